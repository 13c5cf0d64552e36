"""Trajectories into the formats the field's viewers and codes read, with per-particle
observables a viewer can colour by.

Formats (lengths in d, times in tau, velocities in d/tau, masses in raftbox's mass unit;
LAMMPS ``units lj`` reads them as they are):

``gsd``
    HOOMD-blue's GSD (:mod:`gsd.hoomd`; OVITO, HOOMD-blue, freud and VMD read it), one GSD
    frame per exported frame: ``configuration/step`` is raftbox's step,
    ``configuration/dimensions`` 2, ``configuration/box`` a square [L, L, 0, 0, 0, 0]
    about the origin with L = 2 (R_sys + 1 d), large enough for the wall (GSD boxes are
    periodic; the raft never reaches the box's edges). ``particles/position`` (z = 0),
    ``diameter``, ``mass``, ``velocity`` (v_z = 0), ``types`` and ``typeid`` (see the type
    classes below). Per-frame scalars are logged quantities, which OVITO shows as global
    attributes: ``log/raftbox/time`` (tau), ``log/raftbox/frame`` (index in the H5MD
    file), ``log/raftbox/front_radius``, ``log/raftbox/R_T``, ``log/raftbox/R_L`` (d).
    The observables are ``log/particles/<name>`` arrays (N,), which OVITO loads as
    particle properties.
``xyz``
    Extended XYZ (OVITO's and ASE's column format), one block per frame. The comment line
    holds ``Lattice`` (the same square box, 1 d along z), ``Origin``, ``pbc="F F F"``,
    ``Properties=type:I:1:pos:R:3:radius:R:1:mass:R:1:velo:R:3:id:I:1`` followed by the
    observables, ``Time``, ``Step``, ``Frame`` and ``Types`` (the type names, e.g.
    ``"1:d0.80-0.93 2:d0.93-1.07 3:d1.07-1.20"``). The type is a number, as in the LAMMPS
    formats: ASE reads a ``species`` column as chemical elements, which disks are not.
``lammps-dump``
    LAMMPS ``dump custom`` text: per frame ``ITEM: TIME`` (as ``dump_modify time yes``
    writes it), ``ITEM: TIMESTEP``, the count, ``ITEM: BOX BOUNDS ff ff ff`` and
    ``ITEM: ATOMS id type x y z radius vx vy vz mass`` followed by the observables.
``lammps-data``
    One frame as a LAMMPS data file for ``atom_style sphere`` and ``dimension 2``:
    ``Atoms # sphere`` lines ``id type diameter density x y z`` and a ``Velocities``
    section (angular velocities 0: raftbox does not store them). LAMMPS's read_data sets
    mass = density * (pi / 6) diameter^3 for spheres also in 2-D (its documentation: "for
    2d simulations of spheres, this command will treat them as spheres when converting
    density to mass"), so the density written is m / ((pi / 6) d^3) and the masses come out
    as raftbox's. Their moment of inertia is a sphere's (2/5 m a^2) unless the input uses
    ``fix nve/sphere disc``.

Positions and velocities are stored as float32 by raftbox and written with 9 significant
digits (exact for float32); diameters, masses and densities with 17 (exact for float64).

Particle types (``type_by``): ``size`` splits the diameters into ``size_classes`` classes
of equal width between the smallest and largest diameter (one class for equal disks),
named after their range, e.g. ``d0.80-0.93``; ``band`` gives two types per frame,
``outside`` and ``band`` (the observable ``in_band``). A viewer colours by type by default;
any observable can be chosen instead (OVITO: Color coding on that property).

Observables (per particle, per frame):

``local_phi``
    Disk area over the area of the disk's Voronoi cell (:class:`scipy.spatial.Voronoi` of
    the centres, :func:`raftan.voronoi.voronoi_packing`). The wall closes the cells next
    to it: every centre at radius r is mirrored to radius 2 R_sys - r, so a wall cell ends
    on the wall's tangent line at the disk's own angle (a wall cell spanning an angle w at
    the centre overshoots the circle by a factor tan(w/2) / (w/2): below 0.1 % for w < 6
    degrees). Cells that stay unbounded (no wall radius in the file) are NaN. Inside the
    raft cells are not cut: a disk facing the central hole or a crack has a large cell and
    a low ``local_phi``, which is how a viewer shows the free surface. The tessellation
    splits the plane at the bisectors of the centres, not the radical planes of the disks,
    so with unequal diameters a large disk's cell is slightly too small; for equal disks in
    a hexagonal packing in contact it gives pi / (2 sqrt 3) = 0.9069.
``in_band``
    1 when the disk's centre lies between the band edges R_T and R_L of that frame
    (:func:`raftan.analysis.band_edges_at`, the same edges as ``raftan analyze``), else 0
    (0 in every frame where there is no band).
``crack_distance``
    Distance (d) from the disk's centre to the nearest crack face of that frame: the
    faces :class:`raftan.cracks.detector.CrackDetector` fits (segments over each face's extent) with
    the analysis settings. NaN where the frame has no fitted face. ``raftan analyze``
    counts cracks only from the jamming time t* on; the export looks for them in every
    frame that has a band.

Every output is written under a temporary name beside it and renamed when complete, so a
failed export leaves an existing file as it was.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Callable, Iterator, TextIO

import numpy as np

from .analysis import Settings, band_edges_at, crack_detector
from .errors import RaftanError
from .io import Trajectory
from .voronoi import voronoi_packing

__all__ = ["FORMATS", "TYPE_BY", "OBSERVABLES", "ExportError", "select_frames",
           "voronoi_packing", "segment_distance", "FrameData", "Exporter", "export"]

FORMATS = ("gsd", "xyz", "lammps-dump", "lammps-data")
TYPE_BY = ("size", "band")
OBSERVABLES = ("local_phi", "in_band", "crack_distance")
# Margin between the wall and the box edge, d.
BOX_MARGIN = 1.0


class ExportError(RaftanError):
    """The export cannot be done as asked; the message is one line."""


# --------------------------------------------------------------------------- frames
_SLICE = re.compile(r"^\s*(-?\d+)?\s*:\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*)?$")


def select_frames(spec: str | None, time: np.ndarray) -> list[int]:
    """Frame indices for a ``--frames`` spec over frames with times ``time`` (tau, (F,)).

    ``None`` or ``all``: every frame. ``K``: frame K (negative counts from the end).
    ``A:B[:C]``: Python's slice of the frame indices. ``t=T``: the frame nearest to time T
    (tau), which must lie within the run's times. Raises :class:`ExportError` on a spec
    that selects nothing or cannot be read.
    """
    n = int(len(time))
    if n == 0:
        raise ExportError("the file has no complete frame")
    if spec is None or spec.strip() == "all":
        return list(range(n))
    s = spec.strip()
    if s.startswith("t="):
        try:
            t = float(s[2:])
        except ValueError:
            raise ExportError(f"{{spec}} {spec}: expected t=TIME with TIME in tau",
                              params=["spec"]) from None
        if not (np.isfinite(t) and time[0] <= t <= time[-1]):
            raise ExportError(f"{{spec}} {spec}: outside the run's times "
                              f"({time[0]:.6g} to {time[-1]:.6g} tau)", params=["spec"])
        return [int(np.argmin(np.abs(time - t)))]
    if re.fullmatch(r"-?\d+", s):
        k = int(s)
        if not -n <= k < n:
            raise ExportError(f"{{spec}} {spec}: frame out of range (the file has {n} "
                              f"complete frames)", params=["spec"])
        return [k % n]
    m = _SLICE.match(s)
    if m is None:
        raise ExportError(f"{{spec}} {spec}: expected K, A:B:C or t=TIME", params=["spec"])
    start, stop, step = (int(g) if g not in (None, "") else None for g in m.groups())
    if step == 0:
        raise ExportError(f"{{spec}} {spec}: the step of a slice cannot be 0", params=["spec"])
    frames = list(range(n))[slice(start, stop, step)]
    if not frames:
        raise ExportError(f"{{spec}} {spec}: selects no frame (the file has {n} complete "
                          f"frames)", params=["spec"])
    return frames


# --------------------------------------------------------------------------- observables
def segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance from each point (N, 2) to the nearest of the segments (M, 2, 2) (end
    points), in the points' unit; float64 (N,), NaN when M = 0."""
    p = np.asarray(points, dtype=float)
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    if seg.shape[0] == 0:
        return np.full(len(p), np.nan)
    a, b = seg[:, 0], seg[:, 1]                                  # (M, 2)
    ab = b - a
    ab2 = np.einsum("md,md->m", ab, ab)
    ap = p[:, None, :] - a[None, :, :]                           # (N, M, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(ab2 > 0, np.einsum("nmd,md->nm", ap, ab) / ab2, 0.0)
    u = np.clip(u, 0.0, 1.0)
    d = ap - u[:, :, None] * ab[None, :, :]
    return np.sqrt(np.einsum("nmd,nmd->nm", d, d)).min(axis=1)


# --------------------------------------------------------------------------- frames out
@dataclass
class FrameData:
    """One exported frame: arrays (N,) or (N, 2), lengths in d, times in tau."""

    index: int                   # frame index in the H5MD file
    step: int
    time: float
    position: np.ndarray         # (N, 2) float32, d
    velocity: np.ndarray         # (N, 2) float32, d/tau
    typeid: np.ndarray           # (N,) int, 0-based
    observables: dict[str, np.ndarray]   # name -> (N,), empty without observables
    front_radius: float          # d, NaN when the file has none
    R_T: float                   # d, NaN when there is no band (or no observables)
    R_L: float


class Exporter:
    """The frames of a trajectory as written by every format (see the module docstring).

    Parameters
    ----------
    traj : an open trajectory with positions
    type_by : "size" or "band"
    size_classes : number of diameter classes for ``type_by="size"``
    observables : compute local_phi, in_band and crack_distance (needed for "band")
    settings : analysis settings (band edges and the crack detector)
    """

    def __init__(self, traj: Trajectory, *, type_by: str = "size", size_classes: int = 3,
                 observables: bool = True, settings: Settings | None = None) -> None:
        if not traj.has_positions:
            raise ExportError(f"{traj.path}: holds no particle positions (a raftan image "
                              f"result); export needs a raftbox trajectory")
        if type_by not in TYPE_BY:
            raise ExportError(f"unknown type classes {type_by!r} (expected one of "
                              f"{', '.join(TYPE_BY)})")
        if type_by == "band" and not observables:
            raise ExportError("types by band need the observables (give {observables})",
                              params=["observables"])
        if traj.mass is None:
            raise ExportError(f"{traj.path}: no particle masses (/particles/trajectory/mass)")
        if size_classes < 1:
            raise ExportError(f"size classes must be at least 1 (got {size_classes})")
        self.traj = traj
        self.type_by = type_by
        self.observables = observables
        self.settings = settings or Settings()
        self.diameter = np.asarray(traj.diameter, dtype=np.float64)
        self.mass = np.asarray(traj.mass, dtype=np.float64)
        R = traj.system_radius
        if R is None:
            first = traj.positions(0)
            R = float(np.max(np.hypot(first[:, 0], first[:, 1]) + self.diameter / 2))
        self.wall_radius = traj.system_radius
        self.box = 2.0 * (R + BOX_MARGIN)
        if type_by == "size":
            self.size_typeid, self.size_types = _size_classes(self.diameter, size_classes)

    @property
    def type_names(self) -> list[str]:
        return self.size_types if self.type_by == "size" else ["outside", "band"]

    def frames(self, indices: list[int]) -> Iterator[FrameData]:
        """The frames ``indices`` (complete frames, 0-based), in that order."""
        traj = self.traj
        edges = band_edges_at(traj, indices, self.settings) if self.observables else None
        front = traj.observables.get("front_radius")
        det = crack_detector(self.settings)
        for j, i in enumerate(indices):
            pos = traj.positions(i)
            obs: dict[str, np.ndarray] = {}
            R_T = R_L = float("nan")
            if edges is not None:
                R_T, R_L = float(edges.R_T[j]), float(edges.R_L[j])
                rho = np.hypot(pos[:, 0], pos[:, 1])
                band = (rho >= R_T) & (rho <= R_L)          # False where R_T, R_L are NaN
                cracks = det.compute(pos, self.diameter, R_T, R_L)
                faces = [f.segment for c in cracks.cracks for f in c.faces]
                obs = {"local_phi": voronoi_packing(pos, self.diameter, self.wall_radius),
                       "in_band": band.astype(np.int32),
                       "crack_distance": segment_distance(pos, np.array(faces).reshape(-1, 2, 2))}
            typeid = self.size_typeid if self.type_by == "size" else obs["in_band"]
            yield FrameData(index=i, step=int(traj.step[i]), time=float(traj.time[i]),
                            position=pos.astype(np.float32),
                            velocity=traj.velocities(i).astype(np.float32),
                            typeid=np.asarray(typeid, dtype=np.int64), observables=obs,
                            front_radius=float(front[i]) if front is not None else float("nan"),
                            R_T=R_T, R_L=R_L)


def _size_classes(diameter: np.ndarray, k: int) -> tuple[np.ndarray, list[str]]:
    """Equal-width diameter classes: typeid (N,) and names like ``d0.80-0.93``."""
    lo, hi = float(diameter.min()), float(diameter.max())
    if hi - lo <= 1e-9 * max(hi, 1.0):
        return np.zeros(diameter.size, dtype=np.int64), [f"d{lo:.2f}"]
    edges = np.linspace(lo, hi, k + 1)
    typeid = np.clip(np.searchsorted(edges, diameter, side="right") - 1, 0, k - 1)
    return typeid, [f"d{edges[c]:.2f}-{edges[c + 1]:.2f}" for c in range(k)]


# --------------------------------------------------------------------------- writers
def _write_gsd(path: str, ex: Exporter, frames: Iterator[FrameData]) -> None:
    import gsd.hoomd

    n = ex.traj.n_particles
    with gsd.hoomd.open(path, mode="w") as f:
        for fd in frames:
            s = gsd.hoomd.Frame()
            s.configuration.step = fd.step
            s.configuration.dimensions = 2
            s.configuration.box = [ex.box, ex.box, 0.0, 0.0, 0.0, 0.0]
            s.particles.N = n
            s.particles.types = ex.type_names
            s.particles.typeid = fd.typeid.astype(np.uint32)
            s.particles.position = _xyz(fd.position)
            s.particles.velocity = _xyz(fd.velocity)
            s.particles.diameter = ex.diameter.astype(np.float32)
            s.particles.mass = ex.mass.astype(np.float32)
            s.log["raftbox/time"] = np.array([fd.time])
            s.log["raftbox/frame"] = np.array([fd.index], dtype=np.int64)
            for name in ("front_radius", "R_T", "R_L"):
                s.log[f"raftbox/{name}"] = np.array([getattr(fd, name)])
            for name, value in fd.observables.items():
                s.log[f"particles/{name}"] = value.astype(
                    np.int32 if value.dtype.kind == "i" else np.float32)
            f.append(s)


def _xyz(xy: np.ndarray) -> np.ndarray:
    """(N, 2) -> (N, 3) float32 with z = 0."""
    out = np.zeros((len(xy), 3), dtype=np.float32)
    out[:, :2] = xy
    return out


def _obs_columns(fd: FrameData) -> tuple[list[np.ndarray], list[str]]:
    """The observables as columns and their printf formats."""
    cols = [fd.observables[k] for k in OBSERVABLES if k in fd.observables]
    fmts = ["%d" if c.dtype.kind == "i" else "%.7g" for c in cols]
    return cols, fmts


def _write_table(fh: TextIO, columns: list[np.ndarray], fmts: list[str]) -> None:
    """Rows of the columns (N,) with one printf format each; integer columns stay integer."""
    table = np.empty((len(columns[0]), len(columns)), dtype=object)
    for j, c in enumerate(columns):
        table[:, j] = c
    np.savetxt(fh, table, fmt=" ".join(fmts))


def _write_xyz(path: str, ex: Exporter, frames: Iterator[FrameData]) -> None:
    half = 0.5 * ex.box
    legend = " ".join(f"{k + 1}:{t}" for k, t in enumerate(ex.type_names))
    with open(path, "w") as fh:
        for fd in frames:
            cols, fmts = _obs_columns(fd)
            props = "type:I:1:pos:R:3:radius:R:1:mass:R:1:velo:R:3:id:I:1" + "".join(
                f":{k}:{'I' if fd.observables[k].dtype.kind == 'i' else 'R'}:1"
                for k in OBSERVABLES if k in fd.observables)
            n = len(fd.position)
            fh.write(f"{n}\n")
            fh.write(f'Lattice="{ex.box!r} 0 0 0 {ex.box!r} 0 0 0 1" '
                     f'Origin="{-half!r} {-half!r} -0.5" pbc="F F F" Properties={props} '
                     f'Time={fd.time!r} Step={fd.step} Frame={fd.index} Types="{legend}"\n')
            _write_table(fh, [fd.typeid + 1, fd.position[:, 0], fd.position[:, 1],
                              np.zeros(n), 0.5 * ex.diameter, ex.mass, fd.velocity[:, 0],
                              fd.velocity[:, 1], np.zeros(n), np.arange(1, n + 1), *cols],
                         ["%d", "%.9g", "%.9g", "%g", "%.17g", "%.17g", "%.9g", "%.9g", "%g",
                          "%d", *fmts])


def _write_lammps_dump(path: str, ex: Exporter, frames: Iterator[FrameData]) -> None:
    half = 0.5 * ex.box
    with open(path, "w") as fh:
        for fd in frames:
            cols, fmts = _obs_columns(fd)
            n = len(fd.position)
            extra = "".join(f" {k}" for k in OBSERVABLES if k in fd.observables)
            fh.write(f"ITEM: TIME\n{fd.time!r}\nITEM: TIMESTEP\n{fd.step}\n"
                     f"ITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n"
                     f"{-half!r} {half!r}\n{-half!r} {half!r}\n-0.5 0.5\n"
                     f"ITEM: ATOMS id type x y z radius vx vy vz mass{extra}\n")
            _write_table(fh, [np.arange(1, n + 1), fd.typeid + 1, fd.position[:, 0],
                              fd.position[:, 1], np.zeros(n), 0.5 * ex.diameter,
                              fd.velocity[:, 0], fd.velocity[:, 1], np.zeros(n), ex.mass,
                              *cols],
                         ["%d", "%d", "%.9g", "%.9g", "%g", "%.17g", "%.9g", "%.9g", "%g",
                          "%.17g", *fmts])


def _write_lammps_data(path: str, ex: Exporter, frames: Iterator[FrameData]) -> None:
    fd = next(frames)
    n = len(fd.position)
    half = 0.5 * ex.box
    density = ex.mass / (np.pi / 6.0 * ex.diameter ** 3)
    names = ex.type_names
    with open(path, "w") as fh:
        fh.write(f"raftbox {os.path.basename(ex.traj.path)} frame {fd.index} step {fd.step} "
                 f"t = {fd.time!r} tau (raftan export; atom_style sphere, dimension 2, "
                 f"units lj; types: " + ", ".join(f"{k + 1} = {t}" for k, t in enumerate(names))
                 + ")\n\n")
        fh.write(f"{n} atoms\n{len(names)} atom types\n\n"
                 f"{-half!r} {half!r} xlo xhi\n{-half!r} {half!r} ylo yhi\n"
                 f"-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n")
        _write_table(fh, [np.arange(1, n + 1), fd.typeid + 1, ex.diameter, density,
                          fd.position[:, 0], fd.position[:, 1], np.zeros(n)],
                     ["%d", "%d", "%.17g", "%.17g", "%.9g", "%.9g", "%g"])
        fh.write("\nVelocities\n\n")
        zero = np.zeros(n)
        _write_table(fh, [np.arange(1, n + 1), fd.velocity[:, 0], fd.velocity[:, 1], zero,
                          zero, zero, zero], ["%d", "%.9g", "%.9g", "%g", "%g", "%g", "%g"])


_WRITERS: dict[str, Callable[[str, Exporter, Iterator[FrameData]], None]] = {
    "gsd": _write_gsd, "xyz": _write_xyz, "lammps-dump": _write_lammps_dump,
    "lammps-data": _write_lammps_data,
}


def export(traj: Trajectory, path: str, fmt: str, frames: list[int], *,
           type_by: str = "size", size_classes: int = 3, observables: bool = True,
           settings: Settings | None = None,
           progress: Callable[[Iterator[FrameData]], Iterator[FrameData]] | None = None
           ) -> list[int]:
    """Write ``frames`` of ``traj`` to ``path`` in format ``fmt`` (one of :data:`FORMATS`);
    returns the frames written. ``progress`` wraps the frame iterator (a progress bar).
    ``lammps-data`` takes exactly one frame. Raises :class:`ExportError` on bad input."""
    if fmt not in FORMATS:
        raise ExportError(f"unknown format {fmt!r} (expected one of {', '.join(FORMATS)})")
    if fmt == "lammps-data" and len(frames) != 1:
        raise ExportError(f"lammps-data holds one frame ({{frames}} selects {len(frames)}; "
                          f"give one, e.g. {{frames}} -1)", params=["frames"])
    ex = Exporter(traj, type_by=type_by, size_classes=size_classes,
                  observables=observables, settings=settings)
    it = ex.frames(frames)
    if progress is not None:
        it = progress(it)
    directory, name = os.path.split(os.path.abspath(path))
    tmp = os.path.join(directory, f".{name}.partial")
    try:
        # Created here, so that the file gets the permissions the umask gives (the gsd
        # library would create it readable by its owner and group only).
        open(tmp, "w").close()
        _WRITERS[fmt](tmp, ex, it)
        os.replace(tmp, path)
    except OSError as exc:
        raise ExportError(f"{path}: cannot write ({exc.strerror or exc})") from None
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return list(frames)

"""Synthetic trajectories in raftbox's exact file layout, with answers known by construction.

Used by the tests (ground truths) and by :mod:`raftan.bench` (a paper-size file). Nothing
here calls the analysis. Configurations are jittered triangular lattices, whose packing
fraction is known exactly: phi = pi a^2 / (sqrt(3)/2 s^2) for disks of radius a on a
lattice of spacing s. A band frame is a particle-free hole r < R_T, a lattice band at phi_band
for R_T <= r < R_L and an undisturbed lattice at phi_0 out to R_sys, with wedge cracks carved
out of the band: a wedge has its vertex inside the band at radius R_T + depth, its axis along
the inward radial line and faces at +-alpha to it; every disk that touches the wedge is
removed. All lengths in d, times in tau.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

import h5py
import numpy as np

from .io import PHI_RCP

__all__ = ["lattice_spacing", "lattice_disk", "carve_wedges", "band_frame",
           "relaxed_random", "write_trajectory", "BandRun", "band_run", "uniform_run",
           "Wedge", "rough_profile", "porous_band_frame"]

SQRT3_2 = np.sqrt(3.0) / 2.0


def lattice_spacing(phi: float, diameter: float = 1.0) -> float:
    """Triangular-lattice spacing giving packing fraction ``phi`` for monodisperse disks."""
    return float(np.sqrt(np.pi * diameter ** 2 / 4.0 / (phi * SQRT3_2)))


def lattice_disk(r_in: float, r_out: float, phi: float, rng: np.random.Generator,
                 diameter: float = 1.0, jitter: float = 0.3) -> np.ndarray:
    """Centres of a randomly rotated and shifted triangular lattice at packing fraction
    ``phi`` with r_in <= r < r_out, each displaced uniformly by up to ``jitter`` times the
    free gap (s - diameter) / 2 in x and y (so disks never overlap). Returns (n, 2)."""
    if r_out <= r_in:
        return np.zeros((0, 2))
    s = lattice_spacing(phi, diameter)
    n = int(np.ceil(r_out / (s * SQRT3_2))) + 2
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    x = (i + 0.5 * j) * s
    y = j * SQRT3_2 * s
    ang = rng.uniform(0, 2 * np.pi)
    c, sn = np.cos(ang), np.sin(ang)
    off = rng.uniform(-0.5, 0.5, 2) * s
    xr = c * x.ravel() - sn * y.ravel() + off[0]
    yr = sn * x.ravel() + c * y.ravel() + off[1]
    r = np.hypot(xr, yr)
    keep = (r >= r_in) & (r < r_out)
    pts = np.column_stack([xr[keep], yr[keep]])
    gap = max(s - diameter, 0.0) / 2.0
    # Each coordinate moves by at most gap/sqrt(2) so the displacement is at most gap.
    pts += rng.uniform(-1, 1, pts.shape) * jitter * gap / np.sqrt(2.0)
    return pts


def relaxed_random(r_in: float, r_out: float, phi: float, rng: np.random.Generator,
                   diameter: float = 1.0, spread: float = 0.4, iterations: int = 40
                   ) -> np.ndarray:
    """Centres of a disordered dense packing at packing fraction ~``phi`` for disks of
    ``diameter``: a triangular lattice whose sites are displaced at random by up to
    ``spread`` lattice spacings, then relaxed by ``iterations`` steps that push every
    overlapping pair apart (soft repulsion), so overlaps end well below 1% of d at
    phi = 0.8. Returns (n, 2) with r_in <= r < r_out (at construction)."""
    from scipy.spatial import cKDTree

    pts = lattice_disk(r_in, r_out, phi, rng, diameter, 0.0)
    s = lattice_spacing(phi, diameter)
    pts = pts + rng.uniform(-0.5, 0.5, pts.shape) * spread * s
    rad0 = np.hypot(pts[:, 0], pts[:, 1])
    for _ in range(iterations):
        pairs = cKDTree(pts).query_pairs(diameter, output_type="ndarray")
        if len(pairs) == 0:
            break
        i, j = pairs[:, 0], pairs[:, 1]
        dv = pts[i] - pts[j]
        dist = np.maximum(np.hypot(dv[:, 0], dv[:, 1]), 1e-9)
        push = (0.5 * (diameter - dist) / dist)[:, None] * dv * 1.1
        disp = np.zeros_like(pts)
        np.add.at(disp, i, push)
        np.add.at(disp, j, -push)
        pts += disp
    # Keep the region's edges where they were (particles may have moved across them).
    rad = np.hypot(pts[:, 0], pts[:, 1])
    keep = (rad >= r_in) & (rad < r_out) & (np.abs(rad - rad0) < 2 * s)
    return pts[keep]


def carve_wedges(pts: np.ndarray, radius: np.ndarray | float, thetas: Sequence[float],
                 vertex_radius: float, alpha_deg: float) -> np.ndarray:
    """Mask of the disks (centres ``pts`` (n, 2), radii ``radius``) that do NOT touch any
    wedge: vertex at (vertex_radius, theta_k), axis pointing to the centre, half-angle
    alpha. ``thetas`` in radians."""
    keep = np.ones(len(pts), dtype=bool)
    al = np.radians(alpha_deg)
    ca, sa = np.cos(al), np.sin(al)
    a = np.broadcast_to(np.asarray(radius, dtype=float), (len(pts),))
    for th in thetas:
        e = np.array([np.cos(th), np.sin(th)])
        rel = pts - vertex_radius * e
        u = -(rel @ e)                               # along the axis, towards the centre
        v = np.abs(rel @ np.array([-e[1], e[0]]))
        inside = (u > 0) & (v <= u * np.tan(al))
        along = u * ca + v * sa                      # projection onto the face ray
        dist = np.where(along > 0, v * ca - u * sa, np.hypot(u, v))
        near = u < vertex_radius                     # this side of the centre only
        keep &= ~(near & (inside | (dist < a)))
    return keep


def band_frame(R_T: float, R_L: float, R_sys: float, phi_band: float, phi_0: float,
               rng: np.random.Generator, *, crack_thetas: Sequence[float] = (),
               crack_depth: float = 0.0, crack_alpha_deg: float = 20.0,
               diameter: float = 1.0, jitter: float = 0.3, vacancy: float = 0.0,
               disorder: str = "lattice") -> tuple[np.ndarray, np.ndarray]:
    """One band configuration; returns (centres (n, 2), is_outer (n,) bool).

    The band is a jittered lattice (``disorder="lattice"``) or a relaxed random packing
    (``"random"``, see :func:`relaxed_random`); ``vacancy`` removes that fraction of the
    band's disks at random.
    """
    if disorder == "random":
        band = relaxed_random(R_T, R_L, phi_band, rng, diameter)
    else:
        band = lattice_disk(R_T, R_L, phi_band, rng, diameter, jitter)
    if len(crack_thetas):
        band = band[carve_wedges(band, diameter / 2, crack_thetas, R_T + crack_depth,
                                 crack_alpha_deg)]
    if vacancy > 0:
        band = band[rng.random(len(band)) >= vacancy]
    outer = lattice_disk(R_L, R_sys - diameter / 2, phi_0, rng, diameter, jitter)
    pts = np.concatenate([band, outer])
    is_outer = np.concatenate([np.zeros(len(band), bool), np.ones(len(outer), bool)])
    return pts, is_outer


@dataclass
class Wedge:
    """Ground truth of one wedge crack of a porous band (:func:`porous_band_frame`).

    The vertex lies at radius R_T + ``depth`` on the ray at angle ``theta``; the wedge's
    axis points inwards, turned by ``tilt_deg`` from that ray (positive: towards larger
    theta), and its faces make ``alpha_deg`` with the axis, so the cw face (smaller theta)
    makes alpha - tilt and the ccw face alpha + tilt with the radial line through the vertex.
    """

    theta: float                # radians
    alpha_deg: float            # half-opening angle, degrees
    depth: float                # vertex radius - R_T, d
    tilt_deg: float = 0.0       # degrees

    @property
    def face_alphas(self) -> dict[str, float]:
        """Each face's angle to the radial line through the vertex, degrees."""
        return {"cw": self.alpha_deg - self.tilt_deg, "ccw": self.alpha_deg + self.tilt_deg}


def rough_profile(length: float, rms: float, corr: float, rng: np.random.Generator,
                  step: float = 0.25, periodic: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A random height profile h(s) on s in [0, length] d: white noise smoothed by a
    Gaussian of width ``corr`` d, scaled to rms ``rms`` d. Returns (s (m,), h (m,));
    ``periodic`` wraps the smoothing (a closed curve of that perimeter)."""
    from scipy.ndimage import gaussian_filter1d

    m = max(4, int(np.ceil(length / step)) + 1)
    s = np.linspace(0.0, length, m)
    h = gaussian_filter1d(rng.standard_normal(m), corr / step,
                          mode="wrap" if periodic else "reflect")
    sd = h.std()
    return s, (h * (rms / sd) if sd > 0 else h)


def porous_band_frame(R_T: float, R_L: float, R_sys: float, phi_0: float,
                      rng: np.random.Generator, wedges: Sequence[Wedge] = (), *,
                      phi_matrix: float = 0.80, phi_band: float = 0.72,
                      void_diameter: tuple[float, float] = (1.0, 3.0),
                      edge_rms: float = 0.5, face_rms: float = 0.35, corr: float = 1.0,
                      diameter: float = 1.0) -> np.ndarray:
    """A band like the simulated ones: a relaxed random packing at ``phi_matrix`` with
    voids of diameters uniform in ``void_diameter`` (d) cut out until the band, R_T <= r <
    R_L, is at ``phi_band`` before its cracks are cut (disk centres per area); a trailing edge ragged at the grain
    scale, r_edge(theta) = R_T + h (h of rms ``edge_rms`` d and correlation length ``corr``
    d along the edge); wedge cracks (:class:`Wedge`) whose faces are ragged the same way
    (rms ``face_rms``, correlation ``corr``), every disk touching a face's perturbed line
    removed; and an undisturbed lattice at ``phi_0`` out to R_sys. Monodisperse disks of
    ``diameter``. Returns the centres (n, 2), d."""
    a = diameter / 2
    band = relaxed_random(max(R_T - 3 * edge_rms - 1.0, 0.0), R_L, phi_matrix, rng, diameter)
    rho = np.hypot(band[:, 0], band[:, 1])
    th = np.mod(np.arctan2(band[:, 1], band[:, 0]), 2 * np.pi)
    s, h = rough_profile(2 * np.pi * R_T, edge_rms, corr, rng, periodic=True)
    band = band[rho >= R_T + np.interp(th * R_T, s, h)]
    # Voids, placed at random in the uncracked band until its disk count matches phi_band.
    area = np.pi * (R_L ** 2 - R_T ** 2)
    target = int(round(phi_band * area / (np.pi * a * a)))
    alive = np.ones(len(band), bool)
    inside = np.hypot(band[:, 0], band[:, 1]) >= R_T
    from scipy.spatial import cKDTree

    tree = cKDTree(band)
    while (alive & inside).sum() > target:
        rv = 0.5 * rng.uniform(*void_diameter) + a        # centres this close are removed
        r = np.sqrt(rng.uniform(R_T ** 2, R_L ** 2))
        t = rng.uniform(0, 2 * np.pi)
        alive[tree.query_ball_point([r * np.cos(t), r * np.sin(t)], rv)] = False
    band = band[alive]
    for w in wedges:
        band = band[_outside_rough_wedge(band, a, w, R_T, face_rms, corr, rng)]
    outer = lattice_disk(R_L, R_sys - diameter / 2, phi_0, rng, diameter)
    return np.concatenate([band, outer])


def _outside_rough_wedge(pts: np.ndarray, a: float, w: Wedge, R_T: float, rms: float,
                         corr: float, rng: np.random.Generator) -> np.ndarray:
    """Mask of the disks (centres ``pts``, radius ``a``) clear of the wedge ``w`` whose two
    faces are offset along their length by independent rough profiles (:func:`rough_profile`)."""
    e = np.array([np.cos(w.theta), np.sin(w.theta)])
    vertex = (R_T + w.depth) * e
    ax_ang = w.theta + np.pi - np.radians(w.tilt_deg)      # axis, pointing inwards
    ax = np.array([np.cos(ax_ang), np.sin(ax_ang)])
    nrm = np.array([-ax[1], ax[0]])
    rel = pts - vertex
    u = rel @ ax                                           # along the axis
    v = rel @ nrm                                          # across it
    al = np.radians(w.alpha_deg)
    length = R_T + w.depth
    clear = np.ones(len(pts), bool)
    for sign in (1.0, -1.0):
        s, h = rough_profile(length, rms, corr, rng)
        vs = sign * v
        # Signed distance outside the face line through the vertex at angle alpha to the axis.
        along = u * np.cos(al) + vs * np.sin(al)
        dist = vs * np.cos(al) - u * np.sin(al)
        off = np.interp(np.clip(along, 0, length), s, h)
        # A negative offset may leave a disk jutting into the opening, as on real faces.
        cut = (along > 0) & (vs >= 0) & (dist < a + off) & (u < length)
        clear &= ~cut
    clear &= np.hypot(u, v) >= a
    return clear


def _attr(value):
    return np.bytes_(value) if isinstance(value, str) else value


def _write_particles(f: h5py.File, steps: np.ndarray, times: np.ndarray,
                     frames: Sequence[np.ndarray], diameter: np.ndarray, nf: int,
                     compression: int, mass: float) -> None:
    """The H5MD header and /particles/trajectory: every frame's positions (d), the first
    ``nf`` frames' (zero) velocities, the diameters (d) and masses."""
    N = len(diameter)
    h5 = f.create_group("h5md")
    h5.attrs["version"] = np.array([1, 1], dtype=np.int32)
    h5.create_group("author").attrs["name"] = _attr("raftan synthetic")
    cr = h5.create_group("creator")
    cr.attrs["name"] = _attr("raftbox")
    cr.attrs["version"] = _attr("synthetic")
    tr = f.create_group("particles/trajectory")
    box = tr.create_group("box")
    box.attrs["dimension"] = np.int32(3)
    box.attrs["boundary"] = np.array([b"none"] * 3, dtype="S4")
    kw = dict(compression="gzip", compression_opts=compression)
    for name, count in (("position", len(frames)), ("velocity", nf)):
        g = tr.create_group(name)
        g.create_dataset("step", data=steps[:count], maxshape=(None,))
        g.create_dataset("time", data=times[:count], maxshape=(None,))
        ds = g.create_dataset("value", shape=(count, N, 3), dtype=np.float32,
                              maxshape=(None, N, 3), chunks=(1, N, 3), **kw)
        buf = np.zeros((N, 3), dtype=np.float32)
        for k in range(count):
            if name == "position":
                buf[:, :2] = frames[k]
            ds[k] = buf                             # velocities stay zero
    tr.create_dataset("diameter", data=np.asarray(diameter, dtype=np.float64))
    tr.create_dataset("mass", data=np.full(N, mass))


def _write_parameters(f: h5py.File, times: np.ndarray, N: int, engine: str, dt: float,
                      system: dict, surfactant: dict, run: dict, units: dict) -> None:
    """/parameters: raftbox's top-level attributes, its config text and one group per
    section."""
    p = f.create_group("parameters")
    sections = {"system": system, "forces": {"attraction": 1.0, "attraction_range": 0.1,
                                             "friction": 0.0},
                "surfactant": surfactant, "run": run, "units": units}
    config = "\n".join(f"[{s}]\n" + "\n".join(f"{k} = {v}" for k, v in kv.items())
                       for s, kv in sections.items())
    for k, v in {"dimension": 2, "seed": int(system.get("seed", 0)), "engine": engine,
                 "raftbox_version": "synthetic", "box2d_version": "none",
                 "particle_count": N, "t_start": float(times[0]), "dt": dt,
                 "config": config}.items():
        p.attrs[k] = _attr(v)
    for s, kv in sections.items():
        g = p.create_group(s)
        for k, v in kv.items():
            g.attrs[k] = _attr(v)


def write_trajectory(path: str | os.PathLike, times: np.ndarray, frames: Sequence[np.ndarray],
                     diameter: np.ndarray, *, front_radius: np.ndarray,
                     system: dict, surfactant: dict, run: dict | None = None,
                     units: dict | None = None, engine: str = "reference",
                     drop_last: int = 0, compression: int = 4) -> None:
    """Write frames in the raftbox H5MD layout (see :mod:`raftan.io`).

    times : (F,) tau; frames : F arrays (N, 2) in d; diameter : (N,) d;
    front_radius : (F,) d. ``drop_last`` > 0 writes the last frames' positions but not
    their velocities and observables, as a file cut short while being written.
    """
    times = np.asarray(times, dtype=float)
    F, N = len(frames), len(diameter)
    dt = float(run.get("dt", 0.05)) if run else 0.05
    steps = np.round((times - times[0]) / dt).astype(np.int64)
    with h5py.File(path, "w") as f:
        nf = F - drop_last
        _write_particles(f, steps, times, frames, diameter, nf, compression,
                         float(system.get("mass", 1.0)))
        obs = f.create_group("observables")
        K = float(surfactant.get("K", 0.94))
        c = np.sqrt(float(surfactant.get("phi_rcp", PHI_RCP)) / (system["phi_init"] * times))
        for name, val in (("front_radius", np.asarray(front_radius, float)),
                          ("drag_coefficient", c), ("max_overlap", np.zeros(F))):
            g = obs.create_group(name)
            g.create_dataset("step", data=steps[:nf], maxshape=(None,))
            g.create_dataset("time", data=times[:nf], maxshape=(None,))
            g.create_dataset("value", data=val[:nf], maxshape=(None,))
        run = dict(run or {})
        run.setdefault("engine", engine)
        run.setdefault("dt", dt)
        _write_parameters(f, times, N, engine, dt, system, {"K": K, **surfactant}, run,
                          dict(units or {"d": 0.0, "dgamma": 0.0, "mu": 0.0, "rho": 0.0}))


@dataclass
class BandRun:
    """Ground truth of a synthetic band run (what :func:`band_run` built)."""

    path: str
    times: np.ndarray           # (F,) tau
    R_T: np.ndarray             # (F,) d, hole radius (inner edge of the band lattice)
    R_L: np.ndarray             # (F,) d, outer edge of the band lattice
    phi_band: np.ndarray        # (F,) band packing fraction
    exponent: float
    t_jam: float | None
    crack_thetas: np.ndarray    # radians
    crack_alpha_deg: float
    crack_frames: np.ndarray    # (F,) bool: frame has cracks
    n_particles: int
    phi_0: float


def _band_packing(times: np.ndarray, phi_band: float, phi_start: float | None,
                  t_jam: float | None) -> np.ndarray:
    """The band's packing fraction at each of ``times`` (tau): rising linearly in ln t from
    ``phi_start`` to ``phi_band`` at ``t_jam``, then flat (flat throughout without them)."""
    if t_jam is None or phi_start is None:
        return np.full(len(times), phi_band)
    frac = np.clip(np.log(times / times[0]) / np.log(t_jam / times[0]), 0.0, 1.0)
    return phi_start + (phi_band - phi_start) * frac


def _equal_counts(frames: list[np.ndarray], outers: list[np.ndarray], R_L: np.ndarray,
                  rng: np.random.Generator) -> int:
    """Remove random disks of the undisturbed region (``outers``) from each frame, in place,
    down to the smallest frame's count; returns that count. ValueError when a frame has
    too few (its band reaches the wall)."""
    n = min(len(p) for p in frames)
    for k in range(len(frames)):
        extra = len(frames[k]) - n
        if extra:
            cand = np.nonzero(outers[k])[0]
            if cand.size < extra:
                raise ValueError(f"frame {k}: the band reaches the wall (R_L = {R_L[k]:.1f} d)")
            drop = rng.choice(cand, size=extra, replace=False)
            frames[k] = np.delete(frames[k], drop, axis=0)
    return n


def band_run(path: str | os.PathLike, *, R_sys: float = 120.0, phi_0: float = 0.3,
             phi_band: float = 0.8, phi_start: float | None = None, t_jam: float | None = None,
             times: np.ndarray | None = None, R_T0: float = 15.0, exponent: float = 0.75,
             front_exponent: float | None = None, front_factor: float = 1.0, n_cracks: int = 0,
             crack_alpha_deg: float = 20.0, crack_depth_frac: float = 0.6,
             crack_theta0: float = 0.3, vacancy: float = 0.0, disorder: str = "lattice",
             seed: int = 0,
             units: dict | None = None, drop_last: int = 0, frames_written: int | None = None,
             progress=None) -> BandRun:
    """Write a band run and return its ground truth.

    R_T(t) = R_T0 (t / t_0)^exponent. The band packing fraction rises linearly in ln t from
    ``phi_start`` (first frame) to ``phi_band`` at ``t_jam`` and stays there (no rise when
    ``t_jam`` is None). R_L follows from mass conservation, R_L^2 (phi_b - phi_0) =
    phi_b R_T^2, so after jamming R_L and W grow with the same exponent as R_T. Cracks: from
    t_jam on (or always when t_jam is None) ``n_cracks`` wedges at evenly spaced angles
    starting at ``crack_theta0`` (radians), of depth crack_depth_frac * W. The particle
    count is held fixed by removing random disks from the undisturbed region.
    The front radius observable is R_s = front_factor R_T(t) (t/t_0)^(front_exponent -
    exponent).
    ``frames_written`` < len(times) stops after that many frames (a run cut short).
    """
    rng = np.random.default_rng(seed)
    if times is None:
        times = np.geomspace(10.0, 100.0, 12)
    times = np.asarray(times, dtype=float)
    F = len(times)
    R_T = R_T0 * (times / times[0]) ** exponent
    phib = _band_packing(times, phi_band, phi_start, t_jam)
    R_L = R_T * np.sqrt(phib / (phib - phi_0))
    cracked = np.ones(F, bool) if t_jam is None else times >= t_jam
    thetas = (crack_theta0 + 2 * np.pi * np.arange(n_cracks) / max(n_cracks, 1)) % (2 * np.pi)
    frames, outers = [], []
    for k in range(F):
        pts, outer = band_frame(R_T[k], R_L[k], R_sys, phib[k], phi_0, rng,
                                crack_thetas=thetas if cracked[k] else (),
                                crack_depth=crack_depth_frac * (R_L[k] - R_T[k]),
                                crack_alpha_deg=crack_alpha_deg, vacancy=vacancy,
                                disorder=disorder)
        frames.append(pts.astype(np.float32))          # as stored; halves the memory
        outers.append(outer)
        if progress:
            progress(k)
    n = _equal_counts(frames, outers, R_L, rng)
    fe = exponent if front_exponent is None else front_exponent
    front = front_factor * R_T * (times / times[0]) ** (fe - exponent)
    nw = F if frames_written is None else frames_written
    write_trajectory(path, times[:nw], frames[:nw], np.ones(n), front_radius=front[:nw],
                     system={"radius": R_sys, "phi_init": phi_0, "polydispersity": 0.0,
                             "seed": seed, "mass": 1.0},
                     surfactant={"dgamma": 3.0, "K": 0.94, "phi_rcp": PHI_RCP},
                     run={"engine": "reference", "dt": 0.05, "substeps": 1,
                          "stop_time": float(times[-1]), "stop_front_fraction": 0.8,
                          "frames": F, "frame_spacing": "log"},
                     units=units, drop_last=drop_last)
    return BandRun(path=os.fspath(path), times=times[:nw], R_T=R_T[:nw], R_L=R_L[:nw],
                   phi_band=phib[:nw], exponent=exponent, t_jam=t_jam, crack_thetas=thetas,
                   crack_alpha_deg=crack_alpha_deg, crack_frames=cracked[:nw], n_particles=n,
                   phi_0=phi_0)


def uniform_run(path: str | os.PathLike, *, R_sys: float = 60.0, phi: float = 0.4,
                n_frames: int = 2, seed: int = 0) -> float:
    """A uniform lattice packing of a disk (centres within R_sys - d/2), repeated over
    ``n_frames`` frames at t = 1, 2, ...; returns its exact packing fraction phi (the
    lattice's, valid away from the rim)."""
    rng = np.random.default_rng(seed)
    frames = [lattice_disk(0.0, R_sys - 0.5, phi, rng) for _ in range(n_frames)]
    n = min(len(p) for p in frames)
    frames = [p[rng.permutation(len(p))[:n]] if len(p) > n else p for p in frames]
    times = np.arange(1, n_frames + 1, dtype=float)
    write_trajectory(path, times, frames, np.ones(n), front_radius=np.ones(n_frames),
                     system={"radius": R_sys, "phi_init": phi, "polydispersity": 0.0,
                             "seed": seed, "mass": 1.0},
                     surfactant={"dgamma": 3.0, "K": 0.94, "phi_rcp": PHI_RCP})
    return phi

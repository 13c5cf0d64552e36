"""The reader of raftbox trajectories (H5MD 1.1).

The file format this module relies on is specified in docs/output-format.md: natural units
(lengths in d, times in tau) and no ``unit`` attributes; a set of ``/parameters`` keys that
is open (the reader keeps whatever it finds). A file may be read while raftbox writes it, or
after its writer was killed, so such a file is opened with SWMR read access
(:func:`raftan.io.base.open_hdf5`), and the number of *complete* frames is the minimum of
``/checkpoint@frames_complete`` (when present) and the lengths of position/value,
position/time, position/step, velocity/value and the observables' values; frames beyond it
are ignored and counted in :attr:`Trajectory.frames_skipped`. :attr:`Trajectory.completed`
says whether the run finished (None for files without ``/checkpoint``).

What is read is checked against what raftbox can write, so that no number is computed from
a damaged file: declared sizes against the bytes stored, one diameter and mass per particle,
diameters in raftbox's range, finite and increasing times and steps, the parameters the
analysis uses as numbers in their ranges, finite positions inside the wall (each frame as it
is read). Every problem with the input raises :class:`TrajectoryError` with a one-line
message.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Iterator

import h5py
import numpy as np

from ..errors import TrajectoryError
from .base import (H5MD, PHI_RCP, SI_KEYS, Units, check_stored, hdf5_errors, open_hdf5,
                   plain_value, register_reader)

__all__ = ["OBSERVABLES", "STRESS_OBSERVABLES", "VIRIALS", "Trajectory"]

OBSERVABLES = ("front_radius", "drag_coefficient", "max_overlap")
# Written with run.stress (docs/output-format.md#stress): signed, so not among OBSERVABLES.
STRESS_OBSERVABLES = ("wall_force",)
# The per-disk virials of run.stress: (xx, yy, xy) per disk and frame, k d.
VIRIALS = ("contact", "attraction")

# raftbox fails a run whose disk edge passes R_sys + 0.05 d (run.c); positions are stored as
# float32, 0.008 d apart at its largest R_sys.
WALL_TOLERANCE = 0.1
# The parameters the analysis computes with, and the ranges raftbox allows them (params.c):
# (section, key, low, high, low excluded).
NUMERIC_PARAMETERS = (
    ("system", "radius", 5.0, 1.0e5, False),
    ("system", "phi_init", 0.0, 0.7, True),
    ("system", "polydispersity", 0.0, 0.5, False),
    ("surfactant", "phi_rcp", 0.0, 1.0, True),
    *(("units", k, 0.0, np.inf, False) for k in ("d", "dgamma", "mu", "rho", *SI_KEYS)),
)


@dataclass
class Trajectory:
    """A raftbox trajectory opened for reading; frames are read lazily.

    Use as a context manager, or call :meth:`close`. Construct with
    :func:`open_trajectory` or ``Trajectory.open(path)``.

    Attributes
    ----------
    path : str
    n_particles : int
        N, particles per frame.
    frames_stored : int
        Largest frame count over the per-frame datasets.
    n_frames : int
        Complete frames (the minimum length; see the module docstring).
    step : ndarray, int64, shape (n_frames,)
    time : ndarray, float64, shape (n_frames,), tau
    diameter : ndarray, float64, shape (N,), d
    mass : ndarray, float64, shape (N,) or None
    observables : dict[str, ndarray float64 (n_frames,)]
        Whatever of front_radius (d), drag_coefficient, max_overlap (d) the file holds, and
        with run.stress wall_force (k, the total normal force of the wall on the disks).
    parameters : dict
        Top-level attributes of ``/parameters`` as plain Python values.
    sections : dict[str, dict]
        One dict per ``/parameters`` subgroup (INI section), key -> value.
    units : Units
    creator : dict
        ``name`` and ``version`` of the writing program.
    completed : bool or None
        True when raftbox finished the run, False for a run interrupted, failed or still
        going, None when the file does not say (no ``/checkpoint``).
    stop_reason : str or None
        Why the run stopped (``/checkpoint@stop_reason``), None when the file does not say.
    """

    path: str
    _file: h5py.File = field(repr=False)
    n_particles: int
    frames_stored: int
    n_frames: int
    step: np.ndarray
    time: np.ndarray
    diameter: np.ndarray
    mass: np.ndarray | None
    observables: dict[str, np.ndarray]
    parameters: dict[str, Any]
    sections: dict[str, dict[str, Any]]
    units: Units
    creator: dict[str, Any]
    completed: bool | None = None
    stop_reason: str | None = None
    has_positions = True

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, path: str | os.PathLike) -> "Trajectory":
        """Open and validate ``path``; raises :class:`TrajectoryError` on bad input."""
        path = os.fspath(path)
        return cls.read(path, open_hdf5(path))

    @classmethod
    def read(cls, path: str, f: h5py.File) -> "Trajectory":
        """The trajectory in ``f`` (opened by :func:`raftan.io.base.open_hdf5`), validated;
        ``f`` is closed when it raises :class:`TrajectoryError`."""
        try:
            with hdf5_errors(path):
                return cls._from_file(path, f)
        except BaseException:
            f.close()
            raise

    @classmethod
    def _from_file(cls, path: str, f: h5py.File) -> "Trajectory":
        creator, traj, pos = _layout(path, f)
        value = pos["value"]
        n = int(value.shape[1])
        parameters, sections = _parameters(f)
        _check_parameters(path, parameters, sections, n)
        diameter = _per_particle(path, traj, "diameter", n)
        low, high = _diameter_range(sections)
        if not (np.all(diameter >= low) and np.all(diameter <= high)):
            bad = float(diameter[~((diameter >= low) & (diameter <= high))][0])
            raise TrajectoryError(f"{path}: damaged diameters: {bad!r} d, outside raftbox's "
                                  f"[{low:g}, {high:g}] d")
        mass = _per_particle(path, traj, "mass", n) if "mass" in traj else None
        if mass is not None and not np.all((mass > 0) & np.isfinite(mass)):
            raise TrajectoryError(f"{path}: damaged masses: not all finite and positive")
        obs_ds, stored, complete, completed, stop_reason = _frame_counts(path, f, traj, pos)

        for name, ds in (("position/time", pos["time"]), ("position/step", pos["step"]),
                         *((f"observables/{k}", ds) for k, ds in obs_ds.items())):
            check_stored(path, ds, name, slack_chunks=1)
        time = np.asarray(pos["time"][:complete], dtype=np.float64)
        step = np.asarray(pos["step"][:complete], dtype=np.int64)
        complete = _increasing_frames(path, time, step)
        time, step = time[:complete], step[:complete]
        observables = {k: np.asarray(ds[:complete], dtype=np.float64) for k, ds in obs_ds.items()}
        for k, v in observables.items():
            signed = k in STRESS_OBSERVABLES     # a dashpot can pull (reference engine)
            if not np.all(np.isfinite(v) & ((v >= 0) | signed)):
                raise TrajectoryError(f"{path}: damaged observables/{k}: not all finite"
                                      f"{'' if signed else ' and non-negative'}")
        return cls(
            path=path,
            _file=f,
            n_particles=n,
            frames_stored=int(stored),
            n_frames=int(complete),
            step=step,
            time=time,
            diameter=diameter,
            mass=mass,
            observables=observables,
            parameters=parameters,
            sections=sections,
            units=_units(sections.get("units", {})),
            creator=creator,
            completed=completed,
            stop_reason=stop_reason,
        )

    # ------------------------------------------------------------------ access
    @property
    def run_status(self) -> dict[str, Any]:
        """``completed`` (bool or None) and ``stop_reason`` (str or None), for JSON."""
        return {"completed": self.completed, "stop_reason": self.stop_reason}

    @property
    def incomplete_warning(self) -> str | None:
        """One line saying the run did not finish, or None when it did (or the file does
        not say)."""
        if self.completed is not False:
            return None
        reason = self.stop_reason or "unknown"
        if reason == "running":
            reason = "still running, or killed before it could close the file"
        resumable = reason.startswith(("interrupted", "still running"))
        hint = f"; raftbox --resume {self.path} continues it" if resumable else ""
        return f"{self.path}: incomplete run ({reason}): {self.n_frames} complete frames{hint}"

    @property
    def frames_skipped(self) -> int:
        """Stored frames beyond the complete ones (incomplete, not analysed)."""
        return self.frames_stored - self.n_frames

    def param(self, section: str, key: str, default: Any = None) -> Any:
        """Value of ``key`` in INI section ``section`` (``/parameters/<section>``)."""
        return self.sections.get(section, {}).get(key, default)

    @property
    def system_radius(self) -> float | None:
        """R_sys in d, or None when the file does not say."""
        r = self.param("system", "radius")
        return float(r) if r else None

    @property
    def phi_init(self) -> float | None:
        """Initial packing fraction the run was set up with, or None."""
        p = self.param("system", "phi_init")
        return float(p) if p else None

    @property
    def phi_rcp(self) -> float:
        """Random close packing fraction used by the run (:data:`PHI_RCP` when not given)."""
        return float(self.param("surfactant", "phi_rcp") or PHI_RCP)

    def positions(self, frame: int) -> np.ndarray:
        """Particle centres of complete frame ``frame`` (negative counts from the end).

        Returns float64 array of shape (N, 2), in d.
        """
        return self._frame_xy("position", frame)

    def velocities(self, frame: int) -> np.ndarray:
        """Particle velocities of complete frame ``frame`` (negative counts from the end).

        Returns float64 array of shape (N, 2), in d/tau; raises :class:`TrajectoryError`
        when the file holds no velocities.
        """
        return self._frame_xy("velocity", frame)

    @property
    def has_stress(self) -> bool:
        """Whether the file holds the per-disk virials of ``run.stress``."""
        return all(f"/particles/trajectory/virial_{k}/value" in self._file for k in VIRIALS)

    def virial(self, frame: int, kind: str = "contact") -> np.ndarray:
        """Each disk's virial W_i = (1/2) sum_j r_ij (x) f_ij of its ``contact`` forces (the
        wall's included) or its ``attraction`` at complete frame ``frame``
        (docs/output-format.md#stress).

        Returns float64 array of shape (N, 3): W_xx, W_yy, W_xy in k d (compression
        positive: a pressed contact has tr W > 0). Raises :class:`TrajectoryError` when the
        file has no stress (a run without ``run.stress``) or the frame is damaged.
        """
        if kind not in VIRIALS:
            raise ValueError(f"virial kind {kind!r} (expected one of {', '.join(VIRIALS)})")
        if frame < 0:
            frame += self.n_frames
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"frame {frame} out of range (0..{self.n_frames - 1})")
        name = f"/particles/trajectory/virial_{kind}/value"
        if name not in self._file:
            raise TrajectoryError(f"{self.path}: no stress in this file (no {name}; run "
                                  f"raftbox with run.stress = true)")
        with hdf5_errors(self.path, f"cannot read the {kind} virial of frame {frame}"):
            w = np.asarray(self._file[name][frame], dtype=np.float64)
        if w.shape != (self.n_particles, 3) or not np.all(np.isfinite(w)):
            raise TrajectoryError(f"{self.path}: damaged {kind} virial at frame {frame}: "
                                  f"not (N, 3) finite values")
        return w

    def _frame_xy(self, element: str, frame: int) -> np.ndarray:
        """x and y of ``/particles/trajectory/<element>/value`` at one complete frame."""
        if frame < 0:
            frame += self.n_frames
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"frame {frame} out of range (0..{self.n_frames - 1})")
        name = f"/particles/trajectory/{element}/value"
        if name not in self._file:
            raise TrajectoryError(f"{self.path}: no {element} data (no {name})")
        what = "" if element == "position" else f"{element} of "
        with hdf5_errors(self.path, f"cannot read {what}frame {frame}"):
            xy = np.asarray(self._file[name][frame, :, :2], dtype=np.float64)
        if xy.shape != (self.n_particles, 2) or not np.all(np.isfinite(xy)):
            raise TrajectoryError(f"{self.path}: damaged {what}frame {frame}: "
                                  f"not all finite")
        R = self.system_radius
        if element == "position" and R and np.any(
                np.hypot(xy[:, 0], xy[:, 1]) + 0.5 * self.diameter > R + WALL_TOLERANCE):
            raise TrajectoryError(f"{self.path}: damaged frame {frame}: a particle beyond "
                                  f"the wall at R_sys = {R:g} d")
        return xy

    def iter_positions(self, frames: Iterator[int] | list[int] | np.ndarray | None = None
                       ) -> Iterator[tuple[int, np.ndarray]]:
        """Yield (frame index, positions (N, 2) in d) for ``frames`` (default: all)."""
        if frames is None:
            frames = range(self.n_frames)
        for i in frames:
            yield int(i), self.positions(int(i))

    def close(self) -> None:
        if self._file.id.valid:
            self._file.close()

    def __enter__(self) -> "Trajectory":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()




def _layout(path: str, f: h5py.File) -> tuple[dict[str, Any], h5py.Group, h5py.Group]:
    """(creator, /particles/trajectory, its position group) of a file checked to hold the
    groups and datasets of a raftbox trajectory."""
    def need(name: str) -> Any:
        if name not in f:
            raise TrajectoryError(f"{path}: HDF5 file is not a raftbox trajectory (no {name})")
        return f[name]

    h5md = need("/h5md")
    creator = {k: plain_value(v) for k, v in h5md["creator"].attrs.items()} \
        if "creator" in h5md else {}
    name = str(creator.get("name", ""))
    if name and name.lower() != "raftbox":
        raise TrajectoryError(
            f"{path}: HDF5 file is not a raftbox trajectory (written by {name!r})"
        )
    traj = need("/particles/trajectory")
    pos = need("/particles/trajectory/position")
    for sub in ("value", "time", "step"):
        if sub not in pos:
            raise TrajectoryError(
                f"{path}: HDF5 file is not a raftbox trajectory (no position/{sub})"
            )
    value = pos["value"]
    if value.ndim != 3 or value.shape[2] not in (2, 3):
        raise TrajectoryError(
            f"{path}: position/value has shape {value.shape}, expected (frames, N, 3)"
        )
    if "diameter" not in traj:
        raise TrajectoryError(f"{path}: HDF5 file is not a raftbox trajectory (no diameter)")
    return creator, traj, pos


def _frame_counts(path: str, f: h5py.File, traj: h5py.Group, pos: h5py.Group) -> tuple[
        dict[str, h5py.Dataset], int, int, bool | None, str | None]:
    """(observables' value datasets, frames stored, frames complete, completed, stop
    reason): complete is the shortest per-frame dataset, capped by
    ``/checkpoint@frames_complete``."""
    lengths = [pos["value"].shape[0], pos["time"].shape[0], pos["step"].shape[0]]
    if "velocity" in traj and "value" in traj["velocity"]:
        lengths.append(traj["velocity"]["value"].shape[0])
    for kind in VIRIALS:
        if f"virial_{kind}" in traj and "value" in traj[f"virial_{kind}"]:
            ds = traj[f"virial_{kind}"]["value"]
            if ds.ndim != 3 or ds.shape[1:] != pos["value"].shape[1:2] + (3,):
                raise TrajectoryError(f"{path}: virial_{kind}/value has shape {ds.shape}, "
                                      f"expected (frames, N, 3)")
            lengths.append(ds.shape[0])
    obs_ds = {}
    if "observables" in f:
        for key in OBSERVABLES + STRESS_OBSERVABLES:
            if key in f["observables"] and "value" in f["observables"][key]:
                obs_ds[key] = f["observables"][key]["value"]
                lengths.append(obs_ds[key].shape[0])
    complete = min(lengths)
    completed = stop_reason = None
    if "checkpoint" in f:
        status = {k: plain_value(v) for k, v in f["checkpoint"].attrs.items()}
        fc, done = status.get("frames_complete", complete), status.get("completed", 0)
        if not isinstance(fc, int) or fc < 0:
            raise TrajectoryError(f"{path}: damaged /checkpoint@frames_complete (got "
                                  f"{fc!r:.40}, expected a count of frames)")
        if done not in (0, 1):
            raise TrajectoryError(f"{path}: damaged /checkpoint@completed (got {done!r:.40}, "
                                  f"expected 0 or 1)")
        complete = min(complete, fc)
        if "completed" in status:
            completed = bool(done)
        if "stop_reason" in status:
            stop_reason = str(status["stop_reason"])
    return obs_ds, max(lengths), complete, completed, stop_reason


def _parameters(f: h5py.File) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """(``/parameters``' own attributes, one dict per subgroup: INI section -> key -> value)."""
    if "parameters" not in f:
        return {}, {}
    grp = f["parameters"]
    sections = {key: {k: plain_value(v) for k, v in item.attrs.items()}
                for key, item in grp.items() if isinstance(item, h5py.Group)}
    return {k: plain_value(v) for k, v in grp.attrs.items()}, sections


def _units(u: dict[str, Any]) -> Units:
    """The :class:`Units` of a ``/parameters/units`` section."""
    return Units(
        d=float(u.get("d", 0.0) or 0.0),
        dgamma=float(u.get("dgamma", 0.0) or 0.0),
        mu=float(u.get("mu", 0.0) or 0.0),
        rho=float(u.get("rho", 0.0) or 0.0),
        **{k: (float(u[k]) if k in u and u[k] else None) for k in SI_KEYS},
    )


def _check_parameters(path: str, parameters: dict[str, Any],
                      sections: dict[str, dict[str, Any]], n: int) -> None:
    """Refuse a damaged number among :data:`NUMERIC_PARAMETERS`, or a particle count that is
    not the one ``/parameters`` records."""
    for section, key, low, high, open_low in NUMERIC_PARAMETERS:
        value = sections.get(section, {}).get(key)
        if value is None:
            continue
        number = value if isinstance(value, (int, float)) and not isinstance(value, bool) \
            else None
        if number is None or not (low < number if open_low else low <= number) \
                or not number <= high:
            raise TrajectoryError(f"{path}: damaged parameter {section}.{key} (got "
                                  f"{value!r:.40}, expected a number in "
                                  f"{'(' if open_low else '['}{low:g}, {high:g}])")
    count = parameters.get("particle_count")
    if count is not None and count != n:
        raise TrajectoryError(f"{path}: position/value holds {n} particles, /parameters "
                              f"particle_count says {count!r:.40}")
    if n == 0:
        raise TrajectoryError(f"{path}: holds no particles")


def _diameter_range(sections: dict[str, dict[str, Any]]) -> tuple[float, float]:
    """The diameters raftbox draws: uniform in [1 - p, 1 + p], p the polydispersity (at
    most 0.5, the bound when the file does not record it)."""
    p = sections.get("system", {}).get("polydispersity", 0.5)
    return 1.0 - p - 1e-9, 1.0 + p + 1e-9


def _per_particle(path: str, traj: h5py.Group, name: str, n: int) -> np.ndarray:
    """``traj[name]``, one float per particle, its size checked before it is read."""
    ds = traj[name]
    if not isinstance(ds, h5py.Dataset) or ds.shape not in ((n,), (n, 1)):
        shape = ds.shape if isinstance(ds, h5py.Dataset) else "a group"
        raise TrajectoryError(f"{path}: {name} has shape {shape}, expected ({n},) (one per "
                              f"particle)")
    check_stored(path, ds, name)
    values = np.asarray(ds[...], dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(values)):
        raise TrajectoryError(f"{path}: damaged {name}s: not all finite")
    return values


def _increasing_frames(path: str, time: np.ndarray, step: np.ndarray) -> int:
    """How many leading frames have finite, increasing times and steps. A frame slot that was
    extended but not yet written reads as fill (time and step 0) and ends them; any other
    break is damage."""
    good = np.isfinite(time) & (time >= 0) & (step >= 0)
    good[1:] &= (np.diff(time) > 0) & (np.diff(step) > 0)
    complete = int(time.size) if good.all() else int(np.argmin(good))
    if np.any(time[complete:] != 0) or np.any(step[complete:] != 0):
        raise TrajectoryError(f"{path}: damaged times or steps at frame {complete} (got t = "
                              f"{float(time[complete])!r} tau, step {int(step[complete])}; "
                              f"expected finite and increasing)")
    return complete


register_reader(H5MD, Trajectory.read)

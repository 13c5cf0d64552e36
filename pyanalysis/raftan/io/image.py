"""The reader of ``raftan image`` result files (written by
:func:`raftan.imaging.pipeline.process`)."""

from __future__ import annotations

import h5py
import numpy as np

from ..errors import TrajectoryError, one_line
from .base import PHI_RCP, Units, check_stored, hdf5_errors, open_hdf5, register_reader

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "ImageRecord"]

FORMAT_NAME = "raftan-image"
FORMAT_VERSION = 2          # 2: frame times from the sidecar, onset_time for t0_onset


class ImageRecord:
    """A ``raftan image`` result file, readable where a raftbox trajectory is.

    Layout (HDF5)
    -------------
    root attrs : ``format`` = "raftan-image", ``format_version`` = 1, ``raftan_version``,
        ``source``, ``background``, ``fps`` (0: times from a sidecar), ``time_unit`` ("s" or
        "tau"), ``seconds_per_time_unit`` (0: unknown), ``times_from`` (the sidecar's path or
        "--fps F"), ``pixel_d`` (d per pixel), ``pixel_m``,
        ``particle_diameter_m`` (d in m), ``threshold`` and ``threshold_method``
        ("otsu"/"given"), ``centre_px`` (column, row; pixel (i, j) spans [j, j+1) x [i, i+1)),
        ``t0_frame`` (first frame kept), ``onset_time`` (the hole's opening, or frame t0's
        time when t0 was given, on the frames' clock: t = t_start there),
        ``blur_px``, ``R_obs_d`` (observed radius), ``dish_radius_d`` (0: not given), ``dr_d``, ``map_cell_d``, ``map_n_theta``, ``frames_read``, ``frames_written``.
    ``t_start``; ``time`` (F,) in ``time_unit``, t_start at onset_time; ``frame_index`` (F,)
        index in the source.
    ``profile/r_edges`` (K+1,) d; ``profile/phi`` (F, K) phi_theta.
    ``map/r_edges`` (M+1,) d; ``map/phi`` (F, M, n_theta) uint8, phi * 255; column j covers
        theta in [j, j+1) * 2 pi / n_theta, counterclockwise from +x (image right), y up.

    Lengths are in d and times in ``time_unit``: :attr:`units` says 1 d =
    ``particle_diameter_m`` m and one time unit is ``seconds_per_time_unit`` s (unknown: a
    render's frames of a run without physical units).
    """

    has_positions = False
    has_stress = False        # camera frames: no virials (raftan.stress)

    def __init__(self, path: str, f: h5py.File) -> None:
        self.path = path
        self._file = f
        a = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        a = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in a.items()}
        self.attrs = a
        try:
            for name in ("time", "frame_index", "profile/r_edges", "map/r_edges"):
                check_stored(path, f[name], name)
            self.time = np.asarray(f["time"][...], dtype=float)
            self.step = np.asarray(f["frame_index"][...], dtype=np.int64)
            self.r_edges = np.asarray(f["profile/r_edges"][...], dtype=float)
            self.map_r_edges = np.asarray(f["map/r_edges"][...], dtype=float)
            self._phi = f["profile/phi"]
            self._map = f["map/phi"]
        except KeyError as exc:
            raise TrajectoryError(f"{path}: incomplete raftan image file ({one_line(exc)})") \
                from None
        if self.step.shape != self.time.shape or not _increasing(self.time):
            raise TrajectoryError(f"{path}: damaged raftan image file: frame times not finite "
                                  f"and increasing, or not one per frame index")
        for name, edges in (("profile/r_edges", self.r_edges), ("map/r_edges", self.map_r_edges)):
            if edges.size < 2 or not _increasing(edges):
                raise TrajectoryError(f"{path}: damaged raftan image file: {name} not finite "
                                      f"and increasing")
        if self._phi.shape != (self.time.size, self.r_edges.size - 1):
            raise TrajectoryError(f"{path}: damaged raftan image file: profile/phi has shape "
                                  f"{self._phi.shape}, expected ({self.time.size}, "
                                  f"{self.r_edges.size - 1})")
        check_stored(path, self._phi, "profile/phi")
        self.n_frames = self.frames_stored = int(self.time.size)
        self.n_particles = 0
        self.diameter = np.zeros(0)
        self.mass = None
        self.observables: dict[str, np.ndarray] = {}
        self.parameters = {"engine": "image", "source": a.get("source")}
        self.sections = {"system": {"radius": float(a.get("R_obs_d", 0.0))}}
        d_m = float(a.get("particle_diameter_m", 0.0))
        per = float(a.get("seconds_per_time_unit", 1.0))
        self.units = Units(d=d_m, length_m=d_m or None, time_s=per or None)
        self.creator = {"name": "raftan image", "version": a.get("raftan_version")}

    @classmethod
    def open(cls, path: str) -> "ImageRecord":
        """Open ``path``; raises :class:`TrajectoryError` on bad input."""
        return cls.read(path, open_hdf5(path))

    @classmethod
    def read(cls, path: str, f: h5py.File) -> "ImageRecord":
        """The image results in ``f`` (opened by :func:`raftan.io.base.open_hdf5`); ``f`` is
        closed when it raises :class:`TrajectoryError`."""
        try:
            with hdf5_errors(path, "unreadable raftan image file"):
                return cls(path, f)
        except BaseException:
            f.close()
            raise

    frames_skipped = 0
    phi_init = None
    phi_rcp = PHI_RCP
    completed = True
    stop_reason = "images"

    @property
    def run_status(self) -> dict:
        """As :attr:`raftan.io.h5md.Trajectory.run_status`: a complete file of image results."""
        return {"completed": self.completed, "stop_reason": self.stop_reason}

    incomplete_warning = None       # written whole (temporary name, then renamed)

    @property
    def system_radius(self) -> float:
        """The observed radius R_obs, d (the analysis' wall)."""
        return float(self.attrs.get("R_obs_d", 0.0))

    def param(self, section: str, key: str, default=None):
        return self.sections.get(section, {}).get(key, default)

    def positions(self, frame: int) -> np.ndarray:
        raise TrajectoryError(f"{self.path}: a raftan image file holds packing-fraction maps, "
                              "not particle positions")

    def profiles(self, dr: float) -> tuple[np.ndarray, np.ndarray]:
        """(r bin centres (K,) d, phi_theta (F, K)) at bin width ``dr`` (must be the stored one)."""
        stored = float(self.r_edges[1] - self.r_edges[0])
        if abs(stored - dr) > 1e-9 * max(dr, 1.0):
            raise TrajectoryError(f"{self.path}: profiles were measured with {{dr}} {stored:g}; "
                                  f"rerun raftan image with {{dr}} {dr:g} or analyse with "
                                  f"{{dr}} {stored:g}", params=["dr"])
        r = 0.5 * (self.r_edges[1:] + self.r_edges[:-1])
        with hdf5_errors(self.path, "unreadable raftan image file"):
            phi = np.asarray(self._phi[...], dtype=float)
        if not np.all(np.isfinite(phi)):     # (a calibrated image can read slightly below 0)
            raise TrajectoryError(f"{self.path}: damaged raftan image file: profile/phi not "
                                  f"all finite")
        return r, phi

    def polar_map(self, frame: int) -> np.ndarray:
        """phi(r, theta) of ``frame``: float (M, n_theta) in [0, 1] on :attr:`map_r_edges`."""
        return np.asarray(self._map[frame], dtype=np.float32) / np.float32(255.0)

    def close(self) -> None:
        if self._file.id.valid:
            self._file.close()

    def __enter__(self) -> "ImageRecord":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _increasing(x: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(x)) and np.all(np.diff(x) > 0))


register_reader(FORMAT_NAME, ImageRecord.read)

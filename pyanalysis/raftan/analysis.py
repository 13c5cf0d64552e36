"""The full analysis of one trajectory: profiles, band edges, jamming, scaling, cracks, theory.

``Analysis(settings).compute(trajectory)`` returns a :class:`Results`, whose ``to_dict()``
is the JSON document of ``raftan analyze --json`` (keys listed in docs/analysis.md).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from . import __version__, theory
from .cracks.detector import DETECTOR_DEFAULTS, CrackDetector, CrackResult, Track, track_cracks
from .fronts import (BandEdges, Jamming, PowerLaw, Saturation, band_edges, find_jamming,
                     fit_power_law, interp_at, saturation_time)
from .errors import TrajectoryError
from .io import Trajectory
from .profiles import PackingProfile

__all__ = ["Settings", "settings_of", "Results", "Analysis", "save_profiles", "stride_frames",
           "cracks_at", "band_edges_at", "CrackWindow", "window_frames", "profiles_path",
           "wall_contact"]


def stride_frames(first: int, count: int, stride: int) -> list[int]:
    """Frames first, first + stride, ... below count, and the last frame (count - 1)."""
    frames = list(range(first, count, max(1, stride)))
    if frames and frames[-1] != count - 1:
        frames.append(count - 1)
    return frames


def cracks_at(detector: CrackDetector, traj: Trajectory, i: int, edges: BandEdges) -> CrackResult:
    """The cracks of frame i, from the disks or, for a camera-frame result, its polar map."""
    if traj.has_positions:
        return detector.compute(traj.positions(i), traj.diameter, edges.R_T[i], edges.R_L[i])
    return detector.compute_map(traj.polar_map(i), traj.map_r_edges, edges.R_T[i], edges.R_L[i])


def _profile_grid(traj: Trajectory, first: np.ndarray, s: "Settings"
                  ) -> tuple[PackingProfile, float]:
    """The radial grid of every frame's phi_theta: out to the wall or the first frame's
    outermost disk edge (whichever is farther) plus 2 d; and that disk edge, d."""
    extent = (float(np.max(np.hypot(first[:, 0], first[:, 1]) + traj.diameter / 2))
              if len(first) else 1.0)
    return PackingProfile(max(extent, traj.system_radius or 0.0) + 2.0, s.dr), extent


def _undisturbed_phi(traj: Trajectory, r: np.ndarray, phi_first: np.ndarray, extent: float,
                     s: "Settings") -> float:
    """phi_0: phi_init when the file gives it, else the first frame's median phi_theta over
    the outer half of the raft (inside the wall margin)."""
    if traj.phi_init is not None:
        return traj.phi_init
    hi = (traj.system_radius or extent) - s.wall_margin
    sel = (r >= 0.5 * hi) & (r <= hi)
    return float(np.median(phi_first[sel])) if sel.any() else float(np.median(phi_first))


def _edges(traj: Trajectory, r: np.ndarray, phi: np.ndarray, phi_0: float,
           front: np.ndarray | None, s: "Settings") -> BandEdges:
    return band_edges(r, phi, phi_0, smooth=s.smooth, front_radius=front,
                      r_wall=traj.system_radius, min_radius=s.min_radius,
                      wall_margin=s.wall_margin, min_contrast=s.min_contrast)


def band_edges_at(traj: Trajectory, frames: list[int], settings: "Settings | None" = None
                  ) -> BandEdges:
    """R_T, R_L, W of the given complete frames of a trajectory with positions, exactly as
    :meth:`Analysis.compute` finds them for those frames (each frame's edges depend only on
    its own profile, phi_0 and its front radius); arrays (len(frames),)."""
    s = settings or Settings()
    first = traj.positions(0)
    profile, extent = _profile_grid(traj, first, s)
    phi_0 = _undisturbed_phi(traj, profile.r, profile.compute(first, traj.diameter), extent, s)
    phi = np.array([profile.compute(traj.positions(i), traj.diameter) for i in frames])
    front = traj.observables.get("front_radius")
    return _edges(traj, profile.r, phi.reshape(len(frames), profile.n_bins), phi_0,
                  None if front is None else front[frames], s)


def window_frames(time: np.ndarray, t_from: float, stride: int) -> list[int]:
    """The frames with t >= ``t_from`` (tau), every ``stride``-th and the last."""
    return stride_frames(int(np.searchsorted(time, t_from)), time.size, stride)


@dataclass
class CrackWindow:
    """The cracks of the frames from ``t_from`` (tau) on: ``N`` is the median count over
    them, ``alpha_mean`` (degrees) the mean face angle pooled over all their faces. With
    ``t_from`` = t_sat these are what ``raftan ensemble`` measures on each member."""

    t_from: float
    frames: list[int]
    results: list[CrackResult]

    @property
    def N(self) -> float | None:
        return float(np.median([c.n for c in self.results])) if self.results else None

    @property
    def alpha_mean(self) -> float | None:
        """Mean half-opening angle over every primary crack of those frames, degrees."""
        a = [c.crack_alphas for c in self.results if c.crack_alphas.size]
        return float(np.concatenate(a).mean()) if a else None

    def as_dict(self) -> dict[str, Any]:
        return {"t_from": self.t_from, "frames": self.frames,
                "N_series": [c.n for c in self.results], "N": self.N,
                "alpha_mean_deg": self.alpha_mean,
                "n_cracks_measured": int(sum(c.crack_alphas.size for c in self.results))}


@dataclass
class Settings:
    """Analysis parameters (lengths in d, angles in degrees)."""

    dr: float = 0.5                 # phi_theta bin width
    smooth: float = 1.5             # smoothing window for the band edges
    min_radius: float = 3.0         # innermost radius searched for the band peak
    wall_margin: float = 5.0        # band peak searched up to R_sys - wall_margin
    min_contrast: float = 0.05      # peak - phi_0 needed for a band
    sat_tol: float = 0.02           # smallest rise of the peak across a jam_window that counts
    jam_window: float = 0.35        # half-width in ln t of the peak's local slopes
    jam_still: float = 0.25         # the peak rises while its slope exceeds this of its steepest
    min_frames_after: int = 3       # frames needed at or after t*
    fit_from: float = 0.4           # power-law fits over t >= fit_from * t*
    crack_cell: float = DETECTOR_DEFAULTS["cell"]       # polar grid resolution
    crack_dilate: float = DETECTOR_DEFAULTS["dilate"]   # dilation of the disks on the grid
    crack_probe: float = DETECTOR_DEFAULTS["probe"]     # a disk this wide fits through the hole
    crack_edge_tol: float = DETECTOR_DEFAULTS["edge_tol"]  # a crack's mouth within R_T + this
    crack_depth: float = DETECTOR_DEFAULTS["depth_min"]  # tip beyond its mouth and R_T ...
    crack_depth_frac: float = DETECTOR_DEFAULTS["depth_frac"]  # ... by max(depth, frac * W)
    crack_stride: int = 1           # count cracks every this many frames after t*
    crack_persist: int = 3          # a crack exists once seen in this many crack frames
    crack_track_arc: float = 2.0    # a tracked crack moves at most this far a frame (arc)
    alpha_frame: int = -1           # frame for the face angles (negative: from the end)
    hist_bin: float = 5.0           # alpha histogram bin width, degrees
    progress: bool = False          # show progress bars on stderr

    def detector(self) -> CrackDetector:
        return CrackDetector(cell=self.crack_cell, dilate=self.crack_dilate,
                             probe=self.crack_probe, edge_tol=self.crack_edge_tol,
                             depth_min=self.crack_depth, depth_frac=self.crack_depth_frac)


def settings_of(doc: dict[str, Any]) -> Settings:
    """The :class:`Settings` an analysis JSON was made with (keys it lacks at their
    defaults, keys this raftan no longer knows left out)."""
    known = {f.name for f in dataclasses.fields(Settings)}
    return Settings(**{k: v for k, v in (doc.get("settings") or {}).items() if k in known})


@dataclass
class Results:
    """Everything measured on one trajectory, lengths in d, times in tau, angles in degrees
    (the fields with their units: docs/python-api.md; :meth:`to_dict` is the JSON)."""

    path: str
    settings: Settings
    n_particles: int
    frames_stored: int
    frames_skipped: int
    time: np.ndarray                 # (F,) tau
    step: np.ndarray                 # (F,)
    front_radius: np.ndarray | None  # (F,) d
    r: np.ndarray                    # (K,) bin centres, d
    phi: np.ndarray                  # (F, K) phi_theta
    phi_0: float                     # undisturbed packing fraction (phi_init)
    edges: BandEdges
    jamming: Jamming
    saturation: Saturation | None    # t_sat, phi_late (raftan.fronts.saturation_time)
    R_star: float | None             # R_T at t*, d
    W_star: float | None             # W at t*, d
    fits: dict[str, PowerLaw | None]  # R_L, R_T, W, R_s ~ t^exponent over t >= fit_from t*
    crack_frames: list[int]          # frames whose cracks were counted (t* on)
    crack_results: list[CrackResult]
    tracks: list[Track]              # the primary cracks followed through the crack frames
    tracked_counts: list[int]        # N(t): existing tracks alive in each crack frame
    alpha_frame: int | None          # the frame of the face angles alpha
    alpha_result: CrackResult | None  # its cracks (theta, tip_radius, depth, alpha, tilt)
    sat_cracks: CrackWindow | None   # the cracks from t_sat on (as raftan ensemble counts)
    parameters: dict[str, Any]
    units: dict[str, Any]
    phi_rcp: float
    phi_init: float | None
    messages: list[str] = field(default_factory=list)
    saved_to: str | None = None
    run: dict[str, Any] = field(default_factory=lambda: {"completed": None, "stop_reason": None})
    warnings: list[str] = field(default_factory=list)
    # Whether the band's leading edge came within wall_margin of the wall (wall_contact).
    wall: dict[str, Any] = field(default_factory=lambda: {"reached": False})

    # ----------------------------------------------------------------- derived
    @property
    def n_frames(self) -> int:
        return int(self.time.size)

    @property
    def crack_counts(self) -> list[int]:
        """Primary cracks detected in each crack frame (before tracking)."""
        return [c.n for c in self.crack_results]

    @property
    def n_cracks(self) -> int | None:
        """N: the median of N(t), the existing tracked primary cracks, from t* on."""
        counts = self.tracked_counts
        return int(np.median(counts)) if counts else None

    @property
    def alphas(self) -> np.ndarray:
        """Face angles of the alpha frame's primary cracks, degrees."""
        return self.alpha_result.alphas if self.alpha_result else np.zeros(0)

    @property
    def crack_alphas(self) -> np.ndarray:
        """Half-opening angles of the alpha frame's primary cracks, degrees."""
        return self.alpha_result.crack_alphas if self.alpha_result else np.zeros(0)

    def alpha_stats(self) -> dict[str, Any]:
        a, per_crack = self.alphas, self.crack_alphas
        bw = self.settings.hist_bin
        edges = np.arange(-45.0, 90.0 + bw, bw)
        counts = np.histogram(a, bins=edges)[0] if a.size else np.zeros(edges.size - 1, int)
        res = self.alpha_result
        cracks = []
        if res:
            for c in res.cracks:
                fa = {f.side: f for f in c.faces}
                entry = {"theta_deg": c.theta, "tip_radius": c.tip_radius, "depth": c.depth,
                         "mouth_radius": c.mouth_radius, "alpha_deg": c.alpha,
                         "tilt_deg": c.tilt, "asymmetry_deg": c.asymmetry,
                         "sealed": c.sealed}
                for side in ("cw", "ccw"):
                    f = fa.get(side)
                    entry[f"alpha_{side}_deg"] = f.alpha if f else None
                    entry[f"rms_{side}"] = f.rms if f else None
                cracks.append(entry)
        branches = [{"theta_deg": b.theta, "tip_radius": b.tip_radius,
                     "mouth_radius": b.mouth_radius, "parent": b.parent}
                    for b in (res.branches if res else [])]
        return {
            "frame": self.alpha_frame,
            "time": float(self.time[self.alpha_frame]) if self.alpha_frame is not None else None,
            "N": res.n if res else None,
            "n_cracks_measured": int(per_crack.size),
            "mean_deg": float(per_crack.mean()) if per_crack.size else None,
            "std_deg": float(per_crack.std(ddof=1)) if per_crack.size > 1 else None,
            "n_faces": int(a.size),
            "faces_deg": a.tolist(),
            "faces_mean_deg": float(a.mean()) if a.size else None,
            "faces_std_deg": float(a.std(ddof=1)) if a.size > 1 else None,
            "histogram": {"edges_deg": edges.tolist(), "counts": counts.tolist()},
            "cracks": cracks,
            "branches": branches,
        }

    def tracks_dict(self) -> list[dict[str, Any]]:
        """Each tracked primary crack: when it was born, where, and alpha(t) from t* on."""
        out = []
        for t in self.tracks:
            frames = [self.crack_frames[k] for k in t.frames]
            out.append({"born_frame": frames[0], "born_time": float(self.time[frames[0]]),
                        "theta_deg": t.cracks[-1].theta, "frames": frames,
                        "alpha_deg": [c.alpha for c in t.cracks],
                        "depth": [c.depth for c in t.cracks]})
        return out

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (NaN -> null)."""
        j = self.jamming
        counts = self.crack_counts
        e = self.edges
        fits = {k: (v.as_dict() if v else None) for k, v in self.fits.items()}
        doc: dict[str, Any] = {
            "file": self.path,
            "raftan_version": __version__,
            "status": "ok" if j.jammed else "not_jammed",
            "messages": self.messages,
            "warnings": self.warnings,
            "run": self.run,
            "wall": self.wall,
            "frames": {"stored": self.frames_stored, "complete": self.n_frames,
                       "skipped": self.frames_skipped},
            "particles": self.n_particles,
            "parameters": self.parameters,
            "units": self.units,
            "settings": dataclasses.asdict(self.settings),
            "phi_0": self.phi_0,
            "series": {
                "step": self.step.tolist(),
                "time": self.time.tolist(),
                "front_radius": None if self.front_radius is None else self.front_radius.tolist(),
                "phi_peak": e.peak.tolist(),
                "r_peak": e.r_peak.tolist(),
                "R_T": e.R_T.tolist(),
                "R_L": e.R_L.tolist(),
                "W": e.W.tolist(),
            },
            "jamming": {
                "jammed": j.jammed,
                "reason": j.reason or None,
                "phi_star": j.phi_star,
                "t_star": j.t_star,
                "frame_star": j.frame_star,
                "t_star_upper_bound": j.t_star_upper_bound,
                "R_star": self.R_star,
                "W_star": self.W_star,
                "rise_after": j.rise_after,
                "t_knee": j.t_knee,
                "t_star_lo": j.t_star_lo,
                "t_star_hi": j.t_star_hi,
                "rise_rate": j.rise_rate,
                "creep": j.creep,
                "creep_ratio": j.creep_ratio,
                "t_sat": self.saturation.t_sat if self.saturation else None,
                "phi_late": self.saturation.phi_late if self.saturation else None,
            },
            "exponents": fits,
            "cracks": {
                "frames": self.crack_frames,
                "times": [float(self.time[i]) for i in self.crack_frames],
                "N_series": self.tracked_counts,
                "N": self.n_cracks,
                "N_star": self.tracked_counts[0] if self.tracked_counts else None,
                "N_final": self.tracked_counts[-1] if self.tracked_counts else None,
                "N_min": min(self.tracked_counts) if self.tracked_counts else None,
                "N_max": max(self.tracked_counts) if self.tracked_counts else None,
                "born_after_star": (sum(1 for t in self.tracks if t.born > 0
                                        and t.frames[-1] == len(self.crack_frames) - 1)
                                    if self.tracks else None),
                "N_detected_series": counts,
                "branches_series": [len(c.branches) for c in self.crack_results],
                "tracks": self.tracks_dict(),
                "from_t_sat": self.sat_cracks.as_dict() if self.sat_cracks else None,
            },
            "alpha": self.alpha_stats(),
            "theory": theory.compare(self.n_cracks, self.R_star, self.W_star, self.phi_rcp,
                                     self.phi_init),
            "si": self.si(),
            "profile": {"dr": self.settings.dr, "r": self.r.tolist(),
                        "phi_final": self.phi[-1].tolist() if self.n_frames else [],
                        "saved_to": self.saved_to},
        }
        return _clean(doc)

    def si(self) -> dict[str, Any] | None:
        """Times in s and lengths in m, when the file carries physical units."""
        if not self.units.get("physical"):
            return None
        L, T = self.units["length_m"], self.units["time_s"]
        j = self.jamming

        def scale(x, f):
            return None if x is None else x * f

        prefactors = {k: (v.prefactor * L / T ** v.exponent if v else None)
                      for k, v in self.fits.items()}
        return {
            "length_m": L, "time_s": T,
            "t_star_s": scale(j.t_star, T),
            "R_star_m": scale(self.R_star, L),
            "W_star_m": scale(self.W_star, L),
            "time_s_series": (self.time * T).tolist(),
            "R_T_m": (self.edges.R_T * L).tolist(),
            "R_L_m": (self.edges.R_L * L).tolist(),
            "W_m": (self.edges.W * L).tolist(),
            "prefactors_si": prefactors,
        }


def _clean(x: Any) -> Any:
    """Replace NaN/inf by None and numpy scalars by Python ones, recursively."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


class Analysis:
    """Analyse a trajectory with fixed :class:`Settings`; see :meth:`compute`."""

    def __init__(self, settings: Settings | None = None) -> None:
        self.settings = settings or Settings()

    def _bar(self, total: int, desc: str) -> tqdm:
        return tqdm(total=total, desc=desc, unit="frame", file=sys.stderr, leave=False,
                    disable=not self.settings.progress)

    def compute(self, traj: Trajectory) -> Results:
        """Run every measurement on the complete frames of ``traj``."""
        s = self.settings
        F = traj.n_frames
        messages: list[str] = []
        if F == 0:
            raise TrajectoryError(f"{traj.path}: no complete frame to analyse")
        warnings = [w for w in (traj.incomplete_warning,) if w]
        if traj.frames_skipped:
            warnings.append(f"{traj.path}: analysed {F} complete frames, skipped "
                            f"{traj.frames_skipped} incomplete")
        diam = traj.diameter
        R_sys = traj.system_radius
        if traj.has_positions:
            first = traj.positions(0)
            profile, extent = _profile_grid(traj, first, s)
            r = profile.r
            phi = np.empty((F, profile.n_bins))
            with self._bar(F, "profiles") as bar:
                phi[0] = profile.compute(first, diam)
                bar.update()
                for i in range(1, F):
                    phi[i] = profile.compute(traj.positions(i), diam)
                    bar.update()
        else:
            # Packing-fraction maps from images (raftan.imaging.pipeline): the profiles are stored.
            r, phi = traj.profiles(s.dr)
            extent = float(R_sys)

        phi_init = traj.phi_init
        phi_0 = _undisturbed_phi(traj, r, phi[0], extent, s)
        front = traj.observables.get("front_radius")
        edges = _edges(traj, r, phi, phi_0, front, s)
        wall = wall_contact(traj.time, edges.R_L, R_sys, s.wall_margin)
        if wall["reached"]:
            warnings.append(
                f"{traj.path}: the band reaches the wall: R_L = {wall['R_L_max']:.1f} d "
                f"(at t = {wall['t_reached']:.3g} tau it came within {s.wall_margin:g} d of "
                f"the wall at R_sys = {R_sys:g} d); from then on the wall, not the "
                "surfactant alone, confines the band, and the band's peak is searched only "
                f"inside R_sys - {s.wall_margin:g} d: the edges, jamming and cracks of those "
                "frames are not the free raft's (a larger system.radius or a smaller "
                "run.stop_front_fraction keeps the band off the wall)")
        jam = find_jamming(traj.time, edges.peak, phi_0, tol=s.sat_tol,
                           min_frames_after=s.min_frames_after, min_contrast=s.min_contrast,
                           window=s.jam_window, still=s.jam_still)
        saturation = saturation_time(traj.time, edges.peak, phi_0)
        R_star = W_star = None
        fits: dict[str, PowerLaw | None] = {"R_L": None, "R_T": None, "W": None, "R_s": None}
        crack_frames: list[int] = []
        tracks: list[Track] = []
        tracked: list[int] = []
        alpha_frame = None
        sat_frames = (window_frames(traj.time, saturation.t_sat, s.crack_stride)
                      if saturation else [])
        if jam.jammed:
            R_star = interp_at(traj.time, edges.R_T, jam.t_star)
            W_star = interp_at(traj.time, edges.W, jam.t_star)
            t_min = s.fit_from * jam.t_star
            fits = {"R_L": fit_power_law(traj.time, edges.R_L, t_min),
                    "R_T": fit_power_law(traj.time, edges.R_T, t_min),
                    "W": fit_power_law(traj.time, edges.W, t_min),
                    "R_s": fit_power_law(traj.time, front, t_min) if front is not None else None}
            crack_frames = stride_frames(jam.frame_star, F, s.crack_stride)
            alpha_frame = s.alpha_frame + F if s.alpha_frame < 0 else s.alpha_frame
            if not 0 <= alpha_frame < F:
                raise TrajectoryError(f"{traj.path}: alpha frame {s.alpha_frame} out of range "
                                      f"(the file has {F} complete frames)")
        else:
            messages.append(f"{jam.reason}; t*, R*, W*, the exponents, and N and alpha from t* "
                            "on not measured")
        todo = sorted(set(crack_frames) | set(sat_frames)
                      | ({alpha_frame} if alpha_frame is not None else set()))
        det = s.detector()
        found: dict[int, CrackResult] = {}
        with self._bar(len(todo), "cracks") as bar:
            for i in todo:
                found[i] = cracks_at(det, traj, i, edges)
                bar.update()
        crack_results = [found[i] for i in crack_frames]
        alpha_result = found[alpha_frame] if alpha_frame is not None else None
        sat_cracks = (CrackWindow(saturation.t_sat, sat_frames, [found[i] for i in sat_frames])
                      if saturation else None)
        if crack_frames:
            tracks, counts = track_cracks(crack_results, edges.R_T[crack_frames],
                                          persist=s.crack_persist, max_arc=s.crack_track_arc)
            tracked = counts.tolist()

        params = {
            "engine": traj.parameters.get("engine", traj.param("run", "engine")),
            "seed": traj.parameters.get("seed"),
            "raftbox_version": traj.parameters.get("raftbox_version"),
            "raftbox_build": traj.parameters.get("raftbox_build"),
            "R_sys": R_sys,
            "phi_init": phi_init,
            "phi_rcp": traj.phi_rcp,
            "dgamma": traj.param("surfactant", "dgamma"),
            "K": traj.param("surfactant", "K"),
            "t_start": traj.parameters.get("t_start"),
            "dt": traj.parameters.get("dt", traj.param("run", "dt")),
        }
        return Results(
            path=traj.path, settings=s, n_particles=traj.n_particles,
            frames_stored=traj.frames_stored, frames_skipped=traj.frames_skipped,
            time=traj.time, step=traj.step, front_radius=front, r=r, phi=phi,
            phi_0=float(phi_0), edges=edges, jamming=jam, saturation=saturation, R_star=R_star, W_star=W_star,
            fits=fits, crack_frames=crack_frames, crack_results=crack_results,
            tracks=tracks, tracked_counts=tracked,
            alpha_frame=alpha_frame, alpha_result=alpha_result, sat_cracks=sat_cracks,
            parameters=params, wall=wall,
            units=traj.units.as_dict(), phi_rcp=traj.phi_rcp, phi_init=phi_init,
            messages=messages, run=traj.run_status, warnings=warnings)


def wall_contact(time: np.ndarray, R_L: np.ndarray, R_sys: float | None,
                 margin: float) -> dict[str, Any]:
    """Whether the band's leading edge reached the wall: R_L (F,) d against R_sys - margin
    (d; the band peak is searched only inside it). Returns {"reached": bool, "t_reached":
    the first such time, tau, "R_L_max": the largest R_L, d, "R_sys": d, "margin": d};
    nothing is reached without a wall (R_sys None, camera frames of an open field)."""
    finite = np.isfinite(R_L)
    R_max = float(np.max(R_L[finite])) if finite.any() else None
    if not R_sys or R_max is None:
        return {"reached": False, "t_reached": None, "R_L_max": R_max, "R_sys": R_sys,
                "margin": margin}
    near = finite & (np.where(finite, R_L, 0.0) >= R_sys - margin)
    return {"reached": bool(near.any()),
            "t_reached": float(time[np.argmax(near)]) if near.any() else None,
            "R_L_max": R_max, "R_sys": float(R_sys), "margin": float(margin)}


def profiles_path(path: str) -> str:
    """The file :func:`save_profiles` writes for ``path``: ``path`` itself for .npz, .h5 and
    .hdf5, else ``path`` + ".npz"."""
    return path if path.lower().endswith((".npz", ".h5", ".hdf5")) else path + ".npz"


def save_profiles(results: Results, path: str) -> None:
    """Write phi_theta(r, t) and the band-edge series to ``path``: an ``.npz`` file, or HDF5
    for ``.h5``/``.hdf5``. Arrays: r (K,) d, r_edges (K+1,) d, time (F,) tau, phi (F, K),
    R_T, R_L, W, phi_peak (F,)."""
    dr = results.settings.dr
    arrays = {
        "r": results.r,
        "r_edges": np.arange(results.r.size + 1) * dr,
        "time": results.time,
        "step": results.step,
        "phi": results.phi,
        "R_T": results.edges.R_T,
        "R_L": results.edges.R_L,
        "W": results.edges.W,
        "phi_peak": results.edges.peak,
    }
    path = profiles_path(path)
    if path.lower().endswith((".h5", ".hdf5")):
        import h5py

        with h5py.File(path, "w") as f:
            for k, v in arrays.items():
                f.create_dataset(k, data=v, compression="gzip" if v.ndim > 1 else None)
            f.attrs["source"] = results.path
            f.attrs["dr"] = dr
    else:
        np.savez_compressed(path, **arrays)
    results.saved_to = path

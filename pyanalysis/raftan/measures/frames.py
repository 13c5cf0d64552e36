"""What the built-in measures share: which frames they measure, one frame's band edges and
cracks, and the :class:`Context` a pipeline run hands every stage (lengths in d, times
in tau)."""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from tqdm import tqdm

from ..cracks.detector import CrackDetector, CrackResult
from ..fronts import BandEdges, band_edges
from ..io import Trajectory
from ..profiles import PackingProfile
from .results import Results
from .settings import Settings

__all__ = ["Context", "stride_frames", "window_frames", "cracks_at", "crack_detector",
           "profile_grid", "undisturbed_phi", "edges_of", "band_edges_at", "wall_contact"]


def stride_frames(first: int, count: int, stride: int) -> list[int]:
    """Frames first, first + stride, ... below count, and the last frame (count - 1)."""
    frames = list(range(first, count, max(1, stride)))
    if frames and frames[-1] != count - 1:
        frames.append(count - 1)
    return frames


def window_frames(time: np.ndarray, t_from: float, stride: int) -> list[int]:
    """The frames with t >= ``t_from`` (tau), every ``stride``-th and the last."""
    return stride_frames(int(np.searchsorted(time, t_from)), time.size, stride)


def crack_detector(s: Settings) -> CrackDetector:
    """The crack detector of the analysis settings ``s``."""
    return CrackDetector(cell=s.crack_cell, dilate=s.crack_dilate, probe=s.crack_probe,
                         edge_tol=s.crack_edge_tol, depth_min=s.crack_depth,
                         depth_frac=s.crack_depth_frac)


def cracks_at(detector: CrackDetector, traj: Trajectory, i: int, edges: BandEdges) -> CrackResult:
    """The cracks of frame i, from the disks or, for a camera-frame result, its polar map."""
    if traj.has_positions:
        return detector.compute(traj.positions(i), traj.diameter, edges.R_T[i], edges.R_L[i])
    return detector.compute_map(traj.polar_map(i), traj.map_r_edges, edges.R_T[i], edges.R_L[i])


def profile_grid(traj: Trajectory, first: np.ndarray, s: Settings) -> tuple[PackingProfile, float]:
    """The radial grid of every frame's phi_theta: out to the wall or the first frame's
    outermost disk edge (whichever is farther) plus 2 d; and that disk edge, d."""
    extent = (float(np.max(np.hypot(first[:, 0], first[:, 1]) + traj.diameter / 2))
              if len(first) else 1.0)
    return PackingProfile(max(extent, traj.system_radius or 0.0) + 2.0, s.dr), extent


def undisturbed_phi(traj: Trajectory, r: np.ndarray, phi_first: np.ndarray, extent: float,
                    s: Settings) -> float:
    """phi_0: phi_init when the file gives it, else the first frame's median phi_theta over
    the outer half of the raft (inside the wall margin)."""
    if traj.phi_init is not None:
        return traj.phi_init
    hi = (traj.system_radius or extent) - s.wall_margin
    sel = (r >= 0.5 * hi) & (r <= hi)
    return float(np.median(phi_first[sel])) if sel.any() else float(np.median(phi_first))


def edges_of(traj: Trajectory, r: np.ndarray, phi: np.ndarray, phi_0: float,
             front: np.ndarray | None, s: Settings) -> BandEdges:
    """R_T, R_L, W and the peak of every row of ``phi`` (F, K)."""
    return band_edges(r, phi, phi_0, smooth=s.smooth, front_radius=front,
                      r_wall=traj.system_radius, min_radius=s.min_radius,
                      wall_margin=s.wall_margin, min_contrast=s.min_contrast)


def band_edges_at(traj: Trajectory, frames: list[int], settings: Settings | None = None
                  ) -> BandEdges:
    """R_T, R_L, W of the given complete frames of a trajectory with positions, exactly as
    :meth:`raftan.analysis.Analysis.compute` finds them for those frames (each frame's edges
    depend only on its own profile, phi_0 and its front radius); arrays (len(frames),)."""
    s = settings or Settings()
    first = traj.positions(0)
    profile, extent = profile_grid(traj, first, s)
    phi_0 = undisturbed_phi(traj, profile.r, profile.compute(first, traj.diameter), extent, s)
    phi = np.array([profile.compute(traj.positions(i), traj.diameter) for i in frames])
    front = traj.observables.get("front_radius")
    return edges_of(traj, profile.r, phi.reshape(len(frames), profile.n_bins), phi_0,
                    None if front is None else front[frames], s)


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


class Context:
    """One pipeline run: the trajectory, the settings, the Results the stages fill, and
    each frame's cracks detected once however many stages ask for them."""

    def __init__(self, traj: Trajectory, settings: Settings, results: Results) -> None:
        self.traj = traj
        self.settings = settings
        self.results = results
        self._detector = crack_detector(settings)
        self._cracks: dict[int, CrackResult] = {}

    def bar(self, total: int, desc: str) -> tqdm:
        """A progress bar over ``total`` frames (shown with ``settings.progress``)."""
        return tqdm(total=total, desc=desc, unit="frame", file=sys.stderr, leave=False,
                    disable=not self.settings.progress)

    def cracks(self, frames: list[int], desc: str = "cracks") -> list[CrackResult]:
        """The cracks of each of ``frames`` (the band edges must be measured)."""
        todo = sorted(set(frames) - set(self._cracks))
        edges = self.results.edges
        with self.bar(len(todo), desc) as bar:
            for i in todo:
                self._cracks[i] = cracks_at(self._detector, self.traj, i, edges)
                bar.update()
        return [self._cracks[i] for i in frames]

"""The crack estimators measured against synthetic truth: bias and spread of alpha and of N.

A study draws ``bands`` porous, rough bands (:func:`raftan.synthetic.porous_band_frame`)
each cut by ``n_wedges`` wedge cracks of known half-opening angle, tilt and depth, runs a
:class:`raftan.cracks.detector.CrackDetector` on every band and matches the detected cracks to the
wedges: a detected crack belongs to the nearest wedge when its tip lies within
``match_arc`` d (along the arc at R_T) of the wedge's vertex ray, and each wedge takes at
most one crack. Detected cracks left without a wedge are false cracks. A matched crack's
faces are compared side by side (cw with cw) with the wedge's face angles.
All lengths in d, angles in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .. import synthetic as S
from .detector import CrackDetector, CrackResult

__all__ = ["BandDesign", "Match", "draw_wedges", "match_cracks", "Study", "Band", "draw_bands",
           "run_study", "GrowthSeries", "growth_series"]


@dataclass
class BandDesign:
    """How the synthetic bands of a study are drawn (lengths in d, angles in degrees).

    Wedge angles are uniform in ``alpha_range`` (or normal with ``alpha_mean`` and
    ``alpha_std`` when ``alpha_std`` > 0, clipped to ``alpha_range``), tilts normal with
    standard deviation ``tilt_std``, depths uniform in ``depth_range``; the wedges'
    vertices are spread evenly in theta with a random offset and a jitter of a quarter of
    their spacing.
    """

    R_T: float = 50.0
    W: float = 16.0
    R_sys: float = 80.0
    phi_0: float = 0.3
    n_wedges: int = 10
    alpha_range: tuple[float, float] = (10.0, 45.0)
    alpha_mean: float = 30.0
    alpha_std: float = 0.0
    tilt_std: float = 0.0
    depth_range: tuple[float, float] = (1.0, 12.0)
    phi_band: float = 0.72
    edge_rms: float = 1.0
    face_rms: float = 0.4
    corr: float = 1.5


def draw_wedges(design: BandDesign, rng: np.random.Generator) -> list[S.Wedge]:
    """The wedges of one band (see :class:`BandDesign`)."""
    n = design.n_wedges
    lo, hi = design.alpha_range
    if design.alpha_std > 0:
        alpha = np.clip(rng.normal(design.alpha_mean, design.alpha_std, n), lo, hi)
    else:
        alpha = rng.uniform(lo, hi, n)
    tilt = rng.normal(0.0, design.tilt_std, n) if design.tilt_std > 0 else np.zeros(n)
    depth = rng.uniform(*design.depth_range, n)
    step = 2 * np.pi / max(n, 1)
    theta = (rng.uniform(0, 2 * np.pi) + step * np.arange(n)
             + rng.uniform(-0.25, 0.25, n) * step) % (2 * np.pi)
    return [S.Wedge(float(t), float(a), float(d), float(g))
            for t, a, d, g in zip(theta, alpha, depth, tilt)]


@dataclass
class Match:
    """The detected cracks of one band against its wedges."""

    wedges: list[S.Wedge]
    found: list[int | None]                      # per wedge: index of its crack, or None
    false: int                                   # detected cracks matched to no wedge
    face_true: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) degrees
    face_est: np.ndarray = field(default_factory=lambda: np.zeros(0))   # (m,) degrees
    face_depth: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) wedge depth, d


def match_cracks(res: CrackResult, wedges: list[S.Wedge], R_T: float,
                 match_arc: float = 3.0) -> Match:
    """Match the cracks of ``res`` to ``wedges`` (rule in the module docstring)."""
    th_c = np.radians([c.theta for c in res.cracks])
    th_w = np.array([w.theta for w in wedges])
    found: list[int | None] = [None] * len(wedges)
    if th_c.size and th_w.size:
        gap = np.abs(np.angle(np.exp(1j * (th_c[:, None] - th_w[None, :])))) * R_T
        for ci, wi in sorted(zip(*np.nonzero(gap <= match_arc)), key=lambda k: gap[k]):
            if found[wi] is None and ci not in found:
                found[wi] = int(ci)
    ft, fe, fd = [], [], []
    for w, ci in zip(wedges, found):
        if ci is None:
            continue
        truth = w.face_alphas
        for f in res.cracks[ci].faces:
            ft.append(truth[f.side])
            fe.append(f.alpha)
            fd.append(w.depth)
    return Match(wedges, found, len(res.cracks) - sum(c is not None for c in found),
                 np.array(ft), np.array(fe), np.array(fd))


@dataclass
class Study:
    """Matches of every band of a study, pooled (see :func:`run_study`)."""

    design: BandDesign
    matches: list[Match]

    def _cat(self, name: str) -> np.ndarray:
        return np.concatenate([getattr(m, name) for m in self.matches])

    @property
    def face_true(self) -> np.ndarray:
        return self._cat("face_true")

    @property
    def face_est(self) -> np.ndarray:
        return self._cat("face_est")

    @property
    def face_depth(self) -> np.ndarray:
        return self._cat("face_depth")

    def detection(self, depth_edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fraction of the wedges detected per depth bin, and the wedge count per bin;
        both (len(depth_edges) - 1,)."""
        depth = np.array([w.depth for m in self.matches for w in m.wedges])
        hit = np.array([c is not None for m in self.matches for c in m.found])
        k = np.digitize(depth, depth_edges) - 1
        n = np.bincount(k, minlength=depth_edges.size)[:depth_edges.size - 1]
        h = np.bincount(k, weights=hit, minlength=depth_edges.size)[:depth_edges.size - 1]
        return np.divide(h, n, out=np.full(n.size, np.nan), where=n > 0), n

    def summary(self) -> dict[str, float | int | None]:
        """alpha: mean bias (est - true), the estimated faces' std against the true faces'
        std, the rms and std of the per-face error; N: detection rate of the wedges at
        least 3 d deep and of the shallower ones, false cracks per band."""
        t, e = self.face_true, self.face_est
        err = e - t
        depth = np.array([w.depth for m in self.matches for w in m.wedges])
        hit = np.array([c is not None for m in self.matches for c in m.found])

        def rate(sel):
            return float(hit[sel].mean()) if sel.any() else None

        return {
            "bands": len(self.matches),
            "wedges": int(depth.size),
            "faces": int(e.size),
            "alpha_mean_true": float(t.mean()) if t.size else None,
            "alpha_mean_est": float(e.mean()) if e.size else None,
            "alpha_bias": float(err.mean()) if e.size else None,
            "alpha_std_true": float(t.std(ddof=1)) if t.size > 1 else None,
            "alpha_std_est": float(e.std(ddof=1)) if e.size > 1 else None,
            "alpha_err_std": float(err.std(ddof=1)) if e.size > 1 else None,
            "alpha_err_rms": float(np.sqrt(np.mean(err ** 2))) if e.size else None,
            "detected_deep": rate(depth >= 3.0),
            "detected_young": rate(depth < 3.0),
            "false_per_band": float(np.mean([m.false for m in self.matches])),
        }


@dataclass
class Band:
    """One synthetic band: its disk centres (n, 2) d and its wedges."""

    points: np.ndarray
    wedges: list[S.Wedge]


def draw_bands(design: BandDesign | None = None, bands: int = 20, seed: int = 0) -> list[Band]:
    """``bands`` bands of ``design``, band k drawn from seed ``seed`` + k."""
    design = design or BandDesign()
    out = []
    for k in range(bands):
        rng = np.random.default_rng(seed + k)
        wedges = draw_wedges(design, rng)
        pts = S.porous_band_frame(design.R_T, design.R_T + design.W, design.R_sys,
                                  design.phi_0, rng, wedges, phi_band=design.phi_band,
                                  edge_rms=design.edge_rms, face_rms=design.face_rms,
                                  corr=design.corr)
        out.append(Band(pts, wedges))
    return out


def run_study(detector: CrackDetector, bands: list[Band], design: BandDesign) -> Study:
    """Match ``detector``'s cracks on each of ``bands`` (drawn from ``design``) to its
    wedges."""
    R_L = design.R_T + design.W
    matches = [match_cracks(detector.compute(b.points, np.ones(len(b.points)), design.R_T,
                                             R_L), b.wedges, design.R_T) for b in bands]
    return Study(design, matches)


@dataclass
class GrowthSeries:
    """A synthetic band through time whose cracks grow with it (see :func:`growth_series`).

    ``true_n`` (F,) counts the wedges born by each frame; the counts are per frame."""

    R_T: np.ndarray            # (F,) d
    W: np.ndarray              # (F,) d
    true_n: np.ndarray         # (F,) wedges present
    detected: np.ndarray       # (F,) primary cracks detected in each frame
    tracked: np.ndarray        # (F,) N(t): cracks tracked forwards (persisting)


def growth_series(design: BandDesign, frames: int = 8, born: Sequence[int] | None = None,
                  depth0: float = 1.5, growth: float = 2.0, seed: int = 0,
                  detector: CrackDetector | None = None, persist: int = 3) -> GrowthSeries:
    """Frames of a band whose R_T and W grow together by ``growth`` in all (geometrically,
    from design.R_T, design.W) with ``design.n_wedges`` wedges; wedge k appears at frame
    ``born[k]`` (default: all at frame 0) with depth ``depth0`` d and deepens in proportion
    to W afterwards (a crack born young grows self-similarly with the band). Every frame is
    a fresh packing (new voids and roughness) with the same wedge angles, as successive
    frames of a run are to the detector. Runs the detector on every frame and
    :func:`raftan.cracks.detector.track_cracks` over them."""
    from .detector import track_cracks

    detector = detector or CrackDetector()
    rng = np.random.default_rng(seed)
    base = draw_wedges(design, rng)
    n = len(base)
    born_at = np.zeros(n, int) if born is None else np.asarray(born, int)
    scale = growth ** (np.arange(frames) / max(frames - 1, 1))
    R_T, W = design.R_T * scale, design.W * scale
    res, true_n = [], []
    for k in range(frames):
        wedges = [S.Wedge(w.theta, w.alpha_deg, depth0 * scale[k] / scale[b], w.tilt_deg)
                  for w, b in zip(base, born_at) if b <= k]
        true_n.append(len(wedges))
        pts = S.porous_band_frame(R_T[k], R_T[k] + W[k], R_T[k] + W[k] + 3.0, design.phi_0,
                                  rng, wedges, phi_band=design.phi_band,
                                  edge_rms=design.edge_rms, face_rms=design.face_rms,
                                  corr=design.corr)
        d = np.ones(len(pts))
        res.append(detector.compute(pts, d, R_T[k], R_T[k] + W[k]))
    _, tracked = track_cracks(res, R_T, persist=persist)
    return GrowthSeries(R_T, W, np.array(true_n), np.array([r.n for r in res]), tracked)

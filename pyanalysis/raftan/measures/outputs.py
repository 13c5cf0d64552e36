"""What the built-in measures put into ``Results.detail``: one small object per stage.

Read back from an analysis JSON (``Results.from_json``), the fields the JSON does not keep
are None: the profile of every frame but the last, the detected cracks themselves
(outlines, faces, tracks), and the band's stress profiles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..cracks.detector import CrackResult, Track
from ..fronts import Jamming, Saturation
from ..stress import BandStress

__all__ = ["Profiles", "JammingOut", "Cracks", "CrackWindow", "Alpha", "Stress"]


@dataclass
class Profiles:
    """phi_theta(r, t): bin centres ``r`` (K,) d, ``phi`` (F, K) (None when read from a
    JSON), the last frame's ``phi_final`` (K,), and the undisturbed ``phi_0``."""

    r: np.ndarray
    phi: np.ndarray | None
    phi_final: np.ndarray
    phi_0: float


@dataclass
class JammingOut:
    """t*, phi* and the rest of :class:`raftan.fronts.Jamming`, the saturation (t_sat,
    phi_late; None without one), and the band at t*: R* = R_T(t*), W* = W(t*), d."""

    jamming: Jamming
    saturation: Saturation | None
    R_star: float | None
    W_star: float | None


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
class Cracks:
    """The crack frames (from t* on), their detections (None from a JSON), the tracked
    primary cracks (None from a JSON), N(t) of the tracks in each crack frame, and the
    cracks from t_sat on (None without t_sat, or from a JSON)."""

    frames: list[int]
    results: list[CrackResult] | None
    tracks: list[Track] | None
    tracked: list[int]
    window: CrackWindow | None


@dataclass
class Alpha:
    """The alpha frame (None when not measured), its detection (None from a JSON), and its
    primary cracks' half-opening angles and face angles, degrees."""

    frame: int | None
    result: CrackResult | None
    crack_alphas: np.ndarray
    alphas: np.ndarray


@dataclass
class Stress:
    """The band's stress of a ``run.stress`` file (k/d; :mod:`raftan.stress`): ``band``, its
    profiles sigma_rr, sigma_tt and P (F, K) and per-frame series (None when read from a
    JSON, which keeps the series but not the profiles), and ``section``, the JSON block
    ``stress`` (:func:`raftan.stress.stress_summary`)."""

    band: BandStress | None
    section: dict[str, Any]

    @property
    def dr(self) -> float:
        """The annuli's width, d."""
        return float(self.section["dr"])

    @property
    def series(self) -> dict[str, np.ndarray]:
        """The band's series (F,) by name (:data:`raftan.stress.SERIES_KEYS`), NaN where a
        frame has no band."""
        if self.band is not None:
            return self.band.series
        return {k: np.array([np.nan if x is None else x for x in v], dtype=float)
                for k, v in (self.section.get("series") or {}).items()}

"""Everything measured on one trajectory: :class:`Results`, computed by
:class:`raftan.analysis.Analysis` or read back from its JSON (:meth:`Results.from_json`).

The trajectory's description is in the fields (lengths in d, times in tau); each measure's
output is ``detail[name]`` (:mod:`raftan.measures.outputs`); :meth:`Results.to_dict` is the
JSON document, its blocks made by the measures in :func:`~raftan.measures.registry.block_order`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..cracks.detector import CrackResult, Track
from ..fronts import BandEdges, Jamming, PowerLaw, Saturation
from .outputs import Alpha, Cracks, CrackWindow, Profiles, Stress
from .registry import block_order, columns, measure, measures, path_value
from .settings import Settings, settings_of

__all__ = ["Results", "clean"]


def clean(x: Any) -> Any:
    """Replace NaN/inf by None and numpy scalars by Python ones, recursively."""
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _array(values: list[Any] | None) -> np.ndarray | None:
    """A JSON list of numbers as floats, null as NaN (None for no list)."""
    return None if values is None else np.array([np.nan if v is None else v for v in values],
                                                dtype=float)


@dataclass
class Results:
    """One trajectory's analysis. ``stored`` is the JSON document it was read from (None
    when computed); ``detail`` holds each measure's output by measure name;
    ``not_applied`` names the measures that do not apply to the trajectory
    (:attr:`~raftan.measures.registry.Measure.applies`: the band's stress of a file without
    ``run.stress``), whose output is None and whose blocks the JSON leaves out."""

    path: str
    settings: Settings
    n_particles: int
    frames_stored: int
    frames_skipped: int
    time: np.ndarray                 # (F,) tau
    step: np.ndarray                 # (F,)
    front_radius: np.ndarray | None  # (F,) d
    parameters: dict[str, Any]
    units: dict[str, Any]
    phi_rcp: float
    phi_init: float | None
    messages: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    run: dict[str, Any] = field(default_factory=lambda: {"completed": None, "stop_reason": None})
    saved_to: str | None = None
    detail: dict[str, Any] = field(default_factory=dict)
    stored: dict[str, Any] | None = None
    not_applied: tuple[str, ...] = ()

    # ------------------------------------------------------------------ the JSON
    def to_dict(self) -> dict[str, Any]:
        """The JSON document (NaN -> null): every measure's blocks, in document order."""
        if self.stored is not None:
            return self.stored
        return clean({b.key: b.make(self) for b in block_order(self.not_applied)})

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> "Results":
        """The Results an analysis JSON (``raftan analyze --json``) holds; each measure's
        output is restored from its blocks when first asked for, where the JSON keeps it."""
        series, params = doc.get("series") or {}, doc.get("parameters") or {}
        frames = doc.get("frames") or {}
        return cls(path=doc.get("file", ""), settings=settings_of(doc),
                   n_particles=doc.get("particles") or 0,
                   frames_stored=frames.get("stored", 0), frames_skipped=frames.get("skipped", 0),
                   time=_array(series.get("time") or []),
                   step=np.asarray(series.get("step") or [], dtype=int),
                   front_radius=_array(series.get("front_radius")), parameters=params,
                   units=doc.get("units") or {}, phi_rcp=params.get("phi_rcp"),
                   phi_init=params.get("phi_init"), messages=doc.get("messages", []),
                   warnings=doc.get("warnings", []), run=doc.get("run") or {},
                   saved_to=path_value(doc, "profile.saved_to"), stored=doc,
                   not_applied=tuple(m.name for m in measures() if m.applies is not None
                                     and not any(b.key in doc for b in m.blocks)))

    def value(self, path: str) -> Any:
        """The value at dotted ``path`` of the JSON document (None where absent)."""
        return path_value(self.to_dict(), path)

    def columns(self, sweep_only: bool = False) -> dict[str, Any]:
        """Every registered column's value (:func:`~raftan.measures.registry.columns`), by
        column name; None where not measured."""
        doc = self.to_dict()
        return {c.name: path_value(doc, c.path) for c in columns(sweep_only)}

    def stage(self, name: str) -> Any:
        """The output of measure ``name``: computed, or restored from a stored JSON;
        LookupError when the JSON does not hold it; None for a measure that does not apply
        to the trajectory."""
        if name in self.not_applied:
            return None
        if name not in self.detail:
            restore = measure(name).restore if self.stored is not None else None
            if restore is None:
                raise LookupError(f"{self.path}: {name} is not in this analysis (analyse "
                                  "the trajectory for it)")
            self.detail[name] = restore(self)
        return self.detail[name]

    # ------------------------------------------------------------------ typed views
    @property
    def n_frames(self) -> int:
        return int(self.time.size)

    @property
    def profiles(self) -> Profiles:
        return self.stage("profiles")

    @property
    def r(self) -> np.ndarray:
        """Bin centres of phi_theta, d."""
        return self.profiles.r

    @property
    def phi(self) -> np.ndarray:
        """phi_theta(r, t), (F, K); LookupError when read from a JSON (it keeps the last)."""
        if self.profiles.phi is None:
            raise LookupError(f"{self.path}: phi_theta of every frame is not in an analysis "
                              "JSON (its last frame is: phi_final)")
        return self.profiles.phi

    @property
    def phi_0(self) -> float:
        return self.profiles.phi_0

    @property
    def edges(self) -> BandEdges:
        return self.stage("band_edges")

    @property
    def wall(self) -> dict[str, Any]:
        return self.stage("wall")

    @property
    def jamming(self) -> Jamming:
        return self.stage("jamming").jamming

    @property
    def saturation(self) -> Saturation | None:
        return self.stage("jamming").saturation

    @property
    def R_star(self) -> float | None:
        return self.stage("jamming").R_star

    @property
    def W_star(self) -> float | None:
        return self.stage("jamming").W_star

    @property
    def fits(self) -> dict[str, PowerLaw | None]:
        return self.stage("fits")

    @property
    def cracks(self) -> Cracks:
        return self.stage("cracks")

    @property
    def crack_frames(self) -> list[int]:
        return self.cracks.frames

    @property
    def crack_results(self) -> list[CrackResult]:
        return self.cracks.results or []

    @property
    def tracks(self) -> list[Track]:
        return self.cracks.tracks or []

    @property
    def tracked_counts(self) -> list[int]:
        """N(t): existing tracks alive in each crack frame."""
        return self.cracks.tracked

    @property
    def sat_cracks(self) -> CrackWindow | None:
        """The cracks from t_sat on (as raftan ensemble counts)."""
        return self.cracks.window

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
    def alpha(self) -> Alpha:
        return self.stage("alpha")

    @property
    def alpha_frame(self) -> int | None:
        return self.alpha.frame

    @property
    def alpha_result(self) -> CrackResult | None:
        return self.alpha.result

    @property
    def alphas(self) -> np.ndarray:
        """Face angles of the alpha frame's primary cracks, degrees."""
        return self.alpha.alphas

    @property
    def crack_alphas(self) -> np.ndarray:
        """Half-opening angles of the alpha frame's primary cracks, degrees."""
        return self.alpha.crack_alphas

    @property
    def phi_final(self) -> np.ndarray:
        """phi_theta of the last frame, (K,)."""
        return self.profiles.phi_final

    @property
    def stress(self) -> Stress | None:
        """The band's stress (a ``run.stress`` file; None for a file without)."""
        return self.stage("stress")


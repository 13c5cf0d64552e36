"""Ensembles: one configuration run with several seeds, measured as a configuration.

On a small raft t*, N and the crack angle of one run scatter from seed to seed more than
two engines or two time steps differ (docs/analysis.md, "Ensembles"). An ensemble's
statistics estimate the configuration's values, with a standard error, instead of one
realisation's. Times in tau, angles in degrees.

- ``t_sat``: the saturation time (:func:`raftan.fronts.saturation_time`) of the ensemble-mean
  peak series: the members' peaks phi_p(t) averaged frame by frame (each member's series
  interpolated linearly in ln t onto the first member's frame times, over the common range;
  raftbox's frame times depend only on the parameters, so this is normally exact), and
  ``phi_late``, the plateau of that mean series.
  Their standard errors are the jackknife over the members (leave one out, recompute).
- ``N``: for each member the median crack count (:class:`raftan.cracks.detector.CrackDetector`) over
  its frames with t >= t_sat (the ensemble's, every ``crack_stride``-th frame and the last),
  then the mean over members, standard error std / sqrt(k).
- ``alpha``: for each member the mean face angle pooled over the same frames, then the mean
  over members, standard error std / sqrt(k). Pooling over frames uses every face the
  self-similarly growing cracks show; one frame's faces scatter by about 20 degrees.

A single member gives the values without a standard error (None).

:func:`compare_ensembles` sets two ensembles side by side: t_sat and N relatively,
|A - B| / ((A + B) / 2), phi_late and alpha absolutely, each against a tolerance
(:class:`EnsembleTolerances`, defaults those of the cross-model tests, issue 4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .analysis import (CrackWindow, Results, Settings, crack_detector, cracks_at, results_of,
                       window_frames)
from .fronts import saturation_time
from .errors import TrajectoryError
from .io import open_trajectory

__all__ = ["Estimate", "EnsembleResult", "EnsembleTolerances", "mean_estimate",
           "ensemble_saturation", "measure_ensemble", "compare_ensembles"]


@dataclass
class Estimate:
    """An ensemble statistic: ``value`` with its standard error and the members' values."""

    value: float | None
    stderr: float | None
    members: list[float | None]

    def as_dict(self) -> dict:
        return {"value": self.value, "stderr": self.stderr, "members": self.members}


@dataclass
class EnsembleResult:
    """:func:`measure_ensemble`'s statistics of one configuration."""

    paths: list[str]
    t_sat: Estimate
    phi_late: Estimate
    N: Estimate
    alpha: Estimate

    def as_dict(self) -> dict:
        return {"paths": self.paths, "t_sat": self.t_sat.as_dict(),
                "phi_late": self.phi_late.as_dict(), "N": self.N.as_dict(),
                "alpha": self.alpha.as_dict()}


def mean_estimate(values: Sequence[float | None]) -> Estimate:
    """Mean of the members' values with the standard error std(ddof=1) / sqrt(k); a member
    without a value (None) makes the statistic unmeasured (value None)."""
    members = [None if v is None else float(v) for v in values]
    if not members or any(v is None for v in members):
        return Estimate(None, None, members)
    a = np.asarray(members)
    stderr = float(a.std(ddof=1) / np.sqrt(a.size)) if a.size > 1 else None
    return Estimate(float(a.mean()), stderr, members)


def _mean_peak(members: Sequence[Results]) -> tuple[np.ndarray, np.ndarray, float]:
    """The ensemble-mean peak series on the first member's frame times, and mean phi_0."""
    t = members[0].time
    lo = max(float(m.time[0]) for m in members)
    hi = min(float(m.time[-1]) for m in members)
    t = t[(t >= lo * (1 - 1e-12)) & (t <= hi * (1 + 1e-12))]
    if t.size < 4:
        raise TrajectoryError("ensemble: the members share fewer than 4 frame times")
    peaks = []
    for m in members:
        ok = np.isfinite(m.edges.peak) & (m.time > 0)
        peaks.append(np.interp(np.log(t), np.log(m.time[ok]), m.edges.peak[ok]))
    return t, np.mean(peaks, axis=0), float(np.mean([m.phi_0 for m in members]))


def ensemble_saturation(members: Sequence[Results], *, level: float = 0.95,
                        late: float = 0.25) -> tuple[Estimate, Estimate]:
    """(t_sat, phi_late) of the ensemble-mean peak series, each with its jackknife standard
    error; ``members`` holds each member's value (its own series' t_sat and phi_late)."""

    def of(group: Sequence[Results]) -> tuple[float | None, float | None]:
        t, peak, phi_0 = _mean_peak(group)
        s = saturation_time(t, peak, phi_0, level=level, late=late)
        return (None, None) if s is None else (s.t_sat, s.phi_late)

    whole = of(members)
    own = [of([m]) for m in members]
    k = len(members)
    errors: list[float | None] = [None, None]
    if k > 1 and None not in whole:
        leave_one_out = [of([m for j, m in enumerate(members) if j != i]) for i in range(k)]
        for q in range(2):
            values = [v[q] for v in leave_one_out]
            if None not in values:
                a = np.asarray(values, dtype=float)
                errors[q] = float(np.sqrt((k - 1) / k * np.sum((a - a.mean()) ** 2)))
    return (Estimate(whole[0], errors[0], [o[0] for o in own]),
            Estimate(whole[1], errors[1], [o[1] for o in own]))


def measure_ensemble(paths: Sequence[str], settings: Settings | None = None, *,
                     level: float = 0.95, late: float = 0.25) -> EnsembleResult:
    """t_sat, phi_late, N and alpha of the trajectories ``paths``, one configuration's
    members (definitions in the module docstring); a path ending in .json is a member's
    analysis JSON, read back with its own settings (the cracks of the ensemble's t_sat on
    from the trajectory it names). ``settings`` gives the profile, band-edge
    and crack-detector settings and ``crack_stride``. Raises TrajectoryError for an
    unreadable member or members without common frame times."""
    if not paths:
        raise TrajectoryError("ensemble: no trajectory given")
    settings = settings or Settings()
    members = results_of([str(p) for p in paths], settings)
    t_sat, phi_late = ensemble_saturation(members, level=level, late=late)
    counts: list[float | None] = []
    angles: list[float | None] = []
    detector = crack_detector(settings)
    for m in members:
        if t_sat.value is None:
            counts.append(None)
            angles.append(None)
            continue
        frames = window_frames(m.time, t_sat.value, settings.crack_stride)
        if m.sat_cracks is not None and m.sat_cracks.frames == frames:
            window = m.sat_cracks       # the member's own t_sat: counted by its analysis
        else:
            # A member read from its analysis JSON: its cracks from the trajectory it names.
            with open_trajectory(m.path) as trajectory:
                window = CrackWindow(t_sat.value, frames,
                                     [cracks_at(detector, trajectory, i, m.edges)
                                      for i in frames])
        counts.append(window.N)
        angles.append(window.alpha_mean)
    return EnsembleResult([str(p) for p in paths], t_sat, phi_late, mean_estimate(counts),
                          mean_estimate(angles))


@dataclass
class EnsembleTolerances:
    t_sat: float = 0.10     # relative
    phi_late: float = 0.03  # absolute
    n: float = 0.20         # relative
    alpha: float = 4.0      # absolute, degrees


def compare_ensembles(A: EnsembleResult, B: EnsembleResult,
                      tol: EnsembleTolerances | None = None) -> list[dict]:
    """Rows {quantity, a, se_a, b, se_b, difference, relative (difference relative to the
    mean of A and B, else absolute), tolerance, ok, members_a, members_b};
    ok is None when neither side was measured, False when one side was not."""
    tol = tol or EnsembleTolerances()
    rows = []
    for quantity, relative, tolerance in (("t_sat", True, tol.t_sat),
                                          ("phi_late", False, tol.phi_late),
                                          ("N", True, tol.n), ("alpha", False, tol.alpha)):
        ea, eb = getattr(A, quantity), getattr(B, quantity)
        difference = ok = None
        if ea.value is not None and eb.value is not None:
            difference = abs(ea.value - eb.value)
            if relative and ea.value + eb.value > 0:
                difference /= 0.5 * (ea.value + eb.value)
            ok = bool(difference <= tolerance)
        elif ea.value is not None or eb.value is not None:
            ok = False
        rows.append({"quantity": quantity, "a": ea.value, "se_a": ea.stderr, "b": eb.value,
                     "se_b": eb.stderr, "difference": difference, "relative": relative,
                     "tolerance": tolerance,
                     "ok": ok, "members_a": len(ea.members), "members_b": len(eb.members)})
    return rows

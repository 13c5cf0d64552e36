"""Differences between two analysed trajectories, each checked against a tolerance.

Quantities (A and B are two :class:`raftan.analysis.Results`):

- ``phi_final``: mean |phi_A - phi_B| of the final phi_theta profiles over the band,
  r in [min R_T, max R_L] of the two final frames (B's profile interpolated onto A's r).
- ``R_L``, ``R_T``: the largest relative difference |a - b| / ((a + b) / 2) over A's frames in
  the common time range after the transient, t >= fit_from * max(t*_A, t*_B) (without both
  t*, the knees of the peak series, which end the band's formation even in a run whose peak
  still creeps too much to call it jammed; without those, the second half of the common
  range in ln t); B interpolated linearly in t.
  The table's A and B columns show the final peak (phi_final) and final R_L, R_T.
- ``phi_star`` (absolute), ``t_star`` (relative), ``t_sat`` (relative, the saturation time
  of :func:`raftan.fronts.saturation_time`, judged by the t* tolerance), ``N`` (absolute, the
  median counts), ``alpha_mean`` (absolute, degrees: the mean half-opening angle of the
  alpha frame's primary cracks).

A quantity missing on both sides is not compared (ok = None); a difference that cannot be
formed otherwise (missing on one side) fails. Every row says what its difference is
(``difference_is``), whether it is ``relative`` (a fraction, tolerance too) and the ``unit``
of its A and B values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import Results

__all__ = ["Tolerances", "compare_results"]


@dataclass
class Tolerances:
    phi_final: float = 0.03    # mean absolute difference of the final profiles
    front: float = 0.05        # largest relative difference of R_L and R_T
    phi_star: float = 0.03     # absolute
    t_star: float = 0.25       # relative
    n: float = 2.0             # absolute crack count
    alpha: float = 3.0         # absolute, degrees


_RELATIVE = "|A - B| / ((A + B) / 2)"


def _row(quantity: str, a: Any, b: Any, diff: float | None, tol: float, unit: str,
         difference_is: str) -> dict[str, Any]:
    if a is None and b is None:
        ok = None
    elif diff is None or not np.isfinite(diff):
        ok, diff = False, None
    else:
        ok = bool(diff <= tol)
    return {"quantity": quantity, "a": a, "b": b, "unit": unit, "difference": diff,
            "tolerance": tol, "relative": _RELATIVE in difference_is,
            "difference_is": difference_is, "ok": ok}


def _fin(x: np.ndarray) -> float | None:
    v = float(x[-1])
    return v if np.isfinite(v) else None


def _profile_difference(A: Results, B: Results) -> float | None:
    lo = np.nanmin([A.edges.R_T[-1], B.edges.R_T[-1]])
    hi = np.nanmax([A.edges.R_L[-1], B.edges.R_L[-1]])
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        return None
    sel = (A.r >= lo) & (A.r <= hi)
    if not sel.any():
        return None
    pb = np.interp(A.r[sel], B.r, B.phi_final)
    return float(np.mean(np.abs(A.phi_final[sel] - pb)))


def _front_difference(A: Results, B: Results, key: str, fit_from: float
                      ) -> tuple[float | None, float | None]:
    """The largest relative difference of series ``key`` and the time it is taken from."""
    ta, tb = A.time, B.time
    xa, xb = getattr(A.edges, key), getattr(B.edges, key)
    t0, t1 = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if t1 <= t0:
        return None, None
    if A.jamming.t_star and B.jamming.t_star:
        t_after = max(t0, fit_from * max(A.jamming.t_star, B.jamming.t_star))
    elif A.jamming.t_knee and B.jamming.t_knee:
        t_after = max(t0, fit_from * max(A.jamming.t_knee, B.jamming.t_knee))
    else:
        t_after = float(np.sqrt(t0 * t1))
    sel = (ta >= t_after) & (ta <= t1) & np.isfinite(xa)
    okb = np.isfinite(xb)
    if not sel.any() or okb.sum() < 2:
        return None, float(t_after)
    b = np.interp(ta[sel], tb[okb], xb[okb])
    a = xa[sel]
    rel = np.abs(a - b) / (0.5 * (a + b))
    return (float(np.nanmax(rel)) if np.isfinite(rel).any() else None), float(t_after)


def compare_results(A: Results, B: Results, tol: Tolerances | None = None,
                    fit_from: float = 0.4) -> list[dict[str, Any]]:
    """Rows {quantity, a, b, difference, tolerance, ok} comparing A and B."""
    tol = tol or Tolerances()
    ja, jb = A.jamming, B.jamming
    # For the profile and the fronts, a and b show the final frames' peak and edges.
    rows = [_row("phi_final", _fin(A.edges.peak), _fin(B.edges.peak),
                 _profile_difference(A, B), tol.phi_final, "",
                 "mean |phi_A(r) - phi_B(r)| of the final profiles over the band "
                 "(A, B: final peak phi)")]
    for key in ("R_L", "R_T"):
        diff, t_after = _front_difference(A, B, key, fit_from)
        since = (f" over the common time range from t = {t_after:.4g} tau"
                 if t_after is not None else "")
        rows.append(_row(key, _fin(getattr(A.edges, key)), _fin(getattr(B.edges, key)), diff,
                         tol.front, "d", f"largest {_RELATIVE}{since} (A, B: final {key})"))

    def absdiff(a, b):
        return None if a is None or b is None else abs(a - b)

    def reldiff(a, b):
        return None if a is None or b is None or a + b == 0 else abs(a - b) / (0.5 * (a + b))

    sa = A.saturation.t_sat if A.saturation else None
    sb = B.saturation.t_sat if B.saturation else None
    ma = float(A.crack_alphas.mean()) if A.crack_alphas.size else None
    mb = float(B.crack_alphas.mean()) if B.crack_alphas.size else None
    rows += [
        _row("phi_star", ja.phi_star, jb.phi_star, absdiff(ja.phi_star, jb.phi_star),
             tol.phi_star, "", "|A - B|"),
        _row("t_star", ja.t_star, jb.t_star, reldiff(ja.t_star, jb.t_star), tol.t_star, "tau",
             _RELATIVE),
        _row("t_sat", sa, sb, reldiff(sa, sb), tol.t_star, "tau", _RELATIVE),
        _row("N", A.n_cracks, B.n_cracks, absdiff(A.n_cracks, B.n_cracks), tol.n, "cracks",
             "|A - B| of the median counts from t* on"),
        _row("alpha_mean", ma, mb, absdiff(ma, mb), tol.alpha, "deg",
             "|A - B| of the mean crack face angles"),
    ]
    return rows

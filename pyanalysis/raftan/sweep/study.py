"""The study of a sweep: runs grouped over seeds into curves against the swept key (phi_init
when it is swept, else the first swept key that is not the seed: :func:`sweep_axis`), and,
against phi_init, the fitted prefactor C2 of N = C2 * 4 pi phi_RCP / phi_init.

Input rows are those of results.csv (:func:`raftan.sweep.run.point_row`): values are text or
numbers, keyed by raftbox's ``section.key`` names and the result columns. Only rows with
status "ok" (jammed, so R*, W* and N are measured) enter the curves.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .. import theory
from ..io import PHI_RCP

__all__ = ["Stat", "SeriesPoint", "Series", "series_label", "fit_c2", "build_series",
           "write_summary", "sweep_axis", "read_table", "QUANTITIES", "X_KEY", "SEED_KEY"]

X_KEY = "system.phi_init"
SEED_KEY = "system.seed"
# Per-run quantities averaged over seeds; N_strain = 2 pi R*/W* of each run.
QUANTITIES = ("N", "R_star", "W_star", "N_strain", "t_star", "phi_star", "alpha_mean_deg")


@dataclass(frozen=True)
class Stat:
    """Mean and sample standard deviation (ddof 1; 0 for a single run) over ``n`` runs."""

    mean: float
    std: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> "Stat | None":
        v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
        if v.size == 0:
            return None
        return cls(float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0, int(v.size))


@dataclass
class SeriesPoint:
    """One value ``x`` of the series' axis (``Series.x_key``): the statistics of each
    quantity over its runs, and their phi_init when they share one (else None)."""

    x: float
    runs: int
    stats: dict[str, Stat | None]
    phi_init: float | None = None


@dataclass
class Series:
    """Runs sharing every grid value but the axis ``x_key`` and the seed (e.g. one dgamma
    of a sweep over phi_init).

    ``params``: those shared values (section.key -> text); ``C2``/``C2_err``: least-squares
    prefactor of N = C2 * 4 pi phi_RCP/phi_init over the individual runs and its standard
    error (None without two runs with N, and when the axis is not phi_init).
    """

    params: dict[str, str]
    phi_rcp: float
    points: list[SeriesPoint] = field(default_factory=list)
    C2: float | None = None
    C2_err: float | None = None
    x_key: str = X_KEY

    @property
    def label(self) -> str:
        return series_label(self.params)


def series_label(params: dict[str, str]) -> str:
    """A series' legend: its shared grid values ("Δγ = 3 k/d"), or "all runs"."""
    parts = []
    for k, v in params.items():
        if k == "surfactant.dgamma":
            parts.append(f"Δγ = {v} k/d")
        else:
            parts.append(f"{k.partition('.')[2]} = {v}")
    return ", ".join(parts) or "all runs"


def _float(x: Any) -> float | None:
    if x is None or x == "":
        return None
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def fit_c2(phi_init: np.ndarray, n: np.ndarray, phi_rcp: float) -> tuple[float, float] | None:
    """Least-squares C2 for N = C2 * 4 pi phi_rcp / phi_init through the origin, with the
    standard error of the slope; None for fewer than two runs."""
    x = 4.0 * math.pi * phi_rcp / np.asarray(phi_init, float)
    y = np.asarray(n, float)
    if x.size < 2:
        return None
    c2 = float(np.dot(x, y) / np.dot(x, x))
    resid = y - c2 * x
    err = math.sqrt(float(np.dot(resid, resid)) / (x.size - 1) / float(np.dot(x, x)))
    return c2, err


def sweep_axis(grid_keys: list[str], rows: list[dict[str, Any]] | None = None) -> str:
    """The key a sweep's curves run along: phi_init when the grid varies it, else the first
    grid key other than the seed whose values are numbers and vary (in ``rows``, when
    given; without rows every grid key counts as varied), else phi_init (a sweep of seeds
    alone: one point per series)."""
    keys = ([X_KEY] if X_KEY in grid_keys else []) + [k for k in grid_keys
                                                      if k not in (X_KEY, SEED_KEY)]
    for k in keys:
        if rows is None:
            return k
        values = [_float(r.get(k)) for r in rows]
        if all(v is not None for v in values) and len(set(values)) > 1:
            return k
    return X_KEY


def build_series(rows: list[dict[str, Any]], grid_keys: list[str],
                 x_key: str | None = None) -> list[Series]:
    """Group the "ok" rows of the grid into series (every grid key but the axis ``x_key``,
    default :func:`sweep_axis`, and the seed), each a curve over ``x_key`` with statistics
    over seeds (and any other repeat). A variant's rows (a non-empty "variant") belong to
    no series. C2 is fitted only along phi_init."""
    x_key = x_key or sweep_axis(grid_keys, rows)
    by = [k for k in grid_keys if k not in (x_key, SEED_KEY)]
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        if row.get("status") != "ok" or _float(row.get(x_key)) is None or row.get("variant"):
            continue
        groups.setdefault(tuple(str(row.get(k)) for k in by), []).append(row)
    out = []
    for key, members in groups.items():
        phi_rcp = _float(members[0].get("surfactant.phi_rcp")) or PHI_RCP
        s = Series(params=dict(zip(by, key)), phi_rcp=phi_rcp, x_key=x_key)
        per_x: dict[float, list[dict[str, Any]]] = {}
        for row in members:
            per_x.setdefault(_float(row[x_key]), []).append(row)
        for x in sorted(per_x):
            runs = per_x[x]
            values: dict[str, list[float | None]] = {q: [] for q in QUANTITIES}
            for row in runs:
                for q in QUANTITIES:
                    values[q].append(_float(row.get(q)))
                R, W = _float(row.get("R_star")), _float(row.get("W_star"))
                values["N_strain"][-1] = theory.n_strain(R, W) if R is not None and W else None
            phis = {_float(r.get(X_KEY)) for r in runs}
            s.points.append(SeriesPoint(x=x, runs=len(runs),
                                        stats={q: Stat.of(v) for q, v in values.items()},
                                        phi_init=phis.pop() if len(phis) == 1 else None))
        with_n = [(_float(r[X_KEY]), _float(r.get("N"))) for r in members
                  if _float(r.get("N")) is not None and _float(r.get(X_KEY)) is not None]
        if with_n and x_key == X_KEY:
            fit = fit_c2(np.array([p for p, _ in with_n]), np.array([n for _, n in with_n]),
                         phi_rcp)
            if fit:
                s.C2, s.C2_err = fit
        out.append(s)
    return out


def write_summary(path: str | os.PathLike, series: list[Series]) -> None:
    """summary.csv: one row per series and value of its axis, with the series values, the
    axis value, the number of runs, mean and std of every quantity (the std empty for a
    single run: one run has no spread to measure), 4 pi phi_RCP/phi_init (when the point's
    runs share a phi_init) and the series' C2 fit."""
    keys = sorted({k for s in series for k in s.params})
    axes = sorted({s.x_key for s in series}) or [X_KEY]
    cols = keys + axes + ([X_KEY] if X_KEY not in axes else []) + ["runs"]
    for q in QUANTITIES:
        cols += [f"{q}_mean", f"{q}_std"]
    cols += ["N_mass", "C2_fit", "C2_fit_err"]
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for s in series:
            for p in s.points:
                row: list[Any] = [s.params.get(k, "") for k in keys]
                row += [p.x if a == s.x_key else s.params.get(a, "") for a in axes]
                if X_KEY not in axes:
                    row.append("" if p.phi_init is None else p.phi_init)
                row.append(p.runs)
                for q in QUANTITIES:
                    st = p.stats.get(q)
                    row += [st.mean, st.std if st.n > 1 else ""] if st else ["", ""]
                row += ["" if p.phi_init is None else theory.n_mass(s.phi_rcp, p.phi_init),
                        "" if s.C2 is None else s.C2, "" if s.C2_err is None else s.C2_err]
                w.writerow(row)


def read_table(path: str | os.PathLike) -> list[dict[str, Any]]:
    """A sweep's table as rows (column -> value), ready for ``pandas.DataFrame(rows)``:
    ``path`` is a sweep folder (its results.csv, one row per point) or a results.csv or
    summary.csv itself. Numbers come as float, empty fields (unmeasured) as None, the rest
    (status, point names, text values) as str. Units are those of docs/sweeps.md: t_star in
    tau, R_star and W_star in d, alpha_* in degrees, wall_* in s; N, phi_* and exponents are
    dimensionless."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.csv"
    with open(p, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: (None if v == "" else v if _float(v) is None else _float(v))
             for k, v in row.items()} for row in rows]


"""The deliverables of the fidelity study (docs/fidelity.md) from its sweep folder: the
results table with the band measures of :mod:`raftan.bandmeasures`, and its figures.

A study is the sweep file (its [grid] of surfactant.dgamma x system.phi_init x system.seed,
its [centre] and [variants.NAME]) and the folders its points ran into: the sweep's own
folder, and other sweeps' folders whose points are the same configurations (the 200 d
reproduction study's points at dgamma 3 and 6: the same overrides). A point is read from
its folder (point.json, analysis.json, run.h5) as soon as it is finished, so a study still
running gives its partial table: a planned point without a finished folder is "missing",
unless an earlier table of the study (its results.csv) has it finished: run folders are
scratch, the committed table is what a study accumulates across machines and sessions.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import Results, crack_detector
from ..cracks.detector import CrackDetector
from ..io import open_trajectory
from ..jsonfile import read_json
from ..sweep.study import Stat
from .bandmeasures import BandMeasures, band_measures

__all__ = ["Plan", "load_plan", "read_point", "read_previous", "collect", "cracked_boundary",
           "cells", "write_table", "write_markdown", "MEASURES", "FINISHED", "ANALYSIS"]

DGAMMA, PHI, SEED = "surfactant.dgamma", "system.phi_init", "system.seed"
FINISHED = ("ok", "not_jammed")
MEASURES = tuple(f"{k}_{w}" for w in ("final", "star")
                 for k in ("phi_band", "phi_uncracked", "depth_over_W", "cracked_fraction"))
# The columns of raftan analyze's values this table selects (raftan.measures.registry).
ANALYSIS = ("phi_star", "phi_late", "t_star", "R_star", "W_star", "N", "N_final",
            "alpha_mean_deg", "alpha_std_deg", "C2")
# results.csv: the point, then raftan analyze's values, then the band measures.
COLUMNS = ("point", "variant", DGAMMA, PHI, SEED, "status", "source", "sat_tol") + ANALYSIS \
    + MEASURES
# Means over seeds in the tables and figures.
SUMMARY = ("phi_star", "phi_uncracked_final", "N", "depth_over_W_final",
           "cracked_fraction_final", "t_star", "W_star", "phi_late", "N_final")


@dataclass
class Plan:
    """What the sweep file plans: the grid's values (floats), the variants' names, their
    overrides beyond the grid ([set] and the variant's own), and the centre."""

    dgamma: list[float]
    phi_init: list[float]
    seeds: list[int]
    common: dict[str, str]
    centre: dict[str, float]
    variants: dict[str, dict[str, str]] = field(default_factory=dict)

    def points(self) -> list[dict[str, Any]]:
        """Every planned point: {point, variant, dgamma, phi_init, seed}."""
        out = [{"point": f"dgamma={g:g},phi_init={p:g},seed={s}", "variant": "",
                DGAMMA: g, PHI: p, SEED: s}
               for g in self.dgamma for p in self.phi_init for s in self.seeds]
        for name, own in self.variants.items():
            seeds = [int(own[SEED])] if SEED in own else self.seeds
            for s in seeds:
                suffix = "" if SEED in own else f",seed={s}"
                out.append({"point": f"{name}{suffix}", "variant": name,
                            DGAMMA: float(own.get(DGAMMA, self.centre[DGAMMA])),
                            PHI: float(own.get(PHI, self.centre[PHI])), SEED: s})
        return out


def _flat(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A TOML table's values by dotted key (``[grid] surfactant.dgamma = [...]``)."""
    out = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _text(table: dict[str, Any]) -> dict[str, str]:
    return {k: str(v) for k, v in _flat(table).items()}


def load_plan(sweep_file: str | Path) -> Plan:
    """The plan of a fidelity sweep file (docs/sweeps.md); ValueError if it lacks the grid
    keys dgamma, phi_init and seed."""
    with open(sweep_file, "rb") as fh:
        doc = tomllib.load(fh)
    raw = _flat(doc.get("grid", {}))
    missing = [k for k in (DGAMMA, PHI, SEED) if k not in raw]
    if missing:
        raise ValueError(f"[grid] lacks {', '.join(missing)}")
    return Plan(dgamma=[float(x) for x in raw[DGAMMA]], phi_init=[float(x) for x in raw[PHI]],
                seeds=[int(x) for x in raw[SEED]], common=_text(doc.get("set", {})),
                centre={k: float(v) for k, v in _flat(doc.get("centre", {})).items()},
                variants={n: _text(t) for n, t in doc.get("variants", {}).items()})


def _frame_measures(traj, res: Results, k: int, detector: CrackDetector
                    ) -> BandMeasures | None:
    """The band measures of frame ``k`` of the analysis ``res`` (None when its band edges
    are not measured)."""
    R_T, R_L = float(res.edges.R_T[k]), float(res.edges.R_L[k])
    if not R_L > R_T > 0:
        return None
    frame = int(np.argmin(np.abs(traj.time - res.time[k])))
    return band_measures(traj.positions(frame), traj.diameter, R_T, R_L, detector=detector)


def read_point(folder: Path, measures: bool = True) -> dict[str, Any] | None:
    """The row of a finished point folder (None if it is not finished): its grid values,
    status, raftan analyze's values and, with ``measures``, the band measures of its last
    frame and of t* (frame_star) from run.h5 with the analysis's crack settings."""
    record = read_json(folder / "point.json")
    if not record or record.get("status") not in FINISHED:
        return None
    doc = read_json(folder / "analysis.json")
    if doc is None:
        return None
    res = Results.from_json(doc)
    values = res.columns()
    row: dict[str, Any] = {
        "status": record["status"], "source": str(folder),
        "overrides": record.get("overrides", {}),
        "sat_tol": (record.get("settings") or doc.get("settings", {})).get("sat_tol"),
        **{k: values[k] for k in ANALYSIS}}
    if measures and (folder / "run.h5").exists():
        det = crack_detector(res.settings)
        with open_trajectory(folder / "run.h5") as traj:
            for k, suffix in ((res.n_frames - 1, "_final"), (res.jamming.frame_star, "_star")):
                m = _frame_measures(traj, res, k, det) if k is not None else None
                if m is not None:
                    row.update(m.as_dict(suffix))
    return row


def _same(a: dict[str, str], b: dict[str, str]) -> bool:
    """Two override sets naming the same configuration (numbers compared as numbers)."""
    if a.keys() != b.keys():
        return False
    for k in a:
        try:
            if not math.isclose(float(a[k]), float(b[k])):
                return False
        except ValueError:
            if a[k] != b[k]:
                return False
    return True


def _expected_overrides(plan: Plan, p: dict[str, Any]) -> dict[str, str]:
    own = plan.variants.get(p["variant"], {})
    return {**plan.common, **own, DGAMMA: str(p[DGAMMA]), PHI: str(p[PHI]), SEED: str(p[SEED])}


def read_previous(plan: Plan, path: str | Path) -> dict[str, dict[str, Any]]:
    """The finished rows of an earlier results.csv of this study (:func:`write_table`), by
    point name, numbers as floats. ValueError when a row's point is not planned, or names
    other grid values than the plan's point of that name (a table of another study)."""
    planned = {p["point"]: p for p in plan.points()}
    out = {}
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        if not reader.fieldnames or "point" not in reader.fieldnames:
            raise ValueError("not a results.csv of raftan fidelity (no point column)")
        for row in reader:
            want = planned.get(row["point"])
            if want is None:
                raise ValueError(f"point {row['point']!r} is not planned by this study")
            for key in (DGAMMA, PHI, SEED):
                if _num(row.get(key)) != float(want[key]):
                    raise ValueError(f"point {row['point']!r} has {key} = {row.get(key)}, "
                                     f"the study plans {want[key]:g}")
            if row.get("status") not in FINISHED:
                continue
            out[row["point"]] = {k: (v if k in ("status", "source", "variant", "point")
                                     else _num(v)) for k, v in row.items()}
    return out


def collect(plan: Plan, folders: list[Path], measures: bool = True,
            log=lambda m: None, previous: dict[str, dict[str, Any]] | None = None
            ) -> list[dict[str, Any]]:
    """One row per planned point: the first folder (in ``folders`` order) holding a finished
    point with the same overrides, else the point's row in ``previous`` (finished rows of an
    earlier table, :func:`read_previous`: a study whose run folders are gone keeps what it
    measured), else status "missing"."""
    found: list[dict[str, Any]] = []
    for root in folders:
        for folder in sorted((root / "points").glob("*")):
            if (folder / "point.json").exists():
                row = read_point(folder, measures=False)
                if row is not None:
                    found.append(row)
    rows = []
    for p in plan.points():
        want = _expected_overrides(plan, p)
        hit = next((r for r in found if _same(r["overrides"], want)), None)
        if hit is None:
            rows.append({**p, **(previous or {}).get(p["point"], {"status": "missing"})})
            continue
        if measures:
            log(f"raftan fidelity: measuring {hit['source']}")
            hit = read_point(Path(hit["source"]), measures=True) or hit
        rows.append({**p, **{k: v for k, v in hit.items() if k != "overrides"}})
    return rows


# --------------------------------------------------------------------------- summaries
def _num(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def cells(rows: list[dict[str, Any]], variant: str = "") -> dict[tuple[float, float],
                                                                 dict[str, Stat | None]]:
    """Means over seeds per (dgamma, phi_init) of the rows of ``variant`` ("": the grid),
    for every quantity of SUMMARY, plus "runs" (finished runs, as a Stat of its count)."""
    out: dict[tuple[float, float], dict[str, Stat | None]] = {}
    keys = sorted({(r[DGAMMA], r[PHI]) for r in rows if r["variant"] == variant})
    for key in keys:
        sel = [r for r in rows if r["variant"] == variant and (r[DGAMMA], r[PHI]) == key
               and r["status"] in FINISHED]
        out[key] = {q: Stat.of(_num(r.get(q)) for r in sel) for q in SUMMARY}
        out[key]["runs"] = Stat(len(sel), 0.0, len(sel))
    return out


def is_cracked(stats: dict[str, Stat | None]) -> bool | None:
    """A point is cracked when its mean N over seeds (from t* on) is at least 1; without N
    (not jammed) when its mean N at the last frame is; None if neither is measured."""
    n = stats.get("N") or stats.get("N_final")
    return None if n is None else n.mean >= 1.0


def cracked_boundary(grid: dict[tuple[float, float], dict[str, Stat | None]]
                     ) -> list[tuple[float, float]]:
    """The cracked / uncracked boundary: for each phi_init, the geometric mean of the
    largest cracked dgamma and the next measured dgamma above it that is uncracked (the
    boundary is drawn between them on the log axis). (phi_init, dgamma) pairs, only for
    the phi_init that have both."""
    out = []
    for phi in sorted({p for _, p in grid}):
        line = sorted((g, is_cracked(s)) for (g, p), s in grid.items() if p == phi)
        line = [(g, c) for g, c in line if c is not None]
        cracked = [g for g, c in line if c]
        if not cracked:
            continue
        above = [g for g, c in line if g > max(cracked) and not c]
        if above:
            out.append((phi, math.sqrt(max(cracked) * min(above))))
    return out


# --------------------------------------------------------------------------- tables
def write_table(path: Path, rows: list[dict[str, Any]]) -> None:
    """results.csv: one row per planned point (COLUMNS; empty fields where not measured)."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if _num(r.get(k)) is None and not isinstance(r.get(k), str)
                            else r.get(k)) for k in COLUMNS})


def _fmt(s: Stat | None, digits: int) -> str:
    if s is None:
        return "–"
    return f"{s.mean:.{digits}f} ± {s.std:.{digits}f}" if s.n > 1 else f"{s.mean:.{digits}f}"


HEAD = ("runs", "phi*", "phi uncracked (final)", "N", "depth/W (final)",
        "cracked fraction (final)", "t* (tau)", "W* (d)", "late peak phi", "N (final)")
DIGITS = (3, 3, 1, 2, 3, 1, 2, 3, 1)


def _md_line(label: list[str], s: dict[str, Stat | None]) -> str:
    vals = [str(int(s["runs"].mean))] + [_fmt(s[q], d) for q, d in zip(SUMMARY, DIGITS)]
    return "| " + " | ".join(label + vals) + " |"


def write_markdown(path: Path, rows: list[dict[str, Any]], plan: Plan) -> None:
    """table.md: the grid and the variants, mean ± std over the seeds measured."""
    n_done = sum(r["status"] in FINISHED for r in rows)
    lines = [f"{n_done} of {len(rows)} planned runs finished; '–': not measured (missing, "
             "not jammed, or no crack for depth/W). Mean ± std over seeds (one value: one "
             "seed).", "", "## Grid", "",
             "| dgamma (k/d) | phi_init | " + " | ".join(HEAD) + " |",
             "|" + "---|" * (len(HEAD) + 2)]
    for (g, p), s in cells(rows).items():
        lines.append(_md_line([f"{g:g}", f"{p:g}"], s))
    if plan.variants:
        lines += ["", "## Variants (the centre: dgamma "
                  f"{plan.centre.get(DGAMMA, float('nan')):g}, phi_init "
                  f"{plan.centre.get(PHI, float('nan')):g})", "",
                  "| variant | " + " | ".join(HEAD) + " |", "|" + "---|" * (len(HEAD) + 1)]
        centre = cells(rows).get((plan.centre.get(DGAMMA), plan.centre.get(PHI)))
        if centre is not None:
            lines.append(_md_line(["centre (grid)"], centre))
        for name in plan.variants:
            for s in cells(rows, name).values():
                lines.append(_md_line([name], s))
    path.write_text("\n".join(lines) + "\n")

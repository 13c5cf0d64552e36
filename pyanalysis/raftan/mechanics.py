"""The band's measured pressure against dgamma (docs/mechanics.md): a table and a figure from
the ``raftan analyze`` JSON of ``run.stress`` runs.

    python -m raftan.mechanics OUTDIR RUN.json [RUN.json ...]

writes OUTDIR/pressure_vs_dgamma.csv (one row per run), OUTDIR/pressure_vs_dgamma.md (mean
+- std over the seeds of each dgamma) and OUTDIR/pressure_vs_dgamma.png. Stresses in k/d.
"""

from __future__ import annotations

import csv
import json
import os
import sys
from collections import defaultdict

import numpy as np

__all__ = ["COLUMNS", "rows_of", "write_outputs"]

# (column, where in the JSON, what it is)
COLUMNS = (
    ("dgamma", ("stress", "dgamma"), "surface-tension contrast, k/d"),
    ("seed", ("parameters", "seed"), "seed"),
    ("phi_star", ("jamming", "phi_star"), "phi*"),
    ("t_star", ("jamming", "t_star"), "t*, tau"),
    ("push", ("stress", "late", "push"), "drag per length, R_T - 2 d to the pressure peak"),
    ("drag", ("stress", "late", "drag"), "net drag per length on the band window D"),
    ("hoop", ("stress", "late", "hoop"), "hoop term H"),
    ("jump", ("stress", "late", "jump"), "jump of sigma_rr across the window"),
    ("residual", ("stress", "late", "residual"), "jump + D + H"),
    ("P_peak", ("stress", "late", "P_peak"), "peak azimuthal pressure"),
    ("contact_pressure", ("stress", "late", "contact_pressure"), "contacts' pressure there"),
    ("sigma_tt_trailing", ("stress", "late", "sigma_tt_trailing"), "hoop stress at R_T"),
    ("N", ("cracks", "N"), "cracks (median from t*)"),
)


def _get(doc: dict, path: tuple[str, ...]):
    for k in path:
        if not isinstance(doc, dict) or doc.get(k) is None:
            return None
        doc = doc[k]
    return doc


def rows_of(paths: list[str]) -> list[dict]:
    """One dict per analysis JSON (keys: COLUMNS' names, ``file``), sorted by dgamma, seed."""
    rows = []
    for p in paths:
        with open(p) as fh:
            doc = json.load(fh)
        row = {name: _get(doc, where) for name, where, _ in COLUMNS}
        row["file"] = os.path.basename(p)
        rows.append(row)
    return sorted(rows, key=lambda r: (r["dgamma"] or 0, r["seed"] or 0))


def _fmt(values: list) -> str:
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "–"
    if v.size == 1:
        return f"{v[0]:.3g}"
    return f"{v.mean():.3g} ± {v.std(ddof=1):.2g}"


def write_outputs(rows: list[dict], outdir: str, note: str = "") -> dict[str, str]:
    """The csv, the markdown table and the figure of ``rows`` into ``outdir``."""
    os.makedirs(outdir, exist_ok=True)
    names = [c[0] for c in COLUMNS] + ["file"]
    out = {"csv": os.path.join(outdir, "pressure_vs_dgamma.csv"),
           "md": os.path.join(outdir, "pressure_vs_dgamma.md"),
           "png": os.path.join(outdir, "pressure_vs_dgamma.png")}
    with open(out["csv"], "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names)
        w.writeheader()
        w.writerows(rows)
    groups: dict[float, list[dict]] = defaultdict(list)
    for r in rows:
        groups[r["dgamma"]].append(r)
    shown = ("phi_star", "push", "push/dgamma", "P_peak", "P_peak/dgamma", "contact_pressure",
             "drag", "hoop", "residual", "sigma_tt_trailing", "N")
    lines = [note, "", "| dgamma (k/d) | runs | " + " | ".join(shown) + " |",
             "|---" * (len(shown) + 2) + "|"]
    for dg in sorted(groups):
        g = groups[dg]
        cells = []
        for k in shown:
            if k.endswith("/dgamma"):
                base = k.split("/")[0]
                cells.append(_fmt([r[base] / dg if r[base] is not None else None for r in g]))
            else:
                cells.append(_fmt([r[k] for r in g]))
        lines.append(f"| {dg:g} | {len(g)} | " + " | ".join(cells) + " |")
    with open(out["md"], "w") as fh:
        fh.write("\n".join(lines).strip() + "\n")

    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6.8, 2.8), layout="constrained")
    ax, ax2 = fig.subplots(1, 2)
    dg = np.array([r["dgamma"] for r in rows], float)
    for key, label, colour, marker in (("push", "push (drag R_T..peak)", "#E69F00", "o"),
                                       ("P_peak", "peak band pressure", "#000000", "s"),
                                       ("contact_pressure", "contacts' pressure at peak",
                                        "#0072B2", "^")):
        y = np.array([np.nan if r[key] is None else r[key] for r in rows], float)
        ax.scatter(dg, y, label=label, color=colour, marker=marker, s=14)
    grid = np.geomspace(dg.min() / 1.3, dg.max() * 1.3, 10)
    ax.plot(grid, grid, color="0.5", ls="--", lw=0.8, label="= dgamma")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("dgamma (k/d)")
    ax.set_ylabel("k/d (means from t* on)")
    ax.legend(fontsize=6)
    for key, label, colour in (("hoop", "hoop term H", "#009E73"),
                               ("residual", "residual jump + D + H", "#CC79A7"),
                               ("sigma_tt_trailing", "hoop stress at R_T", "#D55E00")):
        y = np.array([np.nan if r[key] is None else r[key] for r in rows], float)
        ax2.scatter(dg, y, label=label, color=colour, s=14)
    ax2.axhline(0, color="0.6", lw=0.5)
    ax2.set_xscale("log")
    ax2.set_xlabel("dgamma (k/d)")
    ax2.set_ylabel("k/d")
    ax2.legend(fontsize=6)
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator
    ticks = sorted(set(dg.tolist()))
    for a in (ax, ax2):
        a.xaxis.set_major_locator(FixedLocator(ticks))
        a.xaxis.set_minor_locator(NullLocator())
        a.xaxis.set_minor_formatter(NullFormatter())
        a.set_xticklabels([f"{t:g}" for t in ticks])
    fig.savefig(out["png"], dpi=200)
    return out


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("usage: python -m raftan.mechanics OUTDIR RUN.json [RUN.json ...]", file=sys.stderr)
        return 2
    rows = rows_of(argv[1:])
    for path in write_outputs(rows, argv[0]).values():
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

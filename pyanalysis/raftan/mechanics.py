"""The band's measured pressure against dgamma (docs/mechanics.md): a table and a figure from
the ``raftan analyze`` JSON of ``run.stress`` runs.

    python -m raftan.mechanics OUTDIR RUN.json [RUN.json ...]

writes OUTDIR/pressure_vs_dgamma.csv (one row per run), OUTDIR/pressure_vs_dgamma.md (mean
+- std over the seeds of each dgamma) and OUTDIR/pressure_vs_dgamma.png. Stresses in k/d.

    python -m raftan.mechanics --predict OUTDIR EOS_ATTR.json EOS_PLAIN.json RUN.json ...

writes OUTDIR/prediction.{csv,md,png}: phi* of each shock run against the packing of the
squeezed cohesive raft (``raftan eos --json`` of the attraction runs) at the band's pressure.
"""

from __future__ import annotations

import csv
import json
import os
import sys
from collections import defaultdict

import numpy as np

__all__ = ["COLUMNS", "rows_of", "write_outputs", "predict", "write_prediction",
           "eos_phi_of_pressure"]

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


def _pressure_table(rows: list[dict], note: str) -> str:
    """The markdown table of ``rows``: mean +- std over the seeds of each dgamma."""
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
    return "\n".join(lines).strip() + "\n"


def _column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([np.nan if r[key] is None else r[key] for r in rows], float)


def _pressure_figure(rows: list[dict], path: str) -> None:
    """The band's push and pressures against dgamma (log-log), and its hoop terms."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator
    fig = Figure(figsize=(6.8, 2.8), layout="constrained")
    ax, ax2 = fig.subplots(1, 2)
    dg = np.array([r["dgamma"] for r in rows], float)
    for key, label, colour, marker in (("push", "push (drag R_T..peak)", "#E69F00", "o"),
                                       ("P_peak", "peak band pressure", "#000000", "s"),
                                       ("contact_pressure", "contacts' pressure at peak",
                                        "#0072B2", "^")):
        ax.scatter(dg, _column(rows, key), label=label, color=colour, marker=marker, s=14)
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
        ax2.scatter(dg, _column(rows, key), label=label, color=colour, s=14)
    ax2.axhline(0, color="0.6", lw=0.5)
    ax2.set_xscale("log")
    ax2.set_xlabel("dgamma (k/d)")
    ax2.set_ylabel("k/d")
    ax2.legend(fontsize=6)
    ticks = sorted(set(dg.tolist()))
    for a in (ax, ax2):
        a.xaxis.set_major_locator(FixedLocator(ticks))
        a.xaxis.set_minor_locator(NullLocator())
        a.xaxis.set_minor_formatter(NullFormatter())
        a.set_xticklabels([f"{t:g}" for t in ticks])
    fig.savefig(path, dpi=200)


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
    with open(out["md"], "w") as fh:
        fh.write(_pressure_table(rows, note))
    _pressure_figure(rows, out["png"])
    return out


def main(argv: list[str]) -> int:
    """``OUTDIR RUN.json ...``: the pressure table; ``--predict OUTDIR EOS_ATTR.json
    EOS_PLAIN.json RUN.json ...``: the prediction (EOS files from ``raftan eos --json``)."""
    if argv[:1] == ["--predict"] and len(argv) >= 5:
        rows = rows_of(argv[4:])
        attr = json.load(open(argv[2]))["runs"]
        plain = json.load(open(argv[3]))["runs"]
        for path in write_prediction(rows, attr, plain, argv[1]).values():
            print(path)
        return 0
    if len(argv) < 2:
        print("usage: python -m raftan.mechanics OUTDIR RUN.json [RUN.json ...]\n"
              "       python -m raftan.mechanics --predict OUTDIR EOS_ATTR.json EOS_PLAIN.json "
              "RUN.json ...", file=sys.stderr)
        return 2
    rows = rows_of(argv[1:])
    for path in write_outputs(rows, argv[0]).values():
        print(path)
    return 0



# ------------------------------------------------------------------ the prediction
def eos_phi_of_pressure(eos_runs: list[dict], pressure: float) -> tuple[float, float, int]:
    """(mean, std, count) over ``eos_runs`` (raftan eos JSON objects) of the first phi at which
    the wall's pressure reaches ``pressure`` (k/d): raftan.eos.phi_at_pressure on each."""
    from .eos import phi_at_pressure
    vals = [phi_at_pressure(np.asarray(d["series"]["phi"]), np.asarray(d["series"]["P_wall"]),
                            pressure) for d in eos_runs]
    vals = [v for v in vals if np.isfinite(v)]
    if not vals:
        return float("nan"), float("nan"), 0
    return (float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0,
            len(vals))


def predict(rows: list[dict], eos_runs: list[dict], key: str = "P_peak") -> list[dict]:
    """For each shock run of ``rows`` (rows_of), the packing the equation of state gives at the
    band's pressure ``key`` (P_peak or push, k/d): ``phi_pred`` (mean over the EOS runs),
    ``phi_pred_std``, beside the run's phi*."""
    out = []
    for r in rows:
        p = r.get(key)
        m, s, n = eos_phi_of_pressure(eos_runs, p) if p else (float("nan"), float("nan"), 0)
        out.append({"dgamma": r["dgamma"], "seed": r["seed"], "phi_star": r["phi_star"],
                    "pressure": p, "phi_pred": m, "phi_pred_std": s, "eos_runs": n})
    return out


def _jamming_phi(runs: list[dict]) -> tuple[float, float]:
    """(mean, std) over ``runs`` (raftan eos JSON objects) of phi where the wall's pressure
    reaches 5 k/d (phi_J)."""
    from .eos import phi_at_pressure
    v = [phi_at_pressure(np.asarray(d["series"]["phi"]), np.asarray(d["series"]["P_wall"]),
                         5.0) for d in runs]
    v = [x for x in v if np.isfinite(x)]
    return (float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0) if v \
        else (float("nan"), float("nan"))


def _prediction_csv(path: str, peak: list[dict], push: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["dgamma", "seed", "phi_star", "P_peak", "phi_pred_peak", "phi_pred_peak_std",
                    "push", "phi_pred_push", "phi_pred_push_std"])
        for a, b in zip(peak, push):
            w.writerow([a["dgamma"], a["seed"], a["phi_star"], a["pressure"], a["phi_pred"],
                        a["phi_pred_std"], b["pressure"], b["phi_pred"], b["phi_pred_std"]])


def _prediction_table(rows: list[dict], peak: list[dict], push: list[dict], head: str) -> str:
    """The markdown table: per dgamma, phi* against phi_EOS at the peak pressure and push."""
    groups: dict[float, list[int]] = defaultdict(list)
    for k, r in enumerate(rows):
        groups[r["dgamma"]].append(k)
    lines = [head, "",
             "| dgamma (k/d) | runs | phi* (shock) | P_peak (k/d) | phi_EOS(P_peak) | "
             "push (k/d) | phi_EOS(push) | phi* - phi_EOS(P_peak) |",
             "|---|---|---|---|---|---|---|---|"]
    for dg in sorted(groups):
        ks = groups[dg]
        f = lambda xs: _fmt(list(xs))  # noqa: E731
        diff = [rows[k]["phi_star"] - peak[k]["phi_pred"] for k in ks]
        lines.append(f"| {dg:g} | {len(ks)} | {f(rows[k]['phi_star'] for k in ks)} | "
                     f"{f(peak[k]['pressure'] for k in ks)} | {f(peak[k]['phi_pred'] for k in ks)} | "
                     f"{f(push[k]['pressure'] for k in ks)} | {f(push[k]['phi_pred'] for k in ks)} | "
                     f"{f(diff)} |")
    return "\n".join(lines).strip() + "\n"


def _prediction_panel(ax, star: np.ndarray, peak: list[dict], push: list[dict],
                      jA: float, j0: float) -> None:
    """phi_EOS at the band's pressures against phi*, the jamming packings marked."""
    for pred, label, colour, marker in ((peak, "at the peak pressure", "#000000", "s"),
                                        (push, "at the push", "#E69F00", "o")):
        y = np.array([p["phi_pred"] for p in pred], float)
        e = np.array([p["phi_pred_std"] for p in pred], float)
        ax.errorbar(star, y, yerr=e, fmt=marker, color=colour, ms=3.5, lw=0.7, label=label)
    lo, hi = 0.66, 0.86
    ax.plot([lo, hi], [lo, hi], color="0.5", ls="--", lw=0.8, label="one to one")
    ax.axhline(jA, color="#0072B2", lw=0.7, ls=":", label=f"phi_J with attraction {jA:.3f}")
    ax.axhline(j0, color="#D55E00", lw=0.7, ls=":", label=f"phi_J without {j0:.3f}")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo - 0.15, hi)
    ax.set_xlabel("phi* of the shock-driven band")
    ax.set_ylabel("phi_EOS at the band's pressure")
    ax.legend(fontsize=5.5, loc="lower right")


def _eos_panel(ax, rows: list[dict], star: np.ndarray, peak: list[dict],
               eos_attr: list[dict], eos_plain: list[dict]) -> None:
    """P(phi) of the equation-of-state runs, the shock bands' (phi*, P_peak) on them."""
    for d in eos_attr:
        ax.plot(d["series"]["phi"], np.maximum(d["series"]["P_wall"], 1e-4), color="#0072B2",
                lw=0.7)
    for d in eos_plain:
        ax.plot(d["series"]["phi"], np.maximum(d["series"]["P_wall"], 1e-4), color="#D55E00",
                lw=0.7)
    dg = np.array([r["dgamma"] for r in rows], float)
    ax.scatter(star, [p["pressure"] for p in peak], c="k", s=10, marker="s", zorder=3,
               label="shock bands: (phi*, P_peak)")
    ax.set_yscale("log")
    ax.set_ylim(1e-3, 50)
    ax.set_xlabel("phi")
    ax.set_ylabel("P (k/d)")
    ax.plot([], [], color="#0072B2", label="EOS, attraction 1 k")
    ax.plot([], [], color="#D55E00", label="EOS, no attraction")
    ax.legend(fontsize=5.5, loc="upper left")
    for x, y, g in zip(star, [p["pressure"] for p in peak], dg):
        ax.annotate(f"{g:g}", (x, y), fontsize=5, xytext=(2, 2), textcoords="offset points")


def write_prediction(rows: list[dict], eos_attr: list[dict], eos_plain: list[dict],
                     outdir: str, note: str = "") -> dict[str, str]:
    """prediction.csv, prediction.md and prediction.png into ``outdir``: phi* of each shock run
    against phi(P) of the cohesive equation of state (``eos_attr``) at the band's peak
    pressure and at its push; the jamming packing without attraction (``eos_plain``) and with
    it, for reference."""
    from matplotlib.figure import Figure
    os.makedirs(outdir, exist_ok=True)
    peak = predict(rows, eos_attr, "P_peak")
    push = predict(rows, eos_attr, "push")
    out = {"csv": os.path.join(outdir, "prediction.csv"),
           "md": os.path.join(outdir, "prediction.md"),
           "png": os.path.join(outdir, "prediction.png")}
    _prediction_csv(out["csv"], peak, push)
    jA, jA_s = _jamming_phi(eos_attr)
    j0, j0_s = _jamming_phi(eos_plain)
    head = (f"{note}\n\nphi_J (P > 5 k/d): with attraction {jA:.4f} ± {jA_s:.4f} "
            f"({len(eos_attr)} runs), without {j0:.4f} ± {j0_s:.4f} ({len(eos_plain)} runs).")
    with open(out["md"], "w") as fh:
        fh.write(_prediction_table(rows, peak, push, head))
    fig = Figure(figsize=(6.8, 3.0), layout="constrained")
    ax, ax2 = fig.subplots(1, 2)
    star = np.array([r["phi_star"] for r in rows], float)
    _prediction_panel(ax, star, peak, push, jA, j0)
    _eos_panel(ax2, rows, star, peak, eos_attr, eos_plain)
    fig.savefig(out["png"], dpi=200)
    return out


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

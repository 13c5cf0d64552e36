"""Figures and table of the estimator study (docs/estimators.md).

``python -m raftan.cracks.estimator_plots OUTDIR [RUN.json ...]`` draws the synthetic bands of
:mod:`raftan.cracks.estimators` (fixed seeds), measures the old ("cut") and the current ("full")
face estimators and the crack counts on them, and writes to OUTDIR: ``alpha_error.png``,
``alpha_hist.png``, ``detection.png``, ``growth.png``, ``summary.json`` and ``table.md``; with
``raftan analyze --json`` documents of real runs, also ``n_of_t.png``. ``make
estimator-figures`` runs it (the synthetic part: 5 minutes on 2 shared cores).
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict, replace

import matplotlib.ticker
import numpy as np
from matplotlib.figure import Figure

from .detector import CrackDetector
from .estimators import BandDesign, Study, draw_bands, growth_series, run_study
from ..jsonfile import write_json

ESTIMATORS = {"faces down to R_T + 1 d": CrackDetector(face_jump=float("inf")),
              "faces down to the wall's turn (default)": CrackDetector()}
# Uniform alpha and depth: bias and spread against the truth, detection against depth.
UNIFORM = BandDesign()
# The paper's distribution (mean 34.0, standard deviation 6.97 deg), cracks 4 to 12 d deep.
PAPER = replace(BandDesign(), alpha_std=6.97, alpha_mean=34.0, alpha_range=(5.0, 60.0),
                depth_range=(4.0, 12.0))
# A young band (R_T 20 d, W 6 d) growing threefold, cracks born 1.5 d deep.
GROWTH = replace(BandDesign(), R_T=20.0, W=6.0, n_wedges=8, alpha_range=(20.0, 40.0))
DEPTH_EDGES = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0])



def studies(bands: int = 24, seed: int = 0) -> dict[str, dict[str, Study]]:
    """The two designs' studies per estimator (bands drawn once per design)."""
    out = {}
    for name, design, s in (("uniform", UNIFORM, seed), ("paper", PAPER, seed + 1000)):
        drawn = draw_bands(design, bands, s)
        out[name] = {k: run_study(det, drawn, design) for k, det in ESTIMATORS.items()}
    return out


def table(st: dict[str, dict[str, Study]]) -> str:
    """The before/after table (markdown)."""
    rows = ["| bands | estimator | faces | true alpha, mean +- std | estimated | bias | "
            "error std | error rms | wedges >= 3 d found | < 3 d found | false per band |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for design, per in st.items():
        for name, s in per.items():
            m = s.summary()
            young = "-" if m["detected_young"] is None else f"{m['detected_young']:.2f}"
            rows.append(
                f"| {design} | {name} | {m['faces']} | {m['alpha_mean_true']:.1f} +- "
                f"{m['alpha_std_true']:.1f} | {m['alpha_mean_est']:.1f} +- "
                f"{m['alpha_std_est']:.1f} | {m['alpha_bias']:+.1f} | {m['alpha_err_std']:.1f} | "
                f"{m['alpha_err_rms']:.1f} | {m['detected_deep']:.2f} | {young} | "
                f"{m['false_per_band']:.2f} |")
    return "\n".join(rows) + "\n"


def _angle_floor(st: dict[str, Study]) -> float:
    """The lower end of the angle axes, degrees: 0, or below the most negative (overhanging)
    face estimated or drawn, in steps of 5."""
    low = min(min(s.face_est.min(initial=0.0), s.face_true.min(initial=0.0)) for s in st.values())
    return 5.0 * np.floor(low / 5.0)


def draw_alpha_error(st: dict[str, Study], path: str) -> None:
    fig = Figure(figsize=(13, 4.2))
    axs = fig.subplots(1, 3)
    lo = _angle_floor(st)
    for ax, (name, s) in zip(axs[:2], st.items()):
        ax.scatter(s.face_true, s.face_est, s=9, c=s.face_depth, cmap="viridis", vmin=0,
                   vmax=12)
        ax.plot([lo, 70], [lo, 70], "k--", lw=0.8)
        m = s.summary()
        ax.set_title(f"{name}\nbias {m['alpha_bias']:+.1f}, error std "
                     f"{m['alpha_err_std']:.1f} deg", fontsize=10)
        ax.set_xlabel(r"true face angle $\alpha$ [deg]")
        ax.set_ylabel(r"estimated $\alpha$ [deg]")
        ax.set_xlim(lo, 70)
        ax.set_ylim(lo, 70)
    centres = 0.5 * (DEPTH_EDGES[1:] + DEPTH_EDGES[:-1])
    for name, s in st.items():
        err = s.face_est - s.face_true
        k = np.digitize(s.face_depth, DEPTH_EDGES) - 1
        rms = [np.sqrt(np.mean(err[k == i] ** 2)) if (k == i).sum() >= 3 else np.nan
               for i in range(centres.size)]
        axs[2].plot(centres, rms, "o-", label=name)
    axs[2].set_xlabel("true crack depth [d]")
    axs[2].set_ylabel(r"rms error of $\alpha$ [deg]")
    axs[2].set_ylim(bottom=0)
    axs[2].legend(fontsize=8)
    axs[2].set_title("error against depth (faces of found cracks)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def draw_alpha_hist(st: dict[str, Study], path: str) -> None:
    fig = Figure(figsize=(6.5, 4.2))
    ax = fig.subplots()
    bins = np.arange(_angle_floor(st), 75, 5.0)
    first = next(iter(st.values()))
    t = first.face_true
    ax.hist(t, bins, histtype="stepfilled", color="0.8",
            label=f"truth {t.mean():.1f} +- {t.std(ddof=1):.1f}")
    for name, s in st.items():
        e = s.face_est
        ax.hist(e, bins, histtype="step", lw=1.8, label=f"{name} {e.mean():.1f} +- "
                f"{e.std(ddof=1):.1f}")
    ax.set_xlabel(r"face angle $\alpha$ [deg]")
    ax.set_ylabel("faces")
    ax.legend(fontsize=8)
    ax.set_title("wedges drawn like the paper's (34.0 +- 6.97 deg), 4-12 d deep", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def draw_detection(st: dict[str, Study], path: str) -> None:
    fig = Figure(figsize=(6.5, 4.2))
    ax = fig.subplots()
    centres = 0.5 * (DEPTH_EDGES[1:] + DEPTH_EDGES[:-1])
    s = next(iter(st.values()))
    for lab, study in (("primary cracks (depth > max(1.5 d, 0.2 W))", s),):
        rate, n = study.detection(DEPTH_EDGES)
        ax.plot(centres, rate, "o-", label=f"{lab}: false "
                f"{study.summary()['false_per_band']:.1f} per band")
    ax.set_xlabel("true crack depth [d]")
    ax.set_ylabel("fraction of wedges found")
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=8)
    ax.set_title(f"{UNIFORM.n_wedges} wedges per band, R_T {UNIFORM.R_T:g} d, W "
                 f"{UNIFORM.W:g} d", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def draw_growth(series: dict[str, object], path: str) -> None:
    fig = Figure(figsize=(6 * len(series), 4.2))
    axs = fig.subplots(1, len(series), squeeze=False)
    for ax, (title, g) in zip(axs[0], series.items()):
        x = np.arange(g.true_n.size)
        ax.plot(x, g.true_n, "k-", lw=3, alpha=0.3, label="truth (wedges present)")
        ax.plot(x, g.detected, "o-", label="primary cracks detected")
        ax.plot(x, g.tracked, "s-", label="N(t): tracked, persisting 3 frames")
        ax.set_xlabel(f"frame (R_T {g.R_T[0]:.0f} to {g.R_T[-1]:.0f} d, W {g.W[0]:.0f} to "
                      f"{g.W[-1]:.0f} d)")
        ax.set_ylabel("cracks")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def draw_n_of_t(docs: list[dict], path: str) -> None:
    fig = Figure(figsize=(6 * len(docs), 4.2))
    axs = fig.subplots(1, len(docs), squeeze=False)
    for ax, d in zip(axs[0], docs):
        c, j = d["cracks"], d["jamming"]
        t = np.array(c["times"]) / j["t_star"]
        ax.plot(t, c["N_detected_series"], "o-", ms=3, label="primary cracks detected")
        ax.plot(t, c["N_series"], "s-", ms=3, label="N(t): tracked, persisting 3 frames")
        ax.plot(t, c["branches_series"], "^:", ms=3, label="branches (not counted)")
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xticks([1, 2, 3, 5, 10, 20][:2 + int(np.searchsorted([3, 5, 10, 20], t.max()))])
        ax.set_xlabel(r"$t / t^*$")
        ax.set_ylabel("cracks")
        ax.set_title(f"{os.path.basename(d['file'])}: R_sys {d['parameters']['R_sys']:g} d, "
                     f"t* {j['t_star']:.1f}, W* {j['W_star']:.1f} d", fontsize=10)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    out, runs = argv[0], argv[1:]
    os.makedirs(out, exist_ok=True)
    st = studies()
    draw_alpha_error(st["uniform"], os.path.join(out, "alpha_error.png"))
    draw_alpha_hist(st["paper"], os.path.join(out, "alpha_hist.png"))
    draw_detection(st["uniform"], os.path.join(out, "detection.png"))
    growth = {"all 8 cracks born at frame 0, 1.5 d deep":
              growth_series(GROWTH, frames=8, growth=3.0, seed=1),
              "4 born at frame 0, one more at frames 1-4, 3 d deep":
              growth_series(GROWTH, frames=8, growth=3.0, seed=2, depth0=3.0,
                            born=[0, 0, 0, 0, 1, 2, 3, 4])}
    draw_growth(growth, os.path.join(out, "growth.png"))
    summary = {"designs": {"uniform": asdict(UNIFORM), "paper": asdict(PAPER),
                           "growth": asdict(GROWTH)},
               "studies": {d: {k: s.summary() for k, s in per.items()} for d, per in st.items()},
               "growth": {k: {f: getattr(g, f).tolist() for f in
                              ("true_n", "detected", "tracked")}
                          for k, g in growth.items()}}
    write_json(summary, os.path.join(out, "summary.json"))
    with open(os.path.join(out, "table.md"), "w") as f:
        f.write(table(st))
    if runs:
        docs = []
        for p in runs:
            with open(p) as f:
                docs.append(json.load(f))
        draw_n_of_t(docs, os.path.join(out, "n_of_t.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

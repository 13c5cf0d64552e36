"""Figures of the fidelity study (matplotlib, no pyplot), from the rows of
:func:`raftan.fidelity.collect`:

- ``figure_phase``: the phase diagram in (dgamma/k, phi_init), each point coloured by its
  mean phi* over seeds, a circle when cracked (mean N >= 1), a square when not, a grey cross
  when missing; a run that did not jam (no phi*, no N) is drawn with a grey rim, coloured by
  its late peak packing (jamming.phi_late) and judged by N at its last frame; and the
  cracked / uncracked boundary;
- ``figure_vs_dgamma``: phi* (with the uncracked band's Voronoi packing and the late peak),
  N (with N at the last frame) and the mean crack depth over W against dgamma, one line
  per phi_init, mean ± std over seeds;
- ``figure_variants``: each variant's phi* and N, mean ± std over seeds, beside the centre.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from ..sweep.plots import MARKERS, OKABE_ITO
from .study import DGAMMA, PHI, Plan, cells, cracked_boundary, is_cracked

PHI_RCP = 0.84
DGAMMA_LABEL = r"surface tension jump $\Delta\gamma$ (k/d)"


def _log_dgamma_axis(ax, plan: Plan) -> None:
    ax.set_xscale("log")
    ax.set_xticks(plan.dgamma, [f"{g:g}" for g in plan.dgamma])
    ax.minorticks_off()
    ax.set_xlabel(DGAMMA_LABEL)


def figure_phase(rows: list[dict[str, Any]], plan: Plan) -> Figure:
    grid = cells(rows)
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    norm = Normalize(0.60, PHI_RCP)
    cmap = colormaps["viridis"]
    for g in plan.dgamma:
        for p in plan.phi_init:
            s = grid.get((g, p))
            phi = s and (s["phi_star"] or s["phi_late"])
            if not phi:
                ax.plot(g, p, "x", color="0.6", ms=9)
                continue
            jammed = s["phi_star"] is not None
            ax.plot(g, p, "o" if is_cracked(s) else "s", ms=15, mec="k" if jammed else "0.5",
                    mew=1 if jammed else 2.5, mfc=cmap(norm(phi.mean)))
            seeds = "" if phi.n > 1 else "\n(1 seed)"
            late = "" if jammed else "\nnot jammed: late peak"
            ax.annotate(f"{phi.mean:.3f}{seeds}{late}", (g, p), xytext=(0, -17), textcoords="offset points",
                        ha="center", va="top", fontsize="x-small")
    bound = cracked_boundary(grid)
    if bound:
        ph, gb = np.array(bound).T
        dp = np.diff(plan.phi_init).min() / 2 if len(plan.phi_init) > 1 else 0.05
        # A step line: vertical at each phi_init's boundary over its row's height.
        xs = np.repeat(gb, 2)
        ys = np.column_stack([ph - dp, ph + dp]).ravel()
        ax.plot(xs, ys, "-", color="#D55E00", lw=2.5, label="cracked | uncracked boundary")
        ax.legend(loc="upper left", fontsize="small")
    _log_dgamma_axis(ax, plan)
    ax.set_ylim(min(plan.phi_init) - 0.07, max(plan.phi_init) + 0.07)
    ax.set_yticks(plan.phi_init)
    ax.set_ylabel(r"initial packing fraction $\phi_\mathrm{init}$")
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax,
                 label=r"$\phi^*$ (mean over seeds)")
    ax.set_title("circle: cracked (mean N ≥ 1); square: no crack; ×: missing;\n"
                 "grey rim: not jammed, coloured by the late peak φ and N of the last frame",
                 fontsize="small")
    return fig


def _line(rows, plan: Plan, q: str):
    grid = cells(rows)
    for i, p in enumerate(plan.phi_init):
        pts = [(g, grid[(g, p)][q]) for g in plan.dgamma if (g, p) in grid and grid[(g, p)][q]]
        if pts:
            yield (i, p, np.array([g for g, _ in pts]), np.array([s.mean for _, s in pts]),
                   np.array([s.std for _, s in pts]))


def figure_vs_dgamma(rows: list[dict[str, Any]], plan: Plan) -> Figure:
    fig = Figure(figsize=(12.8, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, q, label in zip(axes, ("phi_star", "N", "depth_over_W_final"),
                            (r"packing at jamming $\phi^*$", "number of cracks N",
                             "mean crack depth / W (last frame)")):
        for i, p, x, m, e in _line(rows, plan, q):
            c, mk = OKABE_ITO[i % len(OKABE_ITO)], MARKERS[i % len(MARKERS)]
            ax.errorbar(x, m, yerr=e, fmt=mk + "-", color=c, capsize=3,
                        label=rf"$\phi_\mathrm{{init}}$ = {p:g}")
        # Beside phi* and N (from t* on, jammed runs only), what every finished run has.
        extra = {"phi_star": [("phi_uncracked_final", "--",
                               "uncracked band, Voronoi (last frame)"),
                              ("phi_late", ":", "late peak (also not jammed)")],
                 "N": [("N_final", ":", "N at the last frame (also not jammed)")]}
        for q2, style, name in extra.get(q, []):
            for i, p, x, m, e in _line(rows, plan, q2):
                c, mk = OKABE_ITO[i % len(OKABE_ITO)], MARKERS[i % len(MARKERS)]
                ax.errorbar(x, m, yerr=e, fmt=mk + style, mfc="none", color=c, capsize=3)
            ax.plot([], [], "k" + style, label=name)
        if q == "phi_star":
            ax.axhline(PHI_RCP, color="0.3", ls="-.", label=r"$\phi_\mathrm{RCP}$ = 0.84")
        if q == "depth_over_W_final":
            ax.axhline(0.5, color="0.3", ls=":", label="W/2")
        _log_dgamma_axis(ax, plan)
        ax.set_ylabel(label)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="x-small")
    fig.suptitle("Grid points: mean ± std over seeds (missing points left out)")
    return fig


def figure_variants(rows: list[dict[str, Any]], plan: Plan) -> Figure:
    centre = cells(rows).get((plan.centre.get(DGAMMA), plan.centre.get(PHI)))
    names = ["centre"] + list(plan.variants)
    stats = [centre] + [next(iter(cells(rows, n).values()), None) for n in plan.variants]
    fig = Figure(figsize=(11, 5.6), layout="constrained")
    axes = fig.subplots(1, 2)
    x = np.arange(len(names))
    for ax, q, label in zip(axes, ("phi_star", "N"),
                            (r"packing at jamming $\phi^*$", "number of cracks N")):
        m = np.array([s[q].mean if s and s[q] else np.nan for s in stats])
        e = np.array([s[q].std if s and s[q] else 0.0 for s in stats])
        colours = ["0.5"] + [OKABE_ITO[0]] * (len(names) - 1)
        ax.bar(x, np.nan_to_num(m), yerr=e, color=colours, capsize=3)
        for k in np.nonzero(~np.isfinite(m))[0]:
            ax.text(x[k], 0.02, "missing", rotation=90, ha="center", va="bottom",
                    fontsize="x-small", color="0.3", transform=ax.get_xaxis_transform())
        if np.isfinite(m[0]):
            ax.axhline(m[0], color="0.3", ls="--", lw=1)
            ax.axhspan(m[0] - e[0], m[0] + e[0], color="0.5", alpha=0.2, lw=0)
        if q == "phi_star":
            ax.axhline(PHI_RCP, color="#D55E00", ls=":", label=r"$\phi_\mathrm{RCP}$")
            finite = m[np.isfinite(m)]
            ax.set_ylim(0.55 if not finite.size else min(0.55, finite.min() - 0.05), 0.9)
            ax.legend(fontsize="small", loc="upper right")
        if q == "N":
            ax.set_ylim(bottom=0, top=max(1.0, float(np.nanmax(m + e, initial=0)) * 1.15))
        ax.set_xticks(x, names, rotation=60, ha="right", fontsize="small")
        ax.set_ylabel(label)
    fig.suptitle("One-factor variants at the centre (dgamma "
                 f"{plan.centre.get(DGAMMA, float('nan')):g} k/d, phi_init "
                 f"{plan.centre.get(PHI, float('nan')):g}): mean ± std over seeds;\n"
                 "dashed line and grey band: the centre's mean ± std")
    return fig


def save_figures(rows: list[dict[str, Any]], plan: Plan, outdir: Path) -> list[str]:
    """phase_diagram.png, vs_dgamma.png and (with variants) variants.png into ``outdir``;
    their paths."""
    figures = [("phase_diagram.png", figure_phase), ("vs_dgamma.png", figure_vs_dgamma)]
    if plan.variants:
        figures.append(("variants.png", figure_variants))
    paths = []
    for name, make in figures:
        fig = make(rows, plan)
        fig.savefig(outdir / name, dpi=150)
        paths.append(str(outdir / name))
    return paths

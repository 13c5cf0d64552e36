"""Figures of a sweep (matplotlib, no pyplot: safe on headless workers and in tests), drawn
against the swept key (:func:`raftan.sweep.study.sweep_axis`; KEY below is its name without
the section, e.g. ``phi_init`` or ``dgamma``):

- ``N_vs_KEY.png``: the crack count N against the key, one colour per series (e.g. per
  dgamma), mean and standard deviation over seeds, with 2 pi R*/W* of the same runs;
  against phi_init also 4 pi phi_RCP/phi_init and the fitted C2 * 4 pi phi_RCP/phi_init
  (log-log axes), against another key 4 pi phi_RCP/phi_init of the series' one phi_init.
- ``RW_vs_KEY.png``: R* and W* (in d) against the key, one series per colour.

Colours are the Okabe-Ito palette (distinguishable with the common colour-vision
deficiencies), and every series also has its own marker.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter, NullLocator

from .study import X_KEY, Series, Stat

__all__ = ["OKABE_ITO", "figure_n", "figure_rw", "save_figures", "figure_names", "axis_label"]

OKABE_ITO = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
MARKERS = ("o", "s", "^", "D", "v", "P", "X")
PHI_LABEL = r"initial packing fraction $\phi_\mathrm{init}$"
# Axis labels of the keys sweeps usually vary; any other key is labelled by its name.
AXIS_LABELS = {
    X_KEY: PHI_LABEL + " (dimensionless)",
    "surfactant.dgamma": r"surface-tension contrast $\Delta\gamma$ (k/d)",
    "surfactant.K": "drag coefficient K (dimensionless)",
    "system.radius": r"system radius $R_\mathrm{sys}$ (d)",
    "system.polydispersity": "polydispersity (dimensionless)",
    "forces.friction": "friction coefficient (dimensionless)",
    "forces.attraction_range": "attraction range (d)",
}


def axis_label(key: str) -> str:
    return AXIS_LABELS.get(key, key)


def figure_names(series: list[Series]) -> tuple[str, str]:
    """The file names of the two figures: N_vs_KEY.png and RW_vs_KEY.png."""
    short = (series[0].x_key if series else X_KEY).partition(".")[2]
    return f"N_vs_{short}.png", f"RW_vs_{short}.png"


def _style(i: int) -> tuple[str, str]:
    return OKABE_ITO[i % len(OKABE_ITO)], MARKERS[i % len(MARKERS)]


def _column(series: Series, q: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The axis values, mean and std of quantity ``q`` over the points that have it (std
    0 for a single run: no error bar)."""
    pts = [(p.x, p.stats.get(q)) for p in series.points]
    pts = [(x, s) for x, s in pts if isinstance(s, Stat)]
    return (np.array([x for x, _ in pts]), np.array([s.mean for _, s in pts]),
            np.array([s.std for _, s in pts]))


def _plain_log_ticks(ax, xs: np.ndarray) -> None:
    """Log axes labelled in plain numbers: x at the phi_init values of the study, y at
    1, 2, 5 times the powers of ten (a range of 0.1 to 0.6 holds no power of ten)."""
    ax.set_xticks(np.unique(xs), [f"{x:g}" for x in np.unique(xs)])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def figure_n(series: list[Series]) -> Figure:
    """N against the swept key with 2 pi R*/W*; against phi_init with both theories and
    the C2 fit on log-log axes (on which the 1/phi_init laws are straight lines)."""
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    x_key = series[0].x_key if series else X_KEY
    along_phi = x_key == X_KEY
    xs = np.concatenate([_column(s, "N")[0] for s in series] or [np.zeros(0)])
    if xs.size and along_phi:
        grid = np.geomspace(xs.min() * 0.9, xs.max() * 1.1, 100)
        phi_rcp = series[0].phi_rcp
        ax.plot(grid, 4 * np.pi * phi_rcp / grid, ":", color="0.3",
                label=r"$4\pi\phi_\mathrm{RCP}/\phi_\mathrm{init}$")
    for i, s in enumerate(series):
        colour, marker = _style(i)
        x, m, e = _column(s, "N")
        if x.size:
            ax.errorbar(x, m, yerr=e, fmt=marker + "-", color=colour, capsize=3,
                        label=f"N, {s.label}")
        x, m, e = _column(s, "N_strain")
        if x.size:
            ax.errorbar(x, m, yerr=e, fmt=marker + "--", color=colour, mfc="none", capsize=3,
                        label=rf"$2\pi R^*/W^*$, {s.label}")
        if s.C2 is not None and x.size:
            g = np.geomspace(x.min() * 0.9, x.max() * 1.1, 100)
            ax.plot(g, s.C2 * 4 * np.pi * s.phi_rcp / g, "-.", color=colour, alpha=0.8,
                    label=rf"$C_2 = {s.C2:.2f} \pm {s.C2_err:.2f}$ fit, {s.label}")
        phis = {p.phi_init for p in s.points}
        if not along_phi and len(phis) == 1 and None not in phis and x.size:
            # One phi_init along another key: the mass-conservation count is a constant.
            ax.axhline(4 * np.pi * s.phi_rcp / phis.pop(), ls=":", color=colour,
                       label=rf"$4\pi\phi_\mathrm{{RCP}}/\phi_\mathrm{{init}}$, {s.label}")
    if along_phi:
        ax.set_xscale("log")
        ax.set_yscale("log")
        if xs.size:
            _plain_log_ticks(ax, xs)
    else:
        ax.set_ylim(bottom=0)
    ax.set_xlabel(axis_label(x_key))
    ax.set_ylabel("number of cracks N (count)")
    ax.set_title("Crack count: mean ± std over seeds")
    ax.legend(fontsize="small")
    return fig


def figure_rw(series: list[Series]) -> Figure:
    """R* (left) and W* (right) against the swept key, in d."""
    fig = Figure(figsize=(9.6, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, q, name in zip(axes, ("R_star", "W_star"),
                           ("hole radius at jamming $R^*$ (d)", "band width at jamming $W^*$ (d)")):
        for i, s in enumerate(series):
            colour, marker = _style(i)
            x, m, e = _column(s, q)
            if x.size:
                ax.errorbar(x, m, yerr=e, fmt=marker + "-", color=colour, capsize=3,
                            label=s.label)
        ax.set_xlabel(axis_label(series[0].x_key if series else X_KEY))
        ax.set_ylabel(name)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize="small")
    fig.suptitle("Jamming point: mean ± std over seeds (d = mean particle diameter)")
    return fig


def save_figures(series: list[Series], outdir: str | Path) -> list[str]:
    """Write both figures as PNG into ``outdir`` (:func:`figure_names`); returns their
    paths."""
    outdir = Path(outdir)
    paths = []
    for name, fig in zip(figure_names(series), (figure_n(series), figure_rw(series))):
        path = outdir / name
        fig.savefig(path, dpi=150)
        paths.append(str(path))
    return paths

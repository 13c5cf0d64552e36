"""The figure of ``raftan eos --plot``: P(phi) of each run, wall and interior."""

from __future__ import annotations

import numpy as np


def plot_curves(curves, docs, path: str) -> None:
    """P_wall(phi) (solid) and P_in(phi) (dotted) of every run on log P axes, phi_J marked,
    the dynamic floor of each run dashed; written to ``path`` (PNG, 200 dpi)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6.8, 3.4), layout="constrained")
    ax = fig.add_subplot()
    colours = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
               "#F0E442", "#999999", "#882255"]
    for n, (c, d) in enumerate(zip(curves, docs)):
        p = c.params
        col = colours[n % len(colours)]
        label = (f"A={p['attraction']:g}, v_w={p['wall_speed']:g}, seed {p['seed']}"
                 + (f", relax {p['relax_time']:g}" if p["relax_time"] else "")
                 + f": phi_J {d['phi_J']:.3f}")
        ax.plot(c.phi, np.maximum(c.P_wall, 1e-5), color=col, lw=0.9, label=label)
        ax.plot(c.phi, np.maximum(c.P_in, 1e-5), color=col, lw=0.6, ls=":")
        ax.axhline(c.floor, color=col, lw=0.5, ls="--")
    ax.set_yscale("log")
    ax.set_ylim(1e-3, 50)
    ax.set_xlabel("phi (disk area / pi R_w^2)")
    ax.set_ylabel("P (k/d): wall solid, interior dotted")
    ax.axvline(0.84, color="0.6", lw=0.6)
    ax.legend(fontsize=5.5, loc="upper left")
    fig.savefig(path, dpi=200)

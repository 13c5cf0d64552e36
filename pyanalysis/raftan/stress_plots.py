"""``raftan plot``'s stress figure (run.stress files): the band's pressure profiles over time,
its balance terms and hoop stress against t, and the disks coloured by their own pressure."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from .analysis import Results
from .io import Trajectory
from .stress import disk_pressure

__all__ = ["draw_stress"]


def _frames(time: np.ndarray, count: int) -> np.ndarray:
    """About ``count`` frames evenly spaced in log t (frame 0 left out: no step solved)."""
    t = np.log(time[1:])
    marks = np.linspace(t[0], t[-1], count)
    return np.unique(1 + np.searchsorted(t, marks).clip(0, time.size - 2))


def draw_stress(fig: Figure, res: Results, traj: Trajectory, frame: int | None = None) -> None:
    """Three panels on ``fig``: P(r) at a dozen times (k/d), the band's balance terms and the
    trailing edge's hoop stress against t (k/d), and the raft at ``frame`` (default t*, else
    the last frame) with each disk coloured by its Voronoi pressure (k/d, compression red)."""
    bs = res.band_stress
    assert bs is not None, "a run.stress file"
    ax_p, ax_t, ax_d = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.1, 1.1, 1.0]})
    frames = _frames(res.time, 10)
    cmap = __import__("matplotlib").colormaps["viridis"]
    r_max = float(np.nanmax(res.edges.R_L)) + 6.0 if np.any(np.isfinite(res.edges.R_L)) \
        else float(bs.r[-1])
    for n, i in enumerate(frames):
        ax_p.plot(bs.r, bs.pressure[i], color=cmap(n / max(len(frames) - 1, 1)), lw=0.8,
                  label=f"{res.time[i]:.3g}" if n in (0, len(frames) - 1) else None)
    ax_p.axhline(0, color="0.6", lw=0.5)
    ax_p.set_xlim(0, r_max)
    ax_p.set_xlabel("r (d)")
    ax_p.set_ylabel("P(r) (k/d)")
    ax_p.legend(title="t (tau)", fontsize=6, title_fontsize=6)
    s = bs.series
    for key, label, colour in (("push", "push (drag R_T..peak)", "#E69F00"),
                               ("drag", "drag D (band)", "#0072B2"),
                               ("hoop", "hoop term H", "#009E73"),
                               ("residual", "residual jump+D+H", "#CC79A7"),
                               ("P_peak", "peak P", "#000000"),
                               ("sigma_tt_trailing", "sigma_tt at R_T", "#D55E00")):
        ax_t.plot(res.time, s[key], label=label, color=colour, lw=0.9)
    if res.jamming.t_star:
        ax_t.axvline(res.jamming.t_star, color="0.5", ls=":", lw=0.8)
    ax_t.axhline(0, color="0.6", lw=0.5)
    # The first tau: a band of a few disks, whose hoop term (1/r) swings wide; scale to after.
    later = np.isfinite(res.edges.R_T) & (res.edges.R_T > 3.0)
    vals = np.concatenate([s[k][later] for k in ("push", "drag", "hoop", "residual", "P_peak",
                                                 "sigma_tt_trailing")])
    vals = vals[np.isfinite(vals)]
    if vals.size:
        lo, hi = np.percentile(vals, [0.5, 99.5])
        pad = 0.1 * (hi - lo)
        ax_t.set_ylim(lo - pad, hi + pad)
    ax_t.set_xscale("log")
    ax_t.set_xlabel("t (tau)")
    ax_t.set_ylabel("k/d")
    ax_t.legend(fontsize=5.5)
    if frame is None:
        frame = res.jamming.frame_star if res.jamming.frame_star is not None else res.n_frames - 1
    x = traj.positions(frame)
    W = traj.virial(frame, "contact") + traj.virial(frame, "attraction")
    p = disk_pressure(x, traj.diameter, W, traj.system_radius)
    lim = float(np.nanpercentile(np.abs(p), 98)) or 1.0
    r_view = r_max
    sel = np.hypot(x[:, 0], x[:, 1]) < r_view + 2
    sc = ax_d.scatter(x[sel, 0], x[sel, 1], c=p[sel], s=(72.0 / fig.dpi) ** 0 * 2.0,
                      cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -lim, lim), linewidths=0)
    ax_d.set_aspect("equal")
    ax_d.set_xlim(-r_view, r_view)
    ax_d.set_ylim(-r_view, r_view)
    ax_d.set_title(f"t = {res.time[frame]:.3g} tau", fontsize=7)
    ax_d.set_xlabel("x (d)")
    fig.colorbar(sc, ax=ax_d, shrink=0.8, label="disk pressure p_i (k/d)")
    dg = res.stress.get("dgamma") if res.stress else None
    fig.suptitle(f"band stress{f' (dgamma = {dg:g} k/d)' if dg else ''}", fontsize=8)

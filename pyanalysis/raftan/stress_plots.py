"""``raftan plot``'s stress figure (run.stress files): the band's pressure profiles over time,
its balance terms and hoop stress against t, and the disks coloured by their own pressure.
Drawn from a computed analysis or one read from its JSON alike: what the JSON does not keep
(the profiles of the frames drawn, the disks) is taken from the trajectory."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from .io import Trajectory
from .measures import Results
from .stress import disk_pressure, frame_pressure, profile_bins

__all__ = ["draw_stress"]


def _frames(time: np.ndarray, count: int) -> np.ndarray:
    """About ``count`` frames evenly spaced in log t (frame 0 left out: no step solved)."""
    t = np.log(time[1:])
    marks = np.linspace(t[0], t[-1], count)
    return np.unique(1 + np.searchsorted(t, marks).clip(0, time.size - 2))


def _profiles(res: Results, traj: Trajectory, frames: np.ndarray
              ) -> tuple[np.ndarray, list[np.ndarray]]:
    """The annuli's centres (K,) d and P(r) (k/d) of ``frames``: the analysis's, or for one
    read from its JSON (which keeps no profiles) computed from ``traj`` the same way."""
    st = res.stress
    if st.band is not None:
        return st.band.r, [st.band.pressure[i] for i in frames]
    dr = st.dr
    K = profile_bins(traj, res.edges.R_L, dr)
    return (np.arange(K) + 0.5) * dr, [frame_pressure(traj, int(i), dr, K) for i in frames]


def _draw_profiles(ax, res: Results, traj: Trajectory, r_max: float) -> None:
    """P(r) at about ten frames spread in log t, colour by time."""
    frames = _frames(res.time, 10)
    r, profiles = _profiles(res, traj, frames)
    cmap = __import__("matplotlib").colormaps["viridis"]
    for n, (i, P) in enumerate(zip(frames, profiles)):
        ax.plot(r, P, color=cmap(n / max(len(frames) - 1, 1)), lw=0.8,
                label=f"{res.time[i]:.3g}" if n in (0, len(frames) - 1) else None)
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlim(0, r_max)
    ax.set_xlabel("r (d)")
    ax.set_ylabel("P(r) (k/d)")
    ax.legend(title="t (tau)", fontsize=6, title_fontsize=6)


SERIES_DRAWN = (("push", "push (drag R_T..peak)", "#E69F00"),
                ("drag", "drag D (band)", "#0072B2"),
                ("hoop", "hoop term H", "#009E73"),
                ("residual", "residual jump+D+H", "#CC79A7"),
                ("P_peak", "peak P", "#000000"),
                ("sigma_tt_trailing", "sigma_tt at R_T", "#D55E00"))


def _draw_series(ax, res: Results) -> None:
    """The band's balance terms, peak pressure and trailing-edge hoop stress against t."""
    s = res.stress.series
    for key, label, colour in SERIES_DRAWN:
        ax.plot(res.time, s[key], label=label, color=colour, lw=0.9)
    if res.jamming.t_star:
        ax.axvline(res.jamming.t_star, color="0.5", ls=":", lw=0.8)
    ax.axhline(0, color="0.6", lw=0.5)
    # The first tau: a band of a few disks, whose hoop term (1/r) swings wide; scale to after.
    later = np.isfinite(res.edges.R_T) & (res.edges.R_T > 3.0)
    vals = np.concatenate([s[k][later] for k, _, _ in SERIES_DRAWN])
    vals = vals[np.isfinite(vals)]
    if vals.size:
        lo, hi = np.percentile(vals, [0.5, 99.5])
        pad = 0.1 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_xscale("log")
    ax.set_xlabel("t (tau)")
    ax.set_ylabel("k/d")
    ax.legend(fontsize=5.5)


def _draw_disks(fig: Figure, ax, res: Results, traj: Trajectory, frame: int,
                r_view: float) -> None:
    """The raft at ``frame``, each disk coloured by its Voronoi pressure (k/d)."""
    x = traj.positions(frame)
    W = traj.virial(frame, "contact") + traj.virial(frame, "attraction")
    p = disk_pressure(x, traj.diameter, W, traj.system_radius)
    lim = float(np.nanpercentile(np.abs(p), 98)) or 1.0
    sel = np.hypot(x[:, 0], x[:, 1]) < r_view + 2
    sc = ax.scatter(x[sel, 0], x[sel, 1], c=p[sel], s=(72.0 / fig.dpi) ** 0 * 2.0,
                    cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -lim, lim), linewidths=0)
    ax.set_aspect("equal")
    ax.set_xlim(-r_view, r_view)
    ax.set_ylim(-r_view, r_view)
    ax.set_title(f"t = {res.time[frame]:.3g} tau", fontsize=7)
    ax.set_xlabel("x (d)")
    fig.colorbar(sc, ax=ax, shrink=0.8, label="disk pressure p_i (k/d)")


def draw_stress(fig: Figure, res: Results, traj: Trajectory, frame: int | None = None) -> None:
    """Three panels on ``fig``: P(r) at a dozen times (k/d), the band's balance terms and the
    trailing edge's hoop stress against t (k/d), and the raft at ``frame`` (default t*, else
    the last frame) with each disk coloured by its Voronoi pressure (k/d, compression red).
    ``res`` must hold the band's stress (a run.stress file: ``res.stress`` not None)."""
    if res.stress is None:
        raise ValueError(f"{res.path}: no stress in this analysis (a run.stress file has it)")
    ax_p, ax_t, ax_d = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.1, 1.1, 1.0]})
    R_L = res.edges.R_L
    r_max = float(np.nanmax(R_L)) + 6.0 if np.any(np.isfinite(R_L)) \
        else (profile_bins(traj, R_L, res.stress.dr) - 0.5) * res.stress.dr
    _draw_profiles(ax_p, res, traj, r_max)
    _draw_series(ax_t, res)
    if frame is None:
        frame = res.jamming.frame_star if res.jamming.frame_star is not None else res.n_frames - 1
    _draw_disks(fig, ax_d, res, traj, frame, r_max)
    dg = res.stress.section.get("dgamma")
    fig.suptitle(f"band stress{f' (dgamma = {dg:g} k/d)' if dg else ''}", fontsize=8)

"""The paper-style figures of a study (matplotlib Figure objects, Agg; never pyplot).

Each function returns ``(figure, caption)`` or None when the study has nothing to draw.
Per-run figures show, for every group (dgamma), the runs at the phi_init nearest
``ReportSettings.phi_init_shown``; the phi_theta profiles and the snapshots read run.h5,
everything else comes from analysis.json. Lengths in d, times in tau.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from ..plots import STYLE
from ..raster import View, coverage
from ..sweep.study import Series
from ..sweep.plots import OKABE_ITO, figure_n, figure_rw
from .claims import Estimate, mean_depth
from .runs import Group, Run, nearest_phi_init, run_positions, run_profiles
from ..sweep.report_settings import ReportSettings

__all__ = ["FigureCaption", "paper_figures"]

FigureCaption = tuple[Figure, str]
PANEL_IN = 3.4          # one journal column per group panel, inches
SNAPSHOT_PIXELS = 1200


def _shown(group: Group, s: ReportSettings) -> list[Run]:
    return nearest_phi_init(group.runs, s.phi_init_shown)


def _panels(groups: Sequence[Group], height: float) -> tuple[Figure, list[Any]]:
    fig = Figure(figsize=(PANEL_IN * len(groups), height), layout="constrained")
    return fig, list(fig.subplots(1, len(groups), squeeze=False)[0])


def _series(run: Run, key: str) -> np.ndarray:
    """A run's frame times ("time", tau) or one of its band-edge series (R_T, R_L, W; d)."""
    res = run.results
    return np.asarray(res.time if key == "time" else getattr(res.edges, key), float)


def profiles_figure(groups: Sequence[Group], s: ReportSettings) -> FigureCaption | None:
    """phi_theta(r, t) / phi* of one run per group, colour by time (Fig. 2a / 4c)."""
    shown = [(g, _shown(g, s)[:1]) for g in groups]
    shown = [(g, runs[0]) for g, runs in shown if runs]
    if not shown:
        return None
    fig, axes = _panels([g for g, _ in shown], 2.6)
    cmap = matplotlib.colormaps["cividis"]
    for ax, (g, run) in zip(axes, shown):
        r, t, phi = run_profiles(run)
        phi_star = run.results.jamming.phi_star
        norm = LogNorm(t[0], t[-1]) if t[0] > 0 and t[-1] > t[0] else Normalize(t[0], t[-1])
        for tk, p in zip(t, phi):
            ax.plot(r, p / phi_star, color=cmap(norm(tk)), lw=0.8)
        R_L = np.nanmax(_series(run, "R_L"))
        ax.set_xlim(0, min(r[-1], 1.3 * R_L) if np.isfinite(R_L) else r[-1])
        ax.set_ylim(0, None)
        ax.axhline(1.0, color="0.5", lw=0.6, ls=":")
        ax.set_xlabel("r [d]")
        ax.set_ylabel(r"$\phi_\theta / \phi^*$")
        ax.set_title(f"{g.label}: {run.name}", fontsize=7)
        cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, pad=0.02)
        cb.set_label("t [τ]")
    return fig, ("Azimuthally averaged packing fraction φ_θ(r, t) divided by the run's φ*, "
                 "at about a dozen times spread evenly in log t (colour), one run per Δγ "
                 "(the paper's Fig. 2a / 4c). Dotted: φ_θ = φ*.")


def fronts_figure(groups: Sequence[Group], s: ReportSettings) -> FigureCaption | None:
    """R_L, R_T, W against t on log-log axes with t^(3/4) (Fig. 2b)."""
    shown = [(g, _shown(g, s)) for g in groups]
    shown = [(g, runs) for g, runs in shown if runs]
    if not shown:
        return None
    fig, axes = _panels([g for g, _ in shown], 2.6)
    colours = {"R_L": OKABE_ITO[1], "R_T": OKABE_ITO[0], "W": OKABE_ITO[2]}
    for ax, (g, runs) in zip(axes, shown):
        for i, run in enumerate(runs):
            t = _series(run, "time")
            for q, c in colours.items():
                y = _series(run, q)
                ok = np.isfinite(y) & (y > 0) & (t > 0)
                ax.plot(t[ok], y[ok], color=c, lw=0.9, label=q if i == 0 else None)
            t_star = run.results.jamming.t_star
            if t_star:
                ax.axvline(t_star, color="0.6", lw=0.6, ls="-.")
        run = runs[0]
        t, R_L = _series(run, "time"), _series(run, "R_L")
        t_star = run.results.jamming.t_star
        k = int(np.nanargmin(np.abs(t - t_star)))
        tt = np.geomspace(max(t_star / 3, t[t > 0][0]), t[-1], 20)
        ax.plot(tt, 1.3 * R_L[k] * (tt / t[k]) ** 0.75, "k--", lw=1.4,
                label=r"$\propto t^{3/4}$")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("t [τ]")
        ax.set_ylabel("length [d]")
        ax.set_title(f"{g.label}, φ_init = {run.phi_init:g} "
                     f"({len(runs)} run{'s' if len(runs) > 1 else ''})", fontsize=7)
        ax.legend(loc="upper left")
    return fig, ("Leading edge R_L, trailing edge R_T and width W of the band against t "
                 "(log-log) for every seed at one φ_init per Δγ; dashed: t^(3/4); "
                 "dash-dotted: each run's t* (the paper's Fig. 2b).")


def crack_alphas(run: Run) -> list[float]:
    """The half-opening angles of the run's primary cracks at its alpha frame, degrees."""
    return run.results.crack_alphas.tolist()


def alpha_figure(groups: Sequence[Group], s: ReportSettings) -> FigureCaption | None:
    """Per group: the primary cracks' half-opening angles (the headline), the single faces'
    signed angles beside them, and the paper's distribution (Fig. 4)."""
    pooled = []
    for g in groups:
        runs = [r for r in g.runs if r.jammed]
        cracks = [a for r in runs for a in crack_alphas(r)]
        faces = [a for r in runs for a in r.results.alphas.tolist()]
        if cracks or faces:
            pooled.append((g, len(runs), np.asarray(cracks, float), np.asarray(faces, float)))
    if not pooled:
        return None
    fig, axes = _panels([g for g, *_ in pooled], 2.4)
    bins = np.arange(-45, 95, 5)
    grid = np.linspace(-45, 90, 271)
    paper = (np.exp(-0.5 * ((grid - s.alpha_mean_paper) / s.alpha_std_paper) ** 2)
             / (s.alpha_std_paper * math.sqrt(2 * math.pi)))
    for ax, (g, runs, cracks, faces) in zip(axes, pooled):
        if cracks.size:
            ax.hist(cracks, bins=bins, density=True, color=OKABE_ITO[5], edgecolor="white",
                    lw=0.4, label="cracks' α")
        if faces.size:
            ax.hist(faces, bins=bins, density=True, histtype="step", color="0.35", lw=0.8,
                    label="faces")
        ax.plot(grid, paper, color="k", lw=1.0,
                label=f"paper: {s.alpha_mean_paper:g} ± {s.alpha_std_paper:g}°")
        if cracks.size:
            sd = f" ± {cracks.std(ddof=1):.1f}" if cracks.size > 1 else ""
            ax.axvline(cracks.mean(), color=OKABE_ITO[1], lw=1.0,
                       label=f"cracks' mean: {cracks.mean():.1f}{sd}°")
        ax.set_xlim(-45, 90)
        ax.set_xlabel("α [deg]")
        ax.set_ylabel("density [1/deg]")
        ax.set_title(f"{g.label}: {cracks.size} cracks, {faces.size} faces, {runs} "
                     f"run{'s' if runs > 1 else ''}", fontsize=7)
        ax.legend(loc="upper left", fontsize=6)
    return fig, ("α of each primary crack, its half-opening angle: the mean of its two face "
                 "angles, each signed against the radial line through the tip (negative: an "
                 "overhang), so a tilted wedge's α is its opening, not its tilt. Filled: every "
                 "primary crack of every jammed run at its alpha frame, per Δγ; outline: the "
                 "single faces, broader because many wedges are tilted (one face near "
                 "radial, the other steep). Vertical line: the mean over those cracks, "
                 "± their standard deviation in the legend; the claims test each run's mean. "
                 "Black: the paper's experimental distribution as a normal density "
                 "(Fig. 4a, b).")


def depth_figure(groups: Sequence[Group]) -> FigureCaption | None:
    """Mean crack depth of each run against dgamma, one colour per phi_init."""
    pts = [(r.dgamma, r.phi_init, mean_depth(r)) for g in groups for r in g.runs]
    pts = [p for p in pts if p[2] is not None]
    if not pts:
        return None
    fig = Figure(figsize=(PANEL_IN, 2.5), layout="constrained")
    ax = fig.add_subplot()
    phis = sorted({p[1] for p in pts})
    dgs = sorted({p[0] for p in pts})
    step = 0.04 * (max(dgs) - min(dgs) or 1.0)
    for i, phi in enumerate(phis):
        sel = [p for p in pts if p[1] == phi]
        x = np.array([p[0] for p in sel]) + (i - (len(phis) - 1) / 2) * step
        ax.plot(x, [p[2] for p in sel], "o", ms=3, color=OKABE_ITO[i % len(OKABE_ITO)],
                label=f"φ_init = {phi:g}")
    for d in dgs:
        est = Estimate.of(p[2] for p in pts if p[0] == d)
        ax.errorbar([d], [est.mean], yerr=[est.se or 0.0], fmt="_", ms=14, color="k",
                    capsize=3, label="mean ± SE" if d == dgs[0] else None)
    ax.set_xticks(dgs, [f"{d:g}" for d in dgs])
    ax.set_xlabel("Δγ [k/d]")
    ax.set_ylabel("mean crack depth [d]")
    ax.set_ylim(0, 1.25 * max(p[2] for p in pts))
    ax.legend(fontsize=6)
    return fig, ("Mean depth of each run's cracks (tip radius − R_T at the alpha frame) "
                 "against Δγ, one colour per φ_init (points offset sideways to be seen); black: "
                 "mean ± standard error over the runs at each Δγ.")


def snapshots_figure(groups: Sequence[Group], s: ReportSettings) -> FigureCaption | None:
    """The band of one run per group at its alpha frame, crack tips marked (Fig. 4a, b)."""
    shown = [(g, _shown(g, s)[:1]) for g in groups]
    shown = [(g, runs[0]) for g, runs in shown if runs]
    if not shown:
        return None
    fig, axes = _panels([g for g, _ in shown], PANEL_IN + 0.3)
    for ax, (g, run) in zip(axes, shown):
        alpha = run.results.to_dict()["alpha"]
        frame = int(alpha["frame"])
        pos, diam = run_positions(run, frame)
        R_T, R_L = _series(run, "R_T")[frame], _series(run, "R_L")[frame]
        view = View.disk(1.3 * R_L, size=SNAPSHOT_PIXELS)
        x0, x1, y0, y1 = view.extent
        ax.imshow(coverage(pos, diam, view), cmap="Greys", vmin=0, vmax=1,
                  extent=(x0, x1, y0, y1), origin="upper", rasterized=True)
        th = np.linspace(0, 2 * np.pi, 361)
        for R, c in ((R_T, OKABE_ITO[0]), (R_L, OKABE_ITO[1])):
            ax.plot(R * np.cos(th), R * np.sin(th), color=c, lw=0.7, ls="--")
        for c in alpha.get("cracks") or []:
            a = math.radians(c["theta_deg"])
            ax.plot(c["tip_radius"] * math.cos(a), c["tip_radius"] * math.sin(a), "v",
                    color=OKABE_ITO[4], mec="k", mew=0.4, ms=4)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [d]")
        ax.set_ylabel("y [d]")
        ax.set_title(f"{g.label}, φ_init = {run.phi_init:g}: t = {alpha['time']:.3g} τ, "
                     f"N = {alpha.get('N')}", fontsize=7)
    return fig, ("The raft of one run per Δγ at its alpha frame, every disk to scale; "
                 "dashed: R_T (blue) and R_L (vermillion); orange triangles: the tips of "
                 "the primary cracks (the paper's Fig. 4a, b).")


def crack_count_figure(groups: Sequence[Group], s: ReportSettings) -> FigureCaption | None:
    """N(t) from t* on against t/t*, every jammed run, colour by phi_init."""
    have = [(g, [r for r in g.runs if r.jammed and r.results.value(f"cracks.{s.n_series}")])
            for g in groups]
    have = [(g, runs) for g, runs in have if runs]
    if not have:
        return None
    fig, axes = _panels([g for g, _ in have], 2.4)
    phis = sorted({r.phi_init for _, runs in have for r in runs})
    for ax, (g, runs) in zip(axes, have):
        seen = set()
        for r in runs:
            t = np.asarray(r.results.value("cracks.times"), float)
            n = np.asarray(r.results.value(f"cracks.{s.n_series}"), float)
            i = phis.index(r.phi_init)
            ax.step(t / r.results.jamming.t_star, n, where="post", lw=0.9,
                    color=OKABE_ITO[i % len(OKABE_ITO)],
                    label=None if r.phi_init in seen else f"φ_init = {r.phi_init:g}")
            seen.add(r.phi_init)
        ax.set_xlabel("t / t*")
        ax.set_ylabel(f"N (cracks.{s.n_series})")
        ax.set_ylim(0, None)
        ax.set_title(g.label, fontsize=7)
        ax.legend(fontsize=6)
    return fig, (f"Crack count N(t) from t* on against t/t* (cracks.{s.n_series}; by "
                 "default the primary cracks tracked forwards, each counted once it has "
                 "persisted for --crack-persist frames), every jammed run, one colour per "
                 "φ_init: flat lines mean no new crack after jamming.")


def paper_figures(groups: Sequence[Group], series: list[Series], s: ReportSettings
                  ) -> list[tuple[str, Figure, str]]:
    """Every figure that the study can draw, as (name, figure, caption)."""
    out: list[tuple[str, Figure, str]] = []
    with matplotlib.rc_context(STYLE):
        made = [("profiles", profiles_figure(groups, s)),
                ("fronts", fronts_figure(groups, s))]
        if any(p.stats.get("N") for ser in series for p in ser.points):
            made += [("N_vs_phi_init", (figure_n(series),
                      "N against φ_init with 2π R*/W* of the same runs, 4π φ_RCP/φ_init and "
                      "the fitted C2 4π φ_RCP/φ_init (the paper's Fig. 2c / 4d), mean ± "
                      "standard deviation over seeds.")),
                     ("RW_vs_phi_init", (figure_rw(series),
                      "R* and W* (in d) against φ_init: W*/d is the inset of the paper's "
                      "Fig. 2c; mean ± standard deviation over seeds."))]
        made += [("alpha", alpha_figure(groups, s)), ("depth", depth_figure(groups)),
                 ("snapshots", snapshots_figure(groups, s)),
                 ("crack_count", crack_count_figure(groups, s))]
        for name, made_fig in made:
            if made_fig is not None:
                out.append((name, *made_fig))
    return out

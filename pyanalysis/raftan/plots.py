"""Figures of one analysed run (matplotlib, no pyplot). matplotlib is imported by this
module and the other figure modules only: the band's stress figure's
(:mod:`raftan.stress_plots`), the studies' (:mod:`raftan.sweep.plots`,
:mod:`raftan.fidelity.plots`, :mod:`raftan.reproduce.figures`, the report's
:mod:`raftan.reproduce.document`), the crack estimators' and labels'
(:mod:`raftan.cracks.estimator_plots`, :mod:`raftan.cracks.labels`, there inside its drawing
functions only) and the mechanics study's (:mod:`raftan.eos_plots`, :mod:`raftan.mechanics`,
inside its drawing functions); and :mod:`raftan.render`, for the colour scale of its disks
coloured by pressure only.

:func:`run_figures` draws, from an :class:`raftan.analysis.Results` and its trajectory, and
:func:`plot_run` writes (``raftan plot``):

``profiles``  phi_theta(r, t) / phi* against r at about a dozen times spread evenly in
              log t (colour: time, cividis), R_T and R_L of the last of them marked;
``fronts``    R_L, R_T, W and the surfactant front R_s against t (log-log), the fitted
              power laws over t >= fit_from t* with their exponents in the legend, t* marked;
``snapshots`` the raft at t* and at the last frame, every disk drawn to scale (the exact
              covered area per pixel, :mod:`raftan.raster`), R_T, R_L and R_s as circles,
              each detected crack outlined and numbered (the order of ``alpha.cracks`` in
              the JSON), its fitted face lines drawn, N and alpha in the caption;
``alpha``     the histogram of the primary cracks' half-opening angles alpha with their mean
              and standard deviation, the signed face angles beside;
``summary``   one A4 page with all of these and the key numbers (t*, R*, W*, phi*, N,
              alpha, exponents, theory comparison);
``stress``    for a ``run.stress`` file only (:mod:`raftan.stress_plots`): the band's
              pressure profiles, its force balance and hoop stress against t, the disks
              coloured by their pressure at t*.

Sizes are those of a journal: 3.4 in (one column) wide, 7 in for the snapshot pair, 8 pt
text; colours are the Okabe-Ito palette and cividis, both readable with colour-vision
deficiencies. Axes are in d and tau, or in metres and seconds (with an SI prefix) when the
file carries physical units (:mod:`raftan.scales`). Figures are built with
``matplotlib.figure.Figure`` (Agg), never pyplot, so nothing global is touched.
"""

from __future__ import annotations

import math
import os
import textwrap
from dataclasses import dataclass

import matplotlib
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatter, MaxNLocator

from .cracks.detector import CrackResult
from .measures.frames import crack_detector, cracks_at
from .io import Trajectory
from .measures import Results, measures
from .raster import View, coverage
from .scales import Scale, length_scale, time_scale
from .stress_plots import draw_stress

__all__ = ["OKABE_ITO", "Snapshot", "snapshots_of", "run_figures", "plot_run", "FORMATS",
           "FIGURES", "ALL_FIGURES"]

FORMATS = ("png", "pdf", "svg")
FIGURES = ("profiles", "fronts", "snapshots", "alpha", "summary")
# With run.stress files also the band's stress (raftan.stress_plots).
ALL_FIGURES = FIGURES + ("stress",)
COLUMN_IN = 3.4       # one journal column, inches
PAGE_IN = 7.0         # two columns
A4_IN = (8.27, 11.69)
SNAPSHOT_PIXELS = 2048   # raster resolution of a snapshot panel (pixels across)
KEY_WRAP = 30            # characters per line of a key-number value (half an A4 width)
KEY_LINE = 0.05          # height of a key-number line over that of a row of panels

OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "purple": "#CC79A7"}
_C = OKABE_ITO
SERIES_COLOURS = {"R_L": _C["vermillion"], "R_T": _C["blue"], "W": _C["green"],
                  "R_s": _C["purple"]}
CRACK_COLOUR = _C["orange"]
FACE_COLOUR = _C["sky"]

STYLE = {
    "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 6.5,
    "xtick.labelsize": 7, "ytick.labelsize": 7, "lines.linewidth": 1.0,
    "axes.linewidth": 0.6, "xtick.major.width": 0.6, "ytick.major.width": 0.6,
    "legend.frameon": False, "savefig.dpi": 300, "savefig.bbox": "tight",
    "savefig.pad_inches": 0.03, "pdf.fonttype": 42, "svg.fonttype": "none",
    "image.interpolation": "antialiased",
}


T_STAR_LABEL = "first frame after t*"
PEAK_BEYOND_FRONT = 1.0   # d: a band's peak lies at most this far outside the front R_s


@dataclass
class Snapshot:
    """One frame to draw: positions (N, 2) d, diameters (N,) d, band edges and front (d,
    NaN when undefined), the frame's cracks (None when not detected)."""

    frame: int
    time: float
    positions: np.ndarray
    diameters: np.ndarray
    R_T: float
    R_L: float
    R_s: float
    cracks: CrackResult | None
    label: str


def snapshots_of(res: Results, traj: Trajectory) -> list[Snapshot]:
    """The frames to draw: the first frame at or after t* (when jammed) and the last, with
    their cracks where the analysis measured them (detected again from ``traj`` for an
    analysis read from its JSON, which keeps the numbers but not the outlines)."""
    last = res.n_frames - 1
    picks = []
    if res.jamming.jammed and res.jamming.frame_star is not None:
        # t* falls between frames: the frame drawn is the first one at or after it.
        picks.append((res.jamming.frame_star, T_STAR_LABEL))
    if not picks or picks[0][0] != last:
        picks.append((last, "last frame"))
    found = dict(zip(res.crack_frames, res.crack_results))
    if res.alpha_frame is not None and res.alpha_result is not None:
        found[res.alpha_frame] = res.alpha_result
    if res.stored is not None:
        measured = (set(res.crack_frames) | {res.alpha_frame}) & {k for k, _ in picks}
        detector = crack_detector(res.settings)
        found = {k: cracks_at(detector, traj, k, res.edges) for k in measured}
    front = res.front_radius
    out = []
    for k, label in picks:
        out.append(Snapshot(frame=k, time=float(res.time[k]), positions=traj.positions(k),
                            diameters=traj.diameter, R_T=float(res.edges.R_T[k]),
                            R_L=float(res.edges.R_L[k]),
                            R_s=float(front[k]) if front is not None else math.nan,
                            cracks=found.get(k), label=label))
    return out


# ---------------------------------------------------------------------- panels
def _scales(res: Results) -> tuple[Scale, Scale]:
    R = res.parameters.get("R_sys") or float(res.r[-1])
    return length_scale(res.units, R), time_scale(res.units, float(res.time[-1]))


def _phi_norm(res: Results) -> tuple[float, str]:
    j = res.jamming
    if j.jammed and j.phi_star:
        return float(j.phi_star), r"$\phi_\theta / \phi^*$"
    peak = np.nanmax(res.edges.peak) if np.isfinite(res.edges.peak).any() else 1.0
    return float(peak), r"$\phi_\theta$ / highest peak $\phi_p$ (not jammed)"


def profile_frames(time: np.ndarray, count: int = 12) -> np.ndarray:
    """About ``count`` frame indices whose times spread evenly in log t over the run."""
    t = np.asarray(time, dtype=float)
    if t.size <= count:
        return np.arange(t.size)
    lo = t[0] if t[0] > 0 else t[t > 0][0]
    target = np.geomspace(lo, t[-1], count)
    idx = np.unique(np.clip(np.searchsorted(t, target), 0, t.size - 1))
    return idx


def draw_profiles(fig: Figure, ax, res: Results) -> None:
    """phi_theta/phi* against r, one curve per time, colour by time."""
    ls, ts = _scales(res)
    norm_phi, ylabel = _phi_norm(res)
    idx = profile_frames(res.time)
    t_sel = ts(res.time[idx])
    norm = LogNorm(t_sel[0], t_sel[-1]) if t_sel[0] > 0 and t_sel[-1] > t_sel[0] else \
        Normalize(t_sel[0], t_sel[-1] + 1e-12)
    cmap = matplotlib.colormaps["cividis"]
    r = ls(res.r)
    for k, tk in zip(idx, t_sel):
        ax.plot(r, res.phi[k] / norm_phi, color=cmap(norm(tk)), lw=0.8)
    k = idx[-1]
    edges = [("R_T", res.edges.R_T[k]), ("R_L", res.edges.R_L[k])]
    for name, x in edges:
        if np.isfinite(x):
            ax.axvline(ls(x), color=SERIES_COLOURS[name], ls="--", lw=0.8)
            ax.annotate(rf"${name[0]}_{name[2]}$", (ls(x), 1.0), xycoords=("data", "axes fraction"),
                        xytext=(2, -8), textcoords="offset points", fontsize=7,
                        color=SERIES_COLOURS[name])
    R_L_max = np.nanmax(res.edges.R_L) if np.isfinite(res.edges.R_L).any() else np.nan
    xmax = min(r[-1], ls(1.3 * R_L_max)) if np.isfinite(R_L_max) else r[-1]
    ax.set_xlim(0, xmax)
    ax.set_ylim(0, None)
    ax.set_xlabel(ls.label("$r$"))
    ax.set_ylabel(ylabel)
    ax.set_title(rf"edges marked at $t$ = {ts(res.time[k]):.3g} {ts.unit}", fontsize=7)
    cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, pad=0.02)
    cb.set_label(ts.label("$t$"))
    cb.outline.set_linewidth(0.5)
    if isinstance(norm, LogNorm):
        _plain_log_ticks(cb.ax.yaxis)


class _PlainLogFormatter(LogFormatter):
    """LogFormatter's choice of which ticks to label, written as plain numbers (0.6, 20)."""

    def __call__(self, x, pos=None):
        return f"{x:g}" if super().__call__(x, pos) else ""


def _plain_log_ticks(axis) -> None:
    """Log-axis labels as plain numbers (0.5, 20, 100), minor ticks labelled when the axis
    spans few decades, instead of mathtext powers of ten."""
    axis.set_major_formatter(_PlainLogFormatter(labelOnlyBase=False))
    axis.set_minor_formatter(_PlainLogFormatter(labelOnlyBase=False,
                                                minor_thresholds=(1.5, 0.6)))


def band_formed(res: Results) -> np.ndarray:
    """(F,) bool: frames where the highest phi_theta is the band's and not something else.
    Before the band forms, the highest phi_theta is either on the inner limit of the
    radial window it is searched in (max(min_radius, R_s / 2), 3 d at first) or a
    fluctuation of the undisturbed raft beyond the front; the R_L measured outward from it
    is then a flat line (3.5 d, 8.6 d on two raftbox runs), not a band's edge. Once formed,
    the band's peak lies at or inside the front R_s (0.4 d beyond it at most on raftbox
    runs, against 2 to 7 d for the early fluctuations): a peak more than
    :data:`PEAK_BEYOND_FRONT` outside R_s is not the band."""
    s = res.settings
    floor = np.full(res.n_frames, float(s.min_radius))
    r_peak = np.asarray(res.edges.r_peak, dtype=float)
    ahead = np.zeros(res.n_frames, dtype=bool)
    if res.front_radius is not None:
        front = np.asarray(res.front_radius, dtype=float)
        floor = np.maximum(floor, 0.5 * front)
        ahead = r_peak > front + PEAK_BEYOND_FRONT
    # The first bin whose centre is at or beyond the floor holds a pinned peak.
    return (r_peak >= floor + s.dr) & ~ahead


def draw_fronts(ax, res: Results) -> None:
    """R_L, R_T, W, R_s against t on log-log axes, with the power-law fits; R_L and W only
    once the band has formed (:func:`band_formed`)."""
    ls, ts = _scales(res)
    t = ts(res.time)
    series = {"R_L": res.edges.R_L, "R_T": res.edges.R_T, "W": res.edges.W}
    if res.front_radius is not None:
        series["R_s"] = res.front_radius
    names = {"R_L": "$R_L$", "R_T": "$R_T$", "W": "$W$", "R_s": "$R_s$"}
    formed = band_formed(res)
    fitted = False
    for key, y in series.items():
        ok = np.isfinite(y) & (y > 0) & (formed if key in ("R_L", "W") else True)
        if not ok.any():
            continue
        style = dict(ls=":", lw=1.2) if key == "R_s" else dict(ls="-", marker="o", ms=1.6,
                                                               lw=0.8)
        fit = res.fits.get(key)
        label = names[key]
        if fit is not None:
            label += rf" $\propto t^{{{fit.exponent:.3f} \pm {fit.stderr:.3f}}}$"
            fitted = True
            tt = np.geomspace(fit.t_min, fit.t_max, 50)
            ax.plot(ts(tt), ls(fit.prefactor * tt ** fit.exponent), color=SERIES_COLOURS[key],
                    ls="--", lw=2.2, alpha=0.45)
        ax.plot(t[ok], ls(y[ok]), color=SERIES_COLOURS[key], label=label, **style)
    j = res.jamming
    if j.jammed and j.t_star:
        ax.axvline(ts(j.t_star), color="0.4", ls="-.", lw=0.8)
        ax.annotate(r"$t^*$", (ts(j.t_star), 0.02), xycoords=("data", "axes fraction"),
                    xytext=(2, 0), textcoords="offset points", fontsize=7, color="0.3")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log_ticks(ax.xaxis)
    _plain_log_ticks(ax.yaxis)
    ax.set_xlabel(ts.label("$t$"))
    ax.set_ylabel(ls.label("length"))
    ax.legend(loc="upper left", handlelength=1.8, title="wide dashes: fits" if fitted else None,
              title_fontsize=6)


def _circle(ax, R: float, scale: Scale, **kw) -> None:
    if np.isfinite(R) and R > 0:
        th = np.linspace(0, 2 * np.pi, 361)
        ax.plot(scale(R) * np.cos(th), scale(R) * np.sin(th), **kw)


def snapshot_view(snap: Snapshot, R_sys: float | None, pixels: int = SNAPSHOT_PIXELS) -> View:
    """Square view on the band: half-width 1.3 R_L (or the domain when there is no band)."""
    pos = snap.positions
    extent = float(np.max(np.hypot(pos[:, 0], pos[:, 1]))) + 1.0 if len(pos) else 1.0
    full = R_sys or extent
    half = min(full, 1.3 * snap.R_L) if np.isfinite(snap.R_L) and snap.R_L > 0 else full
    return View.disk(half, size=pixels)


def alpha_text(cr: CrackResult | None) -> str:
    """N and the mean half-opening angle of one frame's primary cracks."""
    if cr is None:
        return "cracks not measured"
    a = cr.crack_alphas
    if a.size == 0:
        return f"N = {cr.n}, no crack with two faces"
    sd = f" \u00b1 {a.std(ddof=1):.1f}" if a.size > 1 else ""
    return f"N = {cr.n}, \u03b1 = {a.mean():.1f}{sd}\u00b0 ({a.size} cracks)"


def draw_snapshot(ax, snap: Snapshot, res: Results, cover: np.ndarray | None = None,
                  view: View | None = None) -> tuple[np.ndarray, View]:
    """The raft of one frame with the band edges, front and cracks; returns the coverage
    raster and its view (so that the summary page can reuse them)."""
    ls, ts = _scales(res)
    if view is None:
        view = snapshot_view(snap, res.parameters.get("R_sys"))
    if cover is None:
        cover = coverage(snap.positions, snap.diameters, view)
    x0, x1, y0, y1 = view.extent
    ax.imshow(cover, cmap="Greys", vmin=0.0, vmax=1.0, extent=(ls(x0), ls(x1), ls(y0), ls(y1)),
              origin="upper", interpolation="antialiased", rasterized=True)
    _circle(ax, snap.R_T, ls, color=SERIES_COLOURS["R_T"], ls="--", lw=0.8)
    _circle(ax, snap.R_L, ls, color=SERIES_COLOURS["R_L"], ls="--", lw=0.8)
    _circle(ax, snap.R_s, ls, color=SERIES_COLOURS["R_s"], ls=":", lw=1.0)
    cr = snap.cracks
    if cr is not None:
        for n, c in enumerate(cr.cracks, start=1):
            if len(c.outline):
                o = np.vstack([c.outline, c.outline[:1]])
                ax.plot(ls(o[:, 0]), ls(o[:, 1]), color=CRACK_COLOUR, lw=0.6)
            for f in c.faces:
                # Extended by a quarter of its length each way, so that it shows beside the
                # outline it runs along.
                a, b = f.segment
                seg = np.array([a - 0.25 * (b - a), b + 0.25 * (b - a)])
                ax.plot(ls(seg[:, 0]), ls(seg[:, 1]), color=FACE_COLOUR, lw=0.8,
                        solid_capstyle="butt")
            th = math.radians(c.theta)
            rr = 0.8 * snap.R_T if np.isfinite(snap.R_T) else c.tip_radius
            ax.text(ls(rr * math.cos(th)), ls(rr * math.sin(th)), str(n), fontsize=6,
                    ha="center", va="center", color="black", fontweight="bold")
    ax.set_xlim(ls(x0), ls(x1))
    ax.set_ylim(ls(y0), ls(y1))
    ax.set_aspect("equal")
    ax.set_xlabel(ls.label("$x$"))
    ax.set_ylabel(ls.label("$y$"))
    label = snap.label
    if label == T_STAR_LABEL and res.jamming.t_star is not None:
        label += f" = {ts(res.jamming.t_star):.4g} {ts.unit}"
    ax.set_title(f"{label}: t = {ts(snap.time):.4g} {ts.unit}\n{alpha_text(cr)}",
                 fontsize=7)
    return cover, view


def snapshot_caption(snaps: list[Snapshot]) -> str:
    """The caption of snapshot panels: what they draw, and only that."""
    text = ("Every disk drawn to scale (grey level: covered area per pixel). Dashed circles: "
            "R_T (blue), R_L (vermillion)")
    if any(np.isfinite(sn.R_s) and sn.R_s > 0 for sn in snaps):
        text += "; dotted: surfactant front R_s (purple)"
    text += "."
    if any(sn.cracks is not None and sn.cracks.cracks for sn in snaps):
        text += (" Orange outlines: the primary cracks, numbered as in the JSON "
                 "(alpha.cracks); sky blue: fitted faces; \u03b1: a crack's half-opening "
                 "angle, the mean of its two faces' signed angles to the radial line through "
                 "its tip.")
    return text


def draw_alpha(ax, res: Results) -> None:
    """Histogram of the primary cracks' half-opening angles with their mean and standard
    deviation, the signed face angles beside as an outline."""
    st = res.to_dict()["alpha"]
    a, faces = res.crack_alphas, res.alphas
    edges = np.asarray(st["histogram"]["edges_deg"])
    if a.size:
        ax.hist(a, bins=edges, color=_C["sky"], edgecolor="white", linewidth=0.4, zorder=2,
                label="cracks")
        ax.hist(faces, bins=edges, histtype="step", color=_C["black"], lw=0.6, zorder=3,
                label="faces")
        m = float(a.mean())
        ax.axvline(m, color=_C["vermillion"], lw=1.0, zorder=4, label=f"mean {m:.1f}\u00b0")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        if a.size > 1:
            s = float(a.std(ddof=1))
            ax.axvspan(m - s, m + s, color=_C["orange"], alpha=0.3, lw=0, zorder=1,
                       label=f"\u00b1 s.d. {s:.1f}\u00b0")
        ax.legend(loc="best")
        both = np.concatenate([a, faces])
        filled = np.nonzero(np.histogram(both, bins=edges)[0])[0]
        ax.set_xlim(max(edges[0], edges[filled.min()] - 5.0),
                    min(90.0, edges[filled.max() + 1] + 5.0))
    else:
        ax.text(0.5, 0.5, "alpha not measured", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_xlim(0, 90)
    ax.set_xlabel(r"$\alpha$ [deg]")
    ax.set_ylabel("count")
    t = st["time"]
    ts = _scales(res)[1]
    ax.set_title(f"half-opening angle of {st['n_cracks_measured']} of "
                 f"{st['N'] if st['N'] is not None else 0} cracks ({st['n_faces']} faces)"
                 + (f", t = {ts(t):.3g} {ts.unit}" if t is not None else ""), fontsize=7)


def key_numbers(res: Results) -> list[tuple[str, str]]:
    """(name, value) rows of the summary page: every measure's, in pipeline order."""
    d = res.to_dict()
    ls, ts = _scales(res)
    return [row for m in measures() if m.key_numbers for row in m.key_numbers(d, ls, ts)]


def _key_lines(res: Results) -> tuple[list[str], list[str]]:
    """The key numbers as (name, value) columns of lines, values wrapped to KEY_WRAP."""
    names, values = [], []
    for name, value in key_numbers(res):
        lines = textwrap.wrap(value, KEY_WRAP) or [""]
        names += [name] + [""] * (len(lines) - 1)
        values += lines
    return names, values


def draw_key_numbers(ax, res: Results) -> None:
    """The key numbers as a two-column table filling ``ax`` (kept out of the layout, so
    that a long line cannot squeeze the other panels)."""
    ax.axis("off")
    names, values = _key_lines(res)
    for x, col in ((0.0, names), (0.42, values)):
        t = ax.text(x, 1.0, "\n".join(col), va="top", ha="left", transform=ax.transAxes,
                    fontsize=7.5, linespacing=1.5)
        t.set_in_layout(False)


# ---------------------------------------------------------------------- figures
def _save(fig: Figure, outdir: str, name: str, fmt: str) -> str:
    path = os.path.join(outdir, f"{name}.{fmt}")
    fig.savefig(path, format=fmt)
    return path


def _title(res: Results) -> str:
    p = res.parameters
    bits = [os.path.basename(res.path)]
    images = p.get("engine") == "image"
    if images:
        bits.append("from camera frames")
    elif p.get("engine"):
        bits.append(f"engine {p['engine']}")
    if p.get("R_sys"):
        bits.append(f"{'R_obs' if images else 'R_sys'} = {p['R_sys']:.4g} d")
    if p.get("phi_init"):
        bits.append(f"\u03c6_init = {p['phi_init']:g}")
    if p.get("dgamma"):
        bits.append(f"\u0394\u03b3 = {p['dgamma']:g} k/d")
    return ", ".join(bits)


def _summary(res: Results, snaps: list[Snapshot],
             rasters: dict[int, tuple[np.ndarray, View]]) -> Figure:
    """The summary page: the panels that have something to show, two to a row (profiles
    and fronts; the snapshots; alpha when measured; the key numbers), and the snapshots'
    caption when they are drawn."""
    cells = [("profiles", None), ("fronts", None)] + [("snapshot", sn) for sn in snaps]
    if res.crack_alphas.size:
        cells.append(("alpha", None))
    cells.append(("numbers", None))
    n_rows = (len(cells) + 1) // 2
    ratios = [1.35 if any(kind == "snapshot" for kind, _ in cells[2 * i:2 * i + 2]) else 1.0
              for i in range(n_rows)]
    if len(cells) % 2:                # the key numbers alone on the last row: their height
        ratios[-1] = KEY_LINE * (len(_key_lines(res)[0]) + 1)
    caption = snapshot_caption(snaps) if snaps else ""
    bottom = 0.025 * 3.35 / sum(ratios) if caption else 0.0
    fig = Figure(figsize=(A4_IN[0], A4_IN[1] * (sum(ratios) + 0.3) / 3.65),
                 layout="constrained")
    fig.suptitle(f"raftan summary: {_title(res)}", fontsize=9)
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    gs = fig.add_gridspec(n_rows, 2, height_ratios=ratios)
    for n, (kind, sn) in enumerate(cells):
        ax = fig.add_subplot(gs[n // 2, n % 2])
        if kind == "profiles":
            draw_profiles(fig, ax, res)
        elif kind == "fronts":
            draw_fronts(ax, res)
        elif kind == "snapshot":
            cover, view = rasters.get(sn.frame, (None, None))
            draw_snapshot(ax, sn, res, cover, view)
        elif kind == "alpha":
            draw_alpha(ax, res)
        else:
            draw_key_numbers(ax, res)
    if caption:
        fig.text(0.01, 0.002, caption, fontsize=6, wrap=True, va="bottom")
    return fig


def run_figures(res: Results, traj: Trajectory | None = None,
                figures: tuple[str, ...] = ALL_FIGURES) -> dict[str, Figure]:
    """The figures of ``res`` (analysis of ``traj``) as matplotlib Figures, by name (those of
    :data:`ALL_FIGURES` asked for, in that order): in a notebook ``display(fig)`` shows one,
    ``fig.savefig(path)`` writes it. The snapshots need the disks: without ``traj``, or for
    a ``raftan image`` result (no positions), there is no snapshots figure and the summary
    has no snapshot panels. The stress figure is drawn for a ``run.stress`` file with its
    ``traj`` only. Axes are in d and tau (metres and seconds when the file has units)."""
    unknown = [f for f in figures if f not in ALL_FIGURES]
    if unknown:
        raise ValueError(f"figures must be among {ALL_FIGURES} (got {unknown})")
    drawn = traj is not None and traj.has_positions
    if not drawn:
        figures = tuple(f for f in figures if f != "snapshots")
    if not drawn or res.stress is None:
        figures = tuple(f for f in figures if f != "stress")
    snaps = snapshots_of(res, traj) if drawn and {"snapshots", "summary"} & set(figures) else []
    rasters: dict[int, tuple[np.ndarray, View]] = {}
    out: dict[str, Figure] = {}
    with matplotlib.rc_context(STYLE):
        if "profiles" in figures:
            fig = Figure(figsize=(COLUMN_IN, 2.5), layout="constrained")
            draw_profiles(fig, fig.add_subplot(), res)
            out["profiles"] = fig
        if "fronts" in figures:
            fig = Figure(figsize=(COLUMN_IN, 2.6), layout="constrained")
            draw_fronts(fig.add_subplot(), res)
            out["fronts"] = fig
        if "snapshots" in figures:
            fig = Figure(figsize=(PAGE_IN, PAGE_IN / len(snaps) + 0.5), layout="constrained")
            axes = fig.subplots(1, len(snaps), squeeze=False)[0]
            for ax, sn in zip(axes, snaps):
                rasters[sn.frame] = draw_snapshot(ax, sn, res)
            fig.get_layout_engine().set(rect=(0, 0.06, 1, 0.94))
            fig.text(0.01, 0.0, snapshot_caption(snaps), fontsize=6.5, wrap=True, va="bottom")
            out["snapshots"] = fig
        if "alpha" in figures:
            fig = Figure(figsize=(COLUMN_IN, 2.3), layout="constrained")
            draw_alpha(fig.add_subplot(), res)
            out["alpha"] = fig
        if "summary" in figures:
            out["summary"] = _summary(res, snaps[:2], rasters)
        if "stress" in figures:
            fig = Figure(figsize=(PAGE_IN, 2.6), layout="constrained")
            draw_stress(fig, res, traj)
            out["stress"] = fig
    return out


def plot_run(res: Results, traj: Trajectory, outdir: str, fmt: str = "png",
             figures: tuple[str, ...] = ALL_FIGURES) -> dict[str, str]:
    """Write the figures of ``res`` (analysis of ``traj``; :func:`run_figures`) as
    ``outdir/NAME.fmt``; returns {name: path}; the stress figure for a ``run.stress`` file
    only. ``fmt``: png (300 dpi), pdf or svg (vector, snapshots embedded as images)."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS} (got {fmt!r})")
    with matplotlib.rc_context(STYLE):
        return {name: _save(fig, outdir, name, fmt)
                for name, fig in run_figures(res, traj, figures).items()}

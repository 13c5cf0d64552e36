"""The built-in measures of the run and its band: the run's description, phi_theta(r, t),
the band edges, the wall, jamming (t*, phi*, t_sat) and the power-law fits (lengths in d,
times in tau). Registered on import, in this order."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .. import __version__
from ..fronts import BandEdges, Jamming, PowerLaw, Saturation, find_jamming, fit_power_law
from ..fronts import interp_at, saturation_time
from .frames import Context, edges_of, profile_grid, undisturbed_phi, wall_contact
from .outputs import JammingOut, Profiles
from .registry import Block, Column, Measure, Row, Setting, register
from .results import Results
from .text import BLANK, fmt, nan_if_none, with_scale

__all__ = ["RUN", "PROFILES", "BAND_EDGES", "WALL", "JAMMING", "FITS", "FIT_SERIES"]

# The series the power laws are fitted to, in the order of the JSON's exponents.
FIT_SERIES = ("R_L", "R_T", "W", "R_s")
DOC = dict[str, Any]


# --------------------------------------------------------------------------- the run
def _run_summary(d: DOC) -> list[Row]:
    t, si, fr, run = d["series"]["time"], d["si"], d["frames"], d["run"]
    rows = [("file", d["file"], ""),
            ("status", d["status"], "" if d["status"] == "ok" else
             "a result: what could be measured is below"),
            ("frames", f"{fr['complete']} complete",
             f"{fr['skipped']} incomplete skipped" if fr["skipped"] else "")]
    if run["completed"] is not None:
        rows.append(("raftbox run", "completed" if run["completed"] else "INCOMPLETE",
                     "reached its stop condition" if run["completed"]
                     else run["stop_reason"] or "no reason recorded"))
    rows += [("time", f"{t[0]:.4g} .. {t[-1]:.4g} tau",
              "first .. last frame" + (f" = {t[0] * si['time_s']:.4g} .. "
                                       f"{t[-1] * si['time_s']:.4g} s" if si else "")),
             ("particles", f"{d['particles']}", "")]
    return rows


def _run_keys(d: DOC, ls: Any, ts: Any) -> list[tuple[str, str]]:
    fr = d["frames"]
    rows = [("particles", f"{d['particles']}")] if d["particles"] else []
    return rows + [("frames", f"{fr['complete']}" + (f" ({fr['skipped']} skipped)"
                                                     if fr["skipped"] else ""))]


RUN = register(Measure(
    name="run",
    blocks=(
        Block("file", lambda r: r.path, "- `file`"),
        Block("raftan_version", lambda r: __version__, "- `raftan_version`"),
        Block("status", lambda r: "ok" if r.jamming.jammed else "not_jammed",
              '- `status`: "ok" or "not_jammed"'),
        Block("messages", lambda r: r.messages, """\
- `messages`: what could not be measured and why (a run that did not jam), the
  `raftan: note:` lines on stderr; the run is still a result (exit 0)"""),
        Block("warnings", lambda r: r.warnings, """\
- `warnings`: the warning lines reported on stderr (an incomplete run, incomplete frames
  skipped, a band that reaches the wall)"""),
        Block("run", lambda r: r.run, """\
- `run.completed`: true when raftbox finished the run, false when it did not, null for files
  that do not say (written before raftbox 0.2, or not by raftbox)
- `run.stop_reason`: "completed", "running", "interrupted by SIGINT at step S", "failed: ..."\
"""),
        Block("frames", lambda r: {"stored": r.frames_stored, "complete": r.n_frames,
                                   "skipped": r.frames_skipped}, """\
- `frames.stored`
- `frames.complete`
- `frames.skipped`"""),
        Block("particles", lambda r: r.n_particles, "- `particles`"),
        Block("parameters", lambda r: r.parameters, """\
- `parameters.raftbox_version`
- `parameters.raftbox_build`: the commit raftbox was built from (and any that resumed the run),
  null for files written before raftbox recorded it
- `parameters.raftbox_build_kind`: `checkout` (`make`'s raftbox) or `wheel` (pip's;
  [install.md](install.md)), and any other kind that resumed the run; null for files written
  before raftbox recorded it
- `parameters.engine`
- `parameters.seed`
- `parameters.R_sys`
- `parameters.phi_init`
- `parameters.phi_rcp`
- `parameters.dgamma`
- `parameters.K`
- `parameters.t_start`
- `parameters.dt`"""),
        Block("units", lambda r: r.units, """\
- `units.physical`: true when lengths and times can be given in metres and seconds
- `units.d`: the `[units]` values as given, 0 when not given: d in m
- `units.dgamma`: N/m
- `units.mu`: Pa s
- `units.rho`: kg/m^3
- `units.length_m`: the conversion factors to SI, null without physical units: d in m
- `units.time_s`: tau in s
- `units.force_N`: k in N
- `units.mass_kg`: k tau^2/d in kg
- `units.velocity_m_per_s`: d/tau in m/s"""),
        Block("settings", lambda r: r.settings.as_dict(), "- `settings`: every analysis option"),
    ),
    summary=_run_summary,
    key_numbers=_run_keys,
    # After the theory's columns, where results.csv has always had them.
    columns=(Column("particles", "particles", after="C2"),
             Column("t_end", "series.time.-1", "tau", after="particles")),
))


# --------------------------------------------------------------------------- profiles
def _profiles(ctx: Context) -> None:
    """phi_theta(r, t) of every complete frame, from the disks or (camera frames, no
    positions) as the trajectory stores it, and phi_0."""
    traj, s, F = ctx.traj, ctx.settings, ctx.traj.n_frames
    if traj.has_positions:
        first = traj.positions(0)
        profile, extent = profile_grid(traj, first, s)
        phi = np.empty((F, profile.n_bins))
        with ctx.bar(F, "profiles") as bar:
            phi[0] = profile.compute(first, traj.diameter)
            bar.update()
            for i in range(1, F):
                phi[i] = profile.compute(traj.positions(i), traj.diameter)
                bar.update()
        r = profile.r
    else:
        # Packing-fraction maps from images (raftan.imaging.pipeline): the profiles are stored.
        r, phi = traj.profiles(s.dr)
        extent = float(traj.system_radius)
    phi_0 = undisturbed_phi(traj, r, phi[0], extent, s)
    ctx.results.detail["profiles"] = Profiles(r, phi, phi[-1], float(phi_0))


def _floats(values: list[Any] | None) -> np.ndarray:
    """A JSON list of numbers as floats, null as NaN (empty for a missing list)."""
    return np.array([nan_if_none(x) for x in values or []], dtype=float)


def _known(cls: type, block: dict[str, Any]) -> dict[str, Any]:
    """The fields of dataclass ``cls`` that ``block`` holds, the others at their default
    (None where there is none: a stored document of an older raftan, or made by hand)."""
    return {f.name: block.get(f.name, None if f.default is dataclasses.MISSING else f.default)
            for f in dataclasses.fields(cls)}


def _restore_profiles(res: Results) -> Profiles:
    d = res.to_dict()
    p = d.get("profile") or {}
    return Profiles(_floats(p.get("r")), None, _floats(p.get("phi_final")), d.get("phi_0"))


def _profile_block(res: Results) -> dict[str, Any]:
    return {"dr": res.settings.dr, "r": res.r.tolist(), "phi_final": res.phi_final.tolist(),
            "saved_to": res.saved_to}


def _phi_0_summary(d: DOC) -> list[Row]:
    return [("phi_0 (undisturbed)", f"{d['phi_0']:.4f}",
             "phi_init of the run" if d["parameters"]["phi_init"] else
             "measured outside the band at the first frame")]


PROFILES = register(Measure(
    name="profiles",
    compute=_profiles,
    settings=(Setting("dr", 0.5, "Radial bin width of phi_theta(r, t), in d.", "d", low=0,
                      low_open=True, per_frame=True),),
    blocks=(Block("phi_0", lambda r: r.phi_0,
                  "- `phi_0`: undisturbed packing fraction used for R_L"),
            Block("profile", _profile_block, """\
- `profile.dr`
- `profile.r`: bin centres, d
- `profile.phi_final`: phi_theta of the last frame
- `profile.saved_to`: the `--save` file or null""", after="si")),
    summary=_phi_0_summary,
    key_numbers=lambda d, ls, ts: [("\u03c6_0", f"{d['phi_0']:.3f}")],
    restore=_restore_profiles,
))


# --------------------------------------------------------------------------- band edges
def _band_edges(ctx: Context) -> None:
    p, traj = ctx.results.profiles, ctx.traj
    ctx.results.detail["band_edges"] = edges_of(traj, p.r, p.phi, p.phi_0,
                                                ctx.results.front_radius, ctx.settings)


def _restore_edges(res: Results) -> BandEdges:
    s = res.to_dict().get("series") or {}
    return BandEdges(R_T=_floats(s.get("R_T")), R_L=_floats(s.get("R_L")), W=_floats(s.get("W")),
                     peak=_floats(s.get("phi_peak")), r_peak=_floats(s.get("r_peak")))


def _series_block(res: Results) -> dict[str, Any]:
    e = res.edges
    return {"step": res.step.tolist(), "time": res.time.tolist(),
            "front_radius": None if res.front_radius is None else res.front_radius.tolist(),
            "phi_peak": e.peak.tolist(), "r_peak": e.r_peak.tolist(), "R_T": e.R_T.tolist(),
            "R_L": e.R_L.tolist(), "W": e.W.tolist()}


def _edges_summary(d: DOC) -> list[Row]:
    s = d["series"]
    R_T, R_L, W, peak = (nan_if_none(s[k][-1]) for k in ("R_T", "R_L", "W", "phi_peak"))
    return [("R_T, R_L, W at the end", f"{R_T:.2f}, {R_L:.2f}, {W:.2f} d",
             f"band: trailing edge, leading edge, width; peak phi {peak:.3f}")]


BAND_EDGES = register(Measure(
    name="band_edges",
    compute=_band_edges,
    settings=(
        Setting("smooth", 1.5, "Boxcar window (d) smoothing the profiles before locating "
                "R_T, R_L and the peak.", "d", low=0, per_frame=True),
        Setting("min_radius", 3.0, "Innermost radius (d) searched for the band peak (also "
                ">= R_s/2).", "d", low=0, per_frame=True),
        Setting("wall_margin", 5.0, "The peak is searched up to R_sys minus this (d).", "d",
                low=0, per_frame=True),
        Setting("min_contrast", 0.05, "Peak minus undisturbed packing fraction needed for a "
                "band.", low=0, per_frame=True),
    ),
    blocks=(Block("series", _series_block, """\
- `series.step`
- `series.time`: tau
- `series.front_radius`: R_s, d
- `series.phi_peak`
- `series.r_peak`: d
- `series.R_T`: d
- `series.R_L`: d
- `series.W`: d"""),),
    summary=_edges_summary,
    restore=_restore_edges,
))


# --------------------------------------------------------------------------- the wall
def _wall(ctx: Context) -> None:
    res, s, R_sys = ctx.results, ctx.settings, ctx.traj.system_radius
    wall = wall_contact(res.time, res.edges.R_L, R_sys, s.wall_margin)
    if wall["reached"]:
        res.warnings.append(
            f"{res.path}: the band reaches the wall: R_L = {wall['R_L_max']:.1f} d "
            f"(at t = {wall['t_reached']:.3g} tau it came within {s.wall_margin:g} d of "
            f"the wall at R_sys = {R_sys:g} d); from then on the wall, not the "
            "surfactant alone, confines the band, and the band's peak is searched only "
            f"inside R_sys - {s.wall_margin:g} d: the edges, jamming and cracks of those "
            "frames are not the free raft's (a larger system.radius or a smaller "
            "run.stop_front_fraction keeps the band off the wall)")
    res.detail["wall"] = wall


def _wall_summary(d: DOC) -> list[Row]:
    w = d["wall"]
    if not w["reached"]:
        return []
    return [("band at the wall", f"R_L up to {w['R_L_max']:.1f} d",
             f"within {w['margin']:g} d of the wall R_sys = {w['R_sys']:g} d from t = "
             f"{w['t_reached']:.4g} tau: the wall confines the band")]


WALL = register(Measure(
    name="wall",
    compute=_wall,
    blocks=(Block("wall", lambda r: r.wall, """\
- `wall.reached`: true when the band's leading edge R_L came within `wall_margin` (5 d) of
  the wall R_sys, where the band's peak is no longer searched and the wall, not the
  surfactant alone, confines the band: the run is still analysed, with a warning
- `wall.t_reached`: the first time it did, tau (null when it did not)
- `wall.R_L_max`: the largest R_L of the run, d
- `wall.R_sys`: the wall's radius, d (null without a wall)
- `wall.margin`: the margin used, d""", after="run"),),
    summary=_wall_summary,
    restore=lambda r: r.to_dict().get("wall") or {"reached": False},
))


# --------------------------------------------------------------------------- jamming
# A jammed run whose peak creeps on at this fraction of its rise rate or more is told that
# t* may move. The 24 runs of the 200 d study, each cut at a third, a half and three
# quarters of its length (68 cuts that jam): the 3 cuts whose t* moved by more than 10% to
# the whole run's while the peak crept (two runs at phi_init 0.1) crept at 0.19 to 0.22 of
# the rise rate; 4 stable cuts crept at 0.16 to 0.19; of the 61 cuts creeping at less than
# 0.15, 60 kept t* within 10% of the whole run's, and the other was made before a later
# step up, which no creep shows (docs/estimators.md).
CREEP_WARN = 0.15


def _jamming(ctx: Context) -> None:
    res, s = ctx.results, ctx.settings
    peak, phi_0 = res.edges.peak, res.phi_0
    jam = find_jamming(res.time, peak, phi_0, tol=s.sat_tol,
                       min_frames_after=s.min_frames_after, min_contrast=s.min_contrast,
                       window=s.jam_window, still=s.jam_still)
    R_star = W_star = None
    if jam.jammed:
        R_star = interp_at(res.time, res.edges.R_T, jam.t_star)
        W_star = interp_at(res.time, res.edges.W, jam.t_star)
        if jam.creep_ratio is not None and jam.creep_ratio >= CREEP_WARN:
            res.messages.append(
                f"the peak still creeps after t* = {jam.t_star:.4g} tau, at "
                f"{jam.creep_ratio:.2f} of its rise rate: t* may move later if the run is "
                "extended")
    else:
        res.messages.append(f"{jam.reason}; t*, R*, W*, the exponents, and N and alpha from "
                            "t* on not measured")
    res.detail["jamming"] = JammingOut(jam, saturation_time(res.time, peak, phi_0),
                                       R_star, W_star)


def _jamming_block(res: Results) -> dict[str, Any]:
    j, sat = res.jamming, res.saturation
    return {"jammed": j.jammed, "reason": j.reason or None, "phi_star": j.phi_star,
            "t_star": j.t_star, "frame_star": j.frame_star,
            "t_star_upper_bound": j.t_star_upper_bound, "R_star": res.R_star,
            "W_star": res.W_star, "rise_after": j.rise_after, "t_knee": j.t_knee,
            "t_star_lo": j.t_star_lo, "t_star_hi": j.t_star_hi, "rise_rate": j.rise_rate,
            "creep": j.creep, "creep_ratio": j.creep_ratio,
            "t_sat": sat.t_sat if sat else None, "phi_late": sat.phi_late if sat else None}


def _restore_jamming(res: Results) -> JammingOut:
    b = res.to_dict().get("jamming") or {}
    jam = Jamming(**{**_known(Jamming, b), "jammed": bool(b.get("jammed")),
                     "reason": b.get("reason") or ""})
    # The crossed packing fraction is not in the JSON.
    sat = (Saturation(b["t_sat"], b.get("phi_late"), math.nan)
           if b.get("t_sat") is not None else None)
    return JammingOut(jam, sat, b.get("R_star"), b.get("W_star"))


def _si(si: DOC | None, key: str, unit: str) -> str:
    return f"= {si[key]:.4g} {unit}" if si and si[key] is not None else ""


def _t_star_text(j: DOC) -> str:
    if j["t_star_upper_bound"]:
        return "upper bound (jammed before the first frame) "
    return "end of the last rise of peak phi against ln t" + (
        f", 68% interval {j['t_star_lo']:.4g} .. {j['t_star_hi']:.4g} tau "
        if j["t_star_lo"] is not None else " ")


def _jamming_summary(d: DOC) -> list[Row]:
    j, si = d["jamming"], d["si"]
    rows: list[Row] = []
    if j["t_sat"] is not None:
        rows.append(("t_sat (saturation)", f"{j['t_sat']:.4g} tau",
                     "peak reaches phi_0 + 95% of its rise to the late plateau phi_late = "
                     f"{j['phi_late']:.4f}"))
    rows.append(BLANK)
    if not j["jammed"]:
        return rows
    creep = (f"; it creeps {j['creep']:+.4f} per e-fold of t ({j['creep_ratio']:+.2f} of "
             "the rise)" if j["creep"] is not None and j["creep_ratio"] is not None else "")
    return rows + [
        ("phi* (saturated peak)", f"{j['phi_star']:.4f}", "mean peak phi from t* on" + creep),
        ("t* (jamming)", f"{j['t_star']:.4g} tau", _t_star_text(j) + _si(si, "t_star_s", "s")),
        ("R* = R_T(t*)", f"{fmt(j['R_star'], '.3f')} d", _si(si, "R_star_m", "m")),
        ("W* = W(t*)", f"{fmt(j['W_star'], '.3f')} d", _si(si, "W_star_m", "m")),
        BLANK]


def _jamming_keys(d: DOC, ls: Any, ts: Any) -> list[tuple[str, str]]:
    j = d["jamming"]
    if not j["jammed"]:
        return []
    return [("t*", with_scale(j["t_star"], ts, "\u03c4")
             + (" (upper bound)" if j["t_star_upper_bound"] else "")),
            ("\u03c6*", fmt(j["phi_star"], ".4f")),
            ("R* = R_T(t*)", with_scale(j["R_star"], ls, "d")),
            ("W* = W(t*)", with_scale(j["W_star"], ls, "d"))]


JAMMING = register(Measure(
    name="jamming",
    compute=_jamming,
    settings=(
        Setting("sat_tol", 0.02, "Smallest rise of the peak packing fraction across one "
                "local-slope window that counts as a rise (smaller: the peak is flat).",
                low=0, low_open=True),
        Setting("jam_window", 0.35, "Half-width in ln t of the window of the peak's local "
                "slopes, from which t* (the end of the peak's last rise) is found.", low=0,
                low_open=True),
        Setting("jam_still", 0.25, "The peak still rises where its local slope exceeds this "
                "fraction of its steepest (a run whose peak creeps on after t* at 1/4 of it "
                "or more has not jammed).", low=0, high=1, low_open=True, high_open=True),
        Setting("min_frames_after", 3, "Frames needed at or after t* for the run to count as "
                "jammed.", low=1),
    ),
    blocks=(Block("jamming", _jamming_block, r"""
- `jamming.jammed`
- `jamming.reason`
- `jamming.phi_star`
- `jamming.t_star`: tau
- `jamming.frame_star`: first frame at or after t\*
- `jamming.t_star_upper_bound`
- `jamming.R_star`: d
- `jamming.W_star`: d
- `jamming.rise_after`: the late line's rise from t\* to the end (creep times ln(t_end/t\*))
- `jamming.t_knee`: tau, the end of the peak's last rise (t\* when jammed; kept when not for
  want of frames after it, of contrast or because the peak still creeps too fast; null when
  the peak still rises at the end)
- `jamming.t_star_lo`: tau, t\*'s 68% bootstrap interval, from
- `jamming.t_star_hi`: tau, to
- `jamming.rise_rate`: the steepest local slope of the peak, per e-fold of t
- `jamming.creep`: slope of the late line from t\* on, per e-fold of t
- `jamming.creep_ratio`: creep / rise_rate
- `jamming.t_sat`: tau, the saturation time (95% of the rise; also when not jammed)
- `jamming.phi_late`: the late plateau t_sat is measured against"""),),
    summary=_jamming_summary,
    key_numbers=_jamming_keys,
    columns=(Column("t_star", "jamming.t_star", "tau"), Column("R_star", "jamming.R_star", "d"),
             Column("W_star", "jamming.W_star", "d"), Column("phi_star", "jamming.phi_star"),
             Column("phi_late", "jamming.phi_late", sweep=False)),
    restore=_restore_jamming,
))


# --------------------------------------------------------------------------- fits
def _fits(ctx: Context) -> None:
    res = ctx.results
    fits: dict[str, PowerLaw | None] = dict.fromkeys(FIT_SERIES)
    if res.jamming.jammed:
        t_min = ctx.settings.fit_from * res.jamming.t_star
        e = res.edges
        for key, x in (("R_L", e.R_L), ("R_T", e.R_T), ("W", e.W), ("R_s", res.front_radius)):
            fits[key] = fit_power_law(res.time, x, t_min) if x is not None else None
    res.detail["fits"] = fits


def _fits_summary(d: DOC) -> list[Row]:
    if not d["jamming"]["jammed"]:
        return []
    rows: list[Row] = []
    for k, v in d["exponents"].items():
        rows.append((f"exponent of {k}(t)", f"{v['exponent']:.4f} +- {v['stderr']:.4f}",
                     f"power-law fit over {v['n_points']} frames, t >= {v['t_min']:.4g} tau")
                    if v else (f"exponent of {k}(t)", "-", ""))
    return rows + [BLANK]


def _fits_keys(d: DOC, ls: Any, ts: Any) -> list[tuple[str, str]]:
    if not d["jamming"]["jammed"]:
        return []
    return [(f"exponent {k}", f"{v['exponent']:.3f} \u00b1 {v['stderr']:.3f}" if v else "-")
            for k, v in d["exponents"].items()
            # No front in the file (camera frames): no R_s row.
            if k != "R_s" or d["series"]["front_radius"] is not None]


def _exponent_columns() -> tuple[Column, ...]:
    # After alpha's columns, where results.csv has always had them.
    cols, prev = [], "alpha_faces"
    for q in FIT_SERIES:
        cols += [Column(f"exp_{q}", f"exponents.{q}.exponent", after=prev),
                 Column(f"exp_{q}_err", f"exponents.{q}.stderr", after=f"exp_{q}")]
        prev = f"exp_{q}_err"
    return tuple(cols)


FITS = register(Measure(
    name="fits",
    compute=_fits,
    settings=(Setting("fit_from", 0.4, "Power-law fits use the frames with t >= FIT_FROM * "
                      "t*.", low=0),),
    blocks=(Block("exponents", lambda r: {k: v.as_dict() if v else None
                                          for k, v in r.fits.items()}, """\
- `exponents.R_L`: {exponent, stderr, prefactor, n_points, t_min, t_max} or null
- `exponents.R_T`
- `exponents.W`
- `exponents.R_s`"""),),
    summary=_fits_summary,
    key_numbers=_fits_keys,
    columns=_exponent_columns(),
    restore=lambda r: {k: PowerLaw(**_known(PowerLaw, v)) if v else None
                       for k, v in (r.to_dict().get("exponents") or {}).items()},
))

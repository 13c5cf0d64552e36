"""The built-in measures of the cracks and what follows from them: N (tracked from t* on,
and from t_sat on), the half-opening angles alpha, the theory's predictions, and the SI
values (lengths in d, times in tau, angles in degrees). Registered on import, in this
order, after :mod:`raftan.measures.band`."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import theory
from ..cracks.detector import DETECTOR_DEFAULTS, track_cracks
from ..errors import TrajectoryError
from .frames import Context, stride_frames, window_frames
from .outputs import Alpha, Cracks, CrackWindow
from .registry import Block, Column, Measure, Row, Setting, register
from .results import Results
from .text import BLANK, fmt

__all__ = ["CRACKS", "ALPHA", "THEORY", "SI"]

DOC = dict[str, Any]


# --------------------------------------------------------------------------- cracks
def _cracks(ctx: Context) -> None:
    """The primary cracks of every crack frame from t* on, tracked forwards, and those of
    the frames from t_sat on."""
    res, s = ctx.results, ctx.settings
    jam, sat = res.jamming, res.saturation
    frames = stride_frames(jam.frame_star, res.n_frames, s.crack_stride) if jam.jammed else []
    sat_frames = window_frames(res.time, sat.t_sat, s.crack_stride) if sat else []
    todo = sorted(set(frames) | set(sat_frames))
    by_frame = dict(zip(todo, ctx.cracks(todo)))
    results = [by_frame[i] for i in frames]
    tracks, tracked = [], []
    if frames:
        tracks, counts = track_cracks(results, res.edges.R_T[frames], persist=s.crack_persist,
                                      max_arc=s.crack_track_arc)
        tracked = counts.tolist()
    window = (CrackWindow(sat.t_sat, sat_frames, [by_frame[i] for i in sat_frames])
              if sat else None)
    res.detail["cracks"] = Cracks(frames, results, tracks, tracked, window)


def _tracks(res: Results) -> list[dict[str, Any]]:
    """Each tracked primary crack: when it was born, where, and alpha(t) from t* on."""
    out = []
    for t in res.tracks:
        frames = [res.crack_frames[k] for k in t.frames]
        out.append({"born_frame": frames[0], "born_time": float(res.time[frames[0]]),
                    "theta_deg": t.cracks[-1].theta, "frames": frames,
                    "alpha_deg": [c.alpha for c in t.cracks],
                    "depth": [c.depth for c in t.cracks]})
    return out


def _cracks_block(res: Results) -> dict[str, Any]:
    n, frames, tracks = res.tracked_counts, res.crack_frames, res.tracks
    return {
        "frames": frames, "times": [float(res.time[i]) for i in frames], "N_series": n,
        "N": res.n_cracks, "N_star": n[0] if n else None, "N_final": n[-1] if n else None,
        "N_min": min(n) if n else None, "N_max": max(n) if n else None,
        "born_after_star": (sum(1 for t in tracks if t.born > 0
                                and t.frames[-1] == len(frames) - 1) if tracks else None),
        "N_detected_series": res.crack_counts,
        "branches_series": [len(c.branches) for c in res.crack_results],
        "tracks": _tracks(res),
        "from_t_sat": res.sat_cracks.as_dict() if res.sat_cracks else None,
    }


def _cracks_summary(d: DOC) -> list[Row]:
    c, rows = d["cracks"], []
    if d["jamming"]["jammed"]:
        rows.append(("N, cracks from t*", fmt(c["N"], "d"),
                     f"primary cracks, median of N(t) over {len(c['frames'])} frames; N* at "
                     f"t*: {c['N_star']}, N_final: {c['N_final']}, range "
                     f"{c['N_min']}..{c['N_max']}; born after t*: {c['born_after_star']}"))
    w = c["from_t_sat"]
    if w:
        rows += [("N, cracks from t_sat", fmt(w["N"], "g"),
                  f"median count over {len(w['frames'])} frames, t >= {w['t_from']:.4g} tau "
                  "(raftan ensemble's N)"),
                 ("alpha, cracks from t_sat", f"{fmt(w['alpha_mean_deg'], '.1f')} deg",
                  f"mean half-opening angle of the {w['n_cracks_measured']} primary cracks "
                  "of those frames (raftan ensemble's alpha)")]
    return rows


def _cracks_keys(d: DOC, ls: Any, ts: Any) -> list[tuple[str, str]]:
    c = d["cracks"]
    if not d["jamming"]["jammed"]:
        return []
    return [("N, cracks from t*", fmt(c["N"], "d")
             + f"  (median of N(t); at t*: {fmt(c['N_star'], 'd')}, final: "
             f"{fmt(c['N_final'], 'd')}, born after t*: {fmt(c['born_after_star'], 'd')})")]


def _restore_cracks(res: Results) -> Cracks:
    c = res.to_dict().get("cracks") or {}
    return Cracks(c.get("frames") or [], None, None, c.get("N_series") or [], None)


def _d(key: str) -> float:
    return DETECTOR_DEFAULTS[key]


CRACKS = register(Measure(
    name="cracks",
    compute=_cracks,
    settings=(
        Setting("crack_cell", _d("cell"), "Polar grid resolution (d) for crack detection.",
                "d", low=0, low_open=True, per_frame=True),
        Setting("crack_dilate", _d("dilate"), "Added to every disk radius (d) on the crack "
                "grid, closing the interstices of the packing.", "d", low=0, per_frame=True),
        Setting("crack_probe", _d("probe"), "Diameter (d) of the disk that must fit through "
                "the hole: narrower pores and pore paths are band, not crack.", "d", low=0,
                per_frame=True),
        Setting("crack_edge_tol", _d("edge_tol"), "A primary crack's mouth lies within R_T + "
                "max(CRACK_EDGE_TOL, 0.15 W) (CRACK_EDGE_TOL in d); an opening whose mouth "
                "lies farther out is a branch of another crack.", "d", low=0, per_frame=True),
        Setting("crack_depth", _d("depth_min"), "A primary crack's tip lies max(CRACK_DEPTH, "
                "CRACK_DEPTH_FRAC * W) beyond the higher of its mouth and R_T, CRACK_DEPTH in "
                "d.", "d", low=0, per_frame=True),
        Setting("crack_depth_frac", _d("depth_frac"), "See --crack-depth (fraction of the "
                "band width W).", low=0, per_frame=True),
        Setting("crack_stride", 1, "Count the cracks every this many frames from t* on (the "
                "last frame always).", low=1),
        Setting("crack_persist", 3, "A crack exists once seen in this many counted frames, "
                "missing at most one between two sightings.", low=1),
        Setting("crack_track_arc", _d("track_arc"), "A tracked crack moves at most this far (arc at R_T, "
                "d) from one crack frame to the next.", "d", low=0, option=False),
    ),
    blocks=(Block("cracks", _cracks_block, r"""
- `cracks.frames`: the crack frames, from t\* on
- `cracks.times`
- `cracks.N_series`: N(t), the tracked primary cracks that exist at each crack frame
- `cracks.N`: median of N_series
- `cracks.N_star`: N\*, the first entry (at t\*)
- `cracks.N_final`: the last entry
- `cracks.N_min`
- `cracks.N_max`
- `cracks.born_after_star`: the cracks alive at the last frame that were born after t\*
- `cracks.N_detected_series`: per crack frame, the primary cracks detected in that frame on
  its own (before tracking)
- `cracks.branches_series`: per crack frame, the branches detected
- `cracks.tracks`: per existing crack {born_frame, born_time, theta_deg (where last seen),
  frames (where seen), alpha_deg (its half-opening angle in each of those frames, null
  without two faces), depth (d, in each)}
- `cracks.from_t_sat`: the cracks of the frames from t_sat on (every `--crack-stride`-th and
  the last), what `raftan ensemble` counts on each member; measured whether or not the run
  jammed, null without t_sat
- `cracks.from_t_sat.t_from`: t_sat, tau
- `cracks.from_t_sat.frames`
- `cracks.from_t_sat.N_series`: primary cracks detected in each of those frames
- `cracks.from_t_sat.N`: median count over those frames (an ensemble member's N)
- `cracks.from_t_sat.alpha_mean_deg`: mean half-opening angle pooled over the primary
  cracks of all those frames (an ensemble member's alpha)
- `cracks.from_t_sat.n_cracks_measured`: the cracks with both faces in those frames"""),),
    summary=_cracks_summary,
    key_numbers=_cracks_keys,
    columns=(Column("N", "cracks.N"), Column("N_star", "cracks.N_star"),
             Column("N_final", "cracks.N_final")),
    restore=_restore_cracks,
))


# --------------------------------------------------------------------------- alpha
def _alpha(ctx: Context) -> None:
    """The cracks of the alpha frame (when jammed): their half-opening and face angles."""
    res, s, F = ctx.results, ctx.settings, ctx.results.n_frames
    if not res.jamming.jammed:
        res.detail["alpha"] = Alpha(None, None, np.zeros(0), np.zeros(0))
        return
    frame = s.alpha_frame + F if s.alpha_frame < 0 else s.alpha_frame
    if not 0 <= frame < F:
        raise TrajectoryError(f"{res.path}: alpha frame {s.alpha_frame} out of range "
                              f"(the file has {F} complete frames)")
    (found,) = ctx.cracks([frame], "alpha")
    res.detail["alpha"] = Alpha(frame, found, found.crack_alphas, found.alphas)


def _crack_entry(c: Any) -> dict[str, Any]:
    """One primary crack of the alpha frame, as the JSON lists it."""
    fa = {f.side: f for f in c.faces}
    entry = {"theta_deg": c.theta, "tip_radius": c.tip_radius, "depth": c.depth,
             "mouth_radius": c.mouth_radius, "alpha_deg": c.alpha, "tilt_deg": c.tilt,
             "asymmetry_deg": c.asymmetry, "sealed": c.sealed}
    for side in ("cw", "ccw"):
        f = fa.get(side)
        entry[f"alpha_{side}_deg"] = f.alpha if f else None
        entry[f"rms_{side}"] = f.rms if f else None
    return entry


def _alpha_block(res: Results) -> dict[str, Any]:
    a, per_crack, cr, frame = res.alphas, res.crack_alphas, res.alpha_result, res.alpha_frame
    bw = res.settings.hist_bin
    edges = np.arange(-45.0, 90.0 + bw, bw)
    counts = np.histogram(a, bins=edges)[0] if a.size else np.zeros(edges.size - 1, int)
    return {
        "frame": frame, "time": float(res.time[frame]) if frame is not None else None,
        "N": cr.n if cr else None, "n_cracks_measured": int(per_crack.size),
        "mean_deg": float(per_crack.mean()) if per_crack.size else None,
        "std_deg": float(per_crack.std(ddof=1)) if per_crack.size > 1 else None,
        "n_faces": int(a.size), "faces_deg": a.tolist(),
        "faces_mean_deg": float(a.mean()) if a.size else None,
        "faces_std_deg": float(a.std(ddof=1)) if a.size > 1 else None,
        "histogram": {"edges_deg": edges.tolist(), "counts": counts.tolist()},
        "cracks": [_crack_entry(c) for c in cr.cracks] if cr else [],
        "branches": [{"theta_deg": b.theta, "tip_radius": b.tip_radius,
                      "mouth_radius": b.mouth_radius, "parent": b.parent}
                     for b in (cr.branches if cr else [])],
    }


def _restore_alpha(res: Results) -> Alpha:
    a = res.to_dict().get("alpha") or {}
    return Alpha(a.get("frame"), None,
                 np.array([c["alpha_deg"] for c in a.get("cracks") or []
                           if c.get("alpha_deg") is not None], dtype=float),
                 np.array(a.get("faces_deg") or [], dtype=float))


def _alpha_summary(d: DOC) -> list[Row]:
    if not d["jamming"]["jammed"]:
        return []
    a = d["alpha"]
    h = a["histogram"]
    hist = ", ".join(f"{lo:g}-{lo + (h['edges_deg'][1] - h['edges_deg'][0]):g}:{n}"
                     for lo, n in zip(h["edges_deg"], h["counts"]) if n)
    rows = [(f"alpha, frame {a['frame']}",
             f"{fmt(a['mean_deg'], '.1f')} +- {fmt(a['std_deg'], '.1f')} deg",
             f"half-opening angle, mean +- std over {a['n_cracks_measured']} of {a['N']} "
             "primary cracks"),
            ("alpha, faces", f"{fmt(a['faces_mean_deg'], '.1f')} +- "
             f"{fmt(a['faces_std_deg'], '.1f')} deg",
             f"signed face angle, mean +- std over {a['n_faces']} faces")]
    return rows + ([("faces histogram (deg)", hist, "")] if hist else [])


def _alpha_keys(d: DOC, ls: Any, ts: Any) -> list[tuple[str, str]]:
    if not d["jamming"]["jammed"]:
        return []
    a = d["alpha"]
    return [("\u03b1, half-opening", f"{fmt(a['mean_deg'], '.1f')} \u00b1 "
             f"{fmt(a['std_deg'], '.1f')}\u00b0 ({a['n_cracks_measured']} cracks)"),
            ("\u03b1, faces", f"{fmt(a['faces_mean_deg'], '.1f')} \u00b1 "
             f"{fmt(a['faces_std_deg'], '.1f')}\u00b0 ({a['n_faces']} faces)")]


ALPHA = register(Measure(
    name="alpha",
    compute=_alpha,
    settings=(
        Setting("alpha_frame", -1, "Frame whose crack faces give alpha (negative counts from "
                "the end)."),
        Setting("hist_bin", 5.0, "Bin width of the alpha histogram, degrees.", "deg", low=0,
                low_open=True),
    ),
    blocks=(Block("alpha", _alpha_block, r"""
- `alpha.frame`
- `alpha.time`
- `alpha.N`: primary cracks detected in that frame
- `alpha.n_cracks_measured`: those with both faces fitted
- `alpha.mean_deg`: mean half-opening angle over those cracks (the headline alpha)
- `alpha.std_deg`: their standard deviation
- `alpha.n_faces`
- `alpha.faces_deg`: every fitted face's signed angle
- `alpha.faces_mean_deg`
- `alpha.faces_std_deg`
- `alpha.histogram.edges_deg`: of the faces, -45 to 90 degrees
- `alpha.histogram.counts`
- `alpha.cracks`: per primary crack {theta_deg, tip_radius, depth, mouth_radius, alpha_deg
  (half-opening), tilt_deg, asymmetry_deg, alpha_cw_deg, alpha_ccw_deg (signed faces),
  rms_cw, rms_ccw, sealed} (degrees, d; rms: scatter of the face points about the fitted
  line; null where a face was not fitted; sealed: true for a split sealed at its mouth)
- `alpha.branches`: per branch {theta_deg, tip_radius, mouth_radius, parent (its primary
  crack's index in alpha.cracks)}"""),),
    summary=_alpha_summary,
    key_numbers=_alpha_keys,
    columns=(Column("alpha_mean_deg", "alpha.mean_deg", "deg"),
             Column("alpha_std_deg", "alpha.std_deg", "deg"),
             Column("alpha_faces", "alpha.n_faces")),
    restore=_restore_alpha,
))


# --------------------------------------------------------------------------- theory
def _theory(ctx: Context) -> None:
    res = ctx.results
    res.detail["theory"] = theory.compare(res.n_cracks, res.R_star, res.W_star, res.phi_rcp,
                                          res.phi_init)


def _n_mass_star(d: DOC) -> float | None:
    """4 pi phi*/phi_init: mass conservation with the band at the measured phi* (phi_RCP
    is the paper's stand-in for the band's packing)."""
    phi_star, phi_init = d["jamming"]["phi_star"], d["theory"]["phi_init"]
    return theory.n_mass(phi_star, phi_init) if phi_init and phi_star is not None else None


def _ratio(n: float | None, to: float) -> str:
    return f"{n / to:.3f}" if n is not None else "-"


def _theory_summary(d: DOC) -> list[Row]:
    th, n = d["theory"], d["cracks"]["N"]
    if not d["jamming"]["jammed"]:
        return [BLANK, ("jamming", "not reached", d["jamming"]["reason"] or ""),
                ("N_mass = 4 pi phi_RCP/phi_init", fmt(th["N_mass"], ".3f"),
                 "mass-conservation prediction")]
    rows = [BLANK,
            ("N_strain = 2 pi R*/W*", fmt(th["N_strain"], ".3f"), "strain-relief prediction; "
             f"N / N_strain = {fmt(th['N_over_N_strain'], '.3f')}"),
            ("N_mass = 4 pi phi_RCP/phi_init", fmt(th["N_mass"], ".3f"),
             f"mass-conservation prediction; C2 = N / N_mass = {fmt(th['C2'], '.3f')}")]
    star = _n_mass_star(d)
    if star is not None:
        rows.append(("N_mass* = 4 pi phi*/phi_init", f"{star:.3f}",
                     f"the same with the measured phi*; N / N_mass* = {_ratio(n, star)}"))
    return rows


def _theory_keys(d: DOC, ls: Any, ts: Any) -> list[tuple[str, str]]:
    th, j = d["theory"], d["jamming"]
    mass = "N_mass = 4\u03c0 \u03c6_RCP/\u03c6_0"
    if not j["jammed"]:
        return [("jamming", "not reached: " + (j["reason"] or ""))] + (
            [(mass, fmt(th["N_mass"], ".3g"))] if th["N_mass"] is not None else [])
    # Each prediction, then the measured N divided by it, named in full.
    rows = [("N_strain = 2\u03c0 R*/W*", fmt(th["N_strain"], ".3g")
             + f"  (N / N_strain = {fmt(th['N_over_N_strain'], '.3f')})")]
    if th["N_mass"] is not None:
        rows.append((mass, fmt(th["N_mass"], ".3g")
                     + f"  (C2 = N / N_mass = {fmt(th['C2'], '.3f')})"))
    star = _n_mass_star(d)
    if star is not None:
        rows.append(("N_mass* = 4\u03c0 \u03c6*/\u03c6_0",
                     f"{star:.3g}  (N / N_mass* = {_ratio(d['cracks']['N'], star)})"))
    return rows


THEORY = register(Measure(
    name="theory",
    compute=_theory,
    blocks=(Block("theory", lambda r: r.stage("theory"), r"""
- `theory.N`
- `theory.N_strain`: 2 pi R\*/W\*
- `theory.N_over_N_strain`
- `theory.N_mass`: 4 pi phi_RCP/phi_init
- `theory.C2`: N / N_mass
- `theory.phi_rcp`: the phi_RCP used
- `theory.phi_init`: the phi_init used"""),),
    summary=_theory_summary,
    key_numbers=_theory_keys,
    columns=(Column("N_strain", "theory.N_strain"), Column("N_mass", "theory.N_mass"),
             Column("C2", "theory.C2"),
             Column("N_over_N_strain", "theory.N_over_N_strain", sweep=False)),
    restore=lambda r: r.to_dict().get("theory") or {},
))


# --------------------------------------------------------------------------- SI
def _si_block(res: Results) -> dict[str, Any] | None:
    """Times in s and lengths in m, when the file carries physical units."""
    if not res.units.get("physical"):
        return None
    L, T = res.units["length_m"], res.units["time_s"]

    def scale(x: float | None, f: float) -> float | None:
        return None if x is None else x * f

    return {
        "length_m": L, "time_s": T, "t_star_s": scale(res.jamming.t_star, T),
        "R_star_m": scale(res.R_star, L), "W_star_m": scale(res.W_star, L),
        "time_s_series": (res.time * T).tolist(), "R_T_m": (res.edges.R_T * L).tolist(),
        "R_L_m": (res.edges.R_L * L).tolist(), "W_m": (res.edges.W * L).tolist(),
        "prefactors_si": {k: (v.prefactor * L / T ** v.exponent if v else None)
                          for k, v in res.fits.items()},
    }


SI = register(Measure(
    name="si",
    blocks=(Block("si", _si_block, r"""
- `si`: null without physical units, else {length_m, time_s, t_star_s, R_star_m, W_star_m,
  time_s_series, R_T_m, R_L_m, W_m, prefactors_si}"""),),
))

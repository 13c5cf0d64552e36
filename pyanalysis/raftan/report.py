"""Plain-text tables for the CLI: the analysis summary, the comparison, the file info."""

from __future__ import annotations

import math
from typing import Any

from .analysis import Results
from .io import Trajectory

__all__ = ["summary", "info_dict", "info_text", "comparison_text"]


def _f(x: Any, fmt: str = ".4g", unit: str = "") -> str:
    if x is None:
        return "-"
    return f"{x:{fmt}}{(' ' + unit) if unit else ''}"


def summary(res: Results) -> str:
    """Human-readable summary table of one analysis."""
    d = res.to_dict()
    j, si, th = d["jamming"], d["si"], d["theory"]
    t = res.time
    rows: list[tuple[str, str, str]] = []

    def row(name: str, value: str, extra: str = "") -> None:
        rows.append((name, value, extra))

    def si_s(x):
        return f"= {x:.4g} s" if si and x is not None else ""

    def si_m(x):
        return f"= {x:.4g} m" if si and x is not None else ""

    row("file", res.path)
    row("status", d["status"], "" if j["jammed"] else "a result: what could be measured is below")
    row("frames", f"{res.n_frames} complete",
        f"{res.frames_skipped} incomplete skipped" if res.frames_skipped else "")
    if res.run["completed"] is not None:
        reason = res.run["stop_reason"] or "no reason recorded"
        row("raftbox run", "completed" if res.run["completed"] else "INCOMPLETE",
            "reached its stop condition" if res.run["completed"] else reason)
    row("time", f"{t[0]:.4g} .. {t[-1]:.4g} tau",
        "first .. last frame" + (f" = {t[0] * si['time_s']:.4g} .. "
                                 f"{t[-1] * si['time_s']:.4g} s" if si else ""))
    row("particles", f"{res.n_particles}")
    row("phi_0 (undisturbed)", f"{res.phi_0:.4f}", "phi_init of the run" if res.phi_init else
        "measured outside the band at the first frame")
    e = res.edges
    row("R_T, R_L, W at the end", f"{_f(e.R_T[-1], '.2f')}, {_f(e.R_L[-1], '.2f')}, "
        f"{_f(e.W[-1], '.2f')} d", f"band: trailing edge, leading edge, width; peak phi "
        f"{e.peak[-1]:.3f}")
    wall = d["wall"]
    if wall["reached"]:
        row("band at the wall", f"R_L up to {wall['R_L_max']:.1f} d",
            f"within {wall['margin']:g} d of the wall R_sys = {wall['R_sys']:g} d from t = "
            f"{wall['t_reached']:.4g} tau: the wall confines the band")
    if j["t_sat"] is not None:
        row("t_sat (saturation)", f"{j['t_sat']:.4g} tau",
            f"peak reaches phi_0 + 95% of its rise to the late plateau phi_late = "
            f"{j['phi_late']:.4f}")
    rows.append(("", "", ""))
    if j["jammed"]:
        row("phi* (saturated peak)", f"{j['phi_star']:.4f}",
            "mean peak phi from t* on"
            + (f"; it creeps {j['creep']:+.4f} per e-fold of t ({j['creep_ratio']:+.2f} of the "
               f"rise)" if j["creep"] is not None and j["creep_ratio"] is not None else ""))
        row("t* (jamming)", f"{j['t_star']:.4g} tau",
            ("upper bound (jammed before the first frame) " if j["t_star_upper_bound"] else
             "end of the last rise of peak phi against ln t"
             + (f", 68% interval {j['t_star_lo']:.4g} .. {j['t_star_hi']:.4g} tau "
                if j["t_star_lo"] is not None else " "))
            + si_s(si and si["t_star_s"]))
        row("R* = R_T(t*)", f"{_f(j['R_star'], '.3f')} d", si_m(si and si["R_star_m"]))
        row("W* = W(t*)", f"{_f(j['W_star'], '.3f')} d", si_m(si and si["W_star_m"]))
        rows.append(("", "", ""))
        for k, v in d["exponents"].items():
            if v:
                row(f"exponent of {k}(t)", f"{v['exponent']:.4f} +- {v['stderr']:.4f}",
                    f"power-law fit over {v['n_points']} frames, t >= {v['t_min']:.4g} tau")
            else:
                row(f"exponent of {k}(t)", "-")
        rows.append(("", "", ""))
        c = d["cracks"]
        row("N, cracks from t*", _f(c["N"], "d"),
            f"primary cracks, median of N(t) over {len(c['frames'])} frames; N* at t*: "
            f"{c['N_star']}, N_final: {c['N_final']}, range {c['N_min']}..{c['N_max']}; "
            f"born after t*: {c['born_after_star']}")
    _sat_cracks(row, d["cracks"]["from_t_sat"])
    if j["jammed"]:
        a = d["alpha"]
        row(f"alpha, frame {a['frame']}",
            f"{_f(a['mean_deg'], '.1f')} +- {_f(a['std_deg'], '.1f')} deg",
            f"half-opening angle, mean +- std over {a['n_cracks_measured']} of {a['N']} "
            f"primary cracks")
        row("alpha, faces", f"{_f(a['faces_mean_deg'], '.1f')} +- "
            f"{_f(a['faces_std_deg'], '.1f')} deg",
            f"signed face angle, mean +- std over {a['n_faces']} faces")
        h = a["histogram"]
        hist = ", ".join(f"{lo:g}-{lo + (h['edges_deg'][1] - h['edges_deg'][0]):g}:{n}"
                         for lo, n in zip(h["edges_deg"], h["counts"]) if n)
        if hist:
            row("faces histogram (deg)", hist)
        rows.append(("", "", ""))
        row("N_strain = 2 pi R*/W*", _f(th["N_strain"], ".3f"),
            f"strain-relief prediction; N / N_strain = {_f(th['N_over_N_strain'], '.3f')}")
        row("N_mass = 4 pi phi_RCP/phi_init", _f(th["N_mass"], ".3f"),
            f"mass-conservation prediction; C2 = N / N_mass = {_f(th['C2'], '.3f')}")
        if th["phi_init"] and j["phi_star"] is not None:
            # phi_RCP is the paper's stand-in for the band's packing; phi* is the measured one.
            n_mass_star = 4.0 * math.pi * j["phi_star"] / th["phi_init"]
            row("N_mass* = 4 pi phi*/phi_init", f"{n_mass_star:.3f}",
                "the same with the measured phi*; N / N_mass* = "
                + (f"{c['N'] / n_mass_star:.3f}" if c["N"] is not None else "-"))
    else:
        rows.append(("", "", ""))
        row("jamming", "not reached", j["reason"] or "")
        row("N_mass = 4 pi phi_RCP/phi_init", _f(th["N_mass"], ".3f"),
            "mass-conservation prediction")
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows if r[2] and len(r[1]) < 40)
    return "\n".join(f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() for a, b, c in rows)


def _sat_cracks(row, w: dict[str, Any] | None) -> None:
    """The rows of the cracks from t_sat on (what ``raftan ensemble`` counts per run)."""
    if not w:
        return
    row("N, cracks from t_sat", _f(w["N"], "g"),
        f"median count over {len(w['frames'])} frames, t >= {w['t_from']:.4g} tau (raftan "
        f"ensemble's N)")
    row("alpha, cracks from t_sat", f"{_f(w['alpha_mean_deg'], '.1f')} deg",
        f"mean half-opening angle of the {w['n_cracks_measured']} primary cracks of those "
        f"frames (raftan ensemble's alpha)")


def info_dict(traj: Trajectory) -> dict[str, Any]:
    """What a file holds, as a JSON-able dict."""
    t = traj.time
    front = traj.observables.get("front_radius")
    return {
        "file": traj.path,
        "creator": traj.creator,
        "particles": traj.n_particles,
        "frames": {"stored": traj.frames_stored, "complete": traj.n_frames,
                   "skipped": traj.frames_skipped},
        "time": [float(t[0]), float(t[-1])] if t.size else None,
        "step": [int(traj.step[0]), int(traj.step[-1])] if t.size else None,
        "front_radius": [float(front[0]), float(front[-1])] if front is not None and front.size
        else None,
        "diameter": [float(traj.diameter.min()), float(traj.diameter.max())]
        if traj.diameter.size else None,
        "observables": sorted(traj.observables),
        "units": traj.units.as_dict(),
        "parameters": {k: v for k, v in traj.parameters.items() if k != "config"},
        "sections": traj.sections,
        "run": traj.run_status,
        "warnings": [w for w in (traj.incomplete_warning,) if w],
    }


def info_text(info: dict[str, Any]) -> str:
    fr = info["frames"]
    lines = [
        f"file         {info['file']}",
        f"creator      {info['creator'].get('name', '?')} {info['creator'].get('version', '')}",
        f"particles    {info['particles']}",
        f"frames       {fr['complete']} complete of {fr['stored']} stored"
        + (f" ({fr['skipped']} incomplete, ignored)" if fr["skipped"] else ""),
    ]
    run = info["run"]
    if run["completed"] is not None:
        lines.append("run          " + ("completed" if run["completed"] else
                                        f"INCOMPLETE ({run['stop_reason']})"))
    if info["time"]:
        lines.append(f"time         {info['time'][0]:.6g} .. {info['time'][1]:.6g} tau "
                     f"(steps {info['step'][0]} .. {info['step'][1]})")
    if info["front_radius"]:
        lines.append(f"front R_s    {info['front_radius'][0]:.4g} .. {info['front_radius'][1]:.4g} d")
    if info["diameter"]:
        lines.append(f"diameters    {info['diameter'][0]:.3g} .. {info['diameter'][1]:.3g} d")
    u = info["units"]
    if u["physical"]:
        lines.append(f"units        1 d = {u['length_m']:.4g} m, 1 tau = {u['time_s']:.4g} s")
    else:
        lines.append("units        natural only (no physical units given)")
    top = ", ".join(f"{k}={_value(v)}{TOP_UNITS.get(k, '')}" for k, v in info["parameters"].items())
    lines.append(f"parameters   {top}")
    for sec, kv in info["sections"].items():
        if sec == "units" and not u["physical"] and not kv.get("d") and not kv.get("dgamma"):
            # raftbox writes d = dgamma = 0 for "not given"; printed as numbers they read
            # as a raft of zero-sized disks.
            rest = ", ".join(f"{k}={_value(v)}" for k, v in kv.items() if k not in ("d", "dgamma"))
            lines.append(f"  [units] d and dgamma not given: natural units only"
                         + (f" ({rest} unused)" if rest else ""))
            continue
        lines.append(f"  [{sec}] " + ", ".join(f"{k}={_value(v)}" for k, v in kv.items()))
    return "\n".join(lines)


# The units of raftbox's top-level run attributes that have one.
TOP_UNITS = {"t_start": " tau", "t_end": " tau", "dt": " tau"}


def _value(v: Any) -> str:
    """A parameter as text: floats to 6 significant digits (a time of 129.21952639438888
    tau as 129.22), everything else as it is."""
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _difference(x: float | None, relative: bool) -> str:
    return _f(100 * x, ".3g", "%") if relative and x is not None else _f(x)


def comparison_text(rows: list[dict[str, Any]], name_a: str, name_b: str) -> str:
    """Side-by-side table of :func:`raftan.compare.compare_results` rows: each row's unit,
    and what its difference is (relative ones in %)."""
    head = ("quantity", "A", "B", "difference", "tolerance", "", "the difference is")
    body = [(r["quantity"] + (f" ({r['unit']})" if r["unit"] else ""), _f(r["a"]), _f(r["b"]),
             _difference(r["difference"], r["relative"]),
             _difference(r["tolerance"], r["relative"]),
             {True: "ok", False: "EXCEEDS", None: "n/a"}[r["ok"]], r["difference_is"])
            for r in rows]
    widths = [max(len(x[i]) for x in [head, *body]) for i in range(len(head))]
    lines = [f"A = {name_a}", f"B = {name_b}",
             "  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in body]
    return "\n".join(lines)

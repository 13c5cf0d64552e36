"""Plain-text tables for the CLI: the analysis summary, the comparison, the file info."""

from __future__ import annotations

from typing import Any

from .io import Trajectory
from .measures import Results, measures
from .measures.text import fmt as _f

__all__ = ["summary", "info_dict", "info_text", "comparison_text"]


def summary(res: Results) -> str:
    """Human-readable summary table of one analysis: every measure's rows, in pipeline
    order, in three aligned columns (name, value, what it is)."""
    d = res.to_dict()
    rows = [row for m in measures() if m.summary for row in m.summary(d)]
    w0 = max(len(r[0]) for r in rows)
    # Long values (a histogram) do not widen the value column.
    w1 = max(len(r[1]) for r in rows if r[2] and len(r[1]) < 40)
    return "\n".join(f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() for a, b, c in rows)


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

"""The report of a study from its output folder: runs read back, claims checked, figures
drawn (:func:`build_report`); nothing is run."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

from .. import __version__
from ..build_info import raftan_build
from ..sweep.study import X_KEY, build_series
from ..sweep.file import Sweep
from .claims import evaluate
from .document import Report
from .figures import paper_figures
from .runs import groups_of, load_runs

__all__ = ["build_report"]


def _build_of(parameters: dict) -> str:
    """A run's raftbox as "0.2.0 (build fe64a0d3ef84, wheel)" (without the kind when the file
    is older than the kind's record), or its version alone when it is older than the build's."""
    version = str(parameters.get("raftbox_version"))
    build = parameters.get("raftbox_build")
    kind = parameters.get("raftbox_build_kind")
    return f"{version} (build {build}{', ' + kind if kind else ''})" if build else version


def _cpu() -> str:
    """The processor's model name and the core count, for quoting timings."""
    model = platform.processor() or "unknown processor"
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh
                          if ln.startswith("model name")), model)
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def build_report(sweep: Sweep, outdir: str | Path) -> Report:
    """The report of ``sweep``'s points in ``outdir`` (complete points only; the others
    count as not measured)."""
    runs = load_runs(sweep, outdir)
    grid_keys = [k for k, _ in sweep.grid]
    groups = groups_of(runs, grid_keys)
    # The paper's claims are against phi_init, and groups_of groups by every other key.
    series = build_series([r.row for r in runs], grid_keys, x_key=X_KEY)
    status = [r.status for r in runs]
    counts = ", ".join(f"{status.count(s)} {s}" for s in sorted(set(status)))
    about = [f"study: {sweep.path} ({sweep.description or 'no description'})",
             f"points: {len(runs)} ({counts}); grid: "
             + "; ".join(f"{k} = {', '.join(v)}" for k, v in sweep.grid)
             + ("; set: " + ", ".join(f"{k} = {v}" for k, v in sweep.fixed)
                if sweep.fixed else ""),
             f"raftan {__version__} (build {', '.join(raftan_build())}) on {platform.node()} "
             f"({_cpu()}, {platform.system()}), "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; runs by raftbox "
             + ", ".join(sorted({_build_of(r.doc.get("parameters", {})) for r in runs if r.doc})),
             f"crack counts from analysis.json cracks.{sweep.report.n_series}; per-run "
             f"figures show the runs at the φ_init nearest {sweep.report.phi_init_shown:g}"]
    return Report(title="The paper's claims, measured", about=about,
                  claims=evaluate(groups, sweep.report),
                  figures=paper_figures(groups, series, sweep.report))

"""A study's runs read back from its point folders: the results.csv row and analysis.json
of each point (:mod:`raftan.sweep.run`), read back as a :class:`raftan.measures.Results`,
and, for the figures that need them, profiles and positions from run.h5. Nothing is run or analysed again. Lengths in d, times in tau.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io import open_trajectory
from ..measures import Results
from ..profiles import PackingProfile
from ..sweep.study import SEED_KEY, X_KEY, series_label
from ..sweep.run import point_row, point_state
from ..sweep.file import Sweep

__all__ = ["Run", "Group", "load_runs", "groups_of", "nearest_phi_init", "run_profiles",
           "run_positions", "DGAMMA_KEY"]

DGAMMA_KEY = "surfactant.dgamma"


@dataclass
class Run:
    """One point of the study: ``row`` its results.csv row (grid and resolved values as
    text, results as numbers or None), ``doc`` its analysis.json ({} unless the point is
    complete), ``folder`` its point folder."""

    name: str
    folder: Path
    row: dict[str, Any]
    doc: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        return str(self.row.get("status"))

    @property
    def finished(self) -> bool:
        return self.status in ("ok", "not_jammed")

    @property
    def jammed(self) -> bool:
        return self.status == "ok"

    @property
    def phi_init(self) -> float:
        return float(self.row[X_KEY])

    @property
    def dgamma(self) -> float:
        return float(self.row[DGAMMA_KEY])

    @property
    def results(self) -> Results:
        """The point's analysis read back from its analysis.json, as it is now (empty when
        the point is not complete: ask only of finished runs)."""
        return Results.from_json(self.doc)

    def value(self, column: str) -> float | None:
        """The value of a registered column (raftan.measures: "t_star", "N", ...) as a
        float; None when not measured."""
        v = self.results.columns().get(column)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


@dataclass
class Group:
    """The runs sharing every grid value but phi_init and the seed (one curve of the
    paper's figures, e.g. one dgamma); ``params`` those values (section.key -> text)."""

    params: dict[str, str]
    runs: list[Run]

    @property
    def label(self) -> str:
        return series_label(self.params)

    @property
    def dgamma(self) -> float:
        return self.runs[0].dgamma


def load_runs(sweep: Sweep, outdir: str | Path) -> list[Run]:
    """Every point of ``sweep`` in ``outdir``; a point that is not complete has status
    "missing" (no record), its recorded status, or "incomplete", and an empty doc.
    Raises :class:`~raftan.sweep.file.SweepError` for a folder of other parameters."""
    outdir = Path(outdir)
    runs = []
    for point in sweep.points():
        folder = outdir / "points" / point.name
        state = point_state(sweep, point, folder)
        row = point_row(sweep, point, folder)
        doc: dict[str, Any] = {}
        if state.todo == "done":
            with open(folder / "analysis.json") as fh:
                doc = json.load(fh)
        elif row["status"] != "missing":
            row["status"] = "incomplete"
        runs.append(Run(point.name, folder, row, doc))
    return runs


def groups_of(runs: list[Run], grid_keys: list[str]) -> list[Group]:
    """The runs grouped as :func:`raftan.sweep.study.build_series` groups the rows, in the order
    of their first run."""
    by = [k for k in grid_keys if k not in (X_KEY, SEED_KEY)]
    out: dict[tuple, Group] = {}
    for run in runs:
        key = tuple(str(run.row.get(k)) for k in by)
        out.setdefault(key, Group(dict(zip(by, key)), [])).runs.append(run)
    return list(out.values())


def nearest_phi_init(runs: list[Run], target: float) -> list[Run]:
    """The jammed runs at the phi_init nearest ``target`` among them (every seed)."""
    done = [r for r in runs if r.jammed]
    if not done:
        return []
    best = min({r.phi_init for r in done}, key=lambda x: (abs(x - target), x))
    return [r for r in done if r.phi_init == best]


def run_profiles(run: Run, count: int = 12, dr: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """phi_theta(r, t) of ``run`` at about ``count`` frames spread evenly in log t, from its
    run.h5 with the analysis' bin width: (r (K,) d, t (F,) tau, phi (F, K))."""
    from ..plots import profile_frames

    width = dr or run.results.settings.dr
    with open_trajectory(run.folder / "run.h5") as traj:
        frames = profile_frames(traj.time, count)
        R = traj.system_radius or float(np.max(np.hypot(*traj.positions(0).T)))
        profile = PackingProfile(R + 2.0, width)
        phi = np.array([profile.compute(traj.positions(int(k)), traj.diameter)
                        for k in frames])
        return profile.r, np.asarray(traj.time)[frames], phi


def run_positions(run: Run, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Disk centres (N, 2) and diameters (N,) of one frame of ``run``, in d."""
    with open_trajectory(run.folder / "run.h5") as traj:
        return traj.positions(frame), np.asarray(traj.diameter)

"""``raftan sweep``: every point of a sweep file run by raftbox and analysed, on Dask.

Layout of the output folder DIR::

    DIR/points/NAME/run.h5         the trajectory (renamed into place once raftbox succeeded)
    DIR/points/NAME/analysis.json  raftan analyze's JSON of it
    DIR/points/NAME/point.json     the point's record: grid values, status, error, wall times,
                                   the analysis settings and the trajectory's size and mtime
    DIR/points/NAME/raftbox.log    raftbox's messages
    DIR/results.csv                one row per point (:func:`table_columns`)
    DIR/summary.csv, DIR/*.png     the study (raftan.sweep.study, raftan.sweep.plots)
    DIR/.raftan-sweep.json         which sweep file made the folder (:func:`check_folder`)

A point is *complete* when its run.h5 holds every frame up to the last step, its
/parameters agree with the point's resolved configuration key by key, and point.json
records a finished analysis with the current settings of that very file; a rerun submits
only the other points. A folder whose trajectory or record disagrees with the point's
parameters stops the sweep before anything runs (:class:`~raftan.sweep.file.SweepError`).

The task (:func:`run_point`) runs on a Dask worker; DIR and raftbox must be reachable at
the same paths from the submitting machine and every worker.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import fnmatch
import fcntl
import logging
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from tqdm import tqdm

from .. import __version__
from ..analysis import Analysis, Results, Settings
from ..errors import TrajectoryError, one_line
from ..io import open_trajectory
from ..jsonfile import read_json, write_json
from ..measures import registry
from .file import Point, RaftboxKeys, Sweep, SweepError

__all__ = ["PointJob", "PointState", "SweepOutcome", "table_columns", "point_state", "run_point",
           "folder_state", "point_row", "result_columns", "write_results", "plan", "run_sweep",
           "trajectory_problem", "check_folder", "MARKER"]

FINISHED = ("ok", "not_jammed")
# Resolved values every row carries, whether or not the grid varies them.
ALWAYS = ("system.radius", "system.phi_init", "surfactant.dgamma", "system.seed",
          "surfactant.phi_rcp")
# A point's own columns of results.csv, before and after the analysis's.
HEAD = ("point", "status")
TAIL = ("wall_raftbox_s", "wall_analysis_s", "wall_time_s", "error")


def table_columns() -> tuple[str, ...]:
    """results.csv's columns after the grid and resolved values: :data:`HEAD`, every
    registered measure's sweep columns (:func:`raftan.measures.registry.columns`), then
    :data:`TAIL`."""
    return (*HEAD, *(c.name for c in registry.columns(sweep_only=True)), *TAIL)


# --------------------------------------------------------------------------- point files
def _fingerprint(path: Path) -> dict[str, int]:
    st = path.stat()
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns}


def trajectory_problem(path: Path, expected: dict[str, str], keys: RaftboxKeys
                       ) -> tuple[str, str] | None:
    """None when ``path`` is a complete trajectory run with ``expected``; else (kind, why),
    kind "incomplete" (rerun it) or "mismatch" (it belongs to other parameters).

    Complete means raftbox marked the run completed (``/checkpoint@completed``; files of
    raftbox before 0.2 have no such mark), every stored frame is whole, there are run.frames
    of them and the last is raftbox's final step (/parameters step_count). A key the file
    does not record matches when ``expected`` holds its default: the file was written by a
    raftbox older than the key, which behaved as its default does.
    """
    try:
        traj = open_trajectory(path)
    except TrajectoryError as exc:
        return "incomplete", str(exc)
    with traj:
        diffs = []
        for name, text in expected.items():
            section, _, key = name.partition(".")
            stored = traj.param(section, key)
            spec = keys.specs[name]
            if stored is None:
                if not spec.is_default(text):
                    diffs.append(f"{name} missing (expected {text})")
            elif not spec.same(text, stored):
                diffs.append(f"{name} = {stored} (expected {text})")
        if diffs:
            more = f" and {len(diffs) - 3} more" if len(diffs) > 3 else ""
            return "mismatch", "; ".join(diffs[:3]) + more
        if traj.completed is False:
            return "incomplete", f"run not completed ({traj.stop_reason or 'no reason given'})"
        frames, last = traj.param("run", "frames", 0), traj.parameters.get("step_count")
        try:
            frames, last = int(frames), (None if last is None else int(last))
        except (TypeError, ValueError, OverflowError):
            return "incomplete", (f"damaged run.frames or step_count (got {frames!r:.40}, "
                                  f"{last!r:.40})")
        if traj.frames_skipped or traj.n_frames != frames or frames == 0:
            return "incomplete", (f"{traj.n_frames} of {frames} frames complete")
        if last is None or int(traj.step[-1]) != last:
            return "incomplete", f"last frame at step {int(traj.step[-1])}, run ends at {last}"
    return None


@dataclass(frozen=True)
class PointState:
    """What a point's folder holds: ``todo`` is "done", "analyse" (the trajectory is
    complete, the analysis missing or stale) or "run"; ``why`` says what is missing."""

    todo: str
    why: str
    record: dict[str, Any] | None


def point_state(sweep: Sweep, point: Point, folder: Path) -> PointState:
    """Inspect ``folder`` for ``point``; raises SweepError when it holds other parameters."""
    return folder_state(folder, dict(point.values), sweep.expected(point), sweep.keys,
                        _settings_dict(sweep.settings))


def folder_state(folder: Path, parameters: dict[str, str], expected: dict[str, str],
                 keys: RaftboxKeys, settings: dict[str, Any]) -> PointState:
    """The state of a point's folder, from the point's grid values, resolved configuration
    and analysis settings; raises SweepError when the folder holds other parameters."""
    record = read_json(folder / "point.json")
    if record is not None and record.get("parameters") != parameters:
        raise SweepError(f"{folder}: point.json records parameters "
                         f"{record.get('parameters')}, not {parameters}: use another "
                         f"output folder or remove this one")
    run = folder / "run.h5"
    if not run.exists():
        return PointState("run", "no trajectory", record)
    problem = trajectory_problem(run, expected, keys)
    if problem and problem[0] == "mismatch":
        raise SweepError(f"{run}: run with other parameters than the sweep's ({problem[1]}): "
                         f"use another output folder or remove this one")
    if problem:
        return PointState("run", problem[1], record)
    if record is None or record.get("status") not in FINISHED:
        return PointState("analyse", "no finished analysis", record)
    if record.get("trajectory") != _fingerprint(run):
        return PointState("analyse", "analysis of an older trajectory", record)
    if record.get("settings") != settings:
        return PointState("analyse", "analysis settings changed", record)
    if read_json(folder / "analysis.json") is None:
        return PointState("analyse", "analysis.json missing or unreadable", record)
    return PointState("done", "complete", record)


def _settings_dict(settings: Settings) -> dict[str, Any]:
    d = settings.as_dict()
    d.pop("progress")
    return d


# --------------------------------------------------------------------------- the task
@dataclass(frozen=True)
class PointJob:
    """Everything a worker needs to run one point (paths absolute, values as raftbox text)."""

    name: str
    folder: str
    parameters: dict[str, str]
    raftbox: str
    base: str
    overrides: tuple[tuple[str, str], ...]
    expected: dict[str, str]
    keys: RaftboxKeys
    settings: dict[str, Any]
    threads: int
    simulate: bool
    previous_raftbox_s: float | None = None


def _die_with_parent() -> None:
    """In the raftbox child (Linux): be killed when the worker that started it dies, so a
    killed worker leaves no run going on behind the rescheduled one."""
    _PRCTL(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


if sys.platform.startswith("linux"):
    _PRCTL = ctypes.CDLL(None, use_errno=True).prctl  # looked up before any fork
    _PREEXEC: Callable[[], None] | None = _die_with_parent
else:
    _PREEXEC = None


def _raftbox_error(log: Path, code: int) -> str:
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        lines = []
    errors = [ln for ln in lines if "error" in ln] or lines
    return f"raftbox exit {code}: {errors[-1] if errors else 'no message'}"


def _simulate(job: PointJob, folder: Path) -> tuple[str | None, float]:
    """Run raftbox into a temporary file and move it to run.h5 once complete and checked.
    Returns (error or None, wall time in s)."""
    tmp = folder / f"run.{uuid.uuid4().hex[:8]}.partial.h5"
    cmd = [job.raftbox, job.base, "-o", str(tmp), "--threads", str(job.threads), "--quiet",
           "--force"]
    for name, text in job.overrides:
        cmd += ["--set", f"{name}={text}"]
    start = time.perf_counter()
    log = folder / "raftbox.log"
    with open(log, "w") as fh:
        fh.write(" ".join(cmd) + "\n")
        fh.flush()
        code = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=fh, stderr=fh,
                              preexec_fn=_PREEXEC).returncode
    wall = time.perf_counter() - start
    if code != 0:
        if tmp.exists():
            os.replace(tmp, folder / "run.failed.h5")
        return _raftbox_error(log, code), wall
    problem = trajectory_problem(tmp, job.expected, job.keys)
    if problem:
        os.replace(tmp, folder / "run.failed.h5")
        return f"raftbox wrote a trajectory the sweep does not accept: {problem[1]}", wall
    os.replace(tmp, folder / "run.h5")
    return None, wall


def run_point(job: PointJob) -> dict[str, Any]:
    """Run (unless ``job.simulate`` is False) and analyse one point; write its folder and
    return its record (the content of point.json). Failures are recorded, not raised."""
    folder = Path(job.folder)
    folder.mkdir(parents=True, exist_ok=True)
    # Dask recomputes a finished task whose result died with its worker: a point already
    # complete is left as it is, so the rerun costs nothing and disturbs nothing.
    try:
        state = folder_state(folder, job.parameters, job.expected, job.keys, job.settings)
    except SweepError as exc:
        return {"name": job.name, "parameters": job.parameters, "status": "failed",
                "error": str(exc)}
    if state.todo == "done":
        return state.record or {}
    record: dict[str, Any] = {
        "name": job.name, "parameters": job.parameters, "overrides": dict(job.overrides),
        "status": "running", "error": None, "host": socket.gethostname(), "pid": os.getpid(),
        "raftan_version": __version__, "settings": job.settings, "trajectory": None,
        "wall_raftbox_s": job.previous_raftbox_s, "wall_analysis_s": None,
        "started": time.time(),
    }
    write_json(record, folder / "point.json")
    try:
        if job.simulate:
            (folder / "analysis.json").unlink(missing_ok=True)
            error, record["wall_raftbox_s"] = _simulate(job, folder)
            if error:
                record.update(status="failed", error=error)
                return record
        run = folder / "run.h5"
        start = time.perf_counter()
        with open_trajectory(run) as traj:
            res = Analysis(Settings(**job.settings)).compute(traj)
        doc = res.to_dict()
        write_json(doc, folder / "analysis.json")
        record.update(status=doc["status"], trajectory=_fingerprint(run),
                      wall_analysis_s=time.perf_counter() - start)
        if doc["messages"]:
            record["error"] = "; ".join(doc["messages"])
    except (TrajectoryError, OSError, ValueError) as exc:
        record.update(status="failed", error=one_line(exc))
    except Exception as exc:  # noqa: BLE001  (a bug must not take the other points down)
        record.update(status="failed", error=f"{type(exc).__name__}: "
                                             f"{' '.join(str(exc).split())}")
    finally:
        record["finished"] = time.time()
        write_json(record, folder / "point.json")
    return record


# --------------------------------------------------------------------------- the table
def _num(x: Any) -> Any:
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def point_row(sweep: Sweep, point: Point, folder: Path) -> dict[str, Any]:
    """The results.csv row of a point from its folder (analysis values empty unless ok)."""
    conf = sweep.expected(point)
    row: dict[str, Any] = {k: t for k, t in point.values}
    if sweep.variants:
        row["variant"] = point.variant
    for k in [*ALWAYS, *sweep.variant_keys()]:
        # raftbox prints defaults with 17 digits (0.83999999999999997): the shortest form.
        text = conf[k]
        row.setdefault(k, repr(float(text)) if sweep.keys.specs[k].kind == "number" and
                       k not in dict(sweep.overrides(point)) else text)
    record = read_json(folder / "point.json") or {}
    doc = (read_json(folder / "analysis.json") or {}) if record.get("status") in FINISHED else {}
    wall = [record.get("wall_raftbox_s"), record.get("wall_analysis_s")]
    row.update(Results.from_json(doc).columns(sweep_only=True))
    row.update({
        "point": point.name,
        "status": record.get("status", "missing"),
        "wall_raftbox_s": wall[0], "wall_analysis_s": wall[1],
        "wall_time_s": sum(w for w in wall if w is not None) if any(w is not None for w in wall)
        else None,
        "error": record.get("error"),
    })
    return {k: _num(v) for k, v in row.items()}


def result_columns(sweep: Sweep) -> list[str]:
    """The grid keys, then (with variants) the variant's name and the keys variants set,
    then :data:`ALWAYS` and :func:`table_columns`."""
    grid = [k for k, _ in sweep.grid]
    varied = (["variant"] + [k for k in sweep.variant_keys() if k not in ALWAYS]
              if sweep.variants else [])
    return grid + varied + [k for k in ALWAYS if k not in grid] + list(table_columns())


def write_results(path: Path, columns: list[str], rows: list[dict[str, Any]]) -> None:
    """results.csv: a header of ``columns``, then the rows; empty fields for None."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if row.get(k) is None else row[k]) for k in columns})
    os.replace(tmp, path)


# --------------------------------------------------------------------------- the driver
MARKER = ".raftan-sweep.json"
# What a sweep writes at the top of its folder, besides points/ and the marker.
_SWEEP_FILES = (".sweep.lock", "results.csv", "summary.csv")
# Its figures, named after the swept key (raftan.sweep.plots.figure_names).
_SWEEP_FIGURES = ("N_vs_*.png", "RW_vs_*.png")


def _sweeps_own(name: str) -> bool:
    return name in ("points", *_SWEEP_FILES) or any(fnmatch.fnmatch(name, p)
                                                    for p in _SWEEP_FIGURES)


def check_folder(sweep: Sweep, outdir: str | os.PathLike, inputs: list[str],
                 force: bool = False) -> None:
    """Refuse (SweepError) an output folder that is or contains one of ``inputs`` (the sweep
    file, the base INI, raftbox), even with ``force``; and, without ``force``, a folder
    that exists and is not this sweep's. This sweep's folder (its marker names this sweep
    file; or, made before the marker, it holds nothing but this sweep's points and
    tables) is resumed."""
    out = Path(outdir).resolve()
    for p in (Path(i).resolve() for i in inputs):
        if out == p or out in p.parents:
            raise SweepError(f"-o {outdir}: {'is' if out == p else 'contains'} an input of "
                             f"this sweep ({p}); choose another output folder (--force "
                             f"never writes over an input)")
    if not out.exists():
        return
    if not out.is_dir():
        raise SweepError(f"-o {outdir}: exists and is not a folder")
    mine = str(Path(sweep.path).resolve())
    marker = read_json(out / MARKER)
    if marker is not None:
        owner = marker.get("sweep_file")
        if owner == mine or force:
            return
        raise SweepError(f"-o {outdir}: made by the sweep {owner}, not {mine} (use --force "
                         f"to run this sweep into it)")
    names = {p.name for p in sweep.points()}
    others = [e.name for e in out.iterdir() if not _sweeps_own(e.name)]
    points = out / "points"
    if points.is_dir():
        others += [f"points/{e.name}" for e in points.iterdir() if e.name not in names]
    if others and not force:
        more = " ..." if len(others) > 3 else ""
        raise SweepError(f"-o {outdir}: folder exists and holds what this sweep did not "
                         f"write ({', '.join(sorted(others)[:3])}{more}); use --force to run "
                         f"into it anyway, or another folder")


@dataclass
class SweepOutcome:
    """What a sweep did: point counts, the rows of results.csv and the files written."""

    total: int = 0
    skipped: int = 0
    elsewhere: int = 0
    ran: int = 0
    failed: int = 0
    rows: list[dict[str, Any]] = field(default_factory=list)
    files: list[str] = field(default_factory=list)


class _Lock:
    """An exclusive lock on DIR/.sweep.lock: two sweeps writing one folder would race."""

    def __init__(self, outdir: Path) -> None:
        self.fh = open(outdir / ".sweep.lock", "w")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.close()
            raise SweepError(f"{outdir}: another raftan sweep is writing this folder") from None

    def release(self) -> None:
        self.fh.close()


def _executing_counter(keys: set[str]) -> Callable:
    """A function for Client.run_on_scheduler counting our tasks that workers report as
    executing (a local function, so it travels by value to the scheduler)."""
    def count(dask_scheduler=None) -> int:
        return sum(1 for ws in dask_scheduler.workers.values() for ts in ws.executing
                   if ts.key in keys)
    return count


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def measured_points(path: str | os.PathLike) -> set[str]:
    """The names of the points a results.csv (raftan sweep's or raftan fidelity's, with
    columns ``point`` and ``status``) lists as finished; SweepError if it is no such table."""
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            if not {"point", "status"} <= set(reader.fieldnames or ()):
                raise SweepError(f"{path}: not a results table (needs the columns point "
                                 "and status)")
            return {r["point"] for r in reader if r["status"] in FINISHED}
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SweepError(f"{path}: cannot read ({getattr(exc, 'strerror', None) or exc})"
                         ) from None


def measured_elsewhere(point: Point, state: PointState, measured: frozenset[str]) -> bool:
    """A point not complete here that ``measured`` (:func:`measured_points`) names: not run."""
    return state.todo != "done" and point.name in measured


def plan(sweep: Sweep, outdir: Path) -> Iterator[tuple[Point, Path, PointState]]:
    """Every point with its folder and state (raises SweepError on a mismatched folder)."""
    for point in sweep.points():
        folder = outdir / "points" / point.name
        yield point, folder, point_state(sweep, point, folder)


def run_sweep(sweep: Sweep, outdir: str | os.PathLike, raftbox: str, *,
              scheduler: str | None = None, workers: int | None = None, threads: int = 1,
              progress: bool = True, log: Callable[[str], None] = print,
              measured: frozenset[str] = frozenset()) -> SweepOutcome:
    """Run every incomplete point of ``sweep`` into ``outdir`` and write results.csv.

    Points named in ``measured`` (finished elsewhere, :func:`measured_points`) are not run
    unless ``outdir`` already holds them complete; results.csv lists only this folder's.

    Points run on the Dask scheduler at ``scheduler`` (tcp://HOST:PORT), or on a
    LocalCluster of ``workers`` single-threaded worker processes (default: the machine's
    cores divided by ``threads``); each raftbox run gets ``threads`` threads. ``log``
    receives the one-line messages; ``progress`` draws a tqdm bar (else a line per point).
    """
    outdir = Path(outdir).resolve()
    states = list(plan(sweep, outdir))  # before creating anything: a mismatch stops here
    outdir.mkdir(parents=True, exist_ok=True)
    lock = _Lock(outdir)
    marker = {"sweep_file": str(Path(sweep.path).resolve())}
    if read_json(outdir / MARKER) != marker:
        write_json(marker, outdir / MARKER)
    try:
        return _run_locked(sweep, outdir, raftbox, states, scheduler, workers, threads,
                           progress, log, measured)
    finally:
        lock.release()


State = tuple[Point, Path, PointState]


def _remove_partials(todo: list[State]) -> None:
    """Remove what runs cut short left (a killed worker's raftbox dies with it): called
    before and after the points run, when no task of this sweep is writing them."""
    for _, folder, _ in todo:
        # raftbox writes OUT.h5.XXXXXX.part (a random name) until the file's layout is in place.
        for pattern in ("run.*.partial.h5", "run.*.partial.h5.*.part"):
            for stale in folder.glob(pattern):
                stale.unlink(missing_ok=True)


def _run_locked(sweep: Sweep, outdir: Path, raftbox: str, states: list[State],
                scheduler: str | None, workers: int | None, threads: int, progress: bool,
                log: Callable[[str], None], measured: frozenset[str]) -> SweepOutcome:
    out = SweepOutcome(total=len(states))
    columns = result_columns(sweep)
    out.elsewhere = sum(measured_elsewhere(p, s, measured) for p, _, s in states)
    todo = [(p, f, s) for p, f, s in states
            if s.todo != "done" and not measured_elsewhere(p, s, measured)]
    out.skipped = out.total - len(todo) - out.elsewhere
    _remove_partials(todo)
    rows = {p.name: point_row(sweep, p, f) for p, f, s in states if s.todo == "done"}

    def table() -> list[dict[str, Any]]:
        return [rows[p.name] for p, _, _ in states if p.name in rows]

    if not todo:
        log(f"raftan sweep: {out.total} points, all complete"
            f"{f' or measured elsewhere ({out.elsewhere})' if out.elsewhere else ''}: "
            "nothing to run")
    else:
        elsewhere = f", {out.elsewhere} measured elsewhere" if out.elsewhere else ""
        log(f"raftan sweep: {out.total} points, {out.skipped} complete{elsewhere}, "
            f"{len(todo)} to run ({sum(s.todo == 'analyse' for _, _, s in todo)} only to "
            "analyse)")
        try:
            _submit(sweep, raftbox, todo, scheduler, workers, threads, progress, log, out,
                    rows, lambda: write_results(outdir / "results.csv", columns, table()))
        finally:
            # Also on Ctrl-C: no half-written run is left, and results.csv lists the points
            # finished so far, including those whose worker finished them after the
            # interrupt stopped the loop that collects the results.
            _remove_partials(todo)
            for point, folder, _ in todo:
                if point.name not in rows and point_state(sweep, point, folder).todo == "done":
                    rows[point.name] = point_row(sweep, point, folder)
            write_results(outdir / "results.csv", columns, table())
    out.rows = table()
    write_results(outdir / "results.csv", columns, out.rows)
    out.files.append(str(outdir / "results.csv"))
    return out


Jobs = dict[str, tuple[Point, Path, PointJob]]


def _jobs(sweep: Sweep, raftbox: str, todo: list[State], threads: int) -> Jobs:
    """A Dask key and a :class:`PointJob` for each point of ``todo``."""
    token = uuid.uuid4().hex[:8]
    settings = _settings_dict(sweep.settings)
    jobs = {}
    for i, (point, folder, state) in enumerate(todo):
        prev = (state.record or {}).get("wall_raftbox_s") if state.todo == "analyse" else None
        jobs[f"raftan-sweep-{token}-{i}"] = (point, folder, PointJob(
            name=point.name, folder=str(folder), parameters=dict(point.values),
            raftbox=raftbox, base=sweep.base, overrides=tuple(sweep.overrides(point)),
            expected=sweep.expected(point), keys=sweep.keys, settings=settings,
            threads=threads, simulate=state.todo == "run", previous_raftbox_s=prev))
    return jobs


def _connect(scheduler: str | None, workers: int | None, threads: int, n_points: int
             ) -> tuple[Any, Any]:
    """A Dask client of the scheduler at ``scheduler``, or of a LocalCluster started here
    (then also returned, to be closed); SweepError when the scheduler cannot be reached."""
    # Imported here: distributed takes a second to import, and every raftan command
    # imports this module through the CLI.
    from distributed import Client, LocalCluster

    if scheduler:
        where = ({"scheduler_file": scheduler} if os.path.isfile(scheduler)
                 else {"address": scheduler})
        try:
            return Client(**where, timeout="30s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect "
                             f"({' '.join(str(exc).split())})") from None
    n = min(workers or max(1, _cpu_count() // threads), n_points)
    # No dashboard; its HTTP server (health checks) on a free port, not 8787.
    # The workers start with SIGINT ignored (a disposition kept across exec): Ctrl-C at a
    # terminal reaches the whole process group, and each worker would print a
    # traceback; this process takes the interrupt and closes the cluster instead.
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=":0",
                               scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _outcome(fut: Any, folder: Path, job: PointJob) -> dict[str, Any]:
    """The record of a point whose future is done, however it ended."""
    if fut.status == "finished":
        return fut.result()
    if fut.status == "lost":
        # Finished, then its worker died before the result was fetched: the point's
        # folder holds the record.
        return read_json(folder / "point.json") or {"status": "failed"}
    try:
        exc = fut.exception()
    except Exception as lost:  # noqa: BLE001  (cancelled: no exception kept)
        exc = lost
    return _record_lost(job, f"{type(exc).__name__}: {' '.join(str(exc).split())}")


def _submit(sweep: Sweep, raftbox: str, todo: list[State], scheduler: str | None,
            workers: int | None, threads: int, progress: bool, log: Callable[[str], None],
            out: SweepOutcome, rows: dict[str, dict[str, Any]],
            checkpoint: Callable[[], None]) -> None:
    """Submit the ``todo`` points, follow them to the end and record each in ``rows``."""
    jobs = _jobs(sweep, raftbox, todo, threads)
    client, cluster = _connect(scheduler, workers, threads, len(todo))
    try:
        nthreads = sum(client.nthreads().values())
        log(f"raftan sweep: Dask scheduler {client.scheduler.address}, "
            f"{len(client.nthreads())} workers, {nthreads} threads; raftbox --threads {threads}")
        futures = {client.submit(run_point, job, key=key, pure=False): key
                   for key, (_, _, job) in jobs.items()}
        _follow(sweep, client, jobs, futures, progress, log, out, rows, checkpoint)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _follow(sweep: Sweep, client: Any, jobs: Jobs, futures: dict[Any, str], progress: bool,
            log: Callable[[str], None], out: SweepOutcome, rows: dict[str, dict[str, Any]],
            checkpoint: Callable[[], None]) -> None:
    """Record each point as its future finishes (its row, the table checkpointed), with a
    progress bar or a line per point."""
    from distributed import as_completed

    count_executing = _executing_counter(set(jobs))
    bar = tqdm(total=out.total, initial=out.skipped + out.elsewhere, desc="points",
               unit="point", file=sys.stderr, disable=not progress,
               ncols=shutil.get_terminal_size().columns)
    done = out.skipped + out.elsewhere
    pending = as_completed(futures)
    running: int | str = 0
    last_poll = 0.0
    while pending.count() or pending.has_ready():
        finished = pending.next_batch(block=False)
        for fut in finished:
            point, folder, job = jobs[futures[fut]]
            record = _outcome(fut, folder, job)
            fut.release()  # nothing for Dask to keep, or to recompute if a worker dies
            out.ran += 1
            done += 1
            out.failed += record.get("status") == "failed"
            rows[point.name] = point_row(sweep, point, folder)
            checkpoint()
            bar.update()
            if not progress:
                wall = rows[point.name].get("wall_time_s")
                took = f" in {wall:.1f} s" if wall is not None else ""
                why = f": {record.get('error')}" if record.get("status") == "failed" else ""
                log(f"raftan sweep: {done}/{out.total} {point.name} "
                    f"{record.get('status')}{took}{why}")
        now = time.monotonic()
        if now - last_poll > 1.0:
            last_poll = now
            try:
                running = client.run_on_scheduler(count_executing)
            except Exception:  # noqa: BLE001  (a count for the bar only)
                running = "?"
        if finished or now == last_poll:
            bar.set_postfix_str(f"completed {done - out.failed}, failed {out.failed}, "
                                f"running {running if pending.count() else 0}")
        time.sleep(0.1)
    bar.close()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the block starts processes (main thread only: elsewhere the
    signal is not this code's to change)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _record_lost(job: PointJob, error: str) -> dict[str, Any]:
    """Record a point whose task Dask could not finish (e.g. its workers kept dying)."""
    folder = Path(job.folder)
    folder.mkdir(parents=True, exist_ok=True)
    record = read_json(folder / "point.json") or {"name": job.name,
                                                   "parameters": job.parameters}
    record.update(status="failed", error=error, finished=time.time())
    write_json(record, folder / "point.json")
    return record

"""make bench: speed and memory of raftbox's engines and of raftan's analysis.

1. Both engines on one fixed configuration (params/quick.ini, 2 threads), run alternately
   REPEATS times: wall time to the same simulated time (time to solution), particle-steps per
   second, peak resident memory; medians and the box2d/reference ratio from the same session.
   For box2d also Box2D alone: the wall time inside its world step on the same bodies (the
   limit this engine can approach), and the model's own work (forces, cell list, wake rules)
   and the frames (overlap check, HDF5) as fractions of it, from raftbox's "time split" line.
2. Scaling with N: box2d at R_sys = 100, 200, 400 and 800 d (phi_init 0.3) to R_s = 0.1 R_sys;
   the wall time per particle-step should not grow with N, nor raftbox's own share of it.
   Then raftbox's own share of the step at the LAMMPS race's size (default.ini at R_sys = 100 d
   to R_s = 0.8 R_sys, as make bench-lammps runs it) on 1 and 2 threads: the time outside
   b2World_Step and the engine's passes that make it (raftbox's "model, cells and wake rules"
   line), medians of REPEATS alternating runs; --share-only runs only this, --share-radii
   adds sizes (200: 7 minutes a run on one thread).
3. Threads at R_sys = 200 d: a default.ini run at R_sys = 200 d interrupted at R_s = 0.5 R_sys, then
   from its checkpoint, alternately REPEATS times, the same world stepped through b2World_Step
   alone (tests/bench/box2d_replay.c) on Box2D's own single-thread path and on raftbox's task
   pool with 1 and 2 threads, and raftbox --resume with --threads 1 and 2, each for the steps
   left to the run's end (its last frame); medians and the 2-thread / 1-thread ratios (of the
   medians, and the median of the alternating pairs' ratios).
4. raftan analyze on a paper-size trajectory (python -m raftan.bench).
With --default, also both engines on params/default.ini (the paper's 190 000 disks) to
R_s = 0.1 R_sys, and two full default.ini box2d runs (5 min target): on today's schedule and on
the cheapest schedule of docs/performance.md's lever table at the 0.01 d overlap bound
(CHEAPEST_SCHEDULE, which already crosses it at times), whose time inside b2World_Step bounds
from below what Box2D alone needs for this run on this machine; from each, Box2D's cost law
carried on to the dish (params/experiment.ini). --default-only runs only that last part.
"""
from __future__ import annotations

import argparse
import configparser
import os
import json
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
REPLAY = ROOT / "build" / "bench" / "box2d_replay"


def timed_run(args: list[str]) -> tuple[float, float, str]:
    """Runs a command; returns (wall seconds, peak RSS in MiB, stderr) of that child alone."""
    start = time.perf_counter()
    process = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    stderr = process.stderr.read().decode()
    process.stderr.close()
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        sys.exit(f"bench: error: {' '.join(args)} failed: {stderr.strip()}")
    return wall, usage.ru_maxrss / 1024.0, stderr


DEEPEST_OVERLAP = re.compile(r"wrote .*deepest overlap ([0-9.e+-]+) d")
# Steps of 0.15 tau in 8 sub-steps of 0.019 tau: the cheapest schedule of the lever table in
# docs/performance.md at the 0.01 d bound (it reaches 0.009 d at 400 d and, at a snap, 0.027 d
# at 200 d; steps of 0.2 tau overshoot it further, fewer sub-steps overload the contacts).
CHEAPEST_SCHEDULE = ("--set", "run.dt=0.15", "--set", "run.substep=0.019")
TIME_SPLIT = re.compile(r"time split: steps ([0-9.e+]+) s = contact solver ([0-9.e+]+) s \+ model forces, cells "
                        r"and wake rules ([0-9.e+]+) s .*; frames ([0-9.e+]+) s")
# The box2d engine's own passes, timed apart: "attraction 3.18 s, drag and forces set on Box2D 0.932 s, ...".
OWN_SPLIT = re.compile(r"raftbox: model, cells and wake rules: (.*)$", re.MULTILINE)
OWN_PHASE = re.compile(r"([^,]+?) ([0-9.e+-]+) s(?:, |$)")


def own_phases(log: str) -> dict[str, float]:
    """The engine's own passes and their seconds from a raftbox log; empty when it prints none."""
    line = OWN_SPLIT.search(log)
    return {name.strip(): float(value) for name, value in OWN_PHASE.findall(line.group(1))} if line else {}


def engine_run(ini: Path, engine: str, out: Path, threads: int, extra: tuple[str, ...] = ()) -> dict:
    wall, rss, log = timed_run([str(RAFTBOX), str(ini), "--engine", engine, "-o", str(out), "--force",
                                "--threads", str(threads), *extra])
    with h5py.File(out, "r") as f:
        parameters = f["parameters"].attrs
        n, steps = int(parameters["particle_count"]), int(parameters["step_count"])
        t_end, dt = float(parameters["t_end"]), float(parameters["dt"])
    result = {"wall": wall, "rss": rss, "n": n, "steps": steps, "t_end": t_end, "dt": dt, "rate": n * steps / wall,
              "log": log}
    overlap = DEEPEST_OVERLAP.search(log)
    if overlap:
        result["overlap"] = float(overlap.group(1))
    split = TIME_SPLIT.search(log)
    if split:
        result.update(zip(("step_s", "solver_s", "model_s", "frames_s"), map(float, split.groups())))
    result["phases"] = own_phases(log)
    return result


def bench_engines(ini: Path, repeats: int, threads: int, workdir: Path, extra: tuple[str, ...] = ()) -> None:
    engines = ["box2d", "reference"]
    results: dict[str, list[dict]] = {e: [] for e in engines}
    for k in range(repeats):
        for engine in engines:
            results[engine].append(engine_run(ini, engine, workdir / f"{engine}.h5", threads, extra))
            r = results[engine][-1]
            print(f"  run {k + 1}/{repeats} {engine:9s} {r['wall']:7.2f} s", file=sys.stderr)
    settings = f" {' '.join(extra)}" if extra else ""
    print(f"\nEngines on {ini.relative_to(ROOT)}{settings} ({threads} threads, median of {repeats} alternating runs):")
    print(f"{'engine':10s} {'particles':>9s} {'dt [tau]':>9s} {'steps':>7s} {'t_end':>7s} {'wall [s]':>9s} "
          f"{'particle-steps/s':>17s} {'peak RSS [MiB]':>15s}")
    medians = {}
    for engine in engines:
        rows = results[engine]
        wall = statistics.median(r["wall"] for r in rows)
        rate = statistics.median(r["rate"] for r in rows)
        rss = max(r["rss"] for r in rows)
        medians[engine] = (wall, rate)
        r = rows[0]
        print(f"{engine:10s} {r['n']:9d} {r['dt']:9.4g} {r['steps']:7d} {r['t_end']:7.1f} {wall:9.2f} "
              f"{rate:17.3e} {rss:15.0f}")
    print(f"time to solution, reference / box2d: {medians['reference'][0] / medians['box2d'][0]:.2f}; "
          f"particle-steps/s, box2d / reference: {medians['box2d'][1] / medians['reference'][1]:.2f}")
    rows = results["box2d"]
    solver = statistics.median(r["solver_s"] for r in rows)
    model = statistics.median(r["model_s"] / r["solver_s"] for r in rows)
    frames = statistics.median(r["frames_s"] / r["solver_s"] for r in rows)
    n, steps = rows[0]["n"], rows[0]["steps"]
    print(f"Box2D alone (inside b2World_Step, same bodies): {solver:.2f} s, {n * steps / solver:.3e} particle-steps/s; "
          f"box2d engine / Box2D alone: {medians['box2d'][0] / solver:.2f}; model forces, cells and wake rules "
          f"{100 * model:.0f}% and frames {100 * frames:.0f}% of Box2D's time (medians)")
    phases = {name: statistics.median(r["phases"].get(name, 0.0) for r in rows) for name in rows[0]["phases"]}
    if phases:
        print("  of which (medians, s): " + ", ".join(f"{name} {value:.3g}" for name, value in phases.items()))


def bench_scaling(threads: int, workdir: Path) -> None:
    print(f"\nScaling with N (box2d, {threads} threads, phi_init 0.3, to R_s = 0.1 R_sys):")
    print(f"{'R_sys [d]':>9s} {'particles':>9s} {'steps':>6s} {'wall [s]':>9s} {'us per particle-step':>21s} "
          f"{'Box2D share':>11s} {'own / Box2D':>11s} {'peak RSS [MiB]':>15s} {'KiB/particle':>12s}")
    for radius in (100, 200, 400, 800):
        r = engine_run(ROOT / "params" / "quick.ini", "box2d", workdir / "scale.h5", threads,
                       ("--set", f"system.radius={radius}", "--set", "run.stop_front_fraction=0.1",
                        "--set", "run.frames=10"))
        print(f"{radius:9d} {r['n']:9d} {r['steps']:6d} {r['wall']:9.2f} {1e6 * r['wall'] / (r['n'] * r['steps']):21.3f} "
              f"{r['solver_s'] / r['wall']:11.2f} {r['model_s'] / r['solver_s']:11.3f} {r['rss']:15.0f} "
              f"{1024 * r['rss'] / r['n']:12.2f}", flush=True)


# make bench-lammps's raftbox run (tests/bench/lammps/bench_lammps.py), but for the threads.
RACE_ARGS = ("--set", "run.stop_front_fraction=0.8")


def bench_share(repeats: int, radii: tuple[int, ...], workdir: Path) -> None:
    """raftbox's own share of the step (the time outside b2World_Step) and its passes, at the
    race's size and any other radii, on 1 and 2 threads, alternating."""
    results: dict[tuple[int, int], list[dict]] = {}
    for k in range(repeats):
        for radius in radii:
            for threads in (1, 2):
                r = engine_run(ROOT / "params" / "default.ini", "box2d", workdir / "share.h5", threads,
                               ("--set", f"system.radius={radius}", *RACE_ARGS))
                results.setdefault((radius, threads), []).append(r)
                print(f"  run {k + 1}/{repeats} R_sys {radius} d, {threads} thread{'s' if threads > 1 else ''}: "
                      f"{r['wall']:.2f} s, own {r['model_s']:.3g} s of {r['step_s']:.3g} s of steps", file=sys.stderr)
    print(f"\nraftbox's own share of the step (default.ini to R_s = 0.8 R_sys, the LAMMPS race's run at 100 d; "
          f"medians of {repeats} alternating runs; load {os.getloadavg()[0]:.2f}):")
    print(f"{'R_sys [d]':>9s} {'threads':>7s} {'steps [s]':>9s} {'Box2D [s]':>9s} {'own [s]':>8s} {'own / steps':>11s} "
          f"{'own / Box2D':>11s}  the engine's own passes [s]")
    for (radius, threads), rows in results.items():
        def median(key: str) -> float:
            return statistics.median(r[key] for r in rows)
        phases = {name: statistics.median(r["phases"].get(name, 0.0) for r in rows) for name in rows[0]["phases"]}
        passes = ", ".join(f"{name} {value:.3g}" for name, value in phases.items())
        print(f"{radius:9d} {threads:7d} {median('step_s'):9.2f} {median('solver_s'):9.2f} {median('model_s'):8.3f} "
              f"{statistics.median(r['model_s'] / r['step_s'] for r in rows):11.3f} "
              f"{statistics.median(r['model_s'] / r['solver_s'] for r in rows):11.3f}  {passes}", flush=True)


PROGRESS = re.compile(r"raftbox: t = ([0-9.e+]+) tau  R_s = ([0-9.e+]+) d  step (\d+)/\d+ .* ETA")
PROGRESS_INTERVAL = 30.0  # seconds between raftbox's progress lines in a log (csrc/run.c)


def box2d_cost_law(log: str, solver_share: float, late_fraction: float = 0.25) -> tuple[float, float, float, float]:
    """Box2D's wall time per step against R_s over the late part of a run, from its progress lines.

    A line comes once PROGRESS_INTERVAL seconds have passed, at the next step, so the steps
    between two lines give the wall time per step (slightly under, as the interval is slightly
    over); solver_share, the run's Box2D time over its stepping and frames, turns it into
    Box2D's. Fits cost = c_last (R_s / R_last)^p to the lines with R_s >= late_fraction R_last.
    Returns (c_last [s per step], p, R_last [d], t_last [tau]) at the last progress line;
    ValueError when the log has fewer than 4 progress lines.
    """
    lines = [tuple(map(float, m.groups())) for m in PROGRESS.finditer(log)]
    if len(lines) < 4:
        raise ValueError(f"{len(lines)} progress lines, too few for a cost law (a run of under 2 minutes)")
    t, front, step = (np.array(column) for column in zip(*lines))
    cost = solver_share * PROGRESS_INTERVAL / np.diff(step)
    mid_front = 0.5 * (front[1:] + front[:-1])
    late = mid_front >= late_fraction * front[-1]
    p, log_c = np.polyfit(np.log(mid_front[late] / front[-1]), np.log(cost[late]), 1)
    return float(np.exp(log_c)), float(p), float(front[-1]), float(t[-1])


def dish_box2d_hours(run: dict, log: str, dish_front: float) -> tuple[float, float]:
    """A lower estimate of Box2D's own time for the dish (R_s up to dish_front d), hours.

    The dish is default.ini with R_sys = 1400 d: up to default.ini's final R_s its band is the
    same physics, and Box2D steps it beside a far field (asleep or out of Box2D) that can only
    add, so default.ini's measured Box2D time stands for that part. Beyond the run's end the
    cost law of box2d_cost_law carries the per-step cost on, at steps of the run's largest dt
    (the front rule binds only in the first tau), with the front's R_s ~ t^(3/4).
    Returns (hours, the law's exponent p).
    """
    c_last, p, front_last, t_last = box2d_cost_law(log, run["solver_s"] / (run["step_s"] + run["frames_s"]))
    front_end = front_last * (run["t_end"] / t_last) ** 0.75
    c_end = c_last * (front_end / front_last) ** p
    x_max = (dish_front / front_end) ** (4.0 / 3.0)  # t_dish / t_end
    exponent = 0.75 * p + 1.0
    later = c_end / run["dt"] * run["t_end"] * (x_max ** exponent - 1.0) / exponent
    return (run["solver_s"] + later) / 3600.0, p


def bench_default(threads: int, workdir: Path, engines: bool = True) -> None:
    # The reference engine integrates every disk at its 0.0025 tau step: the whole default.ini
    # run would take it about an hour, so the engines are compared on its first R_s = 0.1 R_sys.
    if engines:
        bench_engines(ROOT / "params" / "default.ini", 1, threads, workdir, ("--set", "run.stop_front_fraction=0.1"))
    print(f"\ndefault.ini in full (box2d, {threads} threads), today's schedule and the cheapest at the 0.01 d bound:")
    print(f"{'schedule':34s} {'steps':>6s} {'wall [min]':>10s} {'Box2D alone [s]':>15s} {'model':>6s} "
          f"{'frames':>6s} {'peak RSS [MiB]':>14s} {'deepest overlap [d]':>19s}")
    runs = {}
    cheapest_name = "dt 0.15 tau, 8 sub-steps of 0.019"
    for name, extra in (("default (dt 0.1 tau, 8 sub-steps)", ()), (cheapest_name, CHEAPEST_SCHEDULE)):
        r = runs[name] = engine_run(ROOT / "params" / "default.ini", "box2d", workdir / "default.h5", threads, extra)
        print(f"{name:34s} {r['steps']:6d} {r['wall'] / 60:10.2f} {r['solver_s']:15.0f} "
              f"{100 * r['model_s'] / r['solver_s']:5.0f}% {100 * r['frames_s'] / r['solver_s']:5.0f}% "
              f"{r['rss']:14.0f} {r['overlap']:19.4f}", flush=True)
    cheapest = runs[cheapest_name]
    verdict = "exceeds" if cheapest["solver_s"] > 300 else "is within"
    print(f"{cheapest['n']} particles to t = {cheapest['t_end']:.0f} tau. 5-minute target: Box2D alone, on the "
          f"cheapest schedule at the overlap bound, takes {cheapest['solver_s']:.0f} s, which {verdict} 300 s "
          f"before raftbox's own work")
    dish = configparser.ConfigParser(inline_comment_prefixes=(";",), comment_prefixes=(";",))
    dish.read(ROOT / "params" / "experiment.ini")
    dish_radius = dish.getfloat("system", "radius")
    dish_front = dish_radius * dish.getfloat("run", "stop_front_fraction")
    for name, r in runs.items():
        try:
            hours, p = dish_box2d_hours(r, r["log"], dish_front)
        except ValueError as error:
            print(f"the dish: no estimate from {name}: {error}")
            continue
        print(f"the dish (params/experiment.ini, R_sys = {dish_radius:.0f} d to R_s = {dish_front:.0f} d): Box2D alone "
              f"by the cost law of {name} (per step ~ R_s^{p:.2f} from R_s = R_end / 4 on) {hours:.1f} h (target 3 h)")


def interrupted_run(out: Path, args: list[str], frames: int) -> None:
    """A raftbox run stopped by SIGINT once frames - 1 frames are complete, so that --resume
    continues it for the steps of its last frame."""
    process = subprocess.Popen([str(RAFTBOX), *args, "--set", f"run.frames={frames}", "--quiet", "--force",
                                "-o", str(out)], stderr=subprocess.PIPE)
    while process.poll() is None:
        time.sleep(0.2)
        try:
            with h5py.File(out, "r", swmr=True, locking=False) as f:
                complete = int(f["checkpoint"].attrs["frames_complete"])
        except (OSError, KeyError):  # not created yet, or between two writes
            continue
        if complete >= frames - 1:
            process.send_signal(signal.SIGINT)
            break
    _, stderr = process.communicate()
    if process.returncode != 128 + signal.SIGINT:
        sys.exit(f"bench: error: the run to interrupt ended with {process.returncode}: {stderr.decode().strip()}")


# The replay's modes: Box2D's own single-thread path, then raftbox's pool (threads, Box2D workers).
REPLAY_MODES = (("box2d",), ("tasks",), ("1", "8"), ("2", "8"))


def replay_name(mode: tuple[str, ...]) -> str:
    if mode == ("box2d",):
        return "Box2D alone, its own single thread"
    if mode == ("tasks",):
        return "Box2D alone, its own single thread, tasks timed"
    return f"Box2D alone, raftbox's pool: {mode[0]} thread{'s' if mode[0] != '1' else ''}, workerCount {mode[1]}"


PAIR = "Box2D alone, its own single thread, two worlds at once"


def replay_start(copy: Path, steps: int, mode: tuple[str, ...]) -> subprocess.Popen:
    return subprocess.Popen([str(REPLAY), str(copy), str(steps), *mode], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def replay_result(process: subprocess.Popen, mode: tuple[str, ...]) -> dict:
    stdout, stderr = process.communicate()
    if process.returncode != 0:
        sys.exit(f"bench: error: box2d_replay {' '.join(mode)} failed: {stderr.strip()}")
    return json.loads(stdout)


def replay(copy: Path, steps: int, mode: tuple[str, ...]) -> dict:
    return replay_result(replay_start(copy, steps, mode), mode)


def bench_threads(repeats: int, workdir: Path, checkpoint: Path | None) -> None:
    if checkpoint is None:
        checkpoint = workdir / "r200.h5"
        print("\nthreads: running default.ini at R_sys = 200 d to R_s = 0.5 R_sys ...", file=sys.stderr, flush=True)
        interrupted_run(checkpoint, [str(ROOT / "params" / "default.ini"), "--set", "system.radius=200",
                                     "--set", "run.stop_front_fraction=0.5", "--threads", "2"], 200)
    with h5py.File(checkpoint, "r") as f:
        frame = int(f["checkpoint"].attrs["frames_complete"]) - 1
        steps_left = int(f["parameters"].attrs["step_count"]) - int(f["particles/trajectory/position/step"][frame])
        n = int(f["parameters"].attrs["particle_count"])
    copy = workdir / "replay.h5"
    results: dict[str, list[float]] = {}
    profiles: dict[str, list[dict]] = {}
    for k in range(repeats):
        # The tasks' share is a ratio within one run: timed once.
        for mode in REPLAY_MODES if k == 0 else [m for m in REPLAY_MODES if m != ("tasks",)]:
            shutil.copyfile(checkpoint, copy)
            record = replay(copy, steps_left, mode)
            name = replay_name(mode)
            results.setdefault(name, []).append(record["seconds"])
            profiles.setdefault(name, []).append(record)
            print(f"  run {k + 1}/{repeats} {name}: {record['seconds']:.2f} s", file=sys.stderr)
        # Two independent single-thread replays at once: the throughput two cores give Box2D's
        # work when nothing is shared, the most any 2-worker step could gain on this machine.
        copies = [workdir / f"pair{j}.h5" for j in range(2)]
        for path in copies:
            shutil.copyfile(checkpoint, path)
        pair = [replay_start(path, steps_left, ("box2d",)) for path in copies]
        seconds = [replay_result(process, ("box2d",))["seconds"] for process in pair]
        results.setdefault(PAIR, []).append(statistics.mean(seconds))
        print(f"  run {k + 1}/{repeats} {PAIR}: {seconds[0]:.2f} s and {seconds[1]:.2f} s", file=sys.stderr)
        for threads in (1, 2):
            shutil.copyfile(checkpoint, copy)
            wall, _, log = timed_run([str(RAFTBOX), "--resume", str(copy), "--threads", str(threads)])
            split = TIME_SPLIT.search(log)
            name = f"raftbox --resume, --threads {threads}"
            results.setdefault(name, []).append(float(split.group(1)) if split else wall)
            results.setdefault(f"{name}: inside b2World_Step", []).append(float(split.group(2)) if split else wall)
            print(f"  run {k + 1}/{repeats} {name}: {wall:.2f} s wall", file=sys.stderr)
    print(f"\nThreads at R_sys = 200 d from R_s = 0.5 R_sys ({n} disks, {steps_left} steps; median of {repeats} "
          f"alternating runs; raftbox: its stepping time, frames and set-up excluded; load {os.getloadavg()[0]:.2f}):")
    medians = {name: statistics.median(values) for name, values in results.items()}
    for name, value in medians.items():
        print(f"  {name:62s} {value:8.2f} s")
    for label, one, two in (("Box2D alone, raftbox's pool", replay_name(("1", "8")), replay_name(("2", "8"))),
                            ("raftbox", "raftbox --resume, --threads 1", "raftbox --resume, --threads 2"),
                            ("raftbox, inside b2World_Step", "raftbox --resume, --threads 1: inside b2World_Step",
                             "raftbox --resume, --threads 2: inside b2World_Step")):
        pairs = [a / b for a, b in zip(results[one], results[two])]
        print(f"  2 threads / 1 thread, {label}: {medians[one] / medians[two]:.2f} times by the medians; "
              f"median of the {len(pairs)} pairs' ratios {statistics.median(pairs):.2f} ("
              + ", ".join(f"{r:.2f}" for r in pairs) + ")")
    own = medians[replay_name(("box2d",))]
    print(f"  Box2D alone, its own single thread / raftbox's pool on 2 threads: "
          f"{own / medians[replay_name(('2', '8'))]:.2f} times")
    print(f"  two worlds at once against one (throughput, the machine's ceiling for Box2D's work): "
          f"{2 * own / medians[PAIR]:.2f} times")
    tasks = [r["task_seconds"] / r["seconds"] for r in profiles[replay_name(("tasks",))]]
    share = statistics.median(tasks)
    print(f"  Box2D's work inside its tasks on one thread: {100 * share:.0f}% of b2World_Step, so two workers "
          f"gain at most {1 / (1 - share / 2):.2f} times (Amdahl)")
    print("  Box2D's step profile (medians over the runs, ms per step):")
    fields = [key for key in next(iter(profiles.values()))[0] if key.endswith("_ms")]
    print(f"  {'':18s}" + "".join(f"{mode_label:>24s}" for mode_label in ("own 1 thread", "own, tasks timed", *(
        f"pool {m[0]}T {m[1]}W" for m in REPLAY_MODES[2:]))))
    for key in fields:
        values = [statistics.median(r[key] for r in profiles[replay_name(mode)]) / steps_left for mode in REPLAY_MODES]
        if max(values) >= 0.05:
            print(f"  {key[:-3]:18s}" + "".join(f"{v:24.2f}" for v in values))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each engine (default 3)")
    parser.add_argument("--threads", type=int, default=2, help="threads per run (default 2)")
    parser.add_argument("--ini", type=Path, default=ROOT / "params" / "quick.ini", help="fixed configuration")
    parser.add_argument("--default", action="store_true", help="also run params/default.ini in full")
    parser.add_argument("--default-only", action="store_true",
                        help="run only the two full default.ini runs (about 25 minutes on 2 cores)")
    parser.add_argument("--threads-only", action="store_true", help="run only the thread scaling at R_sys = 200 d")
    parser.add_argument("--share-only", action="store_true",
                        help="run only raftbox's own share of the step at the race's size (about 4 minutes)")
    parser.add_argument("--share-radii", type=int, nargs="+", default=[100],
                        help="R_sys [d] for the own share (default 100, the race's)")
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="for the thread scaling, an interrupted R_sys = 200 d run to start from (copied, "
                             "never changed) instead of making one")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        if args.default_only:
            bench_default(args.threads, workdir, engines=False)
            return
        if args.threads_only:
            bench_threads(args.repeats, workdir, args.checkpoint)
            return
        if args.share_only:
            bench_share(args.repeats, tuple(args.share_radii), workdir)
            return
        bench_engines(args.ini.resolve(), args.repeats, args.threads, workdir)
        bench_scaling(args.threads, workdir)
        bench_share(args.repeats, tuple(args.share_radii), workdir)
        bench_threads(args.repeats, workdir, args.checkpoint)
        if args.default:
            bench_default(args.threads, workdir)
    print("\nraftan analyze on a paper-size trajectory:", flush=True)
    subprocess.run([sys.executable, "-m", "raftan.bench"], check=True)


if __name__ == "__main__":
    main()

"""make bench: speed and memory of raftbox's engines and of raftan's analysis.

1. Both engines on one fixed configuration (params/quick.ini, 2 threads), run alternately
   REPEATS times: wall time to the same simulated time (time to solution), particle-steps per
   second, peak resident memory; medians and the box2d/reference ratio from the same session.
2. raftan analyze on a paper-size trajectory (python -m raftan.bench).
With --default, also a full params/default.ini run (the paper's 190 000 disks; 15 min budget).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"


def timed_run(args: list[str]) -> tuple[float, float]:
    """Runs a command; returns (wall seconds, peak RSS in MiB) of that child alone."""
    start = time.perf_counter()
    process = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    stderr = process.stderr.read().decode()
    process.stderr.close()
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        sys.exit(f"bench: error: {' '.join(args)} failed: {stderr.strip()}")
    return wall, usage.ru_maxrss / 1024.0


def engine_run(ini: Path, engine: str, out: Path, threads: int) -> dict:
    wall, rss = timed_run([str(RAFTBOX), str(ini), "--engine", engine, "-o", str(out), "--force", "--quiet",
                           "--threads", str(threads)])
    with h5py.File(out, "r") as f:
        parameters = f["parameters"].attrs
        n, steps = int(parameters["particle_count"]), int(parameters["step_count"])
        t_end, dt = float(parameters["t_end"]), float(parameters["dt"])
    return {"wall": wall, "rss": rss, "n": n, "steps": steps, "t_end": t_end, "dt": dt,
            "rate": n * steps / wall}


def bench_engines(ini: Path, repeats: int, threads: int, workdir: Path) -> None:
    engines = ["box2d", "reference"]
    results: dict[str, list[dict]] = {e: [] for e in engines}
    for k in range(repeats):
        for engine in engines:
            results[engine].append(engine_run(ini, engine, workdir / f"{engine}.h5", threads))
            r = results[engine][-1]
            print(f"  run {k + 1}/{repeats} {engine:9s} {r['wall']:7.2f} s", file=sys.stderr)
    print(f"\nEngines on {ini.relative_to(ROOT)} ({threads} threads, median of {repeats} alternating runs):")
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


def bench_default(threads: int, workdir: Path) -> None:
    r = engine_run(ROOT / "params" / "default.ini", "box2d", workdir / "default.h5", threads)
    print(f"\ndefault.ini (box2d, {threads} threads): {r['n']} particles, {r['steps']} steps to t = "
          f"{r['t_end']:.0f} tau in {r['wall'] / 60:.1f} min, {r['rate']:.3e} particle-steps/s, "
          f"peak RSS {r['rss']:.0f} MiB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each engine (default 3)")
    parser.add_argument("--threads", type=int, default=2, help="threads per run (default 2)")
    parser.add_argument("--ini", type=Path, default=ROOT / "params" / "quick.ini", help="fixed configuration")
    parser.add_argument("--default", action="store_true", help="also run params/default.ini in full")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        bench_engines(args.ini.resolve(), args.repeats, args.threads, workdir)
        if args.default:
            bench_default(args.threads, workdir)
    print("\nraftan analyze on a paper-size trajectory:", flush=True)
    subprocess.run([sys.executable, "-m", "raftan.bench"], check=True)


if __name__ == "__main__":
    main()

"""make bench-lammps: raftbox against the same model in LAMMPS, side by side in one run.

1. raftbox (box2d, 2 threads, frames uncompressed as LAMMPS's binary dump) on
   params/default.ini at R_sys = 100 d from t_hat to R_s = 0.8 R_sys; its frame 0 is LAMMPS's
   initial state (raftan export --format lammps-data, one atom type per diameter class).
2. LAMMPS (in.raft) on that state to the same end time, dumping at raftbox's frame times, in
   one or more of the set-ups of SETUPS (--setup; by default the fastest found, FASTEST):
   Debian's LAMMPS (2021) or the PyPI wheel (2025), MPI ranks or OpenMP threads, the number of
   diameter classes of the tabulated attraction, the neighbour list, the dish's wall, and the
   drag through fix python/invoke, fix external or fix addforce.
3. Each LAMMPS dump as an H5MD trajectory (dump2h5md.py) and `raftan compare` of it with
   raftbox's by the cross-model tests' tolerances (tests/cross/cross_runs.py): the physics
   check of the set-up; the deepest overlap, and for a set-up without a wall that no disk
   reached it.
Runs alternate in pairs (raftbox, set-up 1, raftbox, set-up 2, ...) --repeats times; the
wall times are medians, and each set-up's ratio is also given as the median of its pairs'.
Without --setup the other set-ups are printed from their last measurement (RECORDED), labelled
so, not rerun; `--setup all` reruns every one.
Debian's LAMMPS (lammps, python3-lammps) is installed with apt-get when missing and root; the
wheel and its MPI (tests/bench/lammps/requirements.txt) by `make bench-lammps`.
"""
from __future__ import annotations

import argparse
import filecmp
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path[:0] = [str(HERE), str(HERE.parent), str(ROOT / "tests" / "cross")]

from bench import RAFTBOX, timed_run  # noqa: E402
from cross_runs import FIT_FROM, compare_files, table  # noqa: E402
from raftan.analysis import Settings  # noqa: E402
from raftan.ensemble import measure_ensemble  # noqa: E402
from dump2h5md import convert, read_dump  # noqa: E402
from inputs import class_diameters, frame_steps, read_data_atoms, write_attraction  # noqa: E402

VENV = ROOT / ".venv"
RAFTAN = VENV / "bin" / "raftan"
RAFTBOX_ARGS = [str(ROOT / "params" / "default.ini"), "--set", "system.radius=100",
                "--set", "run.stop_front_fraction=0.8", "--threads", "2", "--quiet", "--force"]
# LAMMPS writes its frames as an uncompressed binary dump; raftbox is timed writing them
# uncompressed too (run.compress = false), and with --deflated its default deflated frames too.
RAFTBOX_FRAMES = {"raftbox": ["--set", "run.compress=false"], "raftbox_deflate": []}
# liblammps-dev: the unversioned liblammps.so that python3-lammps loads (fix external runs).
PACKAGES = ("lammps", "python3-lammps", "liblammps-dev", "python3-numpy", "openmpi-bin")
# Debian's LAMMPS (29 Sep 2021 - Update 2, bookworm's 20220106 package): Open MPI, PYTHON package.
DEBIAN_LMP = "/usr/bin/lmp"
DEBIAN_PYTHON = "/usr/bin/python3"
# The PyPI wheel (requirements.txt: lammps 2025.7.22, 22 Jul 2025 - Update 4): MPICH from the
# mpich wheel, whose libmpi.so.12 is in the venv's lib; OPENMP and OPT, no PYTHON package.
WHEEL_SITE = Path(sysconfig.get_paths()["platlib"]) / "lammps"
WHEEL_LMP = WHEEL_SITE / "lmp"
WHEEL_MPIRUN = VENV / "bin" / "mpirun"
# The contact time step: a seventeenth of the lightest pair's contact period (m_red = 0.32 at
# k_n = 5000 k/d), as the reference engine's twentieth (csrc/engine_reference.c).
DT = 0.003
# Open MPI's defaults pin each rank to a core and spin while waiting for messages: on a
# machine shared with other work both cost the ranks their turns (measured: a 1 000-step run
# from the t = 100 tau state took 12.3 s with the defaults, 6.3 s with these).
OPENMPI_OPTIONS = ["--allow-run-as-root", "--bind-to", "none", "--mca", "mpi_yield_when_idle", "1"]
LARGEST_OVERLAP = 0.01  # d, issue 19's accuracy
TIMING_ROWS = ("Pair", "Neigh", "Comm", "Output", "Modify", "Other")


@dataclass(frozen=True)
class Setup:
    """One way of running in.raft: which LAMMPS, how parallel, and in.raft's settings."""
    label: str
    lammps: str = "debian"  # debian (2021, Open MPI, PYTHON) or wheel (2025, MPICH, OPENMP)
    ranks: int = 2
    threads: int = 1  # OpenMP threads per rank (package omp, suffix omp; the wheel only)
    classes: int = 40  # diameter classes (atom types) of the tabulated attraction
    skin: float = 0.2  # d
    every: int = 1
    delay: int = 0
    check: str = "yes"
    binsize: float = 0.0  # d; 0: LAMMPS's default
    wall: str = "region"  # region (fix wall/gran/region), rim (the same on the rim's disks only), none
    rim: float = 2.0  # d: wall rim, the width of the rim whose disks the wall acts on
    flow: str = "python"  # python (fix python/invoke), external (fix external), addforce
    attraction: str = "table"  # table (per pair of classes), lepton (pair lepton/sphere, the wheel)
    notes: dict = field(default_factory=dict, compare=False)


BASE = Setup("Debian 2021, 2 ranks, 40 classes, skin 0.2 d, region wall, fix python/invoke (the bench until issue 36)")
# One change at a time from the bench's set-up before issue 36, then the changes that held
# combined. Each set-up is runnable by name (--setup NAME).
SETUPS: dict[str, Setup] = {
    "base": BASE,
    "classes10": replace(BASE, label="base with 10 diameter classes (55 table pairs, not 820)", classes=10),
    "classes20": replace(BASE, label="base with 20 diameter classes", classes=20),
    "skin0.1": replace(BASE, label="base with skin 0.1 d", skin=0.1),
    "skin0.15": replace(BASE, label="base with skin 0.15 d", skin=0.15),
    "skin0.3": replace(BASE, label="base with skin 0.3 d", skin=0.3),
    "skin0.4": replace(BASE, label="base with skin 0.4 d", skin=0.4),
    "nowall": replace(BASE, label="base without the wall", wall="none"),
    "rimwall": replace(BASE, label="base with the wall on the disks within 2 d of it at the start only", wall="rim"),
    "external": replace(BASE, label="base with the drag through fix external (Python module)", flow="external"),
    "addforce": replace(BASE, label="base with the drag through fix addforce, atom-style variables", flow="addforce"),
    "ranks1": replace(BASE, label="base on 1 rank", ranks=1),
    "wheel": replace(BASE, label="the 2025 wheel, 2 ranks, fix external", lammps="wheel", flow="external"),
    "wheel-addforce": replace(BASE, label="the 2025 wheel, 2 ranks, fix addforce", lammps="wheel", flow="addforce"),
    "wheel-omp": replace(BASE, label="the 2025 wheel, 1 rank of 2 OpenMP threads, fix external", lammps="wheel",
                         flow="external", ranks=1, threads=2),
    "wheel-lepton": replace(BASE, label="the 2025 wheel, 2 ranks, fix external, pair lepton/sphere on 1 type",
                            lammps="wheel", flow="external", attraction="lepton", classes=1),
    "fast": replace(BASE, label="Debian 2021, 2 ranks, 10 classes, skin 0.2 d, rim wall, fix python/invoke",
                    classes=10, wall="rim"),
    "fast-skin0.15": replace(BASE, label="fast with skin 0.15 d", classes=10, wall="rim", skin=0.15),
    "fast-skin0.1": replace(BASE, label="fast with skin 0.1 d", classes=10, wall="rim", skin=0.1),
    "wheel-fast": replace(BASE, label="the 2025 wheel, 2 ranks, 10 classes, skin 0.2 d, rim wall, fix external",
                          lammps="wheel", flow="external", classes=10, wall="rim"),
    "fast-1rank": replace(BASE, label="Debian 2021, 1 rank, 10 classes, skin 0.2 d, rim wall, fix python/invoke",
                          classes=10, wall="rim", ranks=1),
    "wheel-fast-omp": replace(BASE, label="the 2025 wheel, 1 rank of 2 OpenMP threads, 10 classes, skin 0.2 d, "
                              "rim wall, fix external", lammps="wheel", flow="external", classes=10, wall="rim",
                              ranks=1, threads=2),
}
# The fastest faithful set-up found (docs/performance.md, "LAMMPS at its best"), on the quiet
# machine: two ranks, skin 0.15 d (faster than 0.2 d in all ten alternating pairs, median 2.4%;
# a tie with 0.1 d, with two thirds of its neighbour builds). Under load one rank was fastest (`fast-1rank`): two ranks wait for each
# other at every step whenever another job takes a core.
FASTEST = "fast-skin0.15"
# Where and how each recorded row was measured, by the key its RECORDED row names.
MEASURED = {
    "loaded": "22 December 2026 10:30-12:52 UTC, AMD EPYC, 2 cores shared with other work (load 3 to 8.5), "
              "raftbox 122df1e: one alternating pair each",
    "quiet": "22 December 2026 13:40-14:46 UTC, AMD EPYC, 2 cores, quiet (load 0.5 to 1.9), raftbox 813c8b9: "
             "five alternating pairs each (base three); fast, fast-skin0.15 and fast-skin0.1 in one batch",
}
# The last side-by-side measurement of each set-up, printed as labelled rows when a run does
# not rerun them: median LAMMPS wall (s), median of the pairs' ratios to raftbox, physics
# check (against raftbox, one seed), and the MEASURED key.
RECORDED: dict[str, tuple[float, float, str, str]] = {
    "base": (51.8, 4.98, "t_sat out of tolerance against raftbox (as since issue 19), the rest within", "quiet"),
    "classes10": (104.4, 5.33, "as base; within against base; deepest overlap 0.0074 d", "loaded"),
    "skin0.3": (51.4, 3.74, "as base; within against base (a quiet moment; 1.03 of base's work)", "loaded"),
    "nowall": (90.8, 8.78, "not faithful: a disk pushed 0.023 d through where the wall is", "loaded"),
    "rimwall": (224.5, 5.36, "the same trajectory as base's, bit for bit", "loaded"),
    "external": (214.4, 11.16, "as base; within against base", "loaded"),
    "ranks1": (157.8, 5.54, "as base; within against base", "loaded"),
    "wheel": (172.5, 4.49, "as base; within against base", "loaded"),
    "wheel-omp": (154.6, 8.13, "as base; within against base", "loaded"),
    "fast": (41.1, 4.56, "as base; no disk through the wall; deepest overlap 0.0074 d", "quiet"),
    "fast-skin0.15": (40.2, 4.10, "within every tolerance on this seed; no disk through the wall; overlap 0.0074 d",
                      "quiet"),
    "fast-skin0.1": (40.3, 4.29, "as base; no disk through the wall; deepest overlap 0.0074 d", "quiet"),
    "fast-1rank": (73.7, 8.13, "as base; no disk through the wall; deepest overlap 0.0074 d", "quiet"),
    "wheel-fast": (40.6, 4.18, "as base; no disk through the wall; deepest overlap 0.0074 d", "quiet"),
    "wheel-fast-omp": (54.7, 5.88, "as base; no disk through the wall; deepest overlap 0.0074 d", "quiet"),
}


def install_debian() -> None:
    missing = [p for p in PACKAGES if subprocess.run(["dpkg-query", "-W", "-f=${Status}", p],
                                                     capture_output=True, text=True).stdout != "install ok installed"]
    if not missing:
        return
    if not shutil.which("apt-get") or subprocess.run(["id", "-u"], capture_output=True, text=True).stdout.strip() != "0":
        sys.exit(f"bench-lammps: error: missing packages: {' '.join(missing)} (sudo apt-get install {' '.join(missing)})")
    print(f"installing {' '.join(missing)}", file=sys.stderr)
    if subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", *missing],
                      stdout=subprocess.DEVNULL).returncode != 0:
        subprocess.run(["apt-get", "update", "-qq"], check=True)
        subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", *missing],
                       stdout=subprocess.DEVNULL, check=True)


def check_wheel() -> None:
    if not WHEEL_LMP.exists() or not WHEEL_MPIRUN.exists():
        sys.exit(f"bench-lammps: error: the lammps and mpich wheels are not installed in {VENV} "
                 f"({VENV}/bin/pip install -r {HERE / 'requirements.txt'}; make bench-lammps does)")


def lammps_inputs(run: Path, work: Path, classes: int, frame: int = 0, steps: int | None = None) -> dict[str, str]:
    """Data file, attraction tables and dump steps from raftbox's trajectory (its frame
    ``frame``, and to its end or for ``steps`` steps), in ``work``; returns in.raft's -var
    values (every one but the set-up's and dump)."""
    work.mkdir(parents=True, exist_ok=True)
    data = work / "initial.data"
    subprocess.run([str(RAFTAN), "export", str(run), "--frames", str(frame), "--format", "lammps-data",
                    "--size-classes", str(classes), "--no-observables", "--force", "-o", str(data)],
                   check=True, stdout=subprocess.DEVNULL)
    with h5py.File(run, "r") as f:
        p = f["parameters"]
        forces, surfactant, reference = (dict(p[s].attrs) for s in ("forces", "surfactant", "reference"))
        phi_init, radius = float(p["system"].attrs["phi_init"]), float(p["system"].attrs["radius"])
        t_end = float(p.attrs["t_end"])
        times = f["particles/trajectory/position/time"][:]
    t_start = float(times[frame])
    if forces["attraction_law"] != b"constant" and forces["attraction_law"] != "constant":
        sys.exit("bench-lammps: error: in.raft has the constant attraction law only")
    types, diameter = read_data_atoms(data)
    write_attraction(work / "attraction.table", work / "attraction.coeffs", class_diameters(types, diameter),
                     float(forces["attraction"]), float(forces["attraction_range"]))
    nsteps = math.ceil((t_end - t_start) / DT - 1e-9) if steps is None else steps
    dumps = frame_steps(times[frame:], t_start, DT) if steps is None else np.array([], dtype=np.int64)
    (work / "frames.steps").write_text("".join(f"{s}\n" for s in [*dumps[dumps <= nsteps], nsteps + 1]))
    return {"data": str(data), "coeffs": str(work / "attraction.coeffs"), "steps": str(work / "frames.steps"),
            "bench": str(HERE), "t_hat": repr(t_start), "step": repr(DT), "nsteps": str(nsteps),
            "rsys": repr(radius), "kn": repr(float(reference["stiffness"])), "gn": repr(float(reference["damping"])),
            # R_s = K (dgamma^2 / (mu rho))^(1/4) t^(3/4) and c = sqrt(phi_RCP mu rho / phi_init) t^(-1/2), mu rho = 1.
            "front_prefactor": repr(float(surfactant["K"]) * math.sqrt(float(surfactant["dgamma"]))),
            "drag_prefactor": repr(math.sqrt(float(surfactant["phi_rcp"]) / phi_init)),
            "k_attraction": repr(float(forces["attraction"])), "range": repr(float(forces["attraction_range"])),
            "reach": repr(float(diameter.max()) + float(forces["attraction_range"]))}


def lammps_command(setup: Setup, variables: dict[str, str], dump: Path) -> list[str]:
    values = {**variables, "dump": str(dump), "flow": setup.flow, "wall": setup.wall, "skin": repr(setup.skin),
              "every": str(setup.every), "delay": str(setup.delay), "check": setup.check,
              "binsize": repr(setup.binsize), "attraction": setup.attraction, "rim": repr(setup.rim)}
    args = ["-log", "none", "-screen", "/dev/stderr", "-nocite", *[a for k, v in values.items() for a in ("-var", k, v)]]
    if setup.threads > 1:
        args += ["-sf", "omp", "-pk", "omp", str(setup.threads)]
    script = str(HERE / "in.raft")
    if setup.lammps == "debian":
        if setup.threads > 1:
            sys.exit("bench-lammps: error: Debian's LAMMPS has no OPENMP package (threads 1)")
        program = [DEBIAN_PYTHON, str(HERE / "run_external.py"), script] if setup.flow == "external" \
            else [DEBIAN_LMP, "-in", script]
        return ["mpirun", *OPENMPI_OPTIONS, "-np", str(setup.ranks), *program, *args]
    if setup.flow == "python":
        sys.exit("bench-lammps: error: the lammps wheel has no PYTHON package (no fix python/invoke)")
    program = [str(VENV / "bin" / "python"), str(HERE / "run_external.py"), script] if setup.flow == "external" \
        else [str(WHEEL_LMP), "-in", script]
    # OMP_WAIT_POLICY passive: threads waiting at a barrier sleep instead of spinning, as Open
    # MPI's mpi_yield_when_idle for the ranks (measured, 1 000 steps from t = 100 tau on the
    # shared machine: 1 rank of 2 threads 16.0 s spinning, 6.5 s passive).
    environment = [f"LD_LIBRARY_PATH={VENV / 'lib'}", f"OMP_NUM_THREADS={setup.threads}", "OMP_WAIT_POLICY=passive"]
    return ["env", *environment, str(WHEEL_MPIRUN), "-np", str(setup.ranks), *program, *args]


def cpu_timed_run(command: list[str]) -> tuple[float, float, str]:
    """Runs a command; returns (wall seconds, CPU seconds of it and its children, stderr)."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    stderr = process.stderr.read().decode()
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    process.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"bench-lammps: error: {' '.join(command)} failed: {stderr.strip()[-3000:]}")
    return wall, usage.ru_utime + usage.ru_stime, stderr


def lammps_run(setup: Setup, variables: dict[str, str], dump: Path) -> dict:
    wall, cpu, log = cpu_timed_run(lammps_command(setup, variables, dump))
    dump.with_suffix(".log").write_text(log)
    version = re.search(r"LAMMPS \((.*)\)", log)
    loop = re.search(r"Loop time of ([0-9.e+]+) on", log)
    timing = {}
    for name in TIMING_ROWS:
        row = re.search(rf"^{name}\s*\|\s*(?:[0-9.e+-]+)?\s*\|\s*([0-9.e+-]+)", log, re.MULTILINE)
        timing[name] = float(row.group(1)) if row else math.nan
    builds = re.search(r"Neighbor list builds = (\d+)", log)
    # The share of the loop each rank had a core (LAMMPS's "% CPU use"): loop x share is the
    # loop's CPU time per rank, which another job's load on the machine inflates far less.
    share = re.search(r"([0-9.]+)% CPU use", log)
    return {"wall": wall, "cpu": cpu, "version": version.group(1) if version else "?",
            "loop": float(loop.group(1)) if loop else math.nan, "steps": int(variables["nsteps"]),
            "timing": timing, "builds": int(builds.group(1)) if builds else -1,
            "loop_cpu": (float(loop.group(1)) * float(share.group(1)) / 100.0) if loop and share else math.nan}


def agreement(a: Path, b: Path) -> tuple[str, list[str]]:
    """tests/cross's comparison of trajectories A and B (one seed each): its table with
    raftan's notes on what it could not measure, and the quantities out of tolerance."""
    settings = Settings(fit_from=FIT_FROM)
    rows, message = compare_files(a, b, measure_ensemble([a], settings), measure_ensemble([b], settings), 1)
    return table(rows) + (f"\n{message}" if message else ""), [r["quantity"] for r in rows if r["pass"] is False]


def reached_wall(dump: Path, template: Path) -> float:
    """The largest r + d/2 - R_sys over the dump's frames (d): positive if a disk crossed
    where the wall would be."""
    with h5py.File(template, "r") as f:
        radius = float(f["parameters/system"].attrs["radius"])
        half = 0.5 * f["particles/trajectory/diameter"][:]
    return max(float(np.max(np.hypot(rows[:, 0], rows[:, 1]) + half)) for _, rows in read_dump(dump)) - radius


def parse_setups(text: str | None) -> list[str]:
    if text is None:
        return [FASTEST]
    names = list(SETUPS) if text == "all" else text.split(",")
    unknown = [n for n in names if n not in SETUPS]
    if unknown:
        sys.exit(f"bench-lammps: error: unknown set-up {', '.join(unknown)} (one of: {', '.join(SETUPS)}, all)")
    return names


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5,
                        help="alternating pairs of runs of each set-up, for medians (default 5, as the headline's: "
                             "one pair swings with the host by a third)")
    parser.add_argument("--setup", help=f"LAMMPS set-ups, comma-separated, or all (default {FASTEST}); "
                        + "; ".join(f"{k}: {v.label}" for k, v in SETUPS.items()))
    parser.add_argument("--list", action="store_true", help="list the set-ups and their settings, and exit")
    parser.add_argument("--deflated", action="store_true",
                        help="also time raftbox with its default deflated frames, once per repeat")
    parser.add_argument("--screen", type=int, metavar="STEPS",
                        help="no race: the set-ups alone, STEPS steps each from raftbox's state at --screen-from "
                             "(alternating, medians; no physics check): to try settings quickly")
    parser.add_argument("--screen-from", type=float, default=100.0, metavar="TAU", help="(default 100 tau)")
    parser.add_argument("--no-check", action="store_true",
                        help="time only: no physics check of the set-ups (each takes about a minute)")
    parser.add_argument("--reference", action="store_true",
                        help="also raftbox's reference engine (the same contact model as LAMMPS's, not timed) "
                             "and its agreement with the fastest set-up run")
    parser.add_argument("--ranks", type=int, help="every set-up on this many MPI ranks instead of its own")
    parser.add_argument("--keep", type=Path, help="keep the trajectories, LAMMPS inputs and dumps in this folder")
    args = parser.parse_args()
    if args.list:
        for name, s in SETUPS.items():
            print(f"{name:14s} {s.label}\n{'':14s} {replace(s, label='', notes={})}")
        return
    names = parse_setups(args.setup)
    setups = {n: SETUPS[n] if args.ranks is None else replace(SETUPS[n], ranks=args.ranks) for n in names}
    if any(s.lammps == "debian" for s in setups.values()):
        install_debian()
    if any(s.lammps == "wheel" for s in setups.values()):
        check_wheel()
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench-lammps-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        if args.screen:
            screen(args, setups, work)
        else:
            race(args, setups, work)
    finally:
        if args.keep is None:
            shutil.rmtree(work)


def screen(args, setups: dict[str, Setup], work: Path) -> None:
    run = work / "raftbox.h5"
    if not run.exists():
        timed_run([str(RAFTBOX), *RAFTBOX_ARGS, "-o", str(run)])
    with h5py.File(run, "r") as f:
        times = f["particles/trajectory/position/time"][:]
    frame = int(np.argmin(np.abs(times - args.screen_from)))
    inputs = {c: lammps_inputs(run, work / f"screen-{frame}-c{c}", c, frame, args.screen)
              for c in sorted({s.classes for s in setups.values()})}
    results: dict[str, list[dict]] = {n: [] for n in setups}
    for k in range(args.repeats):
        for name, setup in setups.items():
            results[name].append(lammps_run(setup, inputs[setup.classes], work / f"screen-{name}.bin"))
            print(f"  run {k + 1}/{args.repeats} {name:14s} {results[name][-1]['wall']:7.2f} s", file=sys.stderr)
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(f"\nLAMMPS set-ups, {args.screen} steps from t = {times[frame]:.1f} tau (frame {frame}), "
          f"medians of {args.repeats} ({uptime})")
    print(f"{'set-up':14s} {'wall [s]':>9s} {'CPU [s]':>8s} {'loop [s]':>9s} {'loop CPU':>9s} {'/ first':>8s} "
          + " ".join(f"{r:>7s}" for r in TIMING_ROWS) + f" {'builds':>7s}  runs [s]")
    first_cpu = None
    for name, rs in results.items():
        wall = statistics.median(r["wall"] for r in rs)
        loop = statistics.median(r["loop"] for r in rs)
        parts = " ".join(f"{statistics.median(r['timing'][t] for r in rs):7.2f}" for t in TIMING_ROWS)
        cpu = statistics.median(r["cpu"] for r in rs)
        loop_cpu = statistics.median(r["loop_cpu"] for r in rs)
        first_cpu = first_cpu or loop_cpu
        print(f"{name:14s} {wall:9.2f} {cpu:8.2f} {loop:9.2f} {loop_cpu:9.2f} {loop_cpu / first_cpu:8.2f} {parts} {rs[-1]['builds']:7d}  "
              + " ".join(f"{r['wall']:.2f}" for r in rs) + "; loop CPU " + " ".join(f"{r['loop_cpu']:.2f}" for r in rs))


def race(args, setups: dict[str, Setup], work: Path) -> None:
    run = work / "raftbox.h5"
    raftbox_walls: dict[str, list[float]] = {"raftbox": [], "raftbox_deflate": []}
    walls: dict[str, list[float]] = {n: [] for n in setups}
    ratios: dict[str, list[float]] = {n: [] for n in setups}
    lammps: dict[str, dict] = {}
    inputs: dict[int, dict[str, str]] = {}

    def raftbox(name: str, k: int) -> float:
        wall = timed_run([str(RAFTBOX), *RAFTBOX_ARGS, *RAFTBOX_FRAMES[name], "-o", str(run)])[0]
        raftbox_walls[name].append(wall)
        print(f"  run {k + 1}/{args.repeats} {name:16s} {wall:7.2f} s", file=sys.stderr)
        return wall

    cpus: dict[str, list[float]] = {n: [] for n in setups}
    for k in range(args.repeats):
        if args.deflated:
            raftbox("raftbox_deflate", k)
        for name, setup in setups.items():
            before = raftbox("raftbox", k)
            if setup.classes not in inputs:
                inputs[setup.classes] = lammps_inputs(run, work / f"c{setup.classes}", setup.classes)
            lammps[name] = lammps_run(setup, inputs[setup.classes], work / f"lammps-{name}.bin")
            walls[name].append(lammps[name]["wall"])
            cpus[name].append(lammps[name]["cpu"])
            ratios[name].append(lammps[name]["wall"] / before)
            print(f"  run {k + 1}/{args.repeats} LAMMPS {name:12s} {walls[name][-1]:7.2f} s "
                  f"({ratios[name][-1]:.2f} times the raftbox run before)", file=sys.stderr)

    with h5py.File(run, "r") as f:
        particles, steps = int(f["parameters"].attrs["particle_count"]), int(f["parameters"].attrs["step_count"])
        rb_overlap = float(f["observables/max_overlap/value"][:].max())
    checks: dict[str, dict] = {}
    for name, setup in setups.items():
        if args.no_check:
            checks[name] = {"overlap": math.nan, "table": "(not checked: --no-check)", "failing": [],
                            "wall_reach": None, "unchecked": True}
            continue
        dump = work / f"lammps-{name}.bin"
        converted = work / f"lammps-{name}.h5"
        overlap = convert(dump, run, converted, dt=DT, ranks=setup.ranks,
                          engine_version=f"LAMMPS {lammps[name]['version']}")
        text, failing = agreement(run, converted)
        checks[name] = {"overlap": overlap, "table": text, "failing": failing,
                        "wall_reach": reached_wall(dump, run) if setup.wall != "region" else None}
    # The sharper check of a change: the set-up against the bench's LAMMPS set-up before it.
    if "base" in setups and not args.no_check:
        for name in setups:
            if name != "base":
                checks[name]["identical"] = filecmp.cmp(work / "lammps-base.bin", work / f"lammps-{name}.bin",
                                                        shallow=False)
                checks[name]["base_table"], checks[name]["base_failing"] = agreement(
                    work / "lammps-base.h5", work / f"lammps-{name}.h5")
    if args.reference:
        reference = work / "reference.h5"
        subprocess.run([str(RAFTBOX), *RAFTBOX_ARGS, "--engine", "reference", "-o", str(reference)], check=True)
        fastest_run = min(setups, key=lambda n: statistics.median(walls[n]))
        reference_tables = [agreement(reference, work / f"lammps-{fastest_run}.h5")[0], agreement(run, reference)[0]]

    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    rb = statistics.median(raftbox_walls["raftbox"])
    print(f"\nraftbox against LAMMPS: R_sys = 100 d, phi_init 0.3, seed 1, {particles} disks, t_hat to R_s = 80 d "
          f"(medians of {args.repeats} alternating pairs; {uptime})")
    print(f"{'program':16s} {'steps':>7s} {'wall [s]':>9s} {'/ raftbox':>10s} {'pairs':>6s} {'overlap [d]':>12s}  "
          f"physics check; runs [s]")
    print(f"{'raftbox':16s} {steps:7d} {rb:9.2f} {1:10.2f} {'':>6s} {rb_overlap:12.4f}  box2d, 2 threads, uncompressed; "
          + " ".join(f"{w:.2f}" for w in raftbox_walls["raftbox"]))
    if raftbox_walls["raftbox_deflate"]:
        d = statistics.median(raftbox_walls["raftbox_deflate"])
        print(f"{'raftbox deflate':16s} {steps:7d} {d:9.2f} {d / rb:10.2f} {'':>6s} {rb_overlap:12.4f}  "
              "deflated frames (its default); " + " ".join(f"{w:.2f}" for w in raftbox_walls["raftbox_deflate"]))
    for name, setup in setups.items():
        wall, c = statistics.median(walls[name]), checks[name]
        verdict = verdict_text(c)
        print(f"{name:16s} {lammps[name]['steps']:7d} {wall:9.2f} {wall / rb:10.2f} {statistics.median(ratios[name]):6.2f} "
              f"{c['overlap']:12.4f}  {verdict}; " + " ".join(f"{w:.2f}" for w in walls[name]))
    for name, setup in setups.items():
        t = lammps[name]["timing"]
        print(f"  {name}: {setup.label}; LAMMPS {lammps[name]['version']}; CPU {statistics.median(cpus[name]):.1f} s "
              f"(median); last run's loop {lammps[name]['loop']:.1f} s = "
              + ", ".join(f"{r} {t[r]:.1f}" for r in TIMING_ROWS) + f" s; {lammps[name]['builds']} neighbour builds")
    for key, where in MEASURED.items():
        others = [n for n, row in RECORDED.items() if n not in setups and row[3] == key]
        if others:
            print(f"\nOther set-ups, not rerun: their last measurement ({where}):")
        for name in others:
            wall, ratio, verdict, _ = RECORDED[name]
            print(f"  {name:14s} {wall:7.1f} s {ratio:6.2f} times raftbox  {verdict}  ({SETUPS[name].label})")
    fastest = min(setups, key=lambda n: statistics.median(walls[n]))
    print(f"\nraftbox is {statistics.median(walls[fastest]) / rb:.2f} times faster than LAMMPS set up as "
          f"{fastest} ({setups[fastest].label}), both writing uncompressed frames "
          f"(median of the pairs' ratios {statistics.median(ratios[fastest]):.2f})")
    print("\nAgreement with tests/cross's comparison and tolerances, one seed (the _ens rows are judged on "
          "four seeds there):")
    for name in setups:
        print(f"A = raftbox box2d, B = LAMMPS {name}\n{checks[name]['table']}\n")
        if "base_table" in checks[name]:
            print(f"A = LAMMPS base, B = LAMMPS {name}\n{checks[name]['base_table']}\n")
    if args.reference:
        print(f"\nA = raftbox reference, B = LAMMPS {fastest_run}\n{reference_tables[0]}")
        print(f"\nA = raftbox box2d, B = raftbox reference\n{reference_tables[1]}")


def verdict_text(check: dict) -> str:
    if check.get("unchecked"):
        return "not checked"
    parts = ["within the tolerances" if not check["failing"] else "out of tolerance: " + ", ".join(check["failing"])]
    if check["overlap"] > LARGEST_OVERLAP:
        parts.append(f"overlap above {LARGEST_OVERLAP} d")
    if "base_failing" in check:
        parts.append("against base: " + ("within the tolerances" if not check["base_failing"]
                                         else "out of tolerance: " + ", ".join(check["base_failing"])))
    if check.get("identical"):
        parts.append("the same trajectory as base's, bit for bit")
    if check["wall_reach"] is not None:
        parts.append("no disk through the wall" if check["wall_reach"] <= LARGEST_OVERLAP
                     else f"a disk through the wall by {check['wall_reach']:.3f} d")
    return ", ".join(parts)


if __name__ == "__main__":
    main()

"""make bench-lammps: raftbox against the same model in LAMMPS, side by side in one run.

1. raftbox (box2d, 2 threads) on params/default.ini at R_sys = 100 d from t_hat to
   R_s = 0.8 R_sys; its frame 0 is LAMMPS's initial state (raftan export --format lammps-data,
   one atom type per diameter class).
   raftbox is run twice each time, writing its frames uncompressed (run.compress = false, as
   LAMMPS's binary dump) and deflated (its default).
2. LAMMPS (in.raft, 2 MPI ranks) on that state to the same end time, dumping at raftbox's
   frame times; the drag and flow through fix python/invoke (the fastest set-up measured),
   and with --addforce also through fix addforce and atom-style variables.
3. The LAMMPS dump as an H5MD trajectory (dump2h5md.py) and `raftan compare` of the two with
   the cross-model tests' tolerances (tests/cross/cross_runs.py); the deepest overlap.
Runs alternate (raftbox, LAMMPS, ...) --repeats times; the wall times are medians.
LAMMPS (Debian's lammps, python3-lammps) is installed with apt-get when missing and root.
"""
from __future__ import annotations

import argparse
import math
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path[:0] = [str(HERE), str(HERE.parent), str(ROOT / "tests" / "cross")]

from bench import RAFTBOX, timed_run  # noqa: E402
from cross_runs import FIT_FROM, compare_files, table  # noqa: E402
from raftan.analysis import Settings  # noqa: E402
from raftan.ensemble import measure_ensemble  # noqa: E402
from dump2h5md import convert  # noqa: E402
from inputs import class_diameters, frame_steps, read_data_atoms, write_attraction  # noqa: E402

RAFTAN = ROOT / ".venv" / "bin" / "raftan"
RAFTBOX_ARGS = [str(ROOT / "params" / "default.ini"), "--set", "system.radius=100",
                "--set", "run.stop_front_fraction=0.8", "--threads", "2", "--quiet", "--force"]
# LAMMPS writes its frames as an uncompressed binary dump; raftbox is timed writing them
# uncompressed too (run.compress = false), and with its default deflated frames beside it.
RAFTBOX_FRAMES = {"raftbox": ["--set", "run.compress=false"], "raftbox_deflate": []}
PACKAGES = ("lammps", "python3-lammps", "python3-numpy", "openmpi-bin")
LMP = "/usr/bin/lmp"
# The contact time step: a seventeenth of the lightest pair's contact period (m_red = 0.32 at
# k_n = 5000 k/d), as the reference engine's twentieth (csrc/engine_reference.c).
DT = 0.003
CLASSES = 40
SKIN = 0.2
RANKS = 2
# Open MPI's defaults pin each rank to a core and spin while waiting for messages: on a
# machine shared with other work both cost the ranks their turns (measured: a 1 000-step run
# from the t = 100 tau state took 12.3 s with the defaults, 6.3 s with these).
MPI_OPTIONS = ["--bind-to", "none", "--mca", "mpi_yield_when_idle", "1"]
LARGEST_OVERLAP = 0.01  # d, issue 19's accuracy


def install() -> None:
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


def lammps_inputs(run: Path, work: Path) -> dict[str, str]:
    """Data file, attraction tables and dump steps from raftbox's trajectory; returns in.raft's
    -var values (every one but setup and dump)."""
    data = work / "initial.data"
    subprocess.run([str(RAFTAN), "export", str(run), "--frames", "0", "--format", "lammps-data",
                    "--size-classes", str(CLASSES), "--no-observables", "--force", "-o", str(data)],
                   check=True, stdout=subprocess.DEVNULL)
    with h5py.File(run, "r") as f:
        p = f["parameters"]
        forces, surfactant, reference = (dict(p[s].attrs) for s in ("forces", "surfactant", "reference"))
        phi_init, radius = float(p["system"].attrs["phi_init"]), float(p["system"].attrs["radius"])
        t_start, t_end = float(p.attrs["t_start"]), float(p.attrs["t_end"])
        times = f["particles/trajectory/position/time"][:]
    if forces["attraction_law"] != b"constant" and forces["attraction_law"] != "constant":
        sys.exit("bench-lammps: error: in.raft has the constant attraction law only")
    types, diameter = read_data_atoms(data)
    write_attraction(work / "attraction.table", work / "attraction.coeffs", class_diameters(types, diameter),
                     float(forces["attraction"]), float(forces["attraction_range"]))
    nsteps = math.ceil((t_end - t_start) / DT - 1e-9)
    steps = frame_steps(times, t_start, DT)
    (work / "frames.steps").write_text("".join(f"{s}\n" for s in [*steps, nsteps + 1]))
    return {"data": str(data), "coeffs": str(work / "attraction.coeffs"), "steps": str(work / "frames.steps"),
            "bench": str(HERE), "t_hat": repr(t_start), "step": repr(DT), "nsteps": str(nsteps),
            "rsys": repr(radius), "kn": repr(float(reference["stiffness"])), "gn": repr(float(reference["damping"])),
            # R_s = K (dgamma^2 / (mu rho))^(1/4) t^(3/4) and c = sqrt(phi_RCP mu rho / phi_init) t^(-1/2), mu rho = 1.
            "front_prefactor": repr(float(surfactant["K"]) * math.sqrt(float(surfactant["dgamma"]))),
            "drag_prefactor": repr(math.sqrt(float(surfactant["phi_rcp"]) / phi_init)), "skin": repr(SKIN)}


def lammps_run(variables: dict[str, str], setup: str, dump: Path, ranks: int) -> dict:
    values = {**variables, "setup": setup, "dump": str(dump)}
    command = ["mpirun", "--allow-run-as-root", "-np", str(ranks), *MPI_OPTIONS, LMP, "-in", str(HERE / "in.raft"),
               "-log", "none", "-screen", "/dev/stderr", *[a for k, v in values.items() for a in ("-var", k, v)]]
    wall, _, log = timed_run(command)
    version = re.search(r"LAMMPS \((.*)\)", log)
    loop = re.search(r"Loop time of ([0-9.e+]+) on", log)
    return {"wall": wall, "version": version.group(1) if version else "?",
            "loop": float(loop.group(1)) if loop else math.nan, "steps": int(variables["nsteps"])}


def agreement(a: Path, b: Path) -> str:
    """tests/cross's comparison of trajectories A and B (one seed each): its table and
    raftan's notes on what it could not measure."""
    settings = Settings(fit_from=FIT_FROM)
    rows, message = compare_files(a, b, measure_ensemble([a], settings), measure_ensemble([b], settings), 1)
    return table(rows) + (f"\n{message}" if message else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=1, help="alternating runs of each program (medians)")
    parser.add_argument("--addforce", action="store_true",
                        help="also LAMMPS's usual set-up: the drag from fix addforce and atom-style variables")
    parser.add_argument("--ranks", type=int, default=RANKS, help="LAMMPS's MPI ranks")
    parser.add_argument("--reference", action="store_true",
                        help="also raftbox's reference engine (the same contact model as LAMMPS's, not timed) "
                             "and its agreement with both")
    parser.add_argument("--keep", type=Path, help="keep the trajectories, LAMMPS inputs and dumps in this folder")
    args = parser.parse_args()
    install()
    setups = ["python", "addforce"] if args.addforce else ["python"]
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench-lammps-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        run = work / "raftbox.h5"
        walls: dict[str, list[float]] = {**{r: [] for r in RAFTBOX_FRAMES}, **{s: [] for s in setups}}
        lammps: dict[str, dict] = {}
        variables: dict[str, str] = {}
        for k in range(args.repeats):
            for name, frames in RAFTBOX_FRAMES.items():
                walls[name].append(timed_run([str(RAFTBOX), *RAFTBOX_ARGS, *frames, "-o", str(run)])[0])
                print(f"  run {k + 1}/{args.repeats} {name:16s} {walls[name][-1]:7.2f} s", file=sys.stderr)
            if not variables:
                variables = lammps_inputs(run, work)
            for setup in setups:
                lammps[setup] = lammps_run(variables, setup, work / f"lammps-{setup}.bin", args.ranks)
                walls[setup].append(lammps[setup]["wall"])
                print(f"  run {k + 1}/{args.repeats} LAMMPS {setup:10s} {walls[setup][-1]:7.2f} s", file=sys.stderr)
        with h5py.File(run, "r") as f:
            particles, steps = int(f["parameters"].attrs["particle_count"]), int(f["parameters"].attrs["step_count"])
            rb_overlap = float(f["observables/max_overlap/value"][:].max())
        converted = work / "lammps.h5"
        lammps_overlap = convert(work / "lammps-python.bin", run, converted, dt=DT, ranks=args.ranks,
                                 engine_version=f"LAMMPS {lammps['python']['version']}")
        agreement_table = agreement(run, converted)
        if args.reference:
            reference = work / "reference.h5"
            subprocess.run([str(RAFTBOX), *RAFTBOX_ARGS, "--engine", "reference", "-o", str(reference)], check=True)
            reference_tables = [agreement(reference, converted), agreement(run, reference)]
    finally:
        if args.keep is None:
            shutil.rmtree(work)

    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    median = {name: statistics.median(w) for name, w in walls.items()}
    print(f"\nraftbox against LAMMPS {lammps['python']['version']}: R_sys = 100 d, phi_init 0.3, seed 1, "
          f"{particles} disks, t_hat to R_s = 80 d (median of {args.repeats}; {uptime})")
    names = {"raftbox": "raftbox box2d, 2 threads, uncompressed", "raftbox_deflate": "raftbox, deflated frames (default)",
             "python": f"LAMMPS {args.ranks} ranks, fix python/invoke",
             "addforce": f"LAMMPS {args.ranks} ranks, fix addforce"}
    overlaps = {"raftbox": f"{rb_overlap:.4f}", "raftbox_deflate": f"{rb_overlap:.4f}",
                "python": f"{lammps_overlap:.4f}", "addforce": ""}
    print(f"{'program':40s} {'steps':>7s} {'wall [s]':>9s} {'/ raftbox':>10s} {'deepest overlap [d]':>20s}  runs [s]")
    for name, wall in median.items():
        count = steps if name in RAFTBOX_FRAMES else lammps[name]["steps"]
        print(f"{names[name]:40s} {count:7d} {wall:9.2f} {wall / median['raftbox']:10.2f} {overlaps[name]:>20s}  "
              + " ".join(f"{w:.2f}" for w in walls[name]))
    fastest = min(setups, key=median.get)
    print(f"\nraftbox is {median[fastest] / median['raftbox']:.2f} times faster than LAMMPS's fastest set-up "
          f"({names[fastest]}), both writing uncompressed frames; {median[fastest] / median['raftbox_deflate']:.2f} "
          f"times with raftbox's default deflated frames")
    print("\nAgreement with tests/cross's comparison and tolerances, one seed (the _ens rows are judged on "
          "four seeds there):")
    print(f"A = raftbox box2d, B = LAMMPS (fix python/invoke)\n{agreement_table}")
    if args.reference:
        print(f"\nA = raftbox reference, B = LAMMPS (fix python/invoke)\n{reference_tables[0]}")
        print(f"\nA = raftbox box2d, B = raftbox reference\n{reference_tables[1]}")
    if lammps_overlap > LARGEST_OVERLAP:
        print(f"LAMMPS's deepest overlap {lammps_overlap:.4f} d exceeds {LARGEST_OVERLAP} d")


if __name__ == "__main__":
    main()

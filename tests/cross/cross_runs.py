"""Runs, comparisons and tolerances of the cross-model tests; each trajectory is simulated once.

A run is named by its engine (box2d, reference) and its variant: ``base`` is params/quick.ini
as it is, ``phi04`` a raft at phi_init = 0.4 (R_sys = 100 d), ``harmonic`` a raft of R_sys = 60 d
with the harmonic attraction law, ``half_dt`` the base run with half the
engine's default time step (read back from the base run's file), and ``half_mass`` the base
run with system.mass = 0.5 (the reference engine then picks its own default dt for the lighter
contacts, smaller by sqrt(2)).

A run is also named by its seed (system.seed, 1 by default: quick.ini's). The saturation time,
N and the crack angle are judged on ensembles (raftan.ensemble): the same configuration with
the seeds ENSEMBLES gives it, compared by ensemble statistics with standard errors.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import h5py
from raftan.analysis import Settings
from raftan.ensemble import EnsembleResult, EnsembleTolerances, compare_ensembles, measure_ensemble

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
RAFTAN = ROOT / ".venv" / "bin" / "raftan"
QUICK = ROOT / "params" / "quick.ini"

VARIANTS = {
    "base": [],
    # At R_sys = 80 d the phi_init = 0.4 band still creeps (+0.03 in peak phi over the last
    # decade of t) when the run ends, in both engines, so t* is not measured; at 100 d it jams.
    "phi04": ["--set", "system.phi_init=0.4", "--set", "system.radius=100"],
    "half_mass": ["--set", "system.mass=0.5"],
    # The harmonic attraction law (forces.attraction_law): the engines share the force, so they
    # must agree with it as with the constant one. R_sys = 60 d keeps the pair of runs at about
    # 77 s of CPU on the loaded 2-core machine (box2d 6 s, reference 72 s) and still cracks;
    # measured there: phi_final 0.032, R_L 0.017, R_T 0.013, t_sat 8.5%, phi_late 0.0002,
    # alpha 0.4 deg apart, N 7 against 5 (one seed: an XFAIL, as for the reference's half-dt run).
    "harmonic": ["--set", "forces.attraction_law=harmonic", "--set", "system.radius=60"],
    # Resting clusters ahead of the front out of Box2D (box2d.disable_resting): a saving of
    # memory and bookkeeping that must not change the physics (box2d only).
    "disable_resting": ["--set", "box2d.disable_resting=true"],
}

# The tolerances of issue 4. N is relative (20% of the mean of the two counts); the others go
# to raftan compare as its --tol-* options.
TOLERANCES = {
    "phi_final": 0.05,  # mean |phi_A - phi_B| of the final profiles over the band
    "R_L": 0.03,  # largest relative difference after the transient
    "R_T": 0.03,
    "phi_star": 0.03,  # absolute
    "t_star": 0.10,  # relative
    "N": 0.20,  # relative
    "alpha_mean": 4.0,  # degrees, absolute
}
# "After the transient" is t >= t* (raftan's --fit-from 1): the band is established once it has
# jammed (docs/model.md). From raftan's default 0.4 t* on, the half-mass runs still lead by up to 3.3%
# in R_L at t = 15 tau, in both engines alike: inertia, m / (c t) = 0.15 there, fading as t^(-1/2).
FIT_FROM = 1.0
COMPARE_OPTIONS = [
    "--fit-from", str(FIT_FROM),
    "--tol-phi", str(TOLERANCES["phi_final"]),
    "--tol-front", str(TOLERANCES["R_L"]),
    "--tol-phi-star", str(TOLERANCES["phi_star"]),
    "--tol-t-star", str(TOLERANCES["t_star"]),
    "--tol-alpha", str(TOLERANCES["alpha_mean"]),
    "--tol-n", "1e9",  # N is judged relatively, on the ensembles, in compare()
]
# Seeds of each ensemble, by (engine, variant); absent: seed 1 alone. Four seeds make the
# standard error of t_sat about 4% and of N about 7% (measured, docs/validation.md). The
# phi_init = 0.4 raft is the second configuration of issue 4, so it gets four seeds too; the
# reference engine's half-dt and half-mass runs (1.4 to 3 times a quick.ini reference run)
# stay at one seed to keep CI within its budget.
ENSEMBLE_SEEDS = (1, 2, 3, 4)
ENSEMBLES = {("box2d", "base"): ENSEMBLE_SEEDS, ("reference", "base"): ENSEMBLE_SEEDS,
             ("box2d", "half_dt"): ENSEMBLE_SEEDS, ("box2d", "half_mass"): ENSEMBLE_SEEDS,
             ("box2d", "phi04"): ENSEMBLE_SEEDS, ("reference", "phi04"): ENSEMBLE_SEEDS,
             ("box2d", "disable_resting"): ENSEMBLE_SEEDS}
BETA = 0.75  # R_L ~ t^beta
BETA_TOLERANCE = 0.05


class Runs:
    """Simulates every trajectory once and remembers them and their analyses for the session.

    Runs go to a pool of two workers, each a one-thread raftbox process, so both cores stay busy
    (a seed gives the same trajectory for any thread count): ``start`` queues the runs of the
    selected tests in their order, so that the tests' analyses overlap the later runs."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.analyses: dict[Path, dict] = {}
        self.ensembles: dict[tuple[str, str, tuple[int, ...]], EnsembleResult] = {}
        self._pool = ThreadPoolExecutor(max_workers=2)
        self._lock = threading.Lock()
        self._runs: dict[tuple[str, str, int], Future] = {}

    def start(self, needs: list[tuple[str, str, bool]]) -> None:
        """Queues the runs ``needs`` lists, each (engine, variant, ensemble): every seed of the
        configuration when ``ensemble``, else seed 1."""
        for engine, variant, ensemble in needs:
            for seed in self.seeds(engine, variant) if ensemble else (1,):
                self._submit(engine, variant, seed)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def seeds(self, engine: str, variant: str) -> tuple[int, ...]:
        return ENSEMBLES.get((engine, variant), (1,))

    def ensemble(self, engine: str, variant: str, seeds: tuple[int, ...]) -> EnsembleResult:
        """raftan.ensemble's statistics over the configuration's runs with ``seeds``."""
        key = (engine, variant, seeds)
        if key not in self.ensembles:
            paths = [self.path(engine, variant, s) for s in seeds]
            self.ensembles[key] = measure_ensemble(paths, Settings(fit_from=FIT_FROM))
        return self.ensembles[key]

    def path(self, engine: str, variant: str, seed: int = 1) -> Path:
        """The run's trajectory, once simulated (queued now if ``start`` did not)."""
        return self._submit(engine, variant, seed).result()

    def _submit(self, engine: str, variant: str, seed: int) -> Future:
        key = (engine, variant, seed)
        if variant == "half_dt":
            # It reads the base run's dt: queued ahead of it, the base run is running or done
            # before a worker waits on it.
            self._submit(engine, "base", 1)
        with self._lock:
            if key not in self._runs:
                self._runs[key] = self._pool.submit(self._simulate, engine, variant, seed)
            return self._runs[key]

    def _simulate(self, engine: str, variant: str, seed: int) -> Path:
        if variant == "half_dt":
            # Halve every bound on the step: the largest step and the front's advance per step.
            # locking=False as raftan.io opens it: the tests may hold the file open through
            # raftan meanwhile, and HDF5 refuses a second open with other locking flags.
            with h5py.File(self.path(engine, "base"), "r", locking=False) as f:
                dt = float(f["parameters"].attrs["dt"])
                front_step = float(f["parameters/run"].attrs["front_step"])
            extra = ["--set", f"run.dt={dt / 2!r}", "--set", f"run.front_step={front_step / 2!r}"]
        else:
            extra = VARIANTS[variant]
        output = self.directory / f"{engine}_{variant}_seed{seed}.h5"
        command = [str(RAFTBOX), str(QUICK), "-o", str(output), "--engine", engine,
                   "--threads", "1", "--quiet", "--set", f"system.seed={seed}", *extra]
        result = subprocess.run(command, capture_output=True, text=True)
        assert result.returncode == 0, f"{' '.join(command)}: {result.stderr.strip()}"
        return output

    def analysis(self, engine: str, variant: str) -> dict:
        """raftan analyze's JSON document for the run."""
        path = self.path(engine, variant)
        if path not in self.analyses:
            result = subprocess.run([str(RAFTAN), "analyze", "-q", "--json", "-", str(path)],
                                    capture_output=True, text=True)
            document = json.loads(result.stdout) if result.stdout.strip() else {}
            # A run without jamming (status not_jammed) is a result too: exit 0.
            assert result.returncode == 0, f"raftan analyze {path}: {result.stderr.strip()}"
            self.analyses[path] = document
        return self.analyses[path]


# raftan.ensemble's rows, renamed beside raftan compare's one-seed N and alpha_mean.
ENSEMBLE_NAMES = {"t_sat": "t_sat_ens", "phi_late": "phi_late_ens", "N": "N_ens", "alpha": "alpha_ens"}
ENSEMBLE_TOLERANCES = EnsembleTolerances(t_sat=TOLERANCES["t_star"], phi_late=TOLERANCES["phi_star"],
                                         n=TOLERANCES["N"], alpha=TOLERANCES["alpha_mean"])
# Judged on the ensembles; raftan compare's one-seed values of these are shown only. So is a
# seed-1 phi* that raftan's hinge could not measure (no plateau in that run's noisy peak
# series): the ensemble's phi_late, the mean late peak, judges phi* for every comparison.
SHOWN_ONLY = ("t_star", "t_sat", "N", "alpha_mean")


def compare(runs: Runs, a: tuple[str, str], b: tuple[str, str]) -> tuple[list[dict], str]:
    """Rows comparing configuration A with B, each (engine, variant), and raftan's message
    when it could not measure everything on the seed-1 runs (no jamming found).

    The seed-1 runs go through raftan compare: the profiles, fronts and phi* are judged there
    (``pass``), its t*, N and final-frame alpha_mean are shown (``pass`` None), and so is phi*
    when one side has no plateau. Then the
    ensembles' t_sat, phi_late, N and alpha over the seeds both sides have in ENSEMBLES
    (seed 1 alone when one side has none; raftan.ensemble.compare_ensembles) are judged by
    the issue's tolerances: t_sat and N relatively, on |A - B| / ((A + B) / 2). Ensemble rows carry ``se_a``, ``se_b`` (standard
    errors) and ``members`` (the number of seeds)."""
    seeds = tuple(s for s in runs.seeds(*a) if s in runs.seeds(*b))
    return compare_files(runs.path(*a), runs.path(*b), runs.ensemble(*a, seeds), runs.ensemble(*b, seeds),
                         len(seeds))


def compare_files(path_a: Path, path_b: Path, ensemble_a: EnsembleResult, ensemble_b: EnsembleResult,
                  members: int) -> tuple[list[dict], str]:
    """compare()'s rows and message for the seed-1 trajectories ``path_a`` and ``path_b`` and
    the ensembles (of ``members`` seeds each) they belong to."""
    command = [str(RAFTAN), "compare", "-q", "--json", "-", *COMPARE_OPTIONS, str(path_a), str(path_b)]
    result = subprocess.run(command, capture_output=True, text=True)
    # 0: within tolerance, 1: a difference exceeds it; a run without jamming is compared on
    # what it has, with a `raftan: note:` line saying what was not measured.
    assert result.returncode in (0, 1) and result.stdout.strip(), (
        f"raftan compare {path_a.name} {path_b.name}: {result.stderr.strip()}")
    message = " | ".join(line for line in result.stderr.splitlines()
                         if line.startswith("raftan: note:"))
    rows = [row for row in json.loads(result.stdout)["rows"]]
    for row in rows:
        unmeasured_phi_star = row["quantity"] == "phi_star" and (row["a"] is None or row["b"] is None)
        if row["quantity"] in SHOWN_ONLY or unmeasured_phi_star:
            row["pass"], row["tolerance"] = None, None
        else:
            row["pass"] = row["ok"] is True
    for row in compare_ensembles(ensemble_a, ensemble_b, ENSEMBLE_TOLERANCES):
        row["quantity"] = ENSEMBLE_NAMES[row["quantity"]]
        row["members"] = members
        row["pass"] = row["ok"] is True
        rows.append(row)
    return rows, message


def table(rows: list[dict]) -> str:
    def number(x):
        return "-" if x is None else f"{x:.4g}"

    def value(row, side):
        se = row.get(f"se_{side}")
        return number(row[side]) + ("" if se is None else f" +- {se:.2g}")

    lines = [f"{'quantity':<12} {'A':>16} {'B':>16} {'difference':>10} {'tolerance':>9}  seeds"]
    for row in rows:
        verdict = "  (shown)" if row["pass"] is None else "" if row["pass"] else "  FAILS"
        lines.append(f"{row['quantity']:<12} {value(row, 'a'):>16} {value(row, 'b'):>16} "
                     f"{number(row['difference']):>10} {number(row['tolerance']):>9}  "
                     f"{row.get('members', 1)}{verdict}")
    return "\n".join(lines)


def report(title: str, rows: list[dict]) -> None:
    """The figures go to the terminal whether the test passes or not (pytest -s, or -rA)."""
    sys.stdout.write(f"\n{title}\n{table(rows)}\n")

"""Runs, comparisons and tolerances of the cross-model tests; each trajectory is simulated once.

A run is named by its engine (box2d, reference) and its variant: ``base`` is params/quick.ini
as it is, ``phi04`` a raft at phi_init = 0.4 (R_sys = 100 d), ``half_dt`` the base run with half the
engine's default time step (read back from the base run's file), and ``half_mass`` the base
run with system.mass = 0.5 (the reference engine then picks its own default dt for the lighter
contacts, smaller by sqrt(2)).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
from raftan.analysis import Analysis, Settings
from raftan.io import open_trajectory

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
# jammed (MODEL.md). From raftan's default 0.4 t* on, the half-mass runs still lead by up to 3.3%
# in R_L at t = 15 tau, in both engines alike: inertia, m / (c t) = 0.15 there, fading as t^(-1/2).
FIT_FROM = 1.0
COMPARE_OPTIONS = [
    "--fit-from", str(FIT_FROM),
    "--tol-phi", str(TOLERANCES["phi_final"]),
    "--tol-front", str(TOLERANCES["R_L"]),
    "--tol-phi-star", str(TOLERANCES["phi_star"]),
    "--tol-t-star", str(TOLERANCES["t_star"]),
    "--tol-alpha", str(TOLERANCES["alpha_mean"]),
    "--tol-n", "1e9",  # N is judged relatively, in compare()
]
BETA = 0.75  # R_L ~ t^beta
BETA_TOLERANCE = 0.05


class Runs:
    """Simulates on demand and remembers every trajectory and analysis of the session."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.paths: dict[tuple[str, str], Path] = {}
        self.analyses: dict[Path, dict] = {}
        self.alphas: dict[Path, float | None] = {}

    def path(self, engine: str, variant: str) -> Path:
        key = (engine, variant)
        if key not in self.paths:
            if variant == "half_dt":
                # Halve every bound on the step: the largest step and the front's advance per step.
                with h5py.File(self.path(engine, "base"), "r") as f:
                    dt = float(f["parameters"].attrs["dt"])
                    front_step = float(f["parameters/run"].attrs["front_step"])
                extra = ["--set", f"run.dt={dt / 2!r}", "--set", f"run.front_step={front_step / 2!r}"]
            else:
                extra = VARIANTS[variant]
            output = self.directory / f"{engine}_{variant}.h5"
            command = [str(RAFTBOX), str(QUICK), "-o", str(output), "--engine", engine,
                       "--threads", "2", "--quiet", *extra]
            result = subprocess.run(command, capture_output=True, text=True)
            assert result.returncode == 0, f"{' '.join(command)}: {result.stderr.strip()}"
            self.paths[key] = output
        return self.paths[key]

    def analysis(self, engine: str, variant: str) -> dict:
        """raftan analyze's JSON document for the run."""
        path = self.path(engine, variant)
        if path not in self.analyses:
            result = subprocess.run([str(RAFTAN), "analyze", "-q", "--json", "-", str(path)],
                                    capture_output=True, text=True)
            document = json.loads(result.stdout) if result.stdout.strip() else {}
            # Exit 2 with status not_jammed: raftan still measured the profiles and the fronts.
            measured = result.returncode == 0 or (result.returncode == 2 and document.get("status") == "not_jammed")
            assert measured, f"raftan analyze {path}: {result.stderr.strip()}"
            self.analyses[path] = document
        return self.analyses[path]

    def pooled_alpha(self, path: Path) -> float | None:
        """The mean crack-face angle over every frame from t* on (degrees).

        The cracks of quick.ini give 10 to 25 faces a frame with a spread of about 20 degrees,
        so one frame's mean (raftan compare's alpha_mean, taken on the last frame) scatters by
        about 4 degrees from frame to frame of the same run. The cracks grow self-similarly,
        so the mean over the frames after jamming measures the same angle with less noise."""
        if path not in self.alphas:
            with open_trajectory(str(path)) as trajectory:
                results = Analysis(Settings(fit_from=FIT_FROM)).compute(trajectory)
            # No jamming found: raftan counts no cracks, and compare reports why.
            faces = [c.alphas for c in results.crack_results if c.alphas.size]
            self.alphas[path] = float(np.concatenate(faces).mean()) if faces else None
        return self.alphas[path]


def compare(runs: Runs, a: Path, b: Path) -> tuple[list[dict], str]:
    """raftan compare's rows for A and B, judged by the issue's tolerances, and raftan's message
    when it could not measure everything (no jamming found in a run: t*, phi*, N, alpha missing).

    Each row gets ``pass`` (None: shown, not judged; False also when a value is missing). N is
    judged relatively. The final frame's alpha_mean is shown; the judged angle is alpha_pooled,
    the mean over the frames from t* on (Runs.pooled_alpha)."""
    command = [str(RAFTAN), "compare", "-q", "--json", "-", *COMPARE_OPTIONS, str(a), str(b)]
    result = subprocess.run(command, capture_output=True, text=True)
    # 0: within tolerance, 1: a difference exceeds it, 2: bad input or a run without jamming;
    # raftan writes the rows first in every case.
    assert result.returncode in (0, 1, 2) and result.stdout.strip(), (
        f"raftan compare {a.name} {b.name}: {result.stderr.strip()}")
    message = result.stderr.strip() if result.returncode == 2 else ""
    rows = json.loads(result.stdout)["rows"]
    for row in rows:
        if row["quantity"] == "N":
            a_n, b_n = row["a"], row["b"]
            if a_n is None or b_n is None or a_n + b_n == 0:
                row["difference"], row["pass"] = None, False
            else:
                row["difference"] = abs(a_n - b_n) / (0.5 * (a_n + b_n))
                row["tolerance"] = TOLERANCES["N"]
                row["pass"] = row["difference"] <= TOLERANCES["N"]
        elif row["quantity"] == "alpha_mean":
            row["pass"] = None
        else:
            row["pass"] = row["ok"] is True
    alpha_a, alpha_b = runs.pooled_alpha(a), runs.pooled_alpha(b)
    difference = None if alpha_a is None or alpha_b is None else abs(alpha_a - alpha_b)
    rows.append({"quantity": "alpha_pooled", "a": alpha_a, "b": alpha_b, "difference": difference,
                 "tolerance": TOLERANCES["alpha_mean"],
                 "pass": difference is not None and difference <= TOLERANCES["alpha_mean"]})
    return rows, message


def table(rows: list[dict]) -> str:
    def number(x):
        return "-" if x is None else f"{x:.4g}"

    lines = [f"{'quantity':<12} {'A':>8} {'B':>8} {'difference':>10} {'tolerance':>9}"]
    for row in rows:
        verdict = "  (shown)" if row["pass"] is None else "" if row["pass"] else "  FAILS"
        lines.append(f"{row['quantity']:<12} {number(row['a']):>8} {number(row['b']):>8} "
                     f"{number(row['difference']):>10} {number(row['tolerance']):>9}{verdict}")
    return "\n".join(lines)


def report(title: str, rows: list[dict]) -> None:
    """The figures go to the terminal whether the test passes or not (pytest -s, or -rA)."""
    sys.stdout.write(f"\n{title}\n{table(rows)}\n")

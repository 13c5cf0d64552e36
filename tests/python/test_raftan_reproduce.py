"""raftan reproduce: each claim's verdict on hand-built runs whose answers are known by
construction (a study where some claims hold and others do not), the verdict rules on
their own, the [reproduce] table of a study file, and the tiny study end to end through
the CLI (skipped when ./raftbox has not been built)."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from raftan import __version__
from raftan.build_info import raftan_build
from raftan.reproduce.claims import (FAILS, HOLDS, UNDECIDED, UNMEASURED, VERDICTS, CLAIMS,
                                     Estimate, evaluate, interval_verdict, monotone_decrease)
from raftan.reproduce.document import Report, html_page, markdown
from raftan.reproduce.figures import alpha_figure
from raftan.reproduce.runs import Run, groups_of
from raftan.sweep.report_settings import ReportSettings
from raftan.cli import main
from raftan.sweep.file import REPORT_FIELDS, RaftboxKeys, SweepError, load_sweep

from raftan_fixtures import repo_root

RAFTBOX = os.path.join(repo_root(), "raftbox")
PHI_RCP = 0.84
GRID = ["system.phi_init", "surfactant.dgamma", "system.seed"]
needs_raftbox = pytest.mark.skipif(not os.access(RAFTBOX, os.X_OK),
                                   reason="./raftbox not built (run make)")


def fake_run(phi: float, dgamma: float, seed: int, *, N: float, W_star: float,
             exps: dict[str, float], phi_star: float, n_series: list[int],
             alpha_mean: float, alpha_std: float, depth: float) -> Run:
    """A jammed run as analysis.json describes it, every value given; R* set so that
    N = 2 pi R*/W* exactly."""
    R_star = N * W_star / (2 * math.pi)
    name = f"phi_init={phi:g},seed={seed},dgamma={dgamma:g}"
    row = {"system.phi_init": f"{phi:g}", "surfactant.dgamma": f"{dgamma:g}",
           "system.seed": str(seed), "surfactant.phi_rcp": PHI_RCP, "status": "ok",
           "point": name, "N": N, "R_star": R_star, "W_star": W_star}
    doc = {
        "exponents": {q: {"exponent": e, "stderr": 0.01, "t_min": 10.0, "t_max": 100.0}
                      for q, e in exps.items()},
        "jamming": {"jammed": True, "phi_star": phi_star, "t_star": 20.0, "R_star": R_star,
                    "W_star": W_star},
        "cracks": {"N": N, "N_series": n_series, "times": [20.0 + i for i in range(len(n_series))]},
        "theory": {"N_over_N_strain": N / (2 * math.pi * R_star / W_star)},
        "alpha": {"mean_deg": alpha_mean, "std_deg": alpha_std, "faces_deg": [alpha_mean],
                  "cracks": [{"depth": depth}, {"depth": depth}]},
    }
    return Run(name, Path("/nonexistent") / name, row, doc)


def synthetic_study() -> list[Run]:
    """Two dgamma series over phi_init 0.1 .. 0.6, three seeds. By construction:

    - R_L and R_T exponents 0.75 +- 0.01 (hold), W's 0.60 (does not hold);
    - phi* = 0.72 +- 0.005, far below phi_RCP - 0.03 (does not hold);
    - N = 0.5 * 4 pi phi_RCP / phi_init: monotone, slope -1, C2 = 0.5 (hold); with
      phi* in place of phi_RCP, C2* = 0.5 * 0.84 / 0.72 = 0.58 (holds);
      R* = N W*/(2 pi) (monotone, N = 2 pi R*/W* exactly: hold); W* = 6 d +- 0.05 (holds);
    - dgamma 3: N constant after t*; dgamma 6: half the final cracks born after t*;
    - alpha 34 +- 0.5 deg (holds), spread 15 deg (does not hold);
    - cracks 10 d deep at dgamma 3, 4 d at dgamma 6 (shallower: holds).
    """
    rng = np.random.default_rng(1)
    runs = []
    for dgamma in (3, 6):
        for phi in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6):
            for seed in (1, 2, 3):
                N = 0.5 * 4 * math.pi * PHI_RCP / phi * (1 + 0.02 * rng.standard_normal())
                n0 = max(1, round(N))
                series = [n0] * 5 if dgamma == 3 else [n0, n0, 2 * n0, 2 * n0, 2 * n0]
                runs.append(fake_run(
                    phi, dgamma, seed, N=N, W_star=6.0 + 0.05 * rng.standard_normal(),
                    exps={"R_L": 0.75 + 0.01 * rng.standard_normal(),
                          "R_T": 0.75 + 0.01 * rng.standard_normal(),
                          "W": 0.60 + 0.01 * rng.standard_normal()},
                    phi_star=0.72 + 0.005 * rng.standard_normal(), n_series=series,
                    alpha_mean=34 + 0.5 * rng.standard_normal(),
                    alpha_std=15 + 0.5 * rng.standard_normal(),
                    depth=(10.0 if dgamma == 3 else 4.0) + 0.3 * rng.standard_normal()))
    return runs


EXPECTED = {"exponent_R_L": HOLDS, "exponent_R_T": HOLDS, "exponent_W": FAILS,
            "phi_star": FAILS, "N_monotone": HOLDS, "R_star_monotone": HOLDS,
            "W_star_flat": HOLDS, "N_strain": HOLDS, "N_mass": HOLDS, "N_mass_star": HOLDS,
            "alpha_mean": HOLDS,
            "alpha_spread": FAILS, "depth_dgamma": HOLDS}


def verdicts(runs: list[Run]) -> dict[str, str]:
    return {c.key: c.verdict for c in evaluate(groups_of(runs, GRID), ReportSettings())}


def test_claims_on_a_study_with_known_answers():
    got = verdicts(synthetic_study())
    assert set(got) == set(CLAIMS)
    assert {k: got[k] for k in EXPECTED} == EXPECTED
    # no new cracks holds at dgamma 3 and fails at 6: the claim fails, each group as built.
    claim = next(c for c in evaluate(groups_of(synthetic_study(), GRID))
                 if c.key == "no_new_cracks")
    assert [(c.label, c.verdict) for c in claim.checks] == [("Δγ = 3 k/d", HOLDS),
                                                            ("Δγ = 6 k/d", FAILS)]
    assert len(claim.runs) == 36


def test_report_rows_carry_the_verdicts():
    """report.md and report.html of the known-answer study: a row per claim, in order,
    each with its verdict."""
    claims = evaluate(groups_of(synthetic_study(), GRID))
    expected = {**EXPECTED, "no_new_cracks": FAILS}
    report = Report("t", ["about"], claims, [])
    md = markdown(report, {})
    cells = [re.split(r"(?<!\\)\|", ln)[1:-1] for ln in md.splitlines()
             if ln.startswith("| ") and not ln.startswith("| claim")]
    assert [(c[0].strip(), c[4].strip()) for c in cells] == [
        (c.claim, f"**{expected[c.key]}**") for c in claims]
    page = html_page(report, {})
    for verdict in (HOLDS, FAILS):
        row = f"<tr class=\"{verdict.replace(' ', '-')}\">"
        assert page.count(row) == list(expected.values()).count(verdict)


def test_claims_turn_with_the_physics():
    """The same study with the opposite physics: every verdict of EXPECTED flips."""
    runs = synthetic_study()
    for r in runs:
        e = r.doc["exponents"]
        e["W"]["exponent"], e["R_L"]["exponent"] = e["R_L"]["exponent"], 0.9
        e["R_T"]["exponent"] = 0.6
        r.doc["jamming"]["phi_star"] = 0.84 + (r.doc["jamming"]["phi_star"] - 0.72)
        # N rising with phi_init: R* too (N = 2 pi R*/W*), and the ln N slope is +1.
        r.row["N"] = r.doc["cracks"]["N"] = 30 * r.phi_init
        r.row["R_star"] = r.doc["jamming"]["R_star"] = 30 * r.phi_init * 6 / (2 * math.pi)
        r.row["W_star"] = r.doc["jamming"]["W_star"] = 6 * (1 + 2 * r.phi_init)
        r.doc["theory"]["N_over_N_strain"] = 3.0
        r.doc["alpha"]["mean_deg"] -= 20
        r.doc["alpha"]["std_deg"] -= 9
        for c in r.doc["alpha"]["cracks"]:
            c["depth"] = 14 - c["depth"]
    flipped = {HOLDS: FAILS, FAILS: HOLDS}
    got = verdicts(runs)
    assert {k: got[k] for k in EXPECTED} == {k: flipped[v] for k, v in EXPECTED.items()}


def test_too_few_runs_are_not_measured():
    """One run per dgamma at one phi_init: no claim can be decided."""
    runs = [r for r in synthetic_study() if r.phi_init == 0.3 and r.row["system.seed"] == "1"]
    assert set(verdicts(runs).values()) == {UNMEASURED}


def test_other_crack_count_series():
    """ReportSettings.n_series picks another count series of analysis.json."""
    runs = synthetic_study()
    for r in runs:
        r.doc["cracks"]["N_depth_free"] = [r.doc["cracks"]["N_series"][0]] * 5
    groups = groups_of(runs, GRID)
    by = {c.key: c.verdict for c in evaluate(groups, ReportSettings(n_series="N_depth_free"))}
    assert by["no_new_cracks"] == HOLDS
    assert {c.key: c.verdict for c in evaluate(groups)}["no_new_cracks"] == FAILS


@pytest.mark.parametrize("est, verdict", [
    (Estimate(0.76, 0.01, 4), HOLDS),        # 0.74 .. 0.78 inside [0.70, 0.80]
    (Estimate(0.86, 0.01, 4), FAILS),        # 0.84 .. 0.88 wholly above
    (Estimate(0.79, 0.01, 4), UNDECIDED),    # 0.77 .. 0.81 straddles 0.80
    (Estimate(0.75, None, 1), UNMEASURED),   # one run: no standard error
    (None, UNMEASURED),
])
def test_interval_rule(est, verdict):
    assert interval_verdict(est, 0.70, 0.80, 2)[0] == verdict


def test_monotone_rule():
    x = np.repeat([0.1, 0.2, 0.3, 0.4], 3)
    noise = np.tile([-0.1, 0.0, 0.1], 4)
    assert monotone_decrease(x, 10 - 10 * x + noise, 0.05)[0] == HOLDS
    # A step up of 2 at 0.3 against SE 0.06: no longer monotone though rho < 0 overall.
    bump = 10 - 10 * x + noise + 3 * (x == 0.3)
    assert monotone_decrease(x, bump, 0.05)[0] == FAILS
    assert monotone_decrease(x, 5 + noise, 0.05)[0] == UNDECIDED  # flat: measured, no trend
    assert monotone_decrease(x[:6], 10 - x[:6], 0.05)[0] == UNMEASURED  # two phi_init


def test_reasons_say_what_the_rule_found():
    """Outside the interval and straddling it, the reason gives mean +- 2 SE and the bound
    (a straddle is 'cannot tell', not 'not measured': the runs were measured)."""
    assert interval_verdict(Estimate(0.60, 0.01, 4), 0.70, 0.80, 2) == (
        FAILS, "mean ± 2 SE = 0.58 to 0.62, wholly below 0.7")
    assert interval_verdict(Estimate(0.79, 0.01, 4), 0.70, 0.80, 2) == (
        UNDECIDED, "mean ± 2 SE = 0.77 to 0.81 straddles the bound 0.8: these runs cannot tell")
    verdict, why = interval_verdict(Estimate(0.75, 0.01, 1), 0.70, 0.80, 2)
    assert verdict == UNMEASURED and "need 2" in why


def test_c2_row_names_the_rule_that_failed():
    """N at a quarter of 0.5 * 4 pi phi_RCP / phi_init: the slope still holds, C2 = 0.125
    does not: the reason names C2 as the rule that failed and says what it found (the old
    reason was empty, or named only a part that could not tell)."""
    runs = synthetic_study()
    for r in runs:
        r.row["N"] = r.doc["cracks"]["N"] = r.doc["cracks"]["N"] / 4
    claim = next(c for c in evaluate(groups_of(runs, GRID)) if c.key == "N_mass")
    assert claim.verdict == FAILS
    for check in claim.checks:
        assert check.verdict == FAILS
        assert check.why.startswith("slope: holds; C2: does not hold, mean ± 2 SE = 0.1")
        assert check.why.endswith("wholly below 0.333")


def test_c2_row_tells_an_undecided_slope_from_a_failed_c2():
    """N falling as phi_init^-1.25 with 20% scatter, C2 far below 1/3: the slope's part says
    it cannot tell, C2's that it does not hold; the row does not hold because of C2."""
    runs = synthetic_study()
    rng = np.random.default_rng(3)
    for r in runs:
        r.row["N"] = r.doc["cracks"]["N"] = (0.3 * r.phi_init ** -1.25
                                             * (1 + 0.2 * rng.standard_normal()))
    claim = next(c for c in evaluate(groups_of(runs, GRID)) if c.key == "N_mass")
    check = claim.checks[0]
    slope, c2 = check.why.split("; ")
    assert slope.startswith(f"slope: {UNDECIDED}, mean ± 2 SE = ")
    assert "straddles the bound -1.25" in slope
    assert c2.startswith(f"C2: {FAILS}, mean ± 2 SE = ") and c2.endswith("wholly below 0.333")
    assert check.verdict == claim.verdict == FAILS


def test_alpha_row_measured_but_undecided():
    """dgamma 6 runs with alpha 38 +- 3 deg (four runs: mean +- 2 SE reaches past the rule's
    39 deg): the row says it cannot tell and what the rule found, never 'not measured'."""
    runs = synthetic_study()
    rng = np.random.default_rng(2)
    for r in runs:
        if r.dgamma == 6:
            r.doc["alpha"]["mean_deg"] = 38 + 3 * rng.standard_normal()
    claims = evaluate(groups_of(runs, GRID))
    claim = next(c for c in claims if c.key == "alpha_mean")
    assert [k.verdict for k in claim.checks] == [HOLDS, UNDECIDED]
    assert claim.verdict == UNDECIDED
    assert "straddles the bound 39: these runs cannot tell" in claim.checks[1].why
    row = next(ln for ln in markdown(Report("t", [], claims, []), {}).splitlines()
               if ln.startswith(f"| {claim.claim}"))
    assert UNMEASURED not in row and f"**{UNDECIDED}**" in row


def test_mass_row_with_the_measured_phi_star():
    """N = 4 pi phi*/phi_init exactly: C2* = 1 holds; N at a fifth of it: C2* = 0.2 fails,
    while the phi_RCP row (C2 = 0.2 * 0.72 / 0.84 = 0.17) fails too."""
    runs = synthetic_study()
    for r in runs:
        r.row["N"] = r.doc["cracks"]["N"] = 4 * math.pi * r.doc["jamming"]["phi_star"] / r.phi_init
    got = verdicts(runs)
    assert got["N_mass_star"] == HOLDS
    claim = next(c for c in evaluate(groups_of(runs, GRID)) if c.key == "N_mass_star")
    assert all(k.measured.startswith("C2* = 1 ± 0,") for k in claim.checks)
    for r in runs:
        r.row["N"] = r.doc["cracks"]["N"] = r.doc["cracks"]["N"] / 5
    got = verdicts(runs)
    assert got["N_mass_star"] == FAILS and got["N_mass"] == FAILS


def test_alpha_figure_heads_with_the_cracks_half_opening_angles():
    """In each run a tilted wedge with faces at 10 and 60 deg (half-opening 35 deg), a
    second crack at 25 deg and a third with one face only, at 80 deg: the figure's mean
    line is the cracks' 30 deg, not the faces' 40; the faces are drawn beside, and the
    caption says what the mean is."""
    runs = synthetic_study()
    for r in runs:
        r.doc["alpha"]["faces_deg"] = [10.0, 60.0, 25.0, 25.0, 80.0]
        r.doc["alpha"]["cracks"] = [{"depth": 5.0, "alpha_deg": 35.0},
                                    {"depth": 5.0, "alpha_deg": 25.0},
                                    {"depth": 5.0, "alpha_deg": None}]
    fig, caption = alpha_figure(groups_of(runs, GRID), ReportSettings())
    for ax in fig.axes:
        labels = [ln.get_label() for ln in ax.get_lines()]
        assert any(lb.startswith("cracks' mean: 30.0 ± 5.") for lb in labels), labels
        assert {"cracks' α", "faces"} <= {p.get_label() for p in ax.patches + ax.containers}
        assert ax.get_title().endswith("36 cracks, 90 faces, 18 runs")
    assert "half-opening angle" in caption and "mean of its two face angles" in caption
    assert "the mean over those cracks" in caption


# --------------------------------------------------------------------------- study files
@needs_raftbox
def test_study_file_reproduce_table(tmp_path):
    keys = RaftboxKeys.from_raftbox(RAFTBOX)
    quick = os.path.join(repo_root(), "params", "quick.ini")
    body = f'base = "{quick}"\n[grid]\nsystem.seed = [1, 2]\n'
    path = tmp_path / "s.toml"
    path.write_text(body + '[reproduce]\nphi_init_shown = 0.4\nn_series = "N_other"\n')
    s = load_sweep(path, keys)
    assert (s.report.phi_init_shown, s.report.n_series) == (0.4, "N_other")
    for bad, why in (("phi_init_shown = 'a'", "expected float"),
                     ("min_runs = 2.5", "expected int"),
                     ("colour = 1", "unknown setting")):
        path.write_text(body + f"[reproduce]\n{bad}\n")
        with pytest.raises(SweepError, match=why):
            load_sweep(path, keys)
    for name in ("reproduce-tiny", "reproduce-200", "reproduce-paper"):
        load_sweep(os.path.join(repo_root(), "params", f"{name}.toml"), keys)


@needs_raftbox
def test_bad_study_file_writes_nothing(tmp_path):
    quick = os.path.join(repo_root(), "params", "quick.ini")
    path = tmp_path / "s.toml"
    path.write_text(f'base = "{quick}"\n[grid]\nsystem.seed = [1]\n[reproduce]\nmin_run = 3\n')
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["reproduce", str(path), "-o", str(out)])
    assert r.exit_code == 2
    assert r.stderr.strip().splitlines() == [
        f"raftan: error: {path}: reproduce: min_run: unknown setting (expected one of "
        + ", ".join(REPORT_FIELDS) + ")"]
    assert not out.exists()


# --------------------------------------------------------------------------- end to end
def reproduce_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "raftan.cli", "reproduce", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


@needs_raftbox
def test_tiny_study_end_to_end(tmp_path):
    study = os.path.join(repo_root(), "params", "reproduce-tiny.toml")
    out = tmp_path / "tiny"
    run = reproduce_cli(study, "-o", out, "--workers", "1", "-q")
    assert run.returncode == 0, run.stdout + run.stderr
    md = (out / "report.md").read_text()
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and not ln.startswith("| claim")]
    assert len(rows) == len(CLAIMS)
    for row in rows:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]]
        assert len(cells) == 5 and cells[4].strip("*") in VERDICTS, row
        assert int(cells[3]) >= 0
    assert "## Verdict rules" in md and md.count("- **") >= 2 * len(CLAIMS)
    pngs = sorted((out / "report-figures").glob("*.png"))
    assert {p.stem for p in pngs} >= {"profiles", "fronts", "snapshots", "crack_count"}
    assert all(f"report-figures/{p.name}" in md for p in pngs)
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(pngs)
    assert len((out / "results.csv").read_text().splitlines()) == 5
    trajectory = next(out.rglob("*.h5"))
    with h5py.File(trajectory, "r") as f:
        version, build, kind = (f["parameters"].attrs[k] for k in
                                ("raftbox_version", "raftbox_build", "raftbox_build_kind"))
    assert f"runs by raftbox {version} (build {build}, {kind})" in md
    assert f"raftan {__version__} (build {', '.join(raftan_build())}) on " in md
    # An existing report needs --force, checked before anything runs.
    before = (out / "report.md").stat().st_mtime_ns
    again = CliRunner().invoke(main, ["reproduce", study, "-o", str(out), "--no-run"])
    assert again.exit_code == 2
    assert again.stderr.startswith("raftan: error: -o ") and "--force" in again.stderr
    assert (out / "report.md").stat().st_mtime_ns == before


@needs_raftbox
def test_force_replaces_a_report(tmp_path):
    """--no-run --force on a folder without complete points: the old report and its
    figures are replaced by one where nothing is measured."""
    study = os.path.join(repo_root(), "params", "reproduce-tiny.toml")
    (tmp_path / "report-figures").mkdir()
    (tmp_path / "report-figures" / "alpha.png").write_bytes(b"old")
    (tmp_path / "report.md").write_text("old")
    r = CliRunner().invoke(main, ["reproduce", study, "-o", str(tmp_path), "--no-run", "-f"])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "report.md").read_text()
    assert md.count(f"**{UNMEASURED}**") == len(CLAIMS)
    assert "4 missing" in md and not (tmp_path / "report-figures" / "alpha.png").exists()


def test_values_carry_the_digits_their_error_allows():
    """The error to one significant digit (two from 1 to 2), the mean to its place: the
    README's 0.761 ± 0.00223 was noise past the third decimal."""
    from raftan.reproduce.claims import with_error
    assert with_error(0.76112, 0.00223) == "0.761 ± 0.002"
    assert with_error(18.812, 1.391, "°") == "18.8 ± 1.4°"
    assert with_error(20.25, 2.1) == "20 ± 2"
    assert with_error(1234.0, 23.0) == "1230 ± 20"
    assert with_error(8.0, 0.0) == "8 ± 0" and with_error(1.0, 1e-17) == "1 ± 0"
    assert with_error(0.727, None) == "0.727"


"""The click CLI with CliRunner: tables, JSON, saved profiles, compare, bad input."""

import json
import os
import re

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from raftan.cli import main

from raftan_fixtures import (bad_files, crack_run, cut_file, data_dir, power_run,  # noqa: F401
                             ramp_run, short_run, truncated_run, units_run, uniform_file,
                             CRACKS)

ANALYSIS_DOC = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "analysis.md")


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], terminal_width=200)


def documented_json_keys():
    """Dotted keys listed in docs/analysis.md under 'JSON keys' as `a.b` code spans."""
    with open(ANALYSIS_DOC) as f:
        text = f.read()
    section = text.split("## JSON keys", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^- `([A-Za-z_][\w.]*)`", section, flags=re.M)


def undocumented_json_keys(doc, documented):
    """Keys of the JSON that docs/analysis.md does not list: a documented key that has
    documented children must have every child listed; one without is documented whole."""
    documented = set(documented)
    missing = []

    def walk(node, prefix):
        for key, value in node.items():
            dotted = prefix + key
            children = any(d.startswith(dotted + ".") for d in documented)
            if dotted not in documented and not children:
                missing.append(dotted)
            elif children and isinstance(value, dict):
                walk(value, dotted + ".")

    walk(doc, "")
    return missing


def lookup(doc, dotted):
    for part in dotted.split("."):
        assert isinstance(doc, dict) and part in doc, dotted
        doc = doc[part]
    return doc


def test_help_shows_every_option_with_help_and_default():
    for cmd in ("analyze", "compare", "info"):
        r = run(cmd, "--help")
        assert r.exit_code == 0
        assert "--help" in r.output
    r = run("analyze", "--help")
    for opt in ("--json", "--save", "--dr", "--sat-tol", "--fit-from", "--alpha-frame",
                "--crack-depth", "--quiet"):
        assert opt in r.output
    assert re.search(r"--dr FLOAT RANGE\s+Radial bin width.*\[default: 0\.5", r.output, re.S)
    # Every option but --help shows its default, in every command.
    for cmd in ("analyze", "compare", "info", "image"):
        out = run(cmd, "--help").output
        opts = re.findall(r"^  (?:-\w, )?(--[\w-]+)", out, flags=re.M)
        assert out.count("[default:") == len(opts) - 1, cmd


def test_analyze_table_and_json(crack_run, tmp_path):
    out = tmp_path / "res.json"
    r = run("analyze", crack_run.path, "--json", out)
    assert r.exit_code == 0, r.output
    assert "phi*" in r.output and "N, cracks from t*" in r.output
    doc = json.loads(out.read_text())
    # The mass-conservation row with the measured phi* (phi_init 0.5) beside phi_RCP's.
    mass_star = 4 * np.pi * doc["jamming"]["phi_star"] / 0.5
    assert re.search(rf"N_mass\* = 4 pi phi\*/phi_init +{mass_star:.3f} +the same with the "
                     rf"measured phi\*; N / N_mass\* = {CRACKS['n_cracks'] / mass_star:.3f}",
                     r.output), r.output
    assert doc["status"] == "ok"
    assert doc["cracks"]["N"] == CRACKS["n_cracks"]
    assert doc["cracks"]["N_min"] == doc["cracks"]["N_max"] == CRACKS["n_cracks"]
    # Every wedge exists from t* on and has both faces: N* = N_final, none born later, and
    # the per-crack half-opening angles and the faces agree on these symmetric wedges.
    assert doc["cracks"]["N_star"] == doc["cracks"]["N_final"] == CRACKS["n_cracks"]
    assert doc["cracks"]["born_after_star"] == 0
    assert len(doc["cracks"]["tracks"]) == CRACKS["n_cracks"]
    assert doc["alpha"]["n_cracks_measured"] == CRACKS["n_cracks"]
    assert abs(doc["alpha"]["mean_deg"] - CRACKS["crack_alpha_deg"]) < 2.0
    assert abs(doc["alpha"]["faces_mean_deg"] - CRACKS["crack_alpha_deg"]) < 2.0
    assert sum(doc["alpha"]["histogram"]["counts"]) == 2 * CRACKS["n_cracks"]
    assert doc["theory"]["C2"] == pytest.approx(
        CRACKS["n_cracks"] / (4 * np.pi * 0.84 / 0.5))
    assert doc["si"] is None


def test_plot_key_numbers_say_what_they_are(crack_run):
    """The summary page's key numbers: alpha is the cracks' half-opening angle, the faces
    beside; each theory row gives the prediction, then N as a fraction of it (not "N / it");
    the mass-conservation estimate with the run's own phi* beside the one with phi_RCP."""
    from raftan import plots
    from raftan.analysis import Analysis
    from raftan.io import open_trajectory
    with open_trajectory(crack_run.path) as traj:
        res = Analysis().compute(traj)
    rows = dict(plots.key_numbers(res))
    doc = res.to_dict()
    n = CRACKS["n_cracks"]
    assert rows["\u03b1, half-opening"].endswith(f"\u00b0 ({n} cracks)")
    assert rows["\u03b1, faces"].endswith(f"\u00b0 ({2 * n} faces)")
    assert not any("/ it" in v for v in rows.values())
    mass_star = 4 * np.pi * doc["jamming"]["phi_star"] / 0.5
    assert rows["N_mass* = 4\u03c0 \u03c6*/\u03c6_0"] == (
        f"{mass_star:.3g}  (N / N_mass* = {n / mass_star:.3f})")


def conditional_blocks():
    """The JSON blocks of the measures that apply to some files only (the band's stress:
    run.stress files, whose keys tests/python/test_stress.py looks up), absent from the
    others'."""
    from raftan.measures import measures
    return {b.key for m in measures() if m.applies is not None for b in m.blocks}


def unconditional_json_keys():
    """The documented keys of every analysis JSON: all but the conditional blocks'."""
    left_out = conditional_blocks()
    return [k for k in documented_json_keys() if k.split(".")[0] not in left_out]


def test_every_documented_key_is_in_the_json(ramp_run):
    keys = documented_json_keys()
    assert len(keys) > 30
    r = run("analyze", ramp_run.path, "--json", "-")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert conditional_blocks() == {"stress"}
    for k in unconditional_json_keys():
        lookup(doc, k)
    assert not conditional_blocks() & set(doc)
    assert undocumented_json_keys(doc, keys) == []


def test_undocumented_key_is_found():
    doc = {"a": 1, "b": {"c": 2, "d": 3}, "e": {"f": 4}}
    assert undocumented_json_keys(doc, ["a", "b.c", "e"]) == ["b.d"]


def test_json_to_stdout_is_pure_json(power_run):
    r = run("analyze", power_run.path, "--json", "-", "--quiet")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert doc["exponents"]["R_T"]["exponent"] == pytest.approx(power_run.exponent, abs=0.02)


def test_physical_units_reported(units_run):
    r = run("analyze", units_run.path, "--json", "-")
    doc = json.loads(r.stdout)
    si = doc["si"]
    assert si["t_star_s"] == pytest.approx(doc["jamming"]["t_star"] * 5e-5)
    assert si["R_star_m"] == pytest.approx(doc["jamming"]["R_star"] * 50e-6)
    r = run("analyze", units_run.path)
    assert " s" in r.output and " m" in r.output


@pytest.mark.parametrize("ext", [".npz", ".h5"])
def test_save_profiles(ramp_run, tmp_path, ext):
    out = tmp_path / f"prof{ext}"
    r = run("analyze", ramp_run.path, "--save", out, "--dr", 1.0)
    assert r.exit_code == 0, r.output
    if ext == ".npz":
        z = np.load(out)
        phi, rr, t = z["phi"], z["r"], z["time"]
    else:
        with h5py.File(out) as f:
            phi, rr, t = f["phi"][...], f["r"][...], f["time"][...]
    assert phi.shape == (len(ramp_run.times), rr.size)
    assert np.allclose(np.diff(rr), 1.0) and np.allclose(t, ramp_run.times)


def test_info(power_run):
    r = run("info", power_run.path)
    assert r.exit_code == 0
    assert f"{power_run.n_particles}" in r.output and "12 complete of 12 stored" in r.output
    r = run("info", power_run.path, "--json")
    doc = json.loads(r.stdout)
    assert doc["frames"]["complete"] == 12
    assert doc["sections"]["system"]["radius"] == 140.0


def test_info_of_a_raftbox_run_without_units(small_unjammed):
    """raftbox writes d = dgamma = 0 for units not given and times to 17 digits: info says
    "not given" instead of zeros, and prints numbers to at most 6 significant digits, times
    with their unit."""
    r = run("info", small_unjammed)
    assert r.exit_code == 0, r.output
    units = next(ln for ln in r.output.splitlines() if ln.strip().startswith("[units]"))
    assert "d=0" not in units and "dgamma=0" not in units and "not given" in units
    t_end = re.search(r"t_end=(\S+) tau", r.output)
    assert t_end, r.output
    with h5py.File(small_unjammed) as f:
        stored = float(f["parameters"].attrs["t_end"])
    assert len(str(stored).replace(".", "").lstrip("0")) > 6  # the file's own 17 digits
    assert float(t_end.group(1)) == pytest.approx(stored, rel=1e-5)
    # No number anywhere with more than 6 significant digits (integers such as the step
    # count aside).
    for number in re.findall(r"(?<![\w.])\d+\.\d+", r.output):
        assert len(number.replace(".", "").lstrip("0")) <= 6, number


RAFTBOX = os.path.join(os.path.dirname(__file__), "..", "..", "raftbox")
QUICK = os.path.join(os.path.dirname(__file__), "..", "..", "params", "quick.ini")


@pytest.mark.skipif(not os.access(RAFTBOX, os.X_OK), reason="./raftbox is not built (make)")
def test_band_reaching_the_wall_is_flagged(tmp_path, ramp_run):
    """A run carried on until the front reaches the wall (R_sys = 30 d, 1 s of CPU): its
    band's leading edge ends within a disk or two of the wall, and analyze says so on
    stderr, in the table and in the JSON; a band far from its wall is not flagged."""
    import subprocess

    out = tmp_path / "wall.h5"
    subprocess.run([RAFTBOX, QUICK, "-o", str(out), "--quiet", "--threads", "1",
                    "--set", "system.radius=30", "--set", "run.stop_front_fraction=1"],
                   check=True, timeout=120)
    r = run("analyze", out, "--json", tmp_path / "wall.json")
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "wall.json").read_text())
    R_L = np.array([x for x in doc["series"]["R_L"] if x is not None])
    assert R_L.max() > 30 - 2.0           # the premise: the band's edge is at the wall
    assert doc["wall"]["reached"] is True
    assert doc["wall"]["R_L_max"] == pytest.approx(R_L.max())
    assert any("reaches the wall" in w for w in doc["warnings"])
    assert "raftan: warning:" in r.stderr and "reaches the wall" in r.stderr
    assert "band at the wall" in r.stdout
    far = run("analyze", ramp_run.path, "--json", tmp_path / "far.json")
    assert far.exit_code == 0
    assert json.loads((tmp_path / "far.json").read_text())["wall"]["reached"] is False
    assert "wall" not in far.stderr


def test_compare_identical_and_different(ramp_run, power_run, crack_run, tmp_path):
    r = run("compare", ramp_run.path, ramp_run.path)
    assert r.exit_code == 0, r.output
    assert "phi_star" in r.output
    r = run("compare", ramp_run.path, power_run.path, "--json", tmp_path / "c.json")
    assert r.exit_code == 1
    doc = json.loads((tmp_path / "c.json").read_text())
    assert "R_L" in doc["exceeded"]
    # Loose enough tolerances accept the difference.
    r = run("compare", crack_run.path, crack_run.path, "--tol-n", 0)
    assert r.exit_code == 0


# ---------------------------------------------------------------- bad input: exit 2
def assert_one_line_error(r, *words):
    assert r.exit_code == 2, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("raftan: error:"), r.stderr
    assert "Traceback" not in r.output
    for w in words:
        assert w in err[0]


@pytest.mark.parametrize("cmd", ["analyze", "info"])
def test_missing_file(cmd, tmp_path):
    assert_one_line_error(run(cmd, tmp_path / "missing.h5"), "no such file")


@pytest.mark.parametrize("case", ["not_hdf5", "not_raftbox", "other_creator", "no_positions"])
def test_not_a_trajectory(bad_files, case):
    assert_one_line_error(run("analyze", bad_files[case]))


def test_cut_file(cut_file):
    assert_one_line_error(run("analyze", cut_file))


def test_directory(tmp_path):
    assert_one_line_error(run("analyze", tmp_path), "directory")


def test_truncated_analyses_complete_frames(truncated_run, tmp_path):
    """Incomplete frames (a run killed mid-frame) are skipped with a warning: a result."""
    out = tmp_path / "t.json"
    r = run("analyze", truncated_run.path, "--json", out)
    assert r.exit_code == 0, r.output
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("raftan: warning:"), r.stderr
    assert "18 complete frames" in err[0] and "skipped 2" in err[0]
    doc = json.loads(out.read_text())
    assert doc["frames"] == {"stored": 20, "complete": 18, "skipped": 2}
    assert doc["jamming"]["jammed"] is True and len(doc["series"]["time"]) == 18


def test_too_short_to_jam(short_run, tmp_path):
    out = tmp_path / "s.json"
    r = run("analyze", short_run.path, "--json", out)
    assert r.exit_code == 0, r.output              # a run that did not jam is a result
    assert r.stderr.startswith("raftan: note:") and "too short to reach jamming" in r.stderr
    assert "jamming" in r.stdout and "not reached" in r.stdout
    doc = json.loads(out.read_text())
    assert doc["status"] == "not_jammed"
    for k in ("phi_star", "t_star", "R_star", "W_star"):
        assert doc["jamming"][k] is None
    assert doc["cracks"]["N"] is None and doc["alpha"]["mean_deg"] is None
    assert all(v is None for v in doc["exponents"].values())
    assert doc["theory"]["C2"] is None and doc["theory"]["N_mass"] is not None
    assert len(doc["series"]["R_T"]) == len(short_run.times)        # still measured


def test_uniform_packing_has_no_band(uniform_file):
    path, _ = uniform_file
    r = run("analyze", path)
    assert r.exit_code == 0 and "too short to reach jamming" in r.stderr, r.output


def test_alpha_frame_out_of_range(ramp_run):
    assert_one_line_error(run("analyze", ramp_run.path, "--alpha-frame", 99), "alpha frame")


def test_unwritable_output(ramp_run, tmp_path):
    assert_one_line_error(run("analyze", ramp_run.path, "--json", tmp_path / "no" / "x.json"),
                          "cannot write")


def test_compare_bad_input(ramp_run, tmp_path):
    assert_one_line_error(run("compare", ramp_run.path, tmp_path / "missing.h5"), "no such file")

"""Data safety and honest results (issue 15): no output written over an existing file without
--force or over an input ever, no hang on a truncated file, a run that did not jam is a
result (exit 0), tables that say what each number is.

The runs are small raftbox runs (conftest.py: small_jammed, small_unjammed)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from raftan.cli import main
from raftan_fixtures import kill_while_writing

ROOT = Path(__file__).resolve().parents[2]


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], terminal_width=200)


def digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --------------------------------------------------------------------------- truncation
COMMANDS = ("info", "analyze", "compare", "ensemble", "plot", "render", "export", "sweep")
HANG_GUARD_S = 60     # a command still running after this is a hang: the worker dies

# Runs every command on every cut in one process (one import), each command under a
# faulthandler timer that kills the process (with the stack) instead of hanging the suite.
_WORKER = textwrap.dedent("""
    import faulthandler, json, sys, time
    from click.testing import CliRunner
    from raftan.cli import main
    jobs = json.loads(sys.argv[1])
    out = []
    for job in jobs:
        faulthandler.dump_traceback_later(%d, exit=True)
        start = time.perf_counter()
        r = CliRunner().invoke(main, job["args"], terminal_width=200)
        out.append({**job, "code": r.exit_code, "stdout": r.stdout, "stderr": r.stderr,
                    "seconds": time.perf_counter() - start})
        faulthandler.cancel_dump_traceback_later()
    print(json.dumps(out))
""" % HANG_GUARD_S)


def _in_worker(jobs: list[dict]) -> list[dict]:
    """Run raftan ``jobs`` ({"args": [...], ...}) in _WORKER; each gets its result fields."""
    proc = subprocess.run([sys.executable, "-c", _WORKER, json.dumps(jobs)],
                          capture_output=True, text=True,
                          timeout=HANG_GUARD_S * len(jobs) + 120)
    assert proc.returncode == 0, f"worker died (a hang?): {proc.stderr[-3000:]}"
    return json.loads(proc.stdout)


def _cuts(src: Path, folder: Path) -> dict[int, Path]:
    data = src.read_bytes()
    n = len(data)
    out = {}
    for size in sorted({0, 512, 4000, n // 3, 2 * n // 3, n - 1}):
        p = folder / f"cut{size}.h5"
        p.write_bytes(data[:size])
        out[size] = p
    return out


@pytest.fixture(scope="module")
def truncation_results(small_jammed, tmp_path_factory):
    """{command: [job results]} for every command on every cut of the jammed run."""
    work = tmp_path_factory.mktemp("cuts")
    cuts = _cuts(small_jammed, work)
    sweep_file = work / "s.toml"
    sweep_file.write_text(f'base = "{ROOT / "params" / "quick.ini"}"\n'
                          f'[grid]\nsystem.seed = [1]\n[set]\nsystem.radius = 30\n'
                          f'run.stop_front_fraction = 0.9\nrun.frames = 30\n')
    jobs = []
    for size, p in cuts.items():
        args = {
            "info": ["info", p],
            "analyze": ["analyze", p, "-q"],
            "compare": ["compare", small_jammed, p, "-q"],
            "ensemble": ["ensemble", small_jammed, p, "-q"],
            "plot": ["plot", p, "-o", work / f"fig{size}", "-q"],
            "render": ["render", p, "-o", work / f"movie{size}.gif", "-q"],
            "export": ["export", p, "-o", work / f"export{size}.xyz", "--format", "xyz", "-q"],
        }
        for cmd, a in args.items():
            jobs.append({"command": cmd, "size": size, "file": str(p),
                         "args": [str(x) for x in a]})
        # sweep's completeness check, through --dry-run, on a point whose run.h5 is cut
        out = work / f"sweep{size}"
        (out / "points" / "seed=1").mkdir(parents=True)
        target = out / "points" / "seed=1" / "run.h5"
        target.write_bytes(p.read_bytes())
        jobs.append({"command": "sweep", "size": size, "file": str(target),
                     "args": ["sweep", str(sweep_file), "-o", str(out), "--dry-run",
                              "--raftbox", str(ROOT / "raftbox")]})
    results: dict[str, list] = {}
    for r in _in_worker(jobs):
        results.setdefault(r["command"], []).append(r)
    return results


@pytest.mark.parametrize("command", COMMANDS)
def test_truncated_file_is_reported_in_seconds(truncation_results, command):
    """A file cut at 0, 512, 4000 bytes, 1/3, 2/3 and the end minus 1 byte: one line naming
    the file and why, exit 2, under 5 s (it hung in HDF5's SWMR retries before)."""
    for r in truncation_results[command]:
        where = f"{command} on {r['size']} bytes"
        assert r["seconds"] < 5.0, where
        if command == "sweep":
            # --dry-run lists the point as to be rerun, with the reason
            assert r["code"] == 0, (where, r["stderr"])
            line = r["stdout"].strip()
            assert line.startswith("seed=1\trun\t"), (where, line)
            reason = line.split("\t", 2)[2]
        else:
            assert r["code"] == 2, (where, r["stdout"], r["stderr"])
            lines = r["stderr"].strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("raftan: error: "), (where, lines)
            reason = lines[0]
        assert r["file"] in reason, (where, reason)
        expected = "empty file" if r["size"] == 0 else "truncated"
        assert expected in reason, (where, reason)


def test_a_live_run_still_reads_and_a_killed_one_cut_short_does_not_hang(tmp_path):
    """A run being written (SWMR) reads as it did, though its file may lag the end its
    superblock records for a moment; killed (the file stays marked as being written) and
    then cut short, it is refused within 5 s."""
    out = tmp_path / "live.h5"
    reads = []

    def read_while_live(proc):
        while proc.poll() is None and len(reads) < 20:
            if out.exists():
                r = run("info", out, "--json")
                if proc.poll() is not None:
                    break          # finished meanwhile: not a read of a live file
                assert r.exit_code == 0, r.stderr
                reads.append(r)
        assert reads

    kill_while_writing(out, read_while_live)
    assert run("info", out).exit_code == 0          # killed: still readable, with a warning
    cut = tmp_path / "cut.h5"
    cut.write_bytes(out.read_bytes()[: 2 * out.stat().st_size // 3])
    r = _in_worker([{"args": ["analyze", str(cut), "-q"]}])[0]
    assert r["seconds"] < 5.0
    assert r["code"] == 2 and "truncated" in r["stderr"], r


# --------------------------------------------------------------------------- outputs
def test_analyze_never_writes_over_its_input(small_jammed, tmp_path):
    traj = tmp_path / "q.h5"
    traj.write_bytes(small_jammed.read_bytes())
    before = digest(traj)
    for option in ("--json", "--save"):
        for force in ([], ["--force"]):
            r = run("analyze", traj, option, traj, "-q", *force)
            assert r.exit_code == 2, (option, force, r.output)
            assert "is an input of this command" in r.stderr
            assert digest(traj) == before


def test_analyze_refuses_an_existing_output_without_force(small_jammed, tmp_path):
    for option, name in (("--json", "a.json"), ("--save", "p.npz"), ("--save", "o.h5")):
        out = tmp_path / name
        out.write_text("keep me")
        r = run("analyze", small_jammed, option, out, "-q")
        assert r.exit_code == 2 and "exists (use --force" in r.stderr, (option, r.output)
        assert out.read_text() == "keep me"
        r = run("analyze", small_jammed, option, out, "-q", "--force")
        assert r.exit_code == 0, r.output
        assert out.read_bytes() != b"keep me"
    # --save P writes P.npz: that is the file checked
    (tmp_path / "prof.npz").write_text("keep me")
    r = run("analyze", small_jammed, "--save", tmp_path / "prof", "-q")
    assert r.exit_code == 2 and (tmp_path / "prof.npz").read_text() == "keep me"


@pytest.mark.parametrize("command", ["compare", "ensemble"])
def test_compare_and_ensemble_json_guarded(command, small_jammed, tmp_path):
    traj = tmp_path / "q.h5"
    traj.write_bytes(small_jammed.read_bytes())
    before = digest(traj)
    r = run(command, traj, small_jammed, "--json", traj, "-q", "--force")
    assert r.exit_code == 2 and "is an input" in r.stderr, r.output
    assert digest(traj) == before
    out = tmp_path / "c.json"
    out.write_text("keep me")
    r = run(command, traj, small_jammed, "--json", out, "-q")
    assert r.exit_code == 2 and out.read_text() == "keep me", r.output


def test_plot_refuses_existing_figures_without_force(small_unjammed, tmp_path):
    fig = tmp_path / "figs"
    fig.mkdir()
    (fig / "fronts.png").write_text("keep me")
    r = run("plot", small_unjammed, "-o", fig, "-q")
    assert r.exit_code == 2 and "fronts.png: file exists" in r.stderr, r.output
    assert (fig / "fronts.png").read_text() == "keep me"
    assert sorted(os.listdir(fig)) == ["fronts.png"]      # nothing half-written
    r = run("plot", small_unjammed, "-o", fig, "-q", "--force")
    assert r.exit_code == 0, r.output
    assert (fig / "fronts.png").read_bytes()[:4] == b"\x89PNG"


def test_render_refuses_existing_outputs_without_force(small_unjammed, tmp_path):
    snap = tmp_path / "snap.png"
    snap.write_text("keep me")
    r = run("render", small_unjammed, "--frame", "-1", "-o", snap, "-q")
    assert r.exit_code == 2 and "exists" in r.stderr and snap.read_text() == "keep me"
    assert run("render", small_unjammed, "--frame", "-1", "-o", snap, "-q",
               "--force").exit_code == 0
    cam = tmp_path / "cam"
    assert run("render", small_unjammed, "-o", cam, "--stride", "4", "-q").exit_code == 0
    r = run("render", small_unjammed, "-o", cam, "--stride", "4", "-q")
    assert r.exit_code == 2 and "frame_00000.png: file exists" in r.stderr, r.output
    assert run("render", small_unjammed, "-o", cam, "--stride", "4", "-q",
               "--force").exit_code == 0


def test_image_never_writes_over_a_frame(small_unjammed, tmp_path):
    cam = tmp_path / "cam"
    assert run("render", small_unjammed, "-o", cam, "--stride", "4", "-q").exit_code == 0
    frame = cam / "frame_00000.png"
    before = digest(frame)
    common = ["--fps", "10", "--particle-diameter", "1e-3", "--pixel-size", "1e-4", "-q"]
    r = run("image", cam, "-o", frame, *common, "--force")
    assert r.exit_code == 2 and "is an input" in r.stderr, r.output
    assert digest(frame) == before
    out = tmp_path / "exp.h5"
    out.write_text("keep me")
    r = run("image", cam, "-o", out, *common)
    assert r.exit_code == 2 and out.read_text() == "keep me", r.output


def _sweep_file(folder: Path) -> Path:
    p = folder / "s.toml"
    p.write_text(f'base = "{ROOT / "params" / "quick.ini"}"\n[grid]\nsystem.seed = [1]\n')
    return p


def test_sweep_output_folder(tmp_path):
    sweep_file = _sweep_file(tmp_path)
    box = ["--raftbox", str(ROOT / "raftbox"), "--dry-run"]
    # the folder holding the sweep file: never
    for force in ([], ["--force"]):
        r = run("sweep", sweep_file, "-o", tmp_path, *box, *force)
        assert r.exit_code == 2 and "contains an input" in r.stderr, r.output
    # a folder of someone else's files: only with --force
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    r = run("sweep", sweep_file, "-o", other, *box)
    assert r.exit_code == 2 and "notes.txt" in r.stderr, r.output
    assert run("sweep", sweep_file, "-o", other, *box, "--force").exit_code == 0
    assert (other / "notes.txt").read_text() == "keep me"
    # this sweep's folder (its marker, or only its points): resumed
    mine = tmp_path / "mine"
    (mine / "points" / "seed=1").mkdir(parents=True)
    assert run("sweep", sweep_file, "-o", mine, *box).exit_code == 0
    (mine / ".raftan-sweep.json").write_text(json.dumps({"sweep_file": str(sweep_file)}))
    (mine / "extra.txt").write_text("x")
    assert run("sweep", sweep_file, "-o", mine, *box).exit_code == 0
    # another sweep's folder
    (mine / ".raftan-sweep.json").write_text(json.dumps({"sweep_file": "/elsewhere/s.toml"}))
    r = run("sweep", sweep_file, "-o", mine, *box)
    assert r.exit_code == 2 and "made by the sweep /elsewhere/s.toml" in r.stderr, r.output


# --------------------------------------------------------------------------- not jammed
def test_a_run_that_did_not_jam_is_a_result(small_unjammed, tmp_path):
    out = tmp_path / "u.json"
    r = run("analyze", small_unjammed, "--json", out, "-q")
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["status"] == "not_jammed" and doc["jamming"]["jammed"] is False
    # the run really did not jam: its band peak still rises over the last frames
    peak = doc["series"]["phi_peak"]
    assert peak[-1] > peak[len(peak) // 2] + 0.02
    assert "not_jammed" in r.stdout
    # what can be measured is measured
    assert doc["jamming"]["t_sat"] is not None
    assert doc["cracks"]["from_t_sat"]["N"] is not None
    assert doc["series"]["R_T"][-1] is not None
    for args in (["compare", small_unjammed, small_unjammed], ["ensemble", small_unjammed],
                 ["plot", small_unjammed, "-o", tmp_path / "figs"]):
        r = run(*args, "-q")
        assert r.exit_code == 0, (args[0], r.output)


# --------------------------------------------------------------------------- tables
def test_compare_says_what_each_difference_is(small_jammed, small_unjammed):
    r = run("compare", small_jammed, small_unjammed, "-q")
    assert r.exit_code in (0, 1), r.output
    lines = {ln.split()[0]: ln for ln in r.stdout.splitlines()[3:] if ln.strip()}
    # R_L: a relative difference, shown in %, and its definition in the row
    assert "largest |A - B| / ((A + B) / 2)" in lines["R_L"] and "%" in lines["R_L"]
    assert "(d)" in lines["R_L"]
    assert "mean |phi_A(r) - phi_B(r)|" in lines["phi_final"]
    for q, line in lines.items():
        assert "|A - B|" in line or "|phi_A" in line, q


def test_analyze_table_labels(small_jammed):
    r = run("analyze", small_jammed, "-q")
    assert r.exit_code == 0
    out = r.stdout
    assert "N / it" not in out and "completed             completed" not in out
    assert "N_strain = 2 pi R*/W*" in out and "C2 = N / N_mass" in out
    assert "peak reaches phi_0 + 95% of its rise" in out     # t_sat explained beside t*


def test_ensemble_and_analyze_count_the_same_cracks(small_jammed, tmp_path):
    """One run as an ensemble of one: its N and alpha are the analysis' cracks from t_sat,
    which analyze reports (and labels) beside its N from t*."""
    a, e = tmp_path / "a.json", tmp_path / "e.json"
    assert run("analyze", small_jammed, "--json", a, "-q").exit_code == 0
    assert run("ensemble", small_jammed, "--json", e, "-q").exit_code == 0
    cracks = json.loads(a.read_text())["cracks"]["from_t_sat"]
    ens = json.loads(e.read_text())["a"]
    assert ens["N"]["value"] == cracks["N"]
    assert ens["alpha"]["value"] == pytest.approx(cracks["alpha_mean_deg"])
    assert ens["t_sat"]["value"] == pytest.approx(cracks["t_from"])


# --------------------------------------------------------------------------- exit status
def test_exit_status_table_matches_the_behaviour(small_unjammed, tmp_path):
    """docs/reliability.md's raftan table: 0 for a run that did not jam, 2 for a truncated
    file and an output that exists or is an input; each checked against the command."""
    text = (ROOT / "docs" / "reliability.md").read_text()
    section = text.split("\n## Exit status\n", 1)[1].split("\n## ", 1)[0]
    section = section.split("\nraftan:\n", 1)[1]
    rows = {line.split("|")[1].strip(): line for line in section.splitlines()
            if line.startswith("| ") and line.split("|")[1].strip() in ("0", "1", "2")}
    assert set(rows) == {"0", "1", "2"}
    assert "not_jammed" in rows["0"]
    assert run("analyze", small_unjammed, "-q").exit_code == 0
    for words in ("truncated", "exists (without `--force`)", "one of the command's inputs"):
        assert words in rows["2"], words
    cut = tmp_path / "cut.h5"
    cut.write_bytes(small_unjammed.read_bytes()[:4000])
    assert run("analyze", cut, "-q").exit_code == 2
    out = tmp_path / "a.json"
    out.write_text("{}")
    assert run("analyze", small_unjammed, "--json", out, "-q").exit_code == 2
    assert run("analyze", small_unjammed, "--json", small_unjammed, "-q", "--force").exit_code == 2
    assert "never replaces one of the command's own inputs, even with `--force`" in " ".join(
        section.split())

"""raftan sweep: sweep files, resumption, LocalCluster against an external Dask scheduler,
a worker killed mid-run, the study's table and figures.

The sweeps are tiny (R_sys 35 to 45 d, 20 to 30 frames, raftbox --threads 1, single-threaded
workers); the external scheduler and workers are started on 127.0.0.1 by the module's
fixture and stopped afterwards. Skipped when ./raftbox has not been built (``make``).
"""

from __future__ import annotations

import csv
import fcntl
import json
import math
import os
import pty
import re
import shutil
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import h5py
import numpy as np
import psutil
import pytest
from click.testing import CliRunner

from raftan.analysis import Settings
from raftan.cli import main
from raftan.sweep.study import build_series, fit_c2, sweep_axis, write_summary
from raftan.sweep.run import trajectory_problem
from raftan.sweep.plots import figure_n, figure_rw
from raftan.sweep.file import RaftboxKeys, SweepError, load_sweep

from raftan_fixtures import repo_root

RAFTBOX = os.path.join(repo_root(), "raftbox")
QUICK = os.path.join(repo_root(), "params", "quick.ini")
DASK = os.path.join(os.path.dirname(sys.executable), "dask")
RAFTAN = [sys.executable, "-m", "raftan.cli", "sweep"]
TIMEOUT = 180
WALL_COLUMNS = ("wall_raftbox_s", "wall_analysis_s", "wall_time_s")

pytestmark = pytest.mark.skipif(not os.access(RAFTBOX, os.X_OK),
                                reason="./raftbox not built (run make)")

TINY = f"""
base = "{QUICK}"
[grid]
system.phi_init = [0.3, 0.45]
system.seed = [1, 2]
[set]
system.radius = 35
run.frames = 30
"""


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def sweep_cli(*args, check=True, **kw) -> subprocess.CompletedProcess:
    out = subprocess.run(RAFTAN + [str(a) for a in args], capture_output=True, text=True,
                         timeout=TIMEOUT, **kw)
    if check:
        assert out.returncode == 0, out.stdout + out.stderr
    return out


def table(outdir: Path) -> list[dict[str, str]]:
    with open(outdir / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def mtimes(outdir: Path) -> dict[str, int]:
    return {str(p.relative_to(outdir)): p.stat().st_mtime_ns
            for p in (outdir / "points").rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def keys() -> RaftboxKeys:
    return RaftboxKeys.from_raftbox(RAFTBOX)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Dask scheduler and two single-threaded workers (each under its nanny) on
    127.0.0.1, started as a user would with the dask command; yields the address and the
    worker (nanny) processes."""
    from distributed import Client

    d = tmp_path_factory.mktemp("dask")
    info = d / "scheduler.json"
    logs = open(d / "dask.log", "w")
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(info)],
                              stdout=logs, stderr=subprocess.STDOUT, cwd=d)]
    try:
        for _ in range(300):
            if info.exists() and info.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        nannies = [subprocess.Popen([DASK, "worker", address, "--nthreads", "1",
                                     "--nworkers", "1", "--no-dashboard", "--host",
                                     "127.0.0.1"], stdout=logs, stderr=subprocess.STDOUT,
                                    cwd=d) for _ in range(2)]
        procs += nannies
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield {"address": address, "file": info, "nannies": nannies}
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        logs.close()


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("sweepfile") / "tiny.toml", TINY)


@pytest.fixture(scope="module")
def local_run(tiny_file, tmp_path_factory):
    """The tiny sweep on a LocalCluster of two workers."""
    out = tmp_path_factory.mktemp("local") / "out"
    res = sweep_cli(tiny_file, "-o", out, "--workers", "2")
    return out, res


# --------------------------------------------------------------------------- bad input
BAD = {
    "unknown top-level key": (f'base = "{QUICK}"\nbogus = 1\n[grid]\nsystem.seed = [1]\n',
                              "bogus: unknown key"),
    "empty grid": (f'base = "{QUICK}"\n[grid]\n', "grid: empty"),
    "no grid": (f'base = "{QUICK}"\n', "grid: empty"),
    "empty list": (f'base = "{QUICK}"\n[grid]\nsystem.seed = []\n', "empty list of values"),
    "unknown section": (f'base = "{QUICK}"\n[grid]\nsistem.seed = [1]\n', "unknown section"),
    "unknown key": (f'base = "{QUICK}"\n[grid]\nsystem.sed = [1]\n', "unknown key of [system]"),
    "bare key": (f'base = "{QUICK}"\n[grid]\nphi_init = [0.3]\n', "not a section.key name"),
    "too deep": (f'base = "{QUICK}"\n[grid]\nsystem.phi_init.x = [0.3]\n',
                 "not a section.key name"),
    "out of range": (f'base = "{QUICK}"\n[grid]\nsystem.phi_init = [0.3, 0.9]\n',
                     "system.phi_init: out of range"),
    "not an integer": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1.5]\n', "not an integer"),
    "bad choice": (f'base = "{QUICK}"\n[grid]\nrun.engine = ["box3d"]\n', "unknown choice"),
    "duplicate value": (f'base = "{QUICK}"\n[grid]\nsurfactant.dgamma = [3, 3.0]\n',
                        "given twice"),
    "run.output": (f'base = "{QUICK}"\n[grid]\nrun.output = ["a.h5"]\n', "set by the sweep"),
    "grid and set": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[set]\nsystem.seed = 2\n',
                     "also in [grid]"),
    "list in set": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[set]\n'
                    f'system.radius = [30]\n', "not a single value"),
    "unknown analysis": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[analysis]\ndrr = 1\n',
                         "drr: unknown setting"),
    "analysis type": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[analysis]\n'
                      f'crack_stride = 1.5\n', "crack_stride: expected int"),
    "no base": ('[grid]\nsystem.seed = [1]\n', "base: missing"),
    "base missing": ('base = "nowhere.ini"\n[grid]\nsystem.seed = [1]\n', "base: no such file"),
    "not toml": ('base = "x\n[grid', "not valid TOML"),
    "centre off the grid": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[centre]\n'
                            f'system.radius = 30\n[variants.a]\nforces.friction = 0.2\n',
                            "centre: system.radius: not a [grid] key"),
    "centre alone": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1, 2]\n[centre]\n'
                     f'system.seed = 1\n', "no [variants.NAME]"),
    "bad variant name": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n'
                         f'[variants."a=b"]\nforces.friction = 0.2\n', "not a variant name"),
    "empty variant": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[variants.a]\n',
                      "variants.a: not a table of values"),
    "bad variant value": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1]\n[variants.a]\n'
                          f'forces.attraction_law = "cubic"\n', "unknown choice"),
    "variant changes nothing": (f'base = "{QUICK}"\n[grid]\nsystem.seed = [1, 2]\n'
                                f'[variants.same]\nforces.friction = 0\n',
                                "same,seed=1: the same configuration as seed=1"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_sweep_file_one_line_exit_2(case, tmp_path):
    text, message = BAD[case]
    path = write(tmp_path / "bad.toml", text)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["sweep", str(path), "-o", str(out)])
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("raftan: error: "), r.stderr
    assert message in lines[0]
    assert "Traceback" not in r.output and not out.exists()


def test_bad_base_ini_key(tmp_path):
    ini = write(tmp_path / "base.ini", "[system]\nradius = 40\nwobble = 2\n")
    path = write(tmp_path / "s.toml", f'base = "{ini}"\n[grid]\nsystem.seed = [1]\n')
    r = CliRunner().invoke(main, ["sweep", str(path), "-o", str(tmp_path / "out")])
    assert r.exit_code == 2 and "system.wobble: unknown key" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_missing_sweep_file_and_raftbox(tmp_path):
    r = CliRunner().invoke(main, ["sweep", str(tmp_path / "none.toml"), "-o", str(tmp_path)])
    assert r.exit_code == 2 and "cannot read" in r.stderr
    path = write(tmp_path / "s.toml", TINY)
    r = CliRunner().invoke(main, ["sweep", str(path), "-o", str(tmp_path / "o"),
                                  "--raftbox", str(tmp_path / "nope")])
    assert r.exit_code == 2 and "--raftbox" in r.stderr and "not an executable" in r.stderr


def test_workers_with_scheduler_refused(tmp_path):
    path = write(tmp_path / "s.toml", TINY)
    r = CliRunner().invoke(main, ["sweep", str(path), "-o", str(tmp_path / "o"), "--workers",
                                  "2", "--scheduler", "tcp://127.0.0.1:8786"])
    assert r.exit_code == 2 and "--workers: only for the LocalCluster" in r.stderr


def test_bundled_sweep_files(keys):
    """params/sweep-quick.toml and sweep-paper.toml validate (base relative to the file)."""
    quick = load_sweep(os.path.join(repo_root(), "params", "sweep-quick.toml"), keys)
    paper = load_sweep(os.path.join(repo_root(), "params", "sweep-paper.toml"), keys)
    assert len(quick.points()) == 16 and quick.base == QUICK
    assert quick.settings == Settings()              # t* needs no tolerance raised any more
    assert len(paper.points()) == 48
    assert paper.expected(paper.points()[0])["system.radius"] == "400"
    assert {k: len(v) for k, v in paper.grid} == {"system.phi_init": 6, "system.seed": 4,
                                                  "surfactant.dgamma": 2}


def test_fidelity_sweep_files(keys):
    """params/study-fidelity.toml: the 6 x 4 grid over 2 seeds and its one-factor variants,
    each at the centre (dgamma 3, phi_init 0.3) unless it moves it; the tiny one as well."""
    study = load_sweep(os.path.join(repo_root(), "params", "study-fidelity.toml"), keys)
    pts = study.points()
    grid = [p for p in pts if not p.variant]
    assert len(grid) == 6 * 4 * 2
    for p in pts:
        conf = study.expected(p)
        assert conf["system.radius"] in ("200", "400")
        if p.variant and p.variant != "R400-dgamma24":
            assert (float(conf["surfactant.dgamma"]), float(conf["system.phi_init"])) == (3, 0.3)
    harmonic = [p for p in pts if p.variant == "harmonic"]
    assert [study.expected(p)["forces.attraction_law"] for p in harmonic] == ["harmonic"] * 2
    assert {study.expected(p)["system.seed"] for p in harmonic} == {"1", "2"}
    tiny = load_sweep(os.path.join(repo_root(), "params", "study-fidelity-tiny.toml"), keys)
    assert tiny.variants and len(tiny.points()) <= 6


def test_fidelity_tiny_study_end_to_end(tmp_path):
    """params/study-fidelity-tiny.toml runs whole: every grid point and variant finishes,
    and results.csv names each variant beside the values it ran with."""
    out = tmp_path / "tiny"
    res = sweep_cli(os.path.join(repo_root(), "params", "study-fidelity-tiny.toml"), "-o", out,
                    "--workers", "2")
    assert res.returncode == 0, res.stderr
    rows = table(out)
    assert [r["point"] for r in rows] == [
        "dgamma=3,phi_init=0.3,seed=1", "dgamma=12,phi_init=0.3,seed=1", "harmonic,seed=1",
        "relax-10,seed=1", "drag-front,seed=1"]
    assert all(r["status"] in ("ok", "not_jammed") for r in rows), rows
    by = {r["point"]: r for r in rows}
    assert by["harmonic,seed=1"]["forces.attraction_law"] == "harmonic"
    assert by["relax-10,seed=1"]["system.relax_time"] == "10"
    assert by["drag-front,seed=1"]["surfactant.drag_region"] == "front"
    assert by["dgamma=3,phi_init=0.3,seed=1"]["variant"] == ""
    with h5py.File(out / "points" / "relax-10,seed=1" / "run.h5", "r") as f:
        assert f["parameters/system"].attrs["relax_time"] == 10.0


def test_variants_run_over_the_free_grid_keys(keys, tmp_path):
    """A variant is the centre with its values on top, once per value of the grid keys
    neither pins; its rows name it, its keys become columns, and no series holds it."""
    from raftan.sweep.study import build_series
    from raftan.sweep.run import point_row, result_columns
    path = write(tmp_path / "s.toml", f'base = "{QUICK}"\n[grid]\nsurfactant.dgamma = [3, 6]\n'
                                      f'system.seed = [1, 2]\n[set]\nforces.friction = 0.1\n'
                                      f'[centre]\nsurfactant.dgamma = 3\n'
                                      f'[variants.rough]\nforces.friction = 0.5\n'
                                      f'[variants.one]\nsystem.seed = 7\n'
                                      f'forces.attraction_law = "harmonic"\n')
    sweep = load_sweep(path, keys)
    pts = sweep.points()
    assert [p.name for p in pts[4:]] == ["rough,seed=1", "rough,seed=2", "one"]
    rough = sweep.expected(pts[5])
    assert (rough["forces.friction"], rough["surfactant.dgamma"], rough["system.seed"]) == (
        "0.5", "3", "2")
    one = sweep.expected(pts[6])
    assert (one["system.seed"], one["forces.attraction_law"], one["forces.friction"]) == (
        "7", "harmonic", "0.1")
    columns = result_columns(sweep)
    assert columns[:5] == ["surfactant.dgamma", "system.seed", "variant", "forces.friction",
                           "forces.attraction_law"]
    rows = [point_row(sweep, p, tmp_path / "none") | {"status": "ok", "N": 3.0} for p in pts]
    assert rows[0]["variant"] == "" and rows[4]["variant"] == "rough"
    assert rows[0]["forces.friction"] == "0.1" and rows[4]["forces.friction"] == "0.5"
    # One curve along dgamma (the grid's only key besides the seed), without the variants.
    series = build_series(rows, [k for k, _ in sweep.grid])
    assert [s.x_key for s in series] == ["surfactant.dgamma"]
    assert [(p.x, p.runs) for p in series[0].points] == [(3.0, 2), (6.0, 2)]


def test_missing_key_matches_its_default(keys, tmp_path):
    """A trajectory of a raftbox older than a key has no such key in /parameters: it
    matches a point that runs the key's default, and is a mismatch for any other value."""
    run = tmp_path / "old.h5"
    subprocess.run([RAFTBOX, QUICK, "-o", str(run), "--quiet", "--threads", "1", "--set",
                    "system.radius=12", "--set", "run.frames=3"], check=True)
    path = write(tmp_path / "s.toml", f'base = "{QUICK}"\n[grid]\nsystem.radius = [12]\n'
                                      f'forces.attraction_law = ["constant", "harmonic"]\n'
                                      f'[set]\nrun.frames = 3\n')
    sweep = load_sweep(path, keys)
    constant, harmonic = sweep.points()
    assert trajectory_problem(run, sweep.expected(constant), keys) is None
    with h5py.File(run, "r+") as f:
        del f["parameters/forces"].attrs["attraction_law"]
    assert trajectory_problem(run, sweep.expected(constant), keys) is None
    kind, why = trajectory_problem(run, sweep.expected(harmonic), keys)
    assert kind == "mismatch" and "forces.attraction_law missing (expected harmonic)" in why


# --------------------------------------------------------------------------- units
def test_key_table_from_raftbox(keys):
    """The ranges read from --print-defaults are raftbox's (docs/model.md, "Parameters")."""
    phi = keys.specs["system.phi_init"]
    assert (phi.kind, phi.low, phi.high, phi.low_open) == ("number", 0.0, 0.7, True)
    assert phi.check("0") == "out of range" and phi.check("0.7") is None
    assert keys.specs["run.frames"].check("1") == "out of range"
    assert keys.specs["run.engine"].choices == ("box2d", "reference")
    assert keys.specs["box2d.sleep"].check("maybe") == "not a boolean"
    assert keys.specs["box2d.sleep"].same("false", 0) and not keys.specs["box2d.sleep"].same(
        "yes", 0)


def test_point_names_and_resolved_config(keys, tmp_path):
    """Folder names from the grid values (full names where two sections share a key), and
    the resolved configuration: default < base INI < [set] < grid."""
    path = write(tmp_path / "s.toml", f'base = "{QUICK}"\n[grid]\nsystem.seed = [1, 2]\n'
                                      f'units.dgamma = [0.02]\nsurfactant.dgamma = [3, 6.5]\n'
                                      f'[set]\nrun.frames = 25\n')
    sweep = load_sweep(path, keys)
    pts = sweep.points()
    assert [p.name for p in pts] == [
        "seed=1,units.dgamma=0.02,surfactant.dgamma=3",
        "seed=1,units.dgamma=0.02,surfactant.dgamma=6.5",
        "seed=2,units.dgamma=0.02,surfactant.dgamma=3",
        "seed=2,units.dgamma=0.02,surfactant.dgamma=6.5"]
    conf = sweep.expected(pts[1])
    assert conf["system.radius"] == "80"          # quick.ini
    assert conf["run.frames"] == "25"             # [set] over quick.ini's 60
    assert conf["surfactant.dgamma"] == "6.5" and conf["system.seed"] == "1"
    assert float(conf["surfactant.K"]) == 0.94    # raftbox default
    assert "run.output" not in conf


def test_fit_c2_and_series():
    """C2 of exact data N = 0.3 * 4 pi phi_RCP/phi_init is 0.3 with zero error; means and
    standard deviations over seeds are those of the constructed values."""
    phi = np.array([0.2, 0.3, 0.4, 0.5])
    c2, err = fit_c2(phi, 0.3 * 4 * math.pi * 0.84 / phi, 0.84)
    assert c2 == pytest.approx(0.3, rel=1e-12) and err == pytest.approx(0.0, abs=1e-12)
    rows = []
    for dg in ("3", "6"):
        for p in (0.2, 0.4):
            for seed, dn in ((1, -1.0), (2, 1.0)):
                n = (0.25 if dg == "3" else 0.5) * 4 * math.pi * 0.84 / p
                rows.append({"system.phi_init": str(p), "system.seed": str(seed),
                             "surfactant.dgamma": dg, "surfactant.phi_rcp": "0.84",
                             "status": "ok", "N": n + dn, "R_star": 20.0 * (1 - p) + dn,
                             "W_star": 5.0})
    rows.append({**rows[0], "status": "failed", "N": 1000.0})
    series = build_series(rows, ["system.phi_init", "surfactant.dgamma", "system.seed"])
    assert [s.params for s in series] == [{"surfactant.dgamma": "3"}, {"surfactant.dgamma": "6"}]
    s3, s6 = series
    assert [p.x for p in s3.points] == [0.2, 0.4] and s3.x_key == "system.phi_init"
    st = s3.points[0].stats["N"]
    assert st.n == 2 and st.mean == pytest.approx(0.25 * 4 * math.pi * 0.84 / 0.2)
    assert st.std == pytest.approx(math.sqrt(2.0))  # values mean -1 and mean +1, ddof 1
    assert s3.points[1].stats["R_star"].mean == pytest.approx(12.0)
    assert s3.points[0].stats["N_strain"].mean == pytest.approx(
        np.mean([2 * math.pi * 15.0 / 5.0, 2 * math.pi * 17.0 / 5.0]))
    # The +-1 scatter is symmetric at each phi, so the fit recovers each series' C2.
    assert s3.C2 == pytest.approx(0.25, abs=1e-12) and s6.C2 == pytest.approx(0.5, abs=1e-12)

    fig = figure_n(series)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("4\\pi\\phi_\\mathrm{RCP}" in t for t in labels)
    assert sum("C_2 = 0.25" in t for t in labels) == 1 and sum("C_2 = 0.50" in t for t in labels) == 1
    assert sum(t.startswith("N, ") for t in labels) == 2
    assert sum("2\\pi R^*/W^*" in t for t in labels) == 2
    assert "(count)" in ax.get_ylabel() and "phi" in ax.get_xlabel()
    rw = figure_rw(series)
    assert [a.get_ylabel() for a in rw.axes] == ["hole radius at jamming $R^*$ (d)",
                                                 "band width at jamming $W^*$ (d)"]
    assert all(len(a.get_legend().get_texts()) == 2 for a in rw.axes)


# --------------------------------------------------------------------------- sweeps
def test_local_cluster_sweep(local_run, keys):
    """Every point ran with its grid values (read back from the trajectory itself) and
    has its row; the figures and the summary are written."""
    out, res = local_run
    assert "4 points" in res.stdout
    rows = table(out)
    assert [(r["system.phi_init"], r["system.seed"]) for r in rows] == [
        ("0.3", "1"), ("0.3", "2"), ("0.45", "1"), ("0.45", "2")]
    for r in rows:
        assert r["status"] in ("ok", "not_jammed"), r
        folder = out / "points" / r["point"]
        with h5py.File(folder / "run.h5", "r") as f:
            assert f["parameters/system"].attrs["phi_init"] == float(r["system.phi_init"])
            assert f["parameters/system"].attrs["seed"] == int(r["system.seed"])
            assert f["parameters/system"].attrs["radius"] == 35.0
            assert int(r["particles"]) == f["particles/trajectory/diameter"].shape[0]
        doc = json.loads((folder / "analysis.json").read_text())
        assert doc["status"] == r["status"]
        assert float(r["wall_raftbox_s"]) > 0
    assert any(r["status"] == "ok" for r in rows)
    ok = next(r for r in rows if r["status"] == "ok")
    assert 0 < float(ok["W_star"]) and float(ok["N"]) >= 0
    for name in ("N_vs_phi_init.png", "RW_vs_phi_init.png", "summary.csv"):
        assert (out / name).stat().st_size > 0


def test_external_scheduler_gives_same_table(local_run, tiny_file, cluster, tmp_path):
    out, _ = local_run
    ext = tmp_path / "ext"
    res = sweep_cli(tiny_file, "-o", ext, "--scheduler", cluster["address"])
    assert cluster["address"] in res.stderr
    a, b = table(out), table(ext)
    assert len(a) == len(b) == 4
    for ra, rb in zip(a, b):
        for k in WALL_COLUMNS:
            ra.pop(k), rb.pop(k)
        assert ra == rb


def test_rerun_after_completion_does_nothing(local_run, tiny_file):
    out, _ = local_run
    before = mtimes(out)
    res = sweep_cli(tiny_file, "-o", out)
    assert "all complete: nothing to run" in res.stderr
    assert "Dask scheduler" not in res.stderr       # no cluster was even started
    assert mtimes(out) == before


def test_rerun_redoes_only_the_deleted_point(tiny_file, cluster, tmp_path):
    """Deleting one point's trajectory reruns that point only; deleting another's analysis
    reanalyses it without rerunning raftbox. Run under a terminal: the progress bar shows
    the completed, failed and running counts."""
    out = tmp_path / "out"
    sweep_cli(tiny_file, "-o", out, "--scheduler", cluster["file"])
    before = mtimes(out)
    gone = "points/phi_init=0.3,seed=2/run.h5"
    reanalyse = "points/phi_init=0.45,seed=1/analysis.json"
    (out / gone).unlink()
    (out / reanalyse).unlink()
    plan = sweep_cli(tiny_file, "-o", out, "--dry-run").stdout.splitlines()
    assert sorted(ln.split("\t")[1] for ln in plan) == ["analyse", "done", "done", "run"]

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    proc = subprocess.Popen(RAFTAN + [str(tiny_file), "-o", str(out), "--scheduler",
                                      cluster["address"]], stdout=subprocess.PIPE,
                            stderr=slave, text=True)
    os.close(slave)
    screen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        screen += chunk
    proc.wait(timeout=TIMEOUT)
    os.close(master)
    assert proc.returncode == 0, screen.decode(errors="replace")
    text = screen.decode(errors="replace")
    assert "2 to run (1 only to analyse)" in text
    assert "points:" in text and "completed 4, failed 0, running" in text

    after = mtimes(out)
    changed = {k for k in after if after[k] != before.get(k)}
    assert {k.split("/")[1] for k in changed} == {"phi_init=0.3,seed=2", "phi_init=0.45,seed=1"}
    assert gone in changed and "points/phi_init=0.45,seed=1/run.h5" not in changed
    assert len(table(out)) == 4


def test_points_measured_elsewhere_are_not_run(local_run, tiny_file, tmp_path):
    """--skip-measured: a committed table's finished points are not run again in a new
    folder (its run folders gone); a point it lists as failed is, and results.csv holds
    only this folder's points."""
    out, _ = local_run
    rows = table(out)
    redo = "phi_init=0.45,seed=2"
    committed = tmp_path / "committed.csv"
    with open(committed, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({**r, "status": "failed" if r["point"] == redo else r["status"]}
                    for r in rows)
    fresh = tmp_path / "fresh"
    plan = sweep_cli(tiny_file, "-o", fresh, "--dry-run", "--skip-measured", committed
                     ).stdout.splitlines()
    assert sorted(ln.split("\t")[1] for ln in plan) == ["run", "skip", "skip", "skip"]
    res = sweep_cli(tiny_file, "-o", fresh, "--workers", "1", "--skip-measured", committed)
    assert "3 measured elsewhere, 1 to run" in res.stderr
    assert [r["point"] for r in table(fresh)] == [redo]
    assert {p.name for p in (fresh / "points").iterdir()} == {redo}
    again = sweep_cli(tiny_file, "-o", fresh, "--skip-measured", committed)
    assert "all complete or measured elsewhere (3): nothing to run" in again.stderr
    bad = write(tmp_path / "bad.csv", "a,b\n1,2\n")
    res = sweep_cli(tiny_file, "-o", tmp_path / "never", "--skip-measured", bad, check=False)
    assert res.returncode == 2 and "not a results table" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "never").exists()


def test_changed_parameters_refused(local_run, tiny_file, tmp_path):
    """The same folder names with another [set] value: refused before anything runs."""
    out, _ = local_run
    before = mtimes(out)
    other = write(tmp_path / "other.toml", TINY.replace("system.radius = 35",
                                                        "system.radius = 36"))
    res = sweep_cli(other, "-o", out, check=False)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "made by the sweep" in lines[0]      # not this sweep's folder
    res = sweep_cli(other, "-o", out, "--force", check=False)       # into it anyway:
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "other parameters" in lines[0]       # its points are refused
    assert "system.radius = 35.0 (expected 36)" in lines[0]
    assert mtimes(out) == before


def test_trajectory_problems(local_run, keys, tiny_file, tmp_path):
    """A trajectory cut short is incomplete; one with another parameter is a mismatch."""
    out, _ = local_run
    sweep = load_sweep(tiny_file, keys)
    point = sweep.points()[0]
    src = out / "points" / point.name / "run.h5"
    assert trajectory_problem(src, sweep.expected(point), keys) is None
    cut = tmp_path / "cut.h5"
    shutil.copy(src, cut)
    with h5py.File(cut, "r+") as f:
        f["particles/trajectory/position/value"].resize(20, axis=0)
    kind, why = trajectory_problem(cut, sweep.expected(point), keys)
    assert kind == "incomplete" and "20 of 30 frames" in why
    unfinished = tmp_path / "unfinished.h5"
    shutil.copy(src, unfinished)
    with h5py.File(unfinished, "r+") as f:
        f["checkpoint"].attrs["completed"] = 0
        f["checkpoint"].attrs["stop_reason"] = "interrupted by SIGINT at step 9"
    kind, why = trajectory_problem(unfinished, sweep.expected(point), keys)
    assert kind == "incomplete" and "interrupted by SIGINT at step 9" in why
    other = tmp_path / "other.h5"
    shutil.copy(src, other)
    with h5py.File(other, "r+") as f:
        f["parameters/surfactant"].attrs["dgamma"] = 6.0
    kind, why = trajectory_problem(other, sweep.expected(point), keys)
    assert kind == "mismatch" and "surfactant.dgamma = 6.0 (expected 3)" in why


def test_failed_point_recorded_others_done(cluster, tmp_path):
    """A point raftbox refuses once the run is set up (a dt the reference engine's contacts
    cannot take, which only raftbox can judge) is recorded with raftbox's error; the other
    point completes; exit 1."""
    path = write(tmp_path / "f.toml", f'base = "{QUICK}"\n[grid]\n'
                                      f'run.engine = ["box2d", "reference"]\n'
                                      f'[set]\nsystem.radius = 35\nrun.dt = 0.5\n'
                                      f'run.frames = 20\n')
    out = tmp_path / "out"
    res = sweep_cli(path, "-o", out, "--scheduler", cluster["address"], check=False)
    assert res.returncode == 1, res.stderr
    rows = {r["run.engine"]: r for r in table(out)}
    assert rows["box2d"]["status"] in ("ok", "not_jammed")
    assert rows["reference"]["status"] == "failed"
    error = rows["reference"]["error"]
    assert "raftbox exit 2" in error and "run.dt: unstable for the reference engine" in error
    assert not (out / "points" / "engine=reference" / "run.h5").exists()
    assert "1 points failed" in res.stderr


def _dead(p: psutil.Process) -> bool:
    try:
        return not p.is_running() or p.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def test_worker_killed_mid_run(cluster, tmp_path):
    """SIGKILL the worker process running a point while its raftbox writes frames: the
    raftbox child dies with it at once (it would otherwise run on for about a second),
    Dask reruns the point on a live worker, and every point completes."""
    path = write(tmp_path / "k.toml", f'base = "{QUICK}"\n[grid]\nsystem.seed = [1, 2, 3, 4]\n'
                                      f'[set]\nsystem.radius = 45\nrun.frames = 30\n')
    out = tmp_path / "out"
    proc = subprocess.Popen(RAFTAN + [str(path), "-o", str(out), "--scheduler",
                                      cluster["address"]], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    nannies = [psutil.Process(p.pid) for p in cluster["nannies"]]
    victim = child = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline and proc.poll() is None:
        if list(out.glob("points/*/run.*.partial.h5")):  # a run past its set-up
            for p in (c for n in nannies for c in n.children(recursive=True)):
                try:  # by path: raftbox re-executes itself, and is then named "exe"
                    if os.path.basename(p.exe()) == "raftbox":
                        child, victim = p, p.parent()
                        break
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    continue
        time.sleep(0.01)
    assert victim is not None, "no raftbox run seen"
    victim.kill()
    t0 = time.monotonic()
    while not _dead(child) and time.monotonic() - t0 < 0.5:
        time.sleep(0.01)
    assert _dead(child), "raftbox outlived its killed worker"
    stdout, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, stderr
    rows = table(out)
    assert len(rows) == 4 and all(r["status"] in ("ok", "not_jammed") for r in rows), rows
    assert not list(out.glob("points/*/run.*.partial.h5"))


# --------------------------------------------------------------------------- the swept key
def _rows_over_dgamma() -> list[dict]:
    """A dgamma sweep at one phi_init: N falls from 8 to 5 with dgamma (made-up values),
    one seed per point."""
    return [{"surfactant.dgamma": dg, "system.seed": "1", "system.phi_init": "0.3",
             "surfactant.phi_rcp": "0.84", "status": "ok", "N": n, "R_star": 20.0,
             "W_star": 5.0 + i} for i, (dg, n) in enumerate((("3", 8.0), ("6", 5.0)))]


def test_figures_follow_the_swept_key():
    """A sweep of dgamma (phi_init fixed at 0.3) is drawn against dgamma: two x values, no
    C2 fit through one phi_init, the files named after dgamma; a sweep of phi_init stays
    against phi_init, one with a single phi_init value runs along the key that varies."""
    rows = _rows_over_dgamma()
    grid = ["surfactant.dgamma", "system.seed"]
    assert sweep_axis(grid, rows) == "surfactant.dgamma"
    assert sweep_axis(["system.phi_init", "surfactant.dgamma"], rows) == "surfactant.dgamma"
    assert sweep_axis(["system.phi_init", "system.seed"], [{"system.phi_init": "0.2"},
                                                           {"system.phi_init": "0.4"}]) \
        == "system.phi_init"
    series = build_series(rows, grid)
    assert len(series) == 1 and series[0].x_key == "surfactant.dgamma"
    assert [p.x for p in series[0].points] == [3.0, 6.0]
    assert series[0].C2 is None
    from raftan.sweep.plots import figure_names

    assert figure_names(series) == ("N_vs_dgamma.png", "RW_vs_dgamma.png")
    ax = figure_n(series).axes[0]
    assert "Delta" in ax.get_xlabel() and "phi" not in ax.get_xlabel()
    n_line = next(ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2)
    assert list(n_line.get_xdata()) == [3.0, 6.0] and list(n_line.get_ydata()) == [8.0, 5.0]
    assert not any("C_2" in t.get_text() for t in ax.get_legend().get_texts())
    assert all("Delta" in a.get_xlabel() for a in figure_rw(series).axes)


def test_summary_leaves_the_spread_of_one_run_empty(tmp_path):
    """One run per point: no standard deviation to give (0.0 would claim a measured spread
    of zero); two runs give theirs."""
    rows = _rows_over_dgamma()
    rows.append({**rows[0], "system.seed": "2", "N": 10.0})
    write_summary(tmp_path / "summary.csv", build_series(rows, ["surfactant.dgamma",
                                                                "system.seed"]))
    with open(tmp_path / "summary.csv", newline="") as fh:
        got = {r["surfactant.dgamma"]: r for r in csv.DictReader(fh)}
    got = {f"{float(k):g}": r for k, r in got.items()}
    assert got["6"]["runs"] == "1" and got["6"]["N_mean"] == "5.0" and got["6"]["N_std"] == ""
    assert got["3"]["runs"] == "2" and float(got["3"]["N_std"]) == pytest.approx(math.sqrt(2))
    assert float(got["6"]["N_mass"]) == pytest.approx(4 * math.pi * 0.84 / 0.3)


def test_dgamma_sweep_end_to_end(tmp_path):
    """raftan sweep over dgamma alone writes N_vs_dgamma.png and RW_vs_dgamma.png (no
    phi_init figure) and a summary row per dgamma, with N_std empty for its one run."""
    path = write(tmp_path / "dg.toml", f'base = "{QUICK}"\n[grid]\n'
                                       f'surfactant.dgamma = [3, 6]\n[set]\n'
                                       f'system.radius = 40\nrun.frames = 30\n'
                                       f'run.stop_front_fraction = 0.9\n')
    out = tmp_path / "out"
    sweep_cli(path, "-o", out, "--workers", "2")
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["N_vs_dgamma.png", "RW_vs_dgamma.png"], names
    jammed = sorted(float(r["surfactant.dgamma"]) for r in table(out) if r["status"] == "ok")
    with open(out / "summary.csv", newline="") as fh:
        summary = list(csv.DictReader(fh))
    assert jammed and sorted(float(r["surfactant.dgamma"]) for r in summary) == jammed
    assert all(r["runs"] == "1" and r["N_std"] == "" and r["N_mean"] != "" for r in summary)
    # The folder, figures and all, is this sweep's: a rerun resumes it.
    assert "nothing to run" in sweep_cli(path, "-o", out).stderr


@pytest.mark.parametrize("command", ["sweep", "reproduce"])
def test_ctrl_c_exits_130_and_the_sweep_resumes(tmp_path, command):
    """Ctrl-C (SIGINT to the terminal's whole process group: raftan, its Dask workers and
    their raftbox runs) once a point has finished: exit 130, one message saying what was
    kept and how to resume, no click "Aborted!", no traceback, no half-written run left;
    the same command then runs only the rest. raftan reproduce runs its study the same way."""
    import signal

    path = write(tmp_path / "c.toml", f'base = "{QUICK}"\n[grid]\nsystem.seed = [1, 2, 3, 4]\n'
                                      f'[set]\nsystem.radius = 45\nrun.frames = 30\n')
    out = tmp_path / "out"
    cli = [sys.executable, "-m", "raftan.cli", command]
    # SIGINT at its default, as under a terminal: a test run started in the background by
    # a non-interactive shell would hand its ignored SIGINT on to raftan.
    proc = subprocess.Popen(cli + [str(path), "-o", str(out), "--workers", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and proc.poll() is None:
        records = [json.loads(p.read_text()) for p in out.glob("points/*/point.json")
                   if p.stat().st_size]
        if any(r.get("status") in ("ok", "not_jammed") for r in records) and \
                list(out.glob("points/*/run.*.partial.h5")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, stderr
    assert "Aborted!" not in stderr and "Traceback" not in stderr, stderr
    line = next(ln for ln in stderr.splitlines() if ln.startswith("raftan: interrupted"))
    kept = int(re.search(r"(\d+) of 4 points are complete and kept", line).group(1))
    assert 1 <= kept < 4 and f"raftan {command} {path} -o {out}" in line
    assert not list(out.glob("points/*/run.*.partial.h5*"))
    assert len([r for r in table(out) if r["status"] in ("ok", "not_jammed")]) == kept
    res = subprocess.run(cli + [str(path), "-o", str(out)], capture_output=True, text=True,
                         timeout=TIMEOUT)
    assert res.returncode == 0, res.stderr
    assert f"{kept} complete" in res.stderr and f"{4 - kept} to run" in res.stderr
    assert len(table(out)) == 4

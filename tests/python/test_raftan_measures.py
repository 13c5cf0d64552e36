"""raftan.measures: a measure registered from outside reaches every consumer (the JSON, the
summary table, the plot's key numbers, a sweep's results.csv, the docs check) without a
line changed elsewhere; and a stored analysis reads back into the same Results."""

import csv
import json
import os

import numpy as np
import pytest

from raftan.analysis import Analysis, Settings
from raftan.io import open_trajectory
from raftan.measures import Block, Column, Measure, Results, Setting, register, unregister
from raftan.measures.registry import json_keys_markdown, with_json_keys
from raftan.report import summary

from raftan_fixtures import data_dir, power_run, ramp_run, repo_root  # noqa: F401
from test_raftan_cli import ANALYSIS_DOC, undocumented_json_keys


def late_peak(ctx) -> None:
    """The toy estimator: the mean band peak over the frames from ``toy_from`` (tau) on."""
    res = ctx.results
    sel = res.time >= ctx.settings.toy_from
    res.detail["toy"] = float(np.nanmean(res.edges.peak[sel])) if sel.any() else None


TOY = Measure(
    name="toy",
    compute=late_peak,
    settings=(Setting("toy_from", 20.0, "Toy: the late peak's frames start here (tau).", "tau",
                      low=0),),
    blocks=(Block("toy", lambda r: {"late_peak": r.stage("toy")},
                  "- `toy.late_peak`: the mean peak from `--toy-from` on"),),
    summary=lambda d: [("toy late peak", f"{d['toy']['late_peak']:.5f}", "toy measure")],
    key_numbers=lambda d, ls, ts: [("toy", f"{d['toy']['late_peak']:.5f}")],
    columns=(Column("toy_late_peak", "toy.late_peak"),),
)


@pytest.fixture
def toy():
    register(TOY)
    yield TOY
    unregister("toy")


def test_a_registered_measure_is_in_the_json_table_docs_and_sweep(toy, ramp_run, tmp_path):
    from raftan import plots
    from raftan.sweep.file import RaftboxKeys, load_sweep
    from raftan.sweep.run import point_row, result_columns, write_results

    with open_trajectory(ramp_run.path) as traj:
        res = Analysis(Settings(toy_from=25.0)).compute(traj)
    doc = res.to_dict()
    # The toy's value, from the JSON's own series: the peak of the frames at t >= 25 tau.
    t, peak = np.array(doc["series"]["time"]), np.array(doc["series"]["phi_peak"], float)
    assert doc["toy"]["late_peak"] == pytest.approx(peak[t >= 25.0].mean())
    assert doc["settings"]["toy_from"] == 25.0
    assert f"toy late peak  " in summary(res)
    assert ("toy", f"{doc['toy']['late_peak']:.5f}") in plots.key_numbers(res)
    # The docs check: the registry documents the key, and the committed page lacks it.
    keys = [ln[3:].split("`")[0] for ln in json_keys_markdown().splitlines()
            if ln.startswith("- `")]
    assert "toy.late_peak" in keys and undocumented_json_keys(doc, keys) == []
    with open(ANALYSIS_DOC) as fh:
        page = fh.read()
    assert "toy.late_peak" not in page and "toy.late_peak" in with_json_keys(page)
    # A sweep's results.csv, written by the sweep's own row and table functions.
    raftbox = os.path.join(repo_root(), "raftbox")
    if not os.access(raftbox, os.X_OK):
        pytest.skip("./raftbox not built (run make)")
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(f'base = "{os.path.join(repo_root(), "params", "quick.ini")}"\n'
                          "[grid]\nsystem.seed = [1]\n")
    sweep = load_sweep(sweep_file, RaftboxKeys.from_raftbox(raftbox))
    (point,) = sweep.points()
    folder = tmp_path / "points" / point.name
    folder.mkdir(parents=True)
    (folder / "analysis.json").write_text(json.dumps(doc))
    (folder / "point.json").write_text(json.dumps({"status": doc["status"]}))
    write_results(tmp_path / "results.csv", result_columns(sweep),
                  [point_row(sweep, point, folder)])
    with open(tmp_path / "results.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert float(row["toy_late_peak"]) == pytest.approx(doc["toy"]["late_peak"])


def test_the_analysis_options_come_from_the_registry(toy):
    """A command decorated after the toy's registration (the CLI's commands are made on
    import, after the built-in measures) has its option, help and range."""
    import click
    from click.testing import CliRunner

    from raftan.cli.options import analysis_options, settings_from

    @click.command()
    @analysis_options
    def cmd(**kwargs):
        click.echo(json.dumps(settings_from(kwargs).as_dict()))

    runner = CliRunner()
    assert "Toy: the late peak's frames start here (tau)." in runner.invoke(
        cmd, ["--help"], terminal_width=200).output
    assert json.loads(runner.invoke(cmd, ["--toy-from", "30"]).output)["toy_from"] == 30.0
    assert runner.invoke(cmd, ["--toy-from", "-1"]).exit_code == 2


def test_docs_json_keys_are_the_registrys():
    """docs/analysis.md's key list is the registry's (python -m raftan.measures
    docs/analysis.md rewrites it)."""
    with open(ANALYSIS_DOC) as fh:
        page = fh.read()
    assert with_json_keys(page) == page


def test_a_taken_name_is_refused():
    with pytest.raises(ValueError, match="setting dr already registered"):
        register(Measure("other", settings=(Setting("dr", 1.0, "again"),)))


def test_a_measure_for_some_files_only_has_no_settings():
    # Its settings would be in every file's JSON settings, also where it does not apply.
    with pytest.raises(ValueError, match="for some trajectories only"):
        register(Measure("other", applies=lambda traj: False,
                         settings=(Setting("other_dr", 1.0, "a width"),)))


def test_a_measure_that_does_not_apply_leaves_the_json_as_it_was(ramp_run):
    """A measure that applies to no file: not run, its output None, its block absent; the
    JSON is the one without it (the band's stress on a file without run.stress)."""
    with open_trajectory(ramp_run.path) as traj:
        before = Analysis().compute(traj).to_dict()
    never = register(Measure("never", compute=lambda ctx: pytest.fail("ran"),
                             applies=lambda traj: False,
                             blocks=(Block("never", lambda r: 1, "- `never`"),)))
    try:
        with open_trajectory(ramp_run.path) as traj:
            res = Analysis().compute(traj)
        assert res.stage("never") is None and "never" in res.not_applied
        assert res.to_dict() == before and list(res.to_dict()) == list(before)
        back = Results.from_json(json.loads(json.dumps(res.to_dict())))
        assert back.stage("never") is None
    finally:
        unregister(never.name)


def test_from_json_reads_back_the_same_results(power_run, tmp_path):
    """Results.from_json gives the document back unchanged, and the values the summary,
    the key numbers and the comparison read agree with the computed Results."""
    from raftan import plots
    from raftan.compare import compare_results

    with open_trajectory(power_run.path) as traj:
        res = Analysis().compute(traj)
    doc = json.loads(json.dumps(res.to_dict()))
    back = Results.from_json(doc)
    assert back.to_dict() == doc
    assert summary(back) == summary(res)
    assert plots.key_numbers(back) == plots.key_numbers(res)
    assert back.jamming == res.jamming and back.n_cracks == res.n_cracks
    np.testing.assert_array_equal(back.edges.R_T, res.edges.R_T)
    assert [r["ok"] for r in compare_results(back, res)] == [
        r["ok"] for r in compare_results(res, res)]
    with pytest.raises(LookupError, match="not in an analysis JSON"):
        back.phi


def test_plot_and_compare_take_an_analysis_json(power_run, tmp_path):
    """raftan plot of an analysis JSON draws the figures raftan plot of its trajectory
    draws, pixel for pixel; raftan compare of the JSON against its trajectory finds no
    difference."""
    from click.testing import CliRunner

    from raftan.cli import main
    runner = CliRunner()
    doc = tmp_path / "a.json"
    assert runner.invoke(main, ["analyze", power_run.path, "--json", str(doc)]).exit_code == 0
    for src, out in ((power_run.path, "h5"), (str(doc), "json")):
        r = runner.invoke(main, ["plot", src, "-o", str(tmp_path / out), "-q"])
        assert r.exit_code == 0, r.output
    for name in ("profiles", "fronts", "snapshots", "summary"):
        assert (tmp_path / "h5" / f"{name}.png").read_bytes() == (
            tmp_path / "json" / f"{name}.png").read_bytes(), name
    r = runner.invoke(main, ["compare", str(doc), power_run.path, "--json", "-", "-q"])
    assert r.exit_code == 0, r.output
    assert all(row["difference"] in (0, None) for row in json.loads(r.stdout)["rows"])


def test_matplotlib_only_in_the_figure_modules_plots_names():
    """The modules that import matplotlib are raftan.plots and those its docstring names."""
    import ast
    import re
    from pathlib import Path

    import raftan
    from raftan import plots
    root = Path(raftan.__file__).parent
    users = set()
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] == "matplotlib" for n in names):
                rel = path.relative_to(root.parent).with_suffix("")
                users.add(".".join(rel.parts))
    first = plots.__doc__.split("\n\n", 1)[0]
    named = set(re.findall(r":mod:`(raftan\.[\w.]+)`", first)) | {"raftan.plots"}
    assert users == named


def test_no_raftan_module_sets_the_backend_or_uses_pyplot():
    """raftan draws on matplotlib Figure objects only: a module that calls matplotlib.use or
    imports pyplot would switch the backend of a user's notebook or GUI when imported or
    called."""
    import ast
    from pathlib import Path

    import raftan
    offenders = []
    for path in Path(raftan.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [f"{node.module}.{a.name}" for a in node.names] if isinstance(node, ast.ImportFrom) else [])
            if any(n.startswith("matplotlib.pyplot") or n == "matplotlib.use" for n in names):
                offenders.append(f"{path.name}:{node.lineno}")
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use"
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "matplotlib"):
                offenders.append(f"{path.name}:{node.lineno}")
    assert offenders == []

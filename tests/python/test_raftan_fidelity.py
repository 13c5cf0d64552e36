"""The fidelity study's band measures against synthetic truth (raftan.bandmeasures), and
its table and figures on a hand-built study folder (raftan.fidelity, raftan fidelity)."""

import csv
import json
import math
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from raftan import synthetic as S
from raftan.fidelity.bandmeasures import band_measures
from raftan.cli import main
from raftan.fidelity.study import cells, collect, cracked_boundary, load_plan

R_T, R_L = 40.0, 52.0
W = R_L - R_T
R_CUT = R_T + max(2.0, 0.2 * W)       # the crack detector's default r_cut


def _band(n: int, depth_frac: float, alpha: float, seed: int = 1):
    rng = np.random.default_rng(seed)
    thetas = 0.3 + 2 * np.pi * np.arange(n) / max(n, 1)
    pts, _ = S.band_frame(R_T, R_L, 60.0, 0.8, 0.3, rng, crack_thetas=thetas if n else (),
                          crack_depth=depth_frac * W, crack_alpha_deg=alpha)
    return band_measures(pts, np.ones(len(pts)), R_T, R_L)


def test_uncracked_lattice_band_packs_at_its_lattice_fraction():
    m = _band(0, 0.0, 20.0)
    assert m.N == 0
    assert m.phi_band == pytest.approx(0.8, abs=0.003)       # the lattice's phi, exactly
    assert m.phi_uncracked == m.phi_band
    assert math.isnan(m.depth_over_W)
    assert m.cracked_fraction == 0.0


@pytest.mark.parametrize("n, depth_frac, alpha", [(4, 0.6, 20.0), (6, 0.4, 15.0)])
def test_wedges_of_known_depth_and_opening(n, depth_frac, alpha):
    """Wedges carved with their vertex at R_T + depth: depth/W is the carved fraction (the
    removed disks that touched the vertex deepen the tip by up to a disk, 1 d / W, and the
    detector's hole, what a disk of radius 1/2 d reaches, stops short of the apex by up to
    (1/2) (1/sin(alpha) - 1) d); the
    cracked fraction of the circle at r_cut is the wedges' width there, 2 (R_T + depth -
    r_cut) tan(alpha) each, widened by up to a disk on each face (disks touching a face are
    removed) and narrowed by the detector's dilation (0.15 d a face). The band away from
    the wedges keeps the lattice's packing, while the whole band's drops."""
    m = _band(n, depth_frac, alpha)
    assert m.N == n
    short = 0.5 * (1.0 / np.sin(np.radians(alpha)) - 1.0)
    assert depth_frac - short / W <= m.depth_over_W <= depth_frac + 1.0 / W
    width = 2 * (R_T + depth_frac * W - R_CUT) * np.tan(np.radians(alpha))
    circ = 2 * np.pi * R_CUT
    assert n * (width - 0.3) / circ <= m.cracked_fraction <= n * (width + 2.0) / circ
    assert m.phi_uncracked == pytest.approx(0.8, abs=0.003)
    assert m.phi_band < 0.8 - 0.01


def test_porous_band_packing_away_from_the_cracks():
    """A porous band (voids cut until its disk centres are at 0.72 per area) with two deep
    wedges: the Voronoi packing away from the openings is the band's 0.72 (within the
    voids' scatter), while the whole band's is lower. (A void next to the hole opens onto
    it as one more opening, so N may exceed 2.)"""
    rng = np.random.default_rng(3)
    wedges = [S.Wedge(theta=0.5, alpha_deg=20.0, depth=8.0),
              S.Wedge(theta=3.5, alpha_deg=20.0, depth=8.0)]
    pts = S.porous_band_frame(R_T, R_L, 60.0, 0.3, rng, wedges, edge_rms=0.0, face_rms=0.0)
    m = band_measures(pts, np.ones(len(pts)), R_T, R_L)
    assert m.N >= 2
    assert m.phi_uncracked == pytest.approx(0.72, abs=0.02)
    assert m.phi_band < m.phi_uncracked - 0.01


# --------------------------------------------------------------------------- the study
STUDY = """
description = "hand-built"
base = "default.ini"
[grid]
surfactant.dgamma = [3, 6, 12]
system.phi_init = [0.3, 0.4]
system.seed = [1, 2]
[set]
system.radius = 200
[centre]
surfactant.dgamma = 3
system.phi_init = 0.3
[variants.harmonic]
forces.attraction_law = "harmonic"
[variants.mass-10]
system.mass = 10
"""
# (dgamma, phi_init) -> (N, phi*) for seeds 1 and 2: cracked up to dgamma 6 at 0.3 and
# at 3 only at 0.4; (12, 0.4) not run.
TRUTH = {(3, 0.3): ((8, 0.70), (10, 0.72)), (6, 0.3): ((4, 0.75), (2, 0.77)),
         (12, 0.3): ((0, 0.82), (0, 0.80)), (3, 0.4): ((6, 0.71), (6, 0.71)),
         (6, 0.4): ((0, 0.79), (0, 0.81))}


def _point(root, name, overrides, N, phi):
    folder = root / "points" / name
    folder.mkdir(parents=True)
    (folder / "point.json").write_text(json.dumps(
        {"name": name, "status": "ok", "overrides": overrides, "settings": {"sat_tol": 0.02}}))
    (folder / "analysis.json").write_text(json.dumps({
        "jamming": {"phi_star": phi, "t_star": 30.0, "R_star": 50.0, "W_star": 5.0,
                    "frame_star": 1},
        "cracks": {"N": N, "N_final": N}, "alpha": {"mean_deg": 30.0, "std_deg": 5.0},
        "theory": {"C2": 0.3}, "series": {"time": [1.0, 2.0], "R_T": [1, 2], "R_L": [2, 3]},
        "settings": {}}))


@pytest.fixture()
def study(tmp_path):
    (tmp_path / "study.toml").write_text(STUDY)
    own, other = tmp_path / "fid", tmp_path / "repro"
    for (g, p), seeds in TRUTH.items():
        for s, (N, phi) in enumerate(seeds, 1):
            ov = {"system.radius": "200", "surfactant.dgamma": str(g),
                  "system.phi_init": str(p), "system.seed": str(s)}
            # The dgamma 3 points come from the other study, named its own way.
            root, name = ((other, f"phi_init={p},seed={s},dgamma={g}") if g == 3
                          else (own, f"dgamma={g},phi_init={p},seed={s}"))
            _point(root, name, ov, N, phi)
    _point(own, "harmonic,seed=1", {"system.radius": "200", "surfactant.dgamma": "3",
                                    "system.phi_init": "0.3", "system.seed": "1",
                                    "forces.attraction_law": "harmonic"}, 3, 0.66)
    return tmp_path


def test_collect_finds_every_point_and_marks_the_missing(study):
    plan = load_plan(study / "study.toml")
    rows = collect(plan, [study / "fid", study / "repro"], measures=False)
    assert len(rows) == 12 + 2 + 2
    status = {r["point"]: r["status"] for r in rows}
    assert [p for p, s in status.items() if s == "missing"] == [
        "dgamma=12,phi_init=0.4,seed=1", "dgamma=12,phi_init=0.4,seed=2",
        "harmonic,seed=2", "mass-10,seed=1", "mass-10,seed=2"]
    grid = cells(rows)
    assert grid[(3.0, 0.3)]["phi_star"].mean == pytest.approx(0.71)
    assert grid[(3.0, 0.3)]["phi_star"].std == pytest.approx(0.02 / math.sqrt(2))
    assert grid[(12.0, 0.4)]["phi_star"] is None
    assert cracked_boundary(grid) == [(0.3, pytest.approx(math.sqrt(72))),
                                      (0.4, pytest.approx(math.sqrt(18)))]


def test_cli_writes_the_table_and_figures_and_guards_them(study):
    runner = CliRunner()
    args = ["fidelity", str(study / "study.toml"), str(study / "fid"), str(study / "repro"),
            "-o", str(study / "out"), "--no-measures"]
    res = runner.invoke(main, args)
    assert res.exit_code == 0, res.output
    for name in ("results.csv", "table.md", "phase_diagram.png", "vs_dgamma.png",
                 "variants.png"):
        assert (study / "out" / name).stat().st_size > 0
    rows = list(csv.DictReader(open(study / "out" / "results.csv")))
    assert sum(r["status"] == "missing" for r in rows) == 5
    md = (study / "out" / "table.md").read_text()
    assert "| 3 | 0.3 | 2 | 0.710 ± 0.014 |" in md
    assert "| harmonic | 1 | 0.660 |" in md
    again = runner.invoke(main, args)
    assert again.exit_code == 2 and "exists (use --force" in again.output
    (study / "fid" / "results.csv").write_text("the sweep's")
    into = runner.invoke(main, args[:-3] + ["-o", str(study / "fid"), "--no-measures",
                                            "--force"])
    assert into.exit_code == 2 and "is an input" in into.output
    assert (study / "fid" / "results.csv").read_text() == "the sweep's"


def test_phase_diagram_draws_the_boundary_between_the_points(study):
    from raftan.fidelity.plots import figure_phase

    plan = load_plan(study / "study.toml")
    rows = collect(plan, [study / "fid", study / "repro"], measures=False)
    ax = figure_phase(rows, plan).axes[0]
    line = next(l for l in ax.get_lines() if l.get_label().startswith("cracked"))
    np.testing.assert_allclose(line.get_xdata(), np.repeat([math.sqrt(72), math.sqrt(18)], 2))


def test_previous_table_stands_for_the_points_no_folder_holds(study):
    """A table written earlier keeps its finished points once their folders are gone; a
    folder still wins over the table, and a table of another study is refused."""
    runner = CliRunner()
    base = ["fidelity", str(study / "study.toml"), str(study / "fid"), str(study / "repro")]
    assert runner.invoke(main, base + ["-o", str(study / "first"), "--no-measures"]
                         ).exit_code == 0
    first = {r["point"]: r for r in csv.DictReader(open(study / "first" / "results.csv"))}
    # The dgamma 6 folders are lost; a harmonic seed-2 folder appears that the table lacks.
    for folder in (study / "fid" / "points").glob("dgamma=6,*"):
        shutil.rmtree(folder)
    _point(study / "fid", "harmonic,seed=2", {"system.radius": "200",
                                              "surfactant.dgamma": "3",
                                              "system.phi_init": "0.3", "system.seed": "2",
                                              "forces.attraction_law": "harmonic"}, 5, 0.68)
    out = study / "first"
    res = runner.invoke(main, base + ["-o", str(out), "--no-measures", "--force",
                                      "--previous", str(out / "results.csv")])
    assert res.exit_code == 0, res.output
    rows = {r["point"]: r for r in csv.DictReader(open(out / "results.csv"))}
    for seed, (N, phi) in enumerate(TRUTH[(6, 0.3)], 1):
        row = rows[f"dgamma=6,phi_init=0.3,seed={seed}"]
        assert row["status"] == "ok" and float(row["phi_star"]) == phi
        assert float(row["N"]) == N
        assert row["source"] == first[row["point"]]["source"]
    assert float(rows["harmonic,seed=2"]["phi_star"]) == 0.68
    assert sum(r["status"] == "missing" for r in rows.values()) == 4
    assert "| 6 | 0.3 | 2 | 0.760 ± 0.014 |" in (out / "table.md").read_text()
    # Without the table the lost points are missing again.
    res = runner.invoke(main, base + ["-o", str(study / "bare"), "--no-measures"])
    bare = list(csv.DictReader(open(study / "bare" / "results.csv")))
    assert sum(r["status"] == "missing" for r in bare) == 8
    # A table whose point names other grid values is another study's.
    wrong = study / "wrong.csv"
    text = (out / "results.csv").read_text().replace(
        '"dgamma=6,phi_init=0.3,seed=1",,6.0', '"dgamma=6,phi_init=0.3,seed=1",,12.0', 1)
    assert text != (out / "results.csv").read_text()
    wrong.write_text(text)
    res = runner.invoke(main, base + ["-o", str(study / "w"), "--no-measures",
                                      "--previous", str(wrong)])
    assert res.exit_code == 2 and "surfactant.dgamma" in res.output
    assert not (study / "w").exists()

"""The per-disk stress of run.stress (docs/output-format.md#stress) read by raftan and checked
against independent truth: hand calculations on built configurations (raftan.stress), the
virial theorem on a relaxed raft at rest, the other engine, and the radial force balance of
a real band (raftan.stress.band_balance). The hand-made configurations of the engines
themselves (a pair under a known load, a hexagonal patch, a pair held by the attraction alone)
are tests/c/test_stress.c."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from raftan import stress as S
from raftan.analysis import Analysis
from raftan.io import open_trajectory

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
pytestmark = pytest.mark.skipif(not RAFTBOX.exists(), reason="./raftbox not built (make)")


def _run(tmp_path_factory, name: str, *sets: str, engine: str = "box2d") -> Path:
    out = tmp_path_factory.mktemp(name) / f"{name}.h5"
    cmd = [str(RAFTBOX), str(ROOT / "params" / "quick.ini"), "-o", str(out), "--threads", "1",
           "--quiet", "--engine", engine, "--set", "run.stress=true"]
    for s in sets:
        cmd += ["--set", s]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr
    return out


# --------------------------------------------------------------------- by hand (no engine)
def _hex(a: float, rings: int = 2) -> np.ndarray:
    """Centres of a hexagonal patch of spacing a (d): a disk and its rings."""
    pts = [(i * a + 0.5 * j * a, j * a * np.sqrt(3) / 2)
           for i in range(-rings, rings + 1) for j in range(-rings, rings + 1)]
    pts = np.array([p for p in pts if np.hypot(*p) < rings * a + 1e-9])
    return pts


def test_disk_pressure_of_a_hexagonal_cell_is_the_hand_value():
    # W = (3/2) A r I on the central disk (six bonds of force A at r): its hexagonal Voronoi
    # cell (sqrt 3 / 2) r^2 gives p = 3 A r / (sqrt 3 r^2) = sqrt(3) A / r.
    a, A = 1.0, 1.0
    x = _hex(a)
    W = np.zeros((len(x), 3))
    centre = int(np.argmin(np.hypot(x[:, 0], x[:, 1])))
    W[centre] = (1.5 * A * a, 1.5 * A * a, 0.0)
    p = S.disk_pressure(x, np.ones(len(x)), W, wall_radius=None)
    assert p[centre] == pytest.approx(np.sqrt(3) * A / a, rel=1e-9)


def test_polar_components_turn_with_the_disk():
    # A radial pressed bond at angle 30 deg: W = s n (x) n has W_rr = s, W_tt = 0 wherever it is.
    th = np.radians(30.0)
    n = np.array([np.cos(th), np.sin(th)])
    x = 5.0 * n[None, :]
    W = 2.0 * np.array([[n[0] ** 2, n[1] ** 2, n[0] * n[1]]])
    rr, tt, r = S.polar_components(x, W)
    assert (rr[0], tt[0], r[0]) == pytest.approx((2.0, 0.0, 5.0), abs=1e-12)


def test_radial_stress_of_a_ring_under_hoop_load():
    # Disks on a ring of radius R, each with W = s e_t (x) e_t (hoop compression): the annulus
    # holding them has sigma_tt = -N s / area, sigma_rr = 0, P = N s / (2 area).
    R, N, s, dr = 10.2, 60, 0.7, 1.0
    th = np.linspace(0, 2 * np.pi, N, endpoint=False)
    x = R * np.c_[np.cos(th), np.sin(th)]
    et = np.c_[-np.sin(th), np.cos(th)]
    W = s * np.c_[et[:, 0] ** 2, et[:, 1] ** 2, et[:, 0] * et[:, 1]]
    prof = S.radial_stress(x, W, dr, 12)
    area = np.pi * (11.0 ** 2 - 10.0 ** 2)
    assert prof.sigma_tt[10] == pytest.approx(-N * s / area, rel=1e-12)
    assert prof.sigma_rr[10] == pytest.approx(0.0, abs=1e-12)
    assert prof.pressure[10] == pytest.approx(N * s / (2 * area), rel=1e-12)
    assert np.all(prof.pressure[:10] == 0)


def test_drag_forces_follow_the_flow_inside_the_front_only():
    x = np.array([[3.0, 4.0], [30.0, 40.0]])     # r = 5 (inside R_s = 10), r = 50 (outside)
    v = np.zeros((2, 2))
    t, R_s, c = 2.0, 10.0, 0.5
    U = 0.75 * R_s / t
    F = S.drag_forces(x, v, t, R_s, c)
    assert F[0] == pytest.approx(c * U * np.array([0.6, 0.8]))
    assert F[1] == pytest.approx([0.0, 0.0])
    v[1] = (1.0, 0.0)
    assert S.drag_forces(x, v, t, R_s, c)[1] == pytest.approx([-c, 0.0])
    assert S.drag_forces(x, v, t, R_s, c, drag_region="front")[1] == pytest.approx([0.0, 0.0])


# --------------------------------------------------------------------- files of real runs
@pytest.fixture(scope="module")
def relaxed(tmp_path_factory) -> dict[str, Path]:
    """The same placement (R_sys = 30 d, seed 1) relaxed for 10 tau by each engine, Box2D's
    sleep off: the raft at rest, frame 0. 0.3 and 1 s of CPU."""
    sets = ("system.radius=30", "system.relax_time=10", "box2d.sleep=false", "run.stop_time=2",
            "run.frames=3")
    return {e: _run(tmp_path_factory, f"relaxed-{e}", *sets, engine=e)
            for e in ("box2d", "reference")}


def test_stress_is_absent_without_the_switch(small_jammed):
    with open_trajectory(small_jammed) as t:
        assert not t.has_stress
        assert "wall_force" not in t.observables
        with pytest.raises(Exception, match="no stress in this file"):
            t.virial(0)


@pytest.mark.parametrize("engine", ["box2d", "reference"])
def test_raft_at_rest_obeys_the_virial_theorem(relaxed, engine):
    # No external force on a raft at rest (the fluid at rest, every velocity ~0, nothing on
    # the wall): sum_i tr W_i = 0, i.e. the contacts carry exactly what the attraction pulls.
    # Measured: box2d 749.41 against -749.55 k d (2e-4), reference exact to 1e-12.
    with open_trajectory(relaxed[engine]) as t:
        assert t.has_stress
        c, a = t.virial(0, "contact"), t.virial(0, "attraction")
        contact = np.sum(c[:, 0] + c[:, 1])
        attraction = np.sum(a[:, 0] + a[:, 1])
        assert contact > 100.0                        # a cohesive raft: its contacts pressed
        tol = 2e-3 if engine == "box2d" else 1e-9
        assert contact + attraction == pytest.approx(0.0, abs=tol * contact)
        for k in (0, 1, 2):                            # the whole tensor, not just its trace
            assert np.sum(c[:, k] + a[:, k]) == pytest.approx(0.0, abs=tol * contact)
        assert t.observables["wall_force"][0] == pytest.approx(0.0, abs=1e-6)


def test_engines_agree_on_the_relaxed_raft(relaxed):
    # One placement relaxed by both: the same clusters closed to contact, so the same contact
    # virial up to the engines' overlaps (Box2D's soft contacts, 0.02% of d apart from the
    # springs'): measured 749.4 against 745.9 k d (0.5%); tolerance 2%.
    totals = {}
    for engine, path in relaxed.items():
        with open_trajectory(path) as t:
            c = t.virial(0, "contact")
            totals[engine] = np.sum(c[:, 0] + c[:, 1])
    assert totals["box2d"] == pytest.approx(totals["reference"], rel=0.02)


def _band_means(path: Path) -> dict[str, float]:
    """Mean band balance terms over the frames from t*/2 on (raftan.stress.band_balance
    across [R_T - 2 d, R_L + 2 d]), and the rms of the residual."""
    with open_trajectory(path) as t:
        res = Analysis().compute(t)
        e = res.edges
        t_from = 0.5 * (res.jamming.t_star or 10.0)
        rows = []
        for i in range(t.n_frames):
            if t.time[i] < t_from or not np.isfinite(e.R_T[i]):
                continue
            x, v = t.positions(i), t.velocities(i)
            W = t.virial(i, "contact") + t.virial(i, "attraction")
            F = S.drag_forces(x, v, t.time[i], t.observables["front_radius"][i],
                              t.observables["drag_coefficient"][i])
            b = S.band_balance(x, W, F, max(e.R_T[i] - 2.0, 0.5), e.R_L[i] + 2.0)
            rows.append((b.drag, b.hoop, b.jump, b.residual, b.push, b.P_peak))
    r = np.array(rows)
    assert len(r) >= 10
    m = r.mean(axis=0)
    return {"drag": m[0], "hoop": m[1], "jump": m[2], "residual": m[3], "push": m[4],
            "P_peak": m[5], "rms_residual": float(np.sqrt(np.mean(r[:, 3] ** 2)))}


def test_radial_force_balance_holds_on_a_real_band(tmp_path_factory):
    # quick.ini at R_sys = 40 d with the mass at 0.1 (overdamped: m/c below 0.5 tau, so
    # inertia is negligible; the fidelity study's mass-0.1 variant jams like the model,
    # 0.711 +- 0.005), Box2D's sleep off: the jump of sigma_rr across the band plus the drag
    # and the hoop term must vanish. Measured: mean residual 0.0055 k/d against a push of
    # 0.157 k/d (3.5%), rms 0.0125 (8%); with the contact virial doubled (the error of reading
    # Box2D 3.1's totalNormalImpulse) the residual is -0.23 (149% of the push). Tolerance: the
    # mean within 15% of the push, the rms within 25%. At the model's mass 1 the residual is
    # 50-67% of the push on both engines: the band's inertia (the disks it sweeps up from rest).
    path = _run(tmp_path_factory, "balance", "system.radius=40", "system.mass=0.1",
                "box2d.sleep=false")
    m = _band_means(path)
    assert m["push"] > 0.05                       # the band is pushed: something to balance
    assert abs(m["residual"]) < 0.15 * m["push"], m
    assert m["rms_residual"] < 0.25 * m["push"], m


def test_engines_agree_on_the_band_stress(tmp_path_factory):
    # quick.ini at R_sys = 40 d, both engines (mass 1, the model as written): the band's
    # drag per length D and its push (D from the trailing edge to the pressure peak), means
    # over the frames from t*/2 on. Measured: D 0.155 (box2d) against 0.162 (reference),
    # push 0.165 against 0.136; box2d seeds 1 and 2 scatter by 8% (D) and 14% (push), so the
    # tolerance is 30% (about twice the seed scatter).
    means = {e: _band_means(_run(tmp_path_factory, f"cross-{e}", "system.radius=40",
                                 engine=e))
             for e in ("box2d", "reference")}
    for key in ("drag", "push"):
        assert means["box2d"][key] == pytest.approx(means["reference"][key], rel=0.30), means


@pytest.fixture(scope="module")
def stress_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory, "analyze", "system.radius=40", "run.stop_front_fraction=0.9",
                "run.frames=30")


def test_analyze_and_plot_report_the_band_stress(tmp_path_factory, stress_run, small_jammed):
    # A run.stress file gets the JSON section and the stress figure; a file without gets
    # neither, and its JSON is what it was before the stress measure (no `stress` key).
    from raftan.plots import plot_run
    from test_raftan_cli import documented_json_keys, lookup, undocumented_json_keys
    with open_trajectory(stress_run) as t:
        res = Analysis().compute(t)
        full = res.to_dict()
        doc = full["stress"]
        assert doc is not None and doc["dgamma"] == 3
        assert set(doc["series"]) >= {"P_peak", "push", "drag", "hoop", "residual",
                                      "sigma_tt_trailing"}
        assert len(doc["series"]["push"]) == t.n_frames
        assert doc["at_t_star"] is not None and doc["late"]["push"] > 0
        assert res.stress.band.pressure.shape[0] == t.n_frames
        assert list(full)[-1] == "stress"             # after profile, as it always was
        keys = documented_json_keys()
        for k in keys:
            lookup(full, k)
        assert undocumented_json_keys(full, keys) == []
        out = plot_run(res, t, str(tmp_path_factory.mktemp("plot")), figures=("stress",))
        assert Path(out["stress"]).stat().st_size > 10_000
    with open_trajectory(small_jammed) as t:
        res = Analysis().compute(t)
        assert res.stress is None and res.not_applied == ("stress",)
        assert "stress" not in res.to_dict()
        out = plot_run(res, t, str(tmp_path_factory.mktemp("plain")))
        assert "stress" not in out


def test_the_stress_reads_back_from_the_json(tmp_path, stress_run, small_jammed):
    # Results.from_json restores the section and the series (not the profiles); raftan plot
    # of the JSON draws the stress figure of the trajectory, byte for byte (the profiles of
    # the frames drawn and the disks taken from the file). A JSON without the block reads
    # back without stress.
    import json

    from click.testing import CliRunner

    from raftan.cli import main
    from raftan.measures import Results
    runner = CliRunner()
    js = tmp_path / "a.json"
    assert runner.invoke(main, ["analyze", str(stress_run), "--json", str(js)]).exit_code == 0
    doc = json.loads(js.read_text())
    back = Results.from_json(doc)
    assert back.to_dict() == doc and back.stress.section == doc["stress"]
    assert back.stress.band is None and back.stress.dr == 1.0
    with open_trajectory(stress_run) as t:
        res = Analysis().compute(t)
    for k, v in res.stress.series.items():
        np.testing.assert_array_equal(back.stress.series[k], v)
    for src, out in ((str(stress_run), "h5"), (str(js), "json")):
        r = runner.invoke(main, ["plot", src, "-o", str(tmp_path / out), "-q"])
        assert r.exit_code == 0, r.output
    assert (tmp_path / "h5" / "stress.png").read_bytes() == (
        tmp_path / "json" / "stress.png").read_bytes()
    plain = tmp_path / "plain.json"
    assert runner.invoke(main, ["analyze", str(small_jammed), "--json", str(plain)]).exit_code == 0
    assert Results.from_json(json.loads(plain.read_text())).stress is None


def test_save_holds_the_stress_profiles(tmp_path, stress_run):
    from click.testing import CliRunner

    from raftan.cli import main
    r = CliRunner().invoke(main, ["analyze", str(stress_run), "--save", str(tmp_path / "p.npz"),
                                  "-q"])
    assert r.exit_code == 0, r.output
    z = np.load(tmp_path / "p.npz")
    assert {"stress_r", "sigma_rr", "sigma_tt", "pressure"} <= set(z.files)
    assert z["pressure"].shape == (z["time"].size, z["stress_r"].size)


def test_render_colours_each_disk_by_its_own_pressure(relaxed, tmp_path, small_jammed):
    """raftan render --colour pressure: the pixel at each disk's centre (whole inside the disk,
    apart from its neighbours) carries that disk's pressure on the coolwarm scale of
    +-range, a bare pixel stays white; a file without stress, or a greyscale output, is a
    one-line refusal (exit 2)."""
    from click.testing import CliRunner
    from matplotlib import colormaps
    from PIL import Image

    from raftan.cli import main
    from raftan.raster import View
    out = tmp_path / "p.png"
    r = CliRunner().invoke(main, ["render", str(relaxed["box2d"]), "--frame", "0", "--colour",
                                  "pressure", "--pressure-range", "0.004", "--no-overlay",
                                  "--pixel-size", "0.1", "-o", str(out)])
    assert r.exit_code == 0, r.output
    rgb = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    with open_trajectory(relaxed["box2d"]) as t:
        x = t.positions(0)
        W = t.virial(0, "contact") + t.virial(0, "attraction")
        p = S.disk_pressure(x, t.diameter, W, t.system_radius)
        view = View.fit(-t.system_radius, -t.system_radius, t.system_radius, t.system_radius,
                        pixel=0.1)
    # At rest the contacts and the attraction nearly cancel (the virial theorem, above):
    # pressures of a few 1e-3 k/d, a scale of 0.004 spreads them over the colours.
    assert np.isfinite(p).sum() > 500 and (np.abs(p) > 0.001).mean() > 0.1
    cols, rows = view.to_pixel(x).T
    cols, rows = np.floor(cols).astype(int), np.floor(rows).astype(int)
    ok = np.isfinite(p) & (rows >= 0) & (rows < view.height) & (cols >= 0) & (cols < view.width)
    want = 255 * colormaps["coolwarm"](0.5 + 0.5 * np.clip(p[ok] / 0.004, -1, 1))[:, :3]
    got = rgb[rows[ok], cols[ok]]
    assert np.abs(got - want).max() <= 1.0
    assert (rgb[2, 2] == 255).all()                   # a corner of the dish: no disk
    for args in (["--colour", "pressure", "-o", str(tmp_path / "f.tif")],
                 ["--colour", "pressure", "--frame", "0", "-o", str(tmp_path / "g.png")]):
        src = relaxed["box2d"] if args[-1].endswith(".tif") else small_jammed
        r = CliRunner().invoke(main, ["render", str(src), *args])
        assert r.exit_code == 2 and len(r.output.strip().splitlines()) == 1, r.output
        assert "--colour" in r.output

"""The equation-of-state run (eos.wall_speed > 0, docs/mechanics.md#the-equation-of-state-run)
and raftan eos, against independent truth: the wall's push against the drag of the disks it
sweeps (impulses against velocities), the interior's virial against the wall's force, and the
jamming packing of frictionless disks without attraction from the literature."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from raftan.cli import main
from raftan.eos import eos_curve, jamming_packing, phi_at_pressure
from raftan.io import open_trajectory

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
pytestmark = pytest.mark.skipif(not RAFTBOX.exists(), reason="./raftbox not built (make)")


@pytest.fixture(scope="module")
def squeezed(tmp_path_factory) -> Path:
    """params/eos.ini at R_sys = 15 d (about 230 disks), no attraction, the wall at 0.01 d/tau
    to phi 0.88, 100 frames: 3 s of CPU."""
    out = tmp_path_factory.mktemp("eos") / "eos.h5"
    cmd = [str(RAFTBOX), str(ROOT / "params" / "eos.ini"), "-o", str(out), "--threads", "1",
           "--quiet", "--set", "system.radius=15", "--set", "forces.attraction=0", "--set",
           "eos.wall_speed=0.01", "--set", "eos.phi_end=0.88", "--set", "run.frames=100"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return out


def test_the_wall_moves_and_holds_the_disks(squeezed):
    with open_trajectory(squeezed) as t:
        curve = eos_curve(t)
        for k, i in enumerate(range(1, t.n_frames)):
            edge = np.hypot(*t.positions(i).T) + 0.5 * t.diameter
            assert edge.max() <= curve.wall_radius[k] + 0.05        # inside the moving wall
        assert curve.phi[0] == pytest.approx(0.3, abs=0.01)
        assert curve.phi[-1] == pytest.approx(0.88, abs=0.005)     # eos.phi_end reached


def test_the_wall_pushes_what_the_drag_resists(squeezed):
    # Before the disks pack (phi < 0.36) the wall sweeps up a thin layer and nothing else
    # holds it: the wall's total push (Box2D's impulses) equals the drag c sum |v_r| of the
    # disks (their velocities). Measured on seed 1: 0.0125/0.0125, 0.0380/0.0375,
    # 0.0793/0.0788, 0.0992/0.0983 k. Tolerance 5% of the summed push.
    with open_trajectory(squeezed) as t:
        curve = eos_curve(t)
        c = t.param("eos", "drag")
        push = drag = 0.0
        for k, i in enumerate(range(1, t.n_frames)):
            if not 0.305 < curve.phi[k] < 0.36:
                continue
            x, v = t.positions(i), t.velocities(i)
            r = np.hypot(*x.T)
            drag += c * np.sum(-(v * x).sum(axis=1) / r)
            push += t.observables["wall_force"][i]
        assert push > 0.1
        assert drag == pytest.approx(push, rel=0.05)


def test_jammed_interior_carries_the_wall_pressure_and_jams_near_phi_j(squeezed):
    # Where jammed (P > 2.5 k/d) the interior's virial pressure (the disks more than 3 d inside
    # the wall) is the wall's: measured 0.976 to 1.056 over seeds 1 to 3; tolerance 10%.
    # phi_J (P first above 5 k/d): frictionless disks without attraction jam at 0.84 (O'Hern et
    # al., PRE 68, 011306 (2003), bidisperse, periodic); a wall lowers it by the looser layer
    # along it, about (2 d / R) x 0.15 = 0.02 at R = 15 d, and 230 disks scatter by 0.01
    # (measured 0.8165, 0.8241, 0.8139 for seeds 1 to 3): the band [0.80, 0.85].
    with open_trajectory(squeezed) as t:
        curve = eos_curve(t)
    jammed = curve.P_wall > 2.5
    assert np.count_nonzero(jammed) >= 3
    ratio = np.median(curve.P_in[jammed] / curve.P_wall[jammed])
    assert ratio == pytest.approx(1.0, abs=0.10)
    assert 0.80 <= jamming_packing(curve) <= 0.85


def test_phi_at_pressure_interpolates_the_running_maximum():
    phi = np.array([0.5, 0.6, 0.7, 0.8])
    P = np.array([0.01, 0.1, 0.05, 1.0])           # a drop is not a second crossing
    assert phi_at_pressure(phi, P, 0.1) == pytest.approx(0.6)
    assert phi_at_pressure(phi, P, np.sqrt(0.1)) == pytest.approx(0.75)   # halfway in log P
    assert np.isnan(phi_at_pressure(phi, P, 2.0))


def test_raftan_eos_cli(squeezed, tmp_path, small_jammed):
    from click.testing import CliRunner
    out = tmp_path / "eos.json"
    r = CliRunner().invoke(main, ["eos", str(squeezed), "--json", str(out), "--plot",
                                  str(tmp_path / "eos.png")])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())["runs"][0]
    assert 0.80 <= doc["phi_J"] <= 0.85
    assert set(doc["phi_at"]) >= {"0.1", "1", "5"}
    assert (tmp_path / "eos.png").stat().st_size > 10_000
    r = CliRunner().invoke(main, ["eos", str(small_jammed)])       # a surfactant run
    assert r.exit_code == 2
    assert "not an equation-of-state run" in r.output


def test_prediction_reads_phi_off_the_equation_of_state(tmp_path):
    # A made-up equation of state P = (phi - 0.7) * 10 k/d from 0.7 on: a band at P_peak 0.5
    # k/d is predicted at phi 0.75; the table, csv and figure are written.
    from raftan import mechanics
    phi = np.linspace(0.3, 0.85, 200)
    P = np.where(phi > 0.7, (phi - 0.7) * 10.0, 1e-4)
    eos_runs = [{"series": {"phi": phi.tolist(), "P_wall": P.tolist()}}] * 2
    rows = [{"dgamma": 3.0, "seed": 1, "phi_star": 0.74, "P_peak": 0.5, "push": 0.8}]
    pred = mechanics.predict(rows, eos_runs, "P_peak")[0]
    assert pred["phi_pred"] == pytest.approx(0.75, abs=2e-3)
    out = mechanics.write_prediction(rows, eos_runs, eos_runs, str(tmp_path))
    assert "| 3 | 1 |" in Path(out["md"]).read_text()
    assert Path(out["png"]).stat().st_size > 10_000

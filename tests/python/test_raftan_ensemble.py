"""raftan.ensemble against synthetic ground truth: seeds of one constructed configuration."""

import json
from dataclasses import replace

import numpy as np
import pytest

from raftan import synthetic as S
from raftan.analysis import Analysis
from raftan.ensemble import ensemble_saturation, mean_estimate, measure_ensemble
from raftan.errors import TrajectoryError
from raftan.io import open_trajectory

# A band whose packing fraction rises linearly in ln t from 0.5 at t_0 = 10 to 0.8 at
# t_jam = 30, flat after, with 6 wedge cracks of face angle 15 deg from t_jam on. No frame
# lies between the 95% point, 10 * 3^0.95 = 28.4, and t_jam.
T_JAM = 30.0
T_SAT = 10.0 * 3.0 ** 0.95
BAND = dict(R_sys=90.0, phi_0=0.3, phi_start=0.5, phi_band=0.8, t_jam=T_JAM, R_T0=14.0,
            times=np.geomspace(10.0, 60.0, 12), n_cracks=6, crack_alpha_deg=15.0,
            crack_depth_frac=0.6, disorder="random")


@pytest.fixture(scope="module")
def members(tmp_path_factory):
    """Three seeds of the band: different disks, the same construction."""
    d = tmp_path_factory.mktemp("ensemble")
    return [S.band_run(d / f"seed{s}.h5", seed=s, crack_theta0=0.3 + s, **BAND)
            for s in (1, 2, 3)]


def test_ensemble_recovers_the_constructed_t_sat_n_and_alpha(members):
    result = measure_ensemble([m.path for m in members])
    assert result.t_sat.value == pytest.approx(T_SAT, rel=0.1)
    assert result.phi_late.value == pytest.approx(0.8, abs=0.03)
    assert result.N.value == 6 and result.N.members == [6, 6, 6] and result.N.stderr == 0
    assert result.alpha.value == pytest.approx(15.0, abs=2.0)
    assert len(result.alpha.members) == 3 and all(abs(a - 15.0) < 4.0 for a in result.alpha.members)
    assert 0 < result.alpha.stderr < 2.0
    # Jackknife over three members of the same construction: small, but not zero.
    assert 0 < result.t_sat.stderr < 0.05 * T_SAT
    single = measure_ensemble([members[0].path])
    assert single.t_sat.stderr is None and single.N.stderr is None
    assert single.N.value == 6


def test_mean_estimate_and_its_standard_error():
    e = mean_estimate([1.0, 2.0, 3.0, 6.0])
    assert e.value == 3.0 and e.stderr == pytest.approx(np.std([1, 2, 3, 6], ddof=1) / 2)
    assert mean_estimate([1.0, None]).value is None
    assert mean_estimate([4.0]).stderr is None


def test_saturation_of_the_mean_series_averages_the_noise(members):
    """Each member's peak series plus independent frame noise of 0.015: the ensemble-mean
    series' t_sat stays within 10% of the truth; the members' own values scatter more."""
    with open_trajectory(members[0].path) as tr:
        base = Analysis().compute(tr)
    rng = np.random.default_rng(7)
    noisy = [replace(base, detail={**base.detail, "band_edges": replace(
        base.edges, peak=base.edges.peak + rng.normal(0, 0.015, base.edges.peak.size))})
             for _ in range(8)]
    t_sat, _ = ensemble_saturation(noisy)
    own = np.array(t_sat.members)
    assert t_sat.value == pytest.approx(T_SAT, rel=0.1)
    assert abs(t_sat.value - T_SAT) <= np.abs(own - T_SAT).mean()


def test_an_unreadable_member_is_bad_input(tmp_path, members):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(TrajectoryError):
        measure_ensemble([members[0].path, str(bad)])
    with pytest.raises(TrajectoryError):
        measure_ensemble([])


def test_cli_ensemble_and_comparison(members, tmp_path):
    from click.testing import CliRunner

    from raftan.cli import main

    runner = CliRunner()
    paths = [m.path for m in members]
    r = runner.invoke(main, ["ensemble", *paths, "--json", "-", "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["a"]["N"]["value"] == 6 and len(doc["a"]["N"]["members"]) == 3
    assert doc["a"]["t_sat"]["value"] == pytest.approx(T_SAT, rel=0.1)
    r = runner.invoke(main, ["ensemble", *paths, "-q"])
    assert r.exit_code == 0 and "t_sat" in r.output and "+-" in r.output
    # Against itself: every difference zero; against 4 cracks instead of 6: N exceeds 20%.
    same = [a for p in paths for a in ("-b", p)]
    r = runner.invoke(main, ["ensemble", *paths, *same, "-q"])
    assert r.exit_code == 0 and r.output.count(" ok") == 4, r.output
    fewer = S.band_run(tmp_path / "four.h5", seed=9, **{**BAND, "n_cracks": 4})
    r = runner.invoke(main, ["ensemble", *paths, "-b", fewer.path, "--json", "-", "-q"])
    assert r.exit_code == 1
    doc = json.loads(r.stdout)
    assert doc["exceeded"] == ["N"]
    assert doc["rows"][2]["difference"] == pytest.approx(2 / 5)
    r = runner.invoke(main, ["ensemble", paths[0], str(tmp_path / "missing.h5")])
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "raftan: error:" in r.output

"""Band edges, jamming point and power-law fits against synthetic ground truth."""

import numpy as np
import pytest

from raftan.analysis import Analysis
from raftan.fronts import find_jamming, fit_power_law, saturation_time
from raftan.io import open_trajectory

from raftan_fixtures import data_dir, power_run, ramp_run, short_run  # noqa: F401 (fixtures)


def analyse(path):
    with open_trajectory(path) as tr:
        return Analysis().compute(tr)


def test_fit_power_law_recovers_exponent_and_error():
    rng = np.random.default_rng(0)
    t = np.geomspace(1, 1000, 40)
    x = 2.5 * t ** 0.62 * np.exp(rng.normal(0, 0.01, t.size))
    fit = fit_power_law(t, x)
    assert fit.exponent == pytest.approx(0.62, abs=0.01)
    assert fit.prefactor == pytest.approx(2.5, rel=0.05)
    assert 0 < fit.stderr < 0.01
    assert fit_power_law(t, x, t_min=500).n_points == (t >= 500).sum()
    assert fit_power_law(t[:2], x[:2]) is None


def test_find_jamming_on_a_hinge_series():
    t = np.geomspace(1, 100, 30)
    peak = np.where(t < 10, 0.8 - 0.1 * np.log(10 / t), 0.8)
    j = find_jamming(t, peak, 0.3)
    assert j.jammed and j.t_star == pytest.approx(10, rel=0.02)
    assert j.phi_star == pytest.approx(0.8, abs=1e-6)
    still_rising = 0.4 + 0.1 * np.log(t)
    j = find_jamming(t, still_rising, 0.3)
    assert not j.jammed and "too short to reach jamming" in j.reason


def test_band_edges_follow_the_construction(power_run):
    res = analyse(power_run.path)
    assert np.max(np.abs(res.edges.R_T - power_run.R_T)) < 0.3
    assert np.max(np.abs(res.edges.R_L - power_run.R_L)) < 0.3
    assert np.allclose(res.edges.peak, 0.8, atol=0.02)


def test_power_law_front_exponents(power_run):
    """R_T = A t^0.6 (R_L, W proportional to it) and R_s ~ t^0.75, by construction."""
    res = analyse(power_run.path)
    assert res.jamming.jammed
    for key in ("R_T", "R_L", "W"):
        assert res.fits[key].exponent == pytest.approx(power_run.exponent, abs=0.02), key
    assert res.fits["R_s"].exponent == pytest.approx(0.75, abs=0.02)


def test_jamming_time_and_saturated_peak(ramp_run):
    res = analyse(ramp_run.path)
    j = res.jamming
    assert j.jammed and not j.t_star_upper_bound
    assert j.t_star == pytest.approx(ramp_run.t_jam, rel=0.1)
    assert j.phi_star == pytest.approx(0.8, abs=0.02)
    k = np.searchsorted(ramp_run.times, j.t_star)
    assert res.R_star == pytest.approx(np.interp(j.t_star, ramp_run.times, ramp_run.R_T), abs=0.5)
    W = ramp_run.R_L - ramp_run.R_T
    assert res.W_star == pytest.approx(np.interp(j.t_star, ramp_run.times, W), rel=0.1)
    assert k < len(ramp_run.times)
    # After jamming, R_T keeps its exponent 0.75.
    assert res.fits["R_T"].exponent == pytest.approx(0.75, abs=0.02)


def test_short_run_does_not_jam(short_run):
    res = analyse(short_run.path)
    assert not res.jamming.jammed
    assert res.jamming.t_star is None and res.n_cracks is None
    assert any("too short to reach jamming" in m for m in res.messages)
    # What can be measured still is: the edges of the still-compacting band.
    assert np.max(np.abs(res.edges.R_T - short_run.R_T)) < 0.5


def test_find_jamming_tolerates_a_noisy_plateau_but_not_a_noisy_rise():
    rng = np.random.default_rng(3)
    t = np.geomspace(1, 200, 50)
    noise = rng.normal(0, 0.012, t.size)
    peak = np.where(t < 10, 0.75 - 0.12 * np.log(10 / t), 0.75) + noise
    j = find_jamming(t, peak, 0.3)
    assert j.jammed and j.t_star == pytest.approx(10, rel=0.25)
    rising = 0.4 + 0.06 * np.log(t) + noise          # +0.3 over the run, never flat
    assert not find_jamming(t, rising, 0.3).jammed


def test_saturation_time_on_a_log_ramp_and_an_exponential_approach():
    """Known answers: a rise linear in ln t from t_0 = 1 to a plateau at t_j = 10 crosses
    95% of it at 10^0.95; phi_0 + D (1 - exp(-t / tau)) crosses it at tau ln 20."""
    t = np.geomspace(1, 100, 200)
    ramp = np.where(t < 10, 0.3 + 0.5 * np.log(t) / np.log(10), 0.8)
    s = saturation_time(t, ramp, 0.3)
    assert s.t_sat == pytest.approx(10 ** 0.95, rel=0.01)
    assert s.phi_late == pytest.approx(0.8) and s.level == pytest.approx(0.3 + 0.95 * 0.5)
    t = np.geomspace(0.1, 1000, 300)
    approach = 0.3 + 0.4 * (1 - np.exp(-t / 10))
    assert saturation_time(t, approach, 0.3).t_sat == pytest.approx(10 * np.log(20), rel=0.01)
    assert saturation_time(t, approach, 0.3, level=0.5).t_sat == pytest.approx(10 * np.log(2), rel=0.01)


def test_saturation_time_on_a_noisy_approach():
    """The exponential approach with frame noise like quick.ini's (0.01 in the peak), 20 draws:
    unbiased within 10% and scattering by about 11% of tau ln 20 (a monotone fit cannot
    average the noise away where the curve is nearly flat)."""
    t = np.geomspace(0.5, 130, 60)
    truth = 0.3 + 0.4 * (1 - np.exp(-t / 8))
    rng = np.random.default_rng(5)
    sat = np.array([saturation_time(t, truth + rng.normal(0, 0.01, t.size), 0.3).t_sat
                    for _ in range(20)])
    assert sat.mean() == pytest.approx(8 * np.log(20), rel=0.1)
    assert sat.std() / sat.mean() < 0.15


def test_saturation_time_needs_a_rise():
    t = np.geomspace(1, 100, 20)
    assert saturation_time(t, np.full(t.size, 0.3), 0.3) is None
    assert saturation_time(t[:3], np.full(3, 0.8), 0.3) is None
    with pytest.raises(ValueError):
        saturation_time(t, np.full(t.size, 0.8), 0.3, level=1.0)

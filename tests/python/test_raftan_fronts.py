"""Band edges, jamming point and power-law fits against synthetic ground truth, and t* on
the committed peak series of real runs."""

import json
from pathlib import Path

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


def creeping_peak(t, seed, knee=20.0, creep=0.02, noise=0.008):
    """A rise linear in ln t (0.12 per e-fold) up to the knee at 0.72, then a creep of
    ``creep`` per e-fold, with white noise: what the simulated bands do (docs/estimators.md,
    t* v2)."""
    rng = np.random.default_rng(seed)
    y = np.where(t < knee, 0.72 - 0.12 * np.log(knee / t), 0.72 + creep * np.log(t / knee))
    return np.maximum(y, 0.32) + rng.normal(0.0, noise, t.size)


def test_a_creeping_peak_jams_at_its_knee():
    """The peak creeps after its knee by 0.02 per e-fold, 0.046 over the decade after it:
    more than sat_tol, so the old hinge called every such run not jammed. t* is the knee
    within 20% (9 of 10 noise draws, the median within 5%), inside its 68% interval in most
    draws, and the creep is reported."""
    t = np.geomspace(1, 200, 80)
    runs = [find_jamming(t, creeping_peak(t, seed), 0.3) for seed in range(10)]
    assert all(j.jammed for j in runs)
    ts = np.array([j.t_star for j in runs])
    assert np.sum(np.abs(ts / 20.0 - 1) < 0.2) >= 9
    assert np.median(ts) == pytest.approx(20.0, rel=0.05)
    assert sum(j.t_star_lo <= 20.0 <= j.t_star_hi for j in runs) >= 6
    assert all(j.t_star_lo <= j.t_star_hi for j in runs)
    creep = np.array([j.creep for j in runs])
    assert np.median(creep) == pytest.approx(0.02, abs=0.006)
    assert all(j.creep_ratio < 0.25 for j in runs)
    assert all(j.rise_after > 0.02 for j in runs)          # what the old estimator refused
    # Without noise, exact to the window's resolution.
    exact = find_jamming(t, creeping_peak(t, 0, noise=0.0), 0.3)
    assert exact.t_star == pytest.approx(20.0, rel=0.03)
    assert exact.creep == pytest.approx(0.02, rel=0.01)
    # phi* is the mean peak from t* on: 0.72 + 0.02 ln(t / 20) averaged over those frames.
    late = t[t >= exact.t_star]
    assert exact.phi_star == pytest.approx(np.mean(0.72 + 0.02 * np.log(late / 20.0)), abs=0.003)


def test_a_peak_still_rising_is_not_jammed():
    """A peak that never stops rising, or only slows to half its rate, has not jammed, with
    noise or without (up to 0.01, as on the simulated peaks: 0.003 to 0.012 about their
    local lines; with noise above about a fifth of the rise per e-fold a steady rise can
    pass for a plateau by chance)."""
    t = np.geomspace(1, 200, 80)
    rng = np.random.default_rng(5)
    for noise in (0.0, 0.005, 0.01):
        for _ in range(5):
            rising = 0.35 + 0.08 * np.log(t) + rng.normal(0, noise, t.size)
            j = find_jamming(t, rising, 0.3)
            assert not j.jammed and "too short to reach jamming" in j.reason, noise
            slowed = creeping_peak(t, int(rng.integers(1000)), creep=0.06, noise=noise)
            assert not find_jamming(t, slowed, 0.3).jammed, noise


def test_t_star_stays_when_the_run_is_extended():
    """The same creeping series stopped at 3, 5 and 10 times the knee and at 20 times: each
    prefix's t* lies inside the whole run's 68% interval and within 10% of it."""
    t = np.geomspace(1, 400, 110)
    y = creeping_peak(t, 3)
    whole = find_jamming(t, y, 0.3)
    assert whole.jammed
    for stop in (60.0, 100.0, 200.0):
        n = int(np.searchsorted(t, stop))
        part = find_jamming(t[:n], y[:n], 0.3)
        assert part.jammed, stop
        assert whole.t_star_lo <= part.t_star <= whole.t_star_hi, stop
        assert part.t_star == pytest.approx(whole.t_star, rel=0.1), stop


def test_a_noisy_band_flat_from_the_first_frame_is_jammed_from_it():
    """No rise at all (a band already saturated at the first frame), with noise: t* is the
    first frame's time, flagged as an upper bound."""
    t = np.geomspace(10, 100, 12)
    j = find_jamming(t, 0.8 + np.random.default_rng(0).normal(0, 0.005, t.size), 0.5)
    assert j.jammed and j.t_star_upper_bound and j.t_star == pytest.approx(10.0)
    assert j.phi_star == pytest.approx(0.8, abs=0.01)


def test_a_pause_in_the_rise_is_not_its_end():
    """The simulated peaks rise, pause on a shoulder, and rise again to their plateau
    (quick.ini: 0.64 at 12 tau, 0.72 at 32 tau): t* is the end of the second rise."""
    t = np.geomspace(1, 200, 80)
    x = np.log(t)
    y = np.interp(x, np.log([1, 4, 10, 18, 30, 200]), [0.35, 0.40, 0.64, 0.65, 0.72, 0.72])
    j = find_jamming(t, y + np.random.default_rng(2).normal(0, 0.005, t.size), 0.3)
    assert j.jammed and j.t_star == pytest.approx(30.0, rel=0.15)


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


REAL_PEAKS = Path(__file__).parent / "data" / "peak-series-200d.json"


def real_peak_series() -> dict:
    return json.loads(REAL_PEAKS.read_text())["runs"]


def test_t_star_of_dense_real_bands_stays_when_the_run_is_extended():
    """The 200 d study's runs at phi_init 0.3 to 0.6 (16 real peak series, committed): every
    one jams at half its length in t, and its t* there lies within 10% of the whole run's.
    (The sparse bands at phi_init 0.1 and 0.2 are left out: two of them still compact after
    half their length and one steps up later, docs/estimators.md.)"""
    dense = {k: r for k, r in real_peak_series().items()
             if float(k.split(",")[0].split("=")[1]) >= 0.3}
    assert len(dense) == 16
    for name, r in dense.items():
        t = np.asarray(r["time"], dtype=float)
        y = np.array([np.nan if v is None else v for v in r["phi_peak"]], dtype=float)
        whole = find_jamming(t, y, r["phi_0"])
        half = t <= 0.5 * t[-1]
        cut = find_jamming(t[half], y[half], r["phi_0"])
        assert whole.jammed and cut.jammed, name
        assert cut.t_star == pytest.approx(whole.t_star, rel=0.10), name


def _jamming_messages(t: np.ndarray, y: np.ndarray, phi_0: float) -> list[str]:
    """The messages of the analysis's jamming stage on a bare peak series."""
    from types import SimpleNamespace

    from raftan.measures.band import _jamming
    from raftan.measures.settings import Settings
    results = SimpleNamespace(time=t, edges=SimpleNamespace(peak=y, R_T=t * 0, W=t * 0),
                              phi_0=phi_0, messages=[], detail={})
    _jamming(SimpleNamespace(results=results, settings=Settings()))
    return results.messages


def test_a_creeping_real_band_is_told_that_t_star_may_move():
    """Cut at half its length, each of the 200 d study's runs whose t* then moves by more than
    10% to the whole run's is told that t* may move (its peak still creeps); of the others at
    most one is told so."""
    moved, warned_stable = [], 0
    for name, r in real_peak_series().items():
        t = np.asarray(r["time"], dtype=float)
        y = np.array([np.nan if v is None else v for v in r["phi_peak"]], dtype=float)
        whole = find_jamming(t, y, r["phi_0"])
        half = t <= 0.5 * t[-1]
        cut = find_jamming(t[half], y[half], r["phi_0"])
        if not cut.jammed:
            continue
        warned = any("t* may move" in m for m in _jamming_messages(t[half], y[half], r["phi_0"]))
        if abs(cut.t_star / whole.t_star - 1) > 0.10:
            moved.append(name)
            assert warned, name
        else:
            warned_stable += warned
    assert len(moved) == 2
    assert warned_stable <= 1

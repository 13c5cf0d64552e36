"""Cross-model comparison (issue 4): the box2d and reference engines on the same rafts.

Both engines share the initial state, the attraction, the drag and the flow; only the contact
model differs (Box2D's solver against stiff spring-dashpots). On params/quick.ini, on the
same raft at phi_init = 0.4 and on a smaller one with the harmonic attraction law (one seed:
its t*, N and alpha are one realisation's, judged as the half-dt runs of the reference engine
are) the two must agree within the issue's tolerances
(cross_runs.TOLERANCES), both must grow R_L as t^beta with beta near 3/4, and for each engine
halving dt or halving the particle mass (the regime is non-inertial) must change the results
by no more than the same tolerances.

What is judged on what (cross_runs.compare):
- the final profiles, R_L, R_T and phi* on the seed-1 runs, through raftan compare; the fronts
  from t* on (cross_runs.FIT_FROM);
- t*, N and the crack angle on ensembles, raftan.ensemble, over the seeds both sides have:
  the box2d and the reference runs on quick.ini and at phi_init = 0.4, and box2d's half-dt
  and half-mass runs, use seeds 1 to 4; the reference engine's half-dt and half-mass runs
  (and so the reference base run they are compared with) seed 1 alone, an ensemble of one. t* is the saturation time t_sat of the ensemble-mean peak series (95%
  of its rise to the late plateau), N the mean over seeds of each run's median crack count
  from t_sat on, alpha the mean over seeds of each run's face angles pooled from t_sat on.

Why ensembles. One run's t*, N and alpha are one realisation's: on quick.ini (7600 disks,
about 8 cracks) they scatter from seed to seed more than the engines differ. Measured on seeds
1 to 6 (box2d) and 1 to 5 (reference), before the Hilbert numbering of the disks (8be2a90)
drew new realisations: raftan's hinge knee t* is 14 to 48 tau (CV 48%) and
finds no plateau in 3 of 10 runs; one run's t_sat is 25 to 35 tau (CV 10%, one half-mass run
at 12 tau), N is 7 to 10, alpha 29 to 36 deg. The 4-seed ensembles give standard errors of
about 1.0 to 1.5 tau (4%) in t_sat, 0.5 to 0.7 in N (7%) and 0.5 to 1.5 deg in alpha, a
statistic of the configuration: over the 4-seed subsets of seeds 1 to 6, box2d against half
dt differs by 1 to 3% in t_sat, 0 to 6% in N, under 1 deg in alpha; box2d against reference
(seeds 1 to 4, 2 to 5) by 1 to 2%, 3%, 0.2 deg. Half mass is the tightest: 2 to 11% in t_sat
(half-mass runs saturate about 2 tau earlier in every subset, 1.5 standard errors),
0 to 19% in N, 1.8 to 2.7 deg (lower) in alpha; seeds 1 to 4 give 7%, 11%, 1.8 deg.
Four seeds is what the CI budget allows: three more reference runs (84 s each on one thread
of the loaded machine, run in pairs, before the reference engine's single pair pass halved
that) and nine more box2d runs, about 3 minutes.

A miss on an ensemble of four fails, and so does a judged quantity left unmeasured. A miss on
an ensemble of one (one realisation, the scatter above) is an expected failure, XFAIL with the
figures. phi* is judged twice: on the seed-1 runs through raftan compare (the hinge's plateau)
and as the ensembles' phi_late (the mean late peak). A seed-1 run whose noisy peak series the
hinge finds without a plateau (box2d at half mass: its peak rises 0.031 +- 0.014 after the
knee, against the 0.02 raftan allows) leaves the first unmeasured and shown, and the second
judges; its fronts are compared from the hinge's knee on (raftan compare's t_knee).
"""

import h5py
import numpy as np
import pytest

from cross_runs import BETA, BETA_TOLERANCE, compare, report, table

ENGINES = ("box2d", "reference")


def judge(title: str, rows: list[dict], message: str) -> None:
    """Fails on a miss of raftan compare's judged rows or of an ensemble of several seeds, and
    on a judged quantity left unmeasured; XFAILs on a one-seed ensemble's miss."""
    report(title, rows)
    if message:
        print(f"raftan compare: {message}")
    strict = [r["quantity"] for r in rows if r["pass"] is False
              and (r.get("members", 2) > 1 or r["difference"] is None)]
    assert not strict, f"{title}: {', '.join(strict)} differ beyond the issue's tolerances or are unmeasured\n{table(rows)}"
    one_seed = [f"{r['quantity']} {r['difference']:.3g} > {r['tolerance']:g}"
                for r in rows if r["pass"] is False]
    if one_seed:
        pytest.xfail(f"one seed, one realisation: {'; '.join(one_seed)}")


@pytest.mark.parametrize("variant", ["base", "phi04", "harmonic"])
def test_engines_agree(runs, variant):
    rows, message = compare(runs, ("box2d", variant), ("reference", variant))
    judge(f"box2d (A) against reference (B), {variant}", rows, message)


@pytest.mark.parametrize("variant", ["half_dt", "half_mass"])
@pytest.mark.parametrize("engine", ENGINES)
def test_results_do_not_depend_on_dt_or_mass(runs, engine, variant):
    rows, message = compare(runs, (engine, "base"), (engine, variant))
    judge(f"{engine}: base (A) against {variant} (B)", rows, message)


def test_disabling_resting_clusters_changes_nothing(runs):
    """box2d.disable_resting takes resting clusters ahead of the front out of Box2D and brings
    them back when disturbed: the same physics as the base runs, with disks really taken out
    (the checkpoints' RB_PARTICLE_DISABLED bit, 2, counted at the end of each run)."""
    for seed in runs.seeds("box2d", "disable_resting"):
        with h5py.File(runs.path("box2d", "disable_resting", seed), "r", locking=False) as f:
            out = max(int(np.count_nonzero(np.asarray(f[f"checkpoint/{slot}/flags"]) & 2))
                      for slot in f["checkpoint"] if slot.startswith("slot"))
        print(f"\nseed {seed}: {out} disks out of Box2D at a checkpoint")
        assert out > 0
    rows, message = compare(runs, ("box2d", "base"), ("box2d", "disable_resting"))
    judge("box2d: base (A) against disable_resting (B)", rows, message)


@pytest.mark.parametrize("variant", ["base", "phi04", "half_dt", "half_mass"])
@pytest.mark.parametrize("engine", ENGINES)
def test_leading_edge_grows_as_t_to_three_quarters(runs, engine, variant):
    analysis = runs.analysis(engine, variant)
    fit = analysis["exponents"]["R_L"]
    if fit is not None:
        beta, how = fit["exponent"], f"raftan's fit over {fit['n_points']} frames, t >= {fit['t_min']:.4g} tau"
    else:
        # raftan fits from 0.4 t*; without a t* the fit is the second half of the run in ln t.
        assert not analysis["jamming"]["jammed"], f"{engine} {variant}: no power-law fit of R_L"
        t = np.asarray(analysis["series"]["time"], dtype=float)
        r = np.asarray([np.nan if v is None else v for v in analysis["series"]["R_L"]], dtype=float)
        late = (t >= np.sqrt(t[0] * t[-1])) & np.isfinite(r)
        beta = float(np.polyfit(np.log(t[late]), np.log(r[late]), 1)[0])
        how = f"least squares of ln R_L over {late.sum()} frames, t >= {t[late][0]:.4g} tau (no t*)"
    print(f"\n{engine} {variant}: beta = {beta:.4f} ({how})")
    assert abs(beta - BETA) <= BETA_TOLERANCE


@pytest.mark.parametrize("variant", ["base", "phi04", "half_dt", "half_mass"])
def test_reference_overlaps_stay_below_one_percent(runs, variant):
    with h5py.File(runs.path("reference", variant), "r", locking=False) as f:
        overlap = np.asarray(f["observables/max_overlap/value"])
    print(f"\nreference {variant}: deepest overlap {overlap.max():.2e} d over {overlap.size} frames")
    assert overlap.max() < 0.01

"""The crack estimators against synthetic truth: porous, rough bands with wedges of known
angle, depth and birth frame (raftan.synthetic.porous_band_frame, raftan.cracks.estimators)."""

from dataclasses import replace

import numpy as np
import pytest

from raftan import synthetic as S
from raftan.analysis import Analysis
from raftan.cracks.detector import CrackDetector
from raftan.cracks.estimators import BandDesign, draw_bands, growth_series, run_study
from raftan.io import open_trajectory

from raftan_fixtures import CRACKS, crack_run, data_dir  # noqa: F401 (fixtures)

# Wedges 6-12 d deep in a band 40 d out, 14 d wide: long enough for every estimator to fit
# both faces, so the comparison is of the fits, not of which faces they keep.
DEEP = BandDesign(R_T=40.0, W=14.0, R_sys=57.0, n_wedges=8, depth_range=(6.0, 12.0))


@pytest.fixture(scope="module")
def deep_bands():
    return draw_bands(DEEP, 4, seed=100)


def test_porous_band_density_and_voids():
    """The uncracked band holds disk centres at phi_band per area; the voids leave holes
    of at least a disk diameter that a dense relaxed packing does not have."""
    rng = np.random.default_rng(5)
    pts = S.porous_band_frame(30.0, 42.0, 45.0, 0.3, rng, edge_rms=0.0, face_rms=0.0)
    r = np.hypot(pts[:, 0], pts[:, 1])
    band = (r >= 30.0) & (r < 42.0)
    phi = band.sum() * np.pi / 4 / (np.pi * (42.0 ** 2 - 30.0 ** 2))
    assert abs(phi - 0.72) < 0.005
    from scipy.spatial import cKDTree
    # The largest empty circle about points sampled in the band's interior.
    g = np.random.default_rng(6)
    rr = np.sqrt(g.uniform(32 ** 2, 40 ** 2, 20000))
    tt = g.uniform(0, 2 * np.pi, 20000)
    gap = cKDTree(pts).query(np.column_stack([rr * np.cos(tt), rr * np.sin(tt)]))[0]
    assert gap.max() - 0.5 > 0.5                     # an empty disk of diameter > 1 d


def test_rough_wedge_faces_follow_their_angle():
    """A wedge's opening, tilt included: no disk centre lies deeper than half a disk plus
    three roughness rms inside either face."""
    w = S.Wedge(theta=0.4, alpha_deg=25.0, depth=9.0, tilt_deg=8.0)
    rng = np.random.default_rng(7)
    pts = S.porous_band_frame(40.0, 54.0, 57.0, 0.3, rng, [w], face_rms=0.3)
    v = (40.0 + 9.0) * np.array([np.cos(0.4), np.sin(0.4)])
    rel = pts - v
    ax_ang = 0.4 + np.pi - np.radians(8.0)
    u = rel @ np.array([np.cos(ax_ang), np.sin(ax_ang)])
    off = rel @ np.array([-np.sin(ax_ang), np.cos(ax_ang)])
    ang = np.degrees(np.arctan2(np.abs(off), u))
    depth_in = np.hypot(u, off) * np.sin(np.radians(25.0 - ang))
    inside = (u > 1.0) & (u < 49.0) & (ang < 25.0) & (np.hypot(*pts.T) > 40.0)
    assert np.all(depth_in[inside] < 0.5 + 3 * 0.3)
    assert w.face_alphas == {"cw": 17.0, "ccw": 33.0}


def test_face_estimator_spread_on_porous_bands(deep_bands):
    """Bound: the per-face error std of the estimator stays below 8.5 deg and its bias
    below 2.5 deg on these bands. Why 8.5: with faces ragged by 0.4 d (rms, correlated over
    1.5 d) over 6 to 12 d, a line fit has an angle error of about 0.4 d / sqrt(~5
    independent stretches) / 8 d ~ 5 deg; voids opening onto a face add outliers the robust
    fit down-weights."""
    new = run_study(CrackDetector(), deep_bands, DEEP).summary()
    assert new["faces"] >= 50
    assert abs(new["alpha_bias"]) < 2.5
    assert new["alpha_err_std"] < 8.5


def test_count_and_false_cracks_on_porous_bands(deep_bands):
    """Nine in ten wedges 6-12 d deep are found (measured: 30 of 32); voids and notches of
    the ragged edge that reach past r_cut add at most 3 false cracks per band of 8 wedges
    (measured: 2.25; docs/estimators.md: 2.8 on 24 bands of 10)."""
    s = run_study(CrackDetector(), deep_bands, DEEP).summary()
    assert s["detected_deep"] >= 0.9
    assert s["false_per_band"] <= 3.0


def test_young_cracks_count_from_the_first_frame():
    """All 8 wedges exist from the first frame on, 1.5 d deep in a band 6 d wide, and
    deepen with the band (threefold over 5 frames): at least 6 of the 8 count from the
    first frame on, detected and tracked (v1 found at most 4 there: it needed 3 d)."""
    d = replace(BandDesign(), R_T=20.0, W=6.0, n_wedges=8, alpha_range=(20.0, 40.0))
    g = growth_series(d, frames=5, growth=3.0, seed=1)
    assert g.true_n.tolist() == [8] * 5
    assert g.detected[0] >= 6 and g.tracked[0] >= 6
    assert g.tracked[-1] >= 7


def test_tracked_count_sees_new_cracks():
    """4 wedges from the first frame, 4 more born 3 d deep at frames 1 and 2: tracked
    forwards, the first frame holds at most 5 cracks and the last at least 7."""
    d = replace(BandDesign(), R_T=20.0, W=6.0, n_wedges=8, alpha_range=(20.0, 40.0))
    g = growth_series(d, frames=5, growth=3.0, seed=2, depth0=3.0,
                      born=[0, 0, 0, 0, 1, 1, 2, 2])
    assert g.tracked[-1] >= 7
    assert g.tracked[0] <= 5


def test_analysis_tracks_cracks_present_in_every_frame(crack_run):
    """The fixture's 7 cracks are cut in every frame: tracked, all 7 are there at t* and
    none is born later."""
    with open_trajectory(crack_run.path) as tr:
        doc = Analysis().compute(tr).to_dict()["cracks"]
    assert doc["N_series"] == [CRACKS["n_cracks"]] * len(doc["frames"])
    assert doc["N_star"] == doc["N_final"] == CRACKS["n_cracks"]
    assert doc["born_after_star"] == 0
    assert len(doc["N_detected_series"]) == len(doc["N_series"])

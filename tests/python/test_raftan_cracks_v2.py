"""Crack detector v2 against configurations whose answer is known by construction: shoulders
on a crack's wall, young shallow cracks in a narrow band, a tip that leaks into the band's
pores through a narrow path, splits sealed at the mouth, tilted and overhanging wedges,
forward tracking; and against
the cracks labelled by eye on real runs (docs/crack-labels/)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from scipy.spatial import cKDTree

from raftan.cracks.detector import Crack, CrackDetector, CrackResult, track_cracks
from raftan.cracks.labels import evaluate, load_frame, read_labels

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LABELS = os.path.join(ROOT, "docs", "crack-labels")


def hex_band(R_T: float, R_L: float) -> np.ndarray:
    """Centres of touching unit disks on a triangular lattice filling R_T <= r <= R_L."""
    n = int(R_L) + 2
    i, j = np.meshgrid(np.arange(-2 * n, 2 * n), np.arange(-2 * n, 2 * n))
    pts = np.column_stack([(i + 0.5 * (j % 2)).ravel(), (j * np.sqrt(3) / 2).ravel()])
    r = np.hypot(pts[:, 0], pts[:, 1])
    return pts[(r >= R_T) & (r <= R_L)]


def carve(pts: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """The disks (radius 1/2) that do not overlap the polygon (m, 2), in d."""
    from matplotlib.path import Path

    lo, hi = polygon.min(axis=0), polygon.max(axis=0)
    g = np.mgrid[lo[0]:hi[0]:0.05, lo[1]:hi[1]:0.05].reshape(2, -1).T
    inside = g[Path(polygon).contains_points(g)]
    if not len(inside):
        return pts
    d, _ = cKDTree(inside).query(pts)
    return pts[d >= 0.5]


def narrow_path(pts: np.ndarray, start: np.ndarray, end: np.ndarray, width: float
                ) -> np.ndarray:
    """A straight free path ``width`` d wide (less than a disk) from ``start`` to ``end``:
    the disks on its line are taken out and those beside it pushed aside so that their
    edges lie ``width`` / 2 from the line."""
    axis = (end - start) / np.linalg.norm(end - start)
    normal = np.array([-axis[1], axis[0]])
    along = (pts - start) @ axis
    across = (pts - start) @ normal
    on = (along >= 0) & (along <= np.linalg.norm(end - start))
    edge = 0.5 + 0.5 * width
    keep = ~(on & (np.abs(across) < 0.5))
    push = on & (np.abs(across) < edge) & keep
    pts = pts.copy()
    pts[push] += np.outer(np.sign(across[push]) * edge - across[push], normal)
    return pts[keep]


def wedge(theta_deg: float, R_T: float, depth: float, alpha: float, tilt: float = 0.0,
          reach: float = 8.0) -> np.ndarray:
    """Triangle of a wedge crack: apex at R_T + depth on the ray at theta_deg, axis turned by
    ``tilt`` towards larger theta, faces at ``alpha`` to the axis, reaching ``reach`` d
    inside R_T (degrees, d)."""
    t = np.radians(theta_deg)
    apex = (R_T + depth) * np.array([np.cos(t), np.sin(t)])
    ax = t + np.pi - np.radians(tilt)
    length = (depth + reach) / np.cos(np.radians(alpha))
    pts = [apex]
    for s in (-1.0, 1.0):
        a = ax + s * np.radians(alpha)
        pts.append(apex + length * np.array([np.cos(a), np.sin(a)]))
    return np.array(pts)


def detect(pts: np.ndarray, R_T: float, R_L: float, **kw) -> CrackResult:
    return CrackDetector(**kw).compute(pts, np.ones(len(pts)), R_T, R_L)


def test_a_shoulder_on_a_cracks_wall_is_a_branch_not_a_crack():
    # A wide crack (14 d deep, faces at 35 deg) with a slot beside its cw wall that opens
    # into the crack's mouth 2 to 3 d above R_T and reaches 9 d beyond R_T: the v1
    # detector counted the slot as a second crack (its tip passed the depth test); its
    # mouth lies on the other crack's wall.
    R_T, R_L = 40.0, 56.0
    pts = carve(hex_band(R_T, R_L), wedge(90.0, R_T, 14.0, 35.0))
    pts = carve(pts, np.array([[10.0, 40.5], [11.5, 40.5], [11.5, 49.0], [10.0, 49.0]]))
    res = detect(pts, R_T, R_L)
    assert res.n == 1
    assert res.cracks[0].theta == pytest.approx(90.0, abs=2.0)
    assert len(res.branches) == 1
    b = res.branches[0]
    assert b.parent == 0
    assert b.tip_radius > R_T + 8.0 and b.mouth_radius > R_T + 2.0


def test_young_shallow_cracks_of_a_narrow_band_count():
    # At jamming the band is 6 to 7 d wide and the cracks 2 d deep; v1 needed 3 d.
    R_T, R_L = 20.0, 26.5
    pts = hex_band(R_T, R_L)
    for k in range(8):
        pts = carve(pts, wedge(45.0 * k + 10.0, R_T, 2.25, 30.0, reach=4.0))
    res = detect(pts, R_T, R_L)
    assert res.n == 8
    got = np.sort([c.theta for c in res.cracks])
    want = 45.0 * np.arange(8) + 10.0
    assert np.all(np.abs(got - want) < 4.0)


def test_a_band_without_cracks_has_none():
    R_T, R_L = 30.0, 40.0
    res = detect(hex_band(R_T, R_L), R_T, R_L)
    assert res.n == 0 and res.branches == []


def test_a_tip_leaking_into_the_pores_keeps_its_apex_and_faces():
    # A wedge 8 d deep whose apex continues as a path 0.6 d wide into a void 3 d across:
    # the path is not part of the crack (a disk could not move through it), so the tip and
    # the faces are those of the same wedge without the leak (v1 took the tip 6 d farther
    # and the faces 15 deg steeper).
    R_T, R_L, alpha = 40.0, 56.0, 25.0
    clean = carve(hex_band(R_T, R_L), wedge(90.0, R_T, 8.0, alpha))
    apex = np.array([0.0, R_T + 8.0])
    leaky = narrow_path(clean, apex - [0.0, 0.5], apex + [0.0, 4.0], 0.6)
    void = np.array([apex + [np.cos(a) * 1.6, 4.5 + np.sin(a) * 1.6]
                     for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    leaky = carve(leaky, void)
    ref, res = detect(clean, R_T, R_L), detect(leaky, R_T, R_L)
    assert ref.n == 1 and res.n == 1
    assert res.cracks[0].tip_radius <= ref.cracks[0].tip_radius + 1.5
    assert res.cracks[0].alpha == pytest.approx(ref.cracks[0].alpha, abs=2.0)


def _split_band(R_T: float, R_L: float, barrier: list[list[float]]) -> np.ndarray:
    """A band with a split 2 d wide from the hole 12 d into it at theta 90 deg, its mouth
    closed again by the disks ``barrier`` (centres, d)."""
    split = np.array([[-0.9, R_T - 2.0], [0.9, R_T - 2.0], [0.9, R_T + 12.0],
                      [-0.9, R_T + 12.0]])
    return np.vstack([carve(hex_band(R_T, R_L), split), barrier])


def test_a_split_sealed_by_a_chain_of_disks_counts():
    # Two touching disks across the split's mouth, 1 d above R_T: no path from the hole
    # reaches the split (v1 and v2 without the sealed pass: no crack), yet it is a crack
    # 12 d deep, as labelled by eye on the real runs (docs/crack-labels.md).
    R_T, R_L = 40.0, 56.0
    pts = _split_band(R_T, R_L, [[-0.5, R_T + 1.0], [0.5, R_T + 1.0]])
    assert detect(pts, R_T, R_L, seal=0.0).n == 0
    res = detect(pts, R_T, R_L)
    assert res.n == 1
    c = res.cracks[0]
    assert c.sealed and c.theta == pytest.approx(90.0, abs=1.0)
    assert c.tip_radius == pytest.approx(R_T + 12.0, abs=1.0)


def test_a_void_behind_a_thick_strand_or_a_round_pore_is_not_a_crack():
    R_T, R_L = 40.0, 56.0
    # The same split behind a strand two disks thick: a tear, not a crack.
    strand = [[-0.5, R_T + 1.0], [0.5, R_T + 1.0], [0.0, R_T + 1.87]]
    assert detect(_split_band(R_T, R_L, strand), R_T, R_L).n == 0
    # A round pore 2.6 d across one disk behind the edge, its top beyond the depth test.
    pore = np.array([[1.3 * np.cos(a), R_T + 2.6 + 1.3 * np.sin(a)]
                     for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    pts = carve(hex_band(R_T, R_L), pore)
    assert detect(pts, R_T, R_L, seal_aspect=0.0).n == 1      # found without the shape test
    assert detect(pts, R_T, R_L).n == 0


@pytest.mark.parametrize("alpha,tilt", [(25.0, 15.0), (20.0, -10.0), (20.0, 30.0)])
def test_signed_faces_of_tilted_and_overhanging_wedges(alpha, tilt):
    # cw face alpha - tilt, ccw face alpha + tilt (negative: an overhang), their mean the
    # half-opening angle whatever the tilt.
    R_T, R_L = 40.0, 56.0
    res = detect(carve(hex_band(R_T, R_L), wedge(90.0, R_T, 12.0, alpha, tilt)), R_T, R_L)
    assert res.n == 1
    c = res.cracks[0]
    faces = {f.side: f.alpha for f in c.faces}
    assert faces["cw"] == pytest.approx(alpha - tilt, abs=4.0)
    assert faces["ccw"] == pytest.approx(alpha + tilt, abs=4.0)
    assert c.alpha == pytest.approx(alpha, abs=3.0)
    assert c.tilt == pytest.approx(tilt, abs=3.0)


def _result(spans_deg: list[tuple[float, float]]) -> CrackResult:
    cracks = [Crack(theta=0.5 * (a + b), tip_radius=30.0, depth=5.0, n_cells=1,
                    span=np.radians([a, b])) for a, b in spans_deg]
    return CrackResult(len(cracks), cracks, 0.0, (0, 0))


def test_tracking_counts_a_crack_from_its_first_frame_once_it_persists():
    # A: every frame; B: from frame 3 on; C: frame 2 only (flicker); D: the last frame only.
    frames = []
    for k in range(7):
        spans = [(10.0 + k, 14.0 + k)]
        if k >= 3:
            spans.append((100.0, 104.0))
        if k == 2:
            spans.append((200.0, 203.0))
        if k == 6:
            spans.append((300.0, 303.0))
        frames.append(_result(spans))
    tracks, counts = track_cracks(frames, np.full(7, 30.0), persist=3)
    assert counts.tolist() == [1, 1, 1, 2, 2, 2, 2]
    assert sorted(t.born for t in tracks) == [0, 3]


def test_tracking_follows_a_crack_across_the_seam():
    frames = [_result([(358.0 + k, 362.0 + k)]) for k in range(4)]
    tracks, counts = track_cracks(frames, np.full(4, 30.0), persist=3)
    assert len(tracks) == 1 and counts.tolist() == [1, 1, 1, 1]


@pytest.mark.skipif(not os.path.exists(os.path.join(LABELS, "labels.csv")),
                    reason="no labelled set")
def test_detector_on_the_cracks_labelled_by_eye():
    # Frames of real runs (200 d at dgamma 3 and 6, 400 d at dgamma 3), every opening
    # labelled by eye on enlarged crops (docs/crack-labels.md): the primary cracks found
    # with precision and recall >= 0.9 (v2: 0.97 and 0.93; v1: 0.97 and 0.88) and their
    # half-opening angle within 3 degrees on average of the one measured by hand (v2 -0.6,
    # v1 +4.2). The cracks v2 misses are splits narrower than a disk.
    labels = read_labels(os.path.join(LABELS, "labels.csv"))
    frames = [load_frame(os.path.join(LABELS, "frames"), n)
              for n in sorted({lb.frame for lb in labels})]
    det = CrackDetector()

    def primaries(fr):
        r = det.compute(fr.positions, fr.diameters, fr.R_T, fr.R_L)
        return [(c.theta, c.alpha, tuple(np.degrees(c.span))) for c in r.cracks]

    ev = evaluate(primaries, frames, labels)
    assert ev.labelled >= 40 and len(frames) >= 3
    assert ev.precision >= 0.9, ev.false_pos
    assert ev.recall >= 0.9, ev.missed
    assert abs(ev.alpha_err.mean()) <= 3.0

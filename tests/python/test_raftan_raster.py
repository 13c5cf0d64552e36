"""raftan.raster: exact disk coverage per pixel, the camera model, and raftan.scales."""

import math

import numpy as np
import pytest

from raftan import synthetic as S
from raftan.io import Units
from raftan.raster import Camera, View, camera, coverage, coverage_mean, quantize
from raftan.scales import length_scale, time_scale


def supersampled(centres, diameters, view, n=64):
    """Brute-force coverage: the fraction of n x n sub-pixel centres inside some disk."""
    xs = view.x0 + (np.arange(view.width * n) + 0.5) / n * view.pixel
    ys = view.y_top - (np.arange(view.height * n) + 0.5) / n * view.pixel
    X, Y = np.meshgrid(xs, ys)
    inside = np.zeros(X.shape, bool)
    for (cx, cy), d in zip(centres, diameters):
        inside |= (X - cx) ** 2 + (Y - cy) ** 2 <= (d / 2) ** 2
    return inside.reshape(view.height, n, view.width, n).mean(axis=(1, 3))


def test_view_fit():
    v = View.fit(-10, -5, 10, 5, size=200)
    assert (v.width, v.height, v.pixel) == (200, 100, 0.1)
    assert v.extent == pytest.approx((-10, 10, -5, 5))
    v = View.fit(0, 0, 3.05, 1.0, pixel=0.1, even=True)
    assert (v.width, v.height) == (32, 10)            # 31 rounded up to even
    np.testing.assert_allclose(v.to_pixel(np.array([[0.0, 1.0], [0.05, 0.95]])),
                               [[0, 0], [0.5, 0.5]])
    with pytest.raises(ValueError):
        View.fit(0, 0, 1, 1, size=10, pixel=0.1)
    with pytest.raises(ValueError):
        View.fit(0, 0, 0, 1, size=10)


def test_single_disks_have_their_exact_area():
    rng = np.random.default_rng(1)
    view = View.fit(0, 0, 10, 8, pixel=0.37)
    for _ in range(20):
        c = rng.uniform(2.0, 6.0, 2)
        d = rng.uniform(0.2, 3.0)
        cov = coverage(c[None], [d], view)
        assert cov.sum() * view.pixel ** 2 == pytest.approx(math.pi * d * d / 4, rel=1e-5)


def test_pixel_areas_match_brute_force():
    rng = np.random.default_rng(2)
    view = View.fit(-3, -2, 3, 2, pixel=0.25)
    centres = np.array([[-1.6, 0.2], [0.3, -0.7], [3.0, 2.0], [0.9, 1.1]])  # one on a corner
    diam = rng.uniform(0.6, 1.4, len(centres))
    exact = coverage(centres, diam, view)
    brute = supersampled(centres, diam, view)
    assert np.abs(exact - brute).max() < 0.02        # the brute force's own error
    assert abs(exact.sum() - brute.sum()) < 0.02 * exact.sum()
    # The disk on the corner contributes only its part inside the view.
    only = coverage(centres[2:3], diam[2:3], view)
    assert only.sum() * view.pixel ** 2 == pytest.approx(math.pi * diam[2] ** 2 / 16, rel=0.02)


def test_coverage_mean_is_each_pixels_area_weighted_value():
    """Two disks apart carry their own values on every pixel they cover alone; where two
    overlap a pixel the mean weights each by its covered area (here equal: mirror images
    about the pixel's centre line); bare pixels are NaN, a NaN value stays NaN."""
    view = View.fit(0, 0, 10, 10, pixel=0.5)
    pos = np.array([[2.5, 2.5], [7.5, 7.5], [5.0, 1.75], [5.0, 2.75]])
    cov, mean = coverage_mean(pos[:2], 2.0, view, np.array([1.5, -4.0]))
    np.testing.assert_array_equal(cov, coverage(pos[:2], 2.0, view))
    full = cov == 1.0
    rows, cols = np.nonzero(full)
    on_first = cols < 10
    assert np.allclose(mean[rows[on_first], cols[on_first]], 1.5)
    assert np.allclose(mean[rows[~on_first], cols[~on_first]], -4.0)
    assert np.isnan(mean[cov == 0]).all()
    _, pair = coverage_mean(pos[2:], 1.5, view, np.array([2.0, 6.0]))
    row = int(view.to_pixel(np.array([[5.0, 2.25]]))[0, 1])    # the row centred between them
    assert pair[row, 9] == pytest.approx(4.0) and pair[row, 10] == pytest.approx(4.0)
    _, nan = coverage_mean(pos[:1], 2.0, view, np.array([np.nan]))
    assert np.isnan(nan).all()


def test_known_packing_fraction_is_the_mean_coverage():
    """A jittered triangular lattice has packing fraction phi exactly; any window much
    larger than the lattice spacing has mean coverage phi."""
    rng = np.random.default_rng(3)
    for phi in (0.3, 0.6):
        pts = S.lattice_disk(0.0, 60.0, phi, rng)
        view = View.fit(-30, -30, 30, 30, size=500)
        cov = coverage(pts, np.ones(len(pts)), view)
        assert cov.mean() == pytest.approx(phi, abs=0.005)
        assert cov.max() <= 1.0


def test_camera_grey_levels_blur_noise_gradient():
    rng = np.random.default_rng(4)
    pts = S.lattice_disk(0.0, 40.0, 0.5, rng)
    cov = coverage(pts, np.ones(len(pts)), View.fit(-20, -20, 20, 20, pixel=0.2))
    # Transmitted light: I = background (1 - contrast coverage), exactly.
    img = camera(cov, contrast=0.6, background=0.8)
    np.testing.assert_allclose(img, 0.8 * (1 - 0.6 * cov), atol=1e-6)
    assert camera(cov).mean() == pytest.approx(1 - cov.mean(), abs=1e-6)
    # The blur keeps the mean light and washes out the particles.
    blurred = camera(cov, blur=3.0)
    assert blurred.mean() == pytest.approx(1 - cov.mean(), abs=0.005)
    assert blurred.std() < 0.3 * img.std()
    # The gradient spans 1 -+ g/2 from left to right (angle 0) on a blank field.
    blank = np.zeros((50, 80), np.float32)
    lit = camera(blank, gradient=0.4, background=0.5)
    assert lit[:, 0] == pytest.approx(0.5 * 0.8, abs=1e-6)
    assert lit[:, -1] == pytest.approx(0.5 * 1.2, abs=1e-6)
    up = camera(blank, gradient=0.4, gradient_angle=90.0, background=0.5)
    assert up[0, 0] > up[-1, 0] and np.ptp(up[:, 0]) == pytest.approx(0.2, abs=1e-6)
    # Noise: the asked standard deviation, reproducible with its seed.
    a = camera(blank + 0.5, noise=0.05, seed=7)
    assert (a - 0.5).std() == pytest.approx(0.05, rel=0.05)
    np.testing.assert_array_equal(a, camera(blank + 0.5, noise=0.05, seed=7))
    assert not np.array_equal(a, camera(blank + 0.5, noise=0.05, seed=8))
    cam = Camera(noise=0.05, seed=3)
    assert not np.array_equal(cam.image(blank, 0), cam.image(blank, 1))
    np.testing.assert_array_equal(cam.image(blank, 1), Camera(noise=0.05, seed=3).image(blank, 1))


def test_quantize():
    x = np.array([[0.0, 0.5, 1.0, 1.2]])
    np.testing.assert_array_equal(quantize(x, 8), [[0, 128, 255, 255]])
    q = quantize(x, 16)
    assert q.dtype == np.uint16 and q[0, 2] == 65535
    with pytest.raises(ValueError):
        quantize(x, 12)


def test_scales_natural_and_si():
    natural = Units()
    assert length_scale(natural, 400).unit == "d" and time_scale(natural, 800).unit == "\u03c4"
    assert time_scale(natural, 800).ascii == "tau"
    si = Units(d=50e-6, length_m=50e-6, time_s=5e-5)
    L, T = length_scale(si, 400.0), time_scale(si, 779.0)   # 0.02 m, 0.039 s
    assert (L.unit, T.unit) == ("mm", "ms")
    assert L(400.0) == pytest.approx(20.0) and T(779.0) == pytest.approx(38.95)
    assert length_scale(si.as_dict(), 4.0).unit == "\u00b5m"
    assert length_scale(si, 4.0).ascii == "um"

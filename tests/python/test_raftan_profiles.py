"""phi_theta from exact disk/annulus overlap areas."""

import numpy as np
import pytest

from raftan.io import open_trajectory

from raftan_fixtures import data_dir, uniform_file  # noqa: F401 (fixtures)
from raftan.profiles import PackingProfile, disk_area_inside, phi_theta


def quadrature_area(R, rho, a, n=1601):
    """Area of the disk (rho, 0), radius a, inside |x| < R, on a fine grid (independent)."""
    g = (np.arange(n) + 0.5) / n * 2 * a - a
    X, Y = np.meshgrid(g + rho, g)
    inside_disk = (X - rho) ** 2 + Y ** 2 < a * a
    cell = (2 * a / n) ** 2
    return np.array([(inside_disk & (X ** 2 + Y ** 2 < r * r)).sum() * cell for r in R])


@pytest.mark.parametrize("rho,a", [(3.3, 0.55), (0.2, 0.5), (0.5, 0.5), (10.0, 0.4)])
def test_lens_area_matches_quadrature(rho, a):
    R = np.linspace(0.0, rho + a + 0.5, 23)
    exact = disk_area_inside(R, rho, a)
    assert np.allclose(exact, quadrature_area(R, rho, a), atol=2e-3 * np.pi * a * a)


def test_limits():
    assert disk_area_inside(10.0, 3.0, 0.5) == pytest.approx(np.pi * 0.25)
    assert disk_area_inside(2.0, 3.0, 0.5) == 0.0
    assert disk_area_inside(0.2, 0.1, 0.5) == pytest.approx(np.pi * 0.04)  # circle in disk


def test_single_disk_area_is_conserved_and_split_exactly():
    pos = np.array([[2.1, 1.3]])
    rho = np.hypot(2.1, 1.3)
    dr = 0.5
    phi = phi_theta(pos, [1.1], dr, 20)
    edges = np.arange(21) * dr
    ring = np.pi * np.diff(edges ** 2)
    covered = phi * ring
    assert covered.sum() == pytest.approx(np.pi * 0.55 ** 2, rel=1e-12)
    expect = np.diff(quadrature_area(edges, rho, 0.55))
    assert np.allclose(covered, expect, atol=3e-3)


def test_disk_at_origin():
    phi = phi_theta(np.zeros((1, 2)), [2.0], 0.25, 8)   # radius 1 disk: phi = 1 then 0
    assert np.allclose(phi[:4], 1.0) and np.allclose(phi[4:], 0.0)


def test_uniform_packing_equals_its_packing_fraction(uniform_file):
    """A lattice packing of known phi. Its annuli of width d/2 hold so few disks that their
    coverage really fluctuates by a few percent (lattice shells), so phi_theta is checked
    against phi per bin with 5 d bins, and as a bulk average with the default d/2 bins."""
    path, phi_true = uniform_file
    with open_trajectory(path) as tr:
        for i in range(tr.n_frames):
            pos, d = tr.positions(i), tr.diameter
            coarse = PackingProfile(62.0, 5.0)
            phi = coarse.compute(pos, d)
            bulk = (coarse.edges[:-1] >= 10.0) & (coarse.edges[1:] <= 55.0)
            assert np.max(np.abs(phi[bulk] - phi_true)) < 0.01
            fine = PackingProfile(62.0, 0.5)
            phi = fine.compute(pos, d)
            bulk = (fine.r > 10.0) & (fine.r < 55.0)
            w = fine.r[bulk]                       # annulus areas are proportional to r
            assert abs(np.sum(phi[bulk] * w) / w.sum() - phi_true) < 0.003
            assert np.all(phi[fine.r > 61.0] == 0.0)   # centres < 59.5 + jitter


def test_fine_bins_equal_the_covered_fraction(uniform_file):
    """Per d/2 bin, phi_theta equals the covered fraction of the annulus measured by
    Monte Carlo sampling of points (independent of the lens formula)."""
    from scipy.spatial import cKDTree

    path, _ = uniform_file
    with open_trajectory(path) as tr:
        pos, d = tr.positions(0), tr.diameter
    prof = PackingProfile(62.0, 0.5)
    phi = prof.compute(pos, d)
    tree = cKDTree(pos)
    rng = np.random.default_rng(7)
    n = 200_000
    for k in range(20, 60, 4):                          # r from 10 d to 30 d
        lo, hi = prof.edges[k], prof.edges[k + 1]
        r = np.sqrt(rng.uniform(lo * lo, hi * hi, n))
        t = rng.uniform(0, 2 * np.pi, n)
        dist, idx = tree.query(np.column_stack([r * np.cos(t), r * np.sin(t)]))
        covered = np.mean(dist < d[idx] / 2)
        assert abs(phi[k] - covered) < 0.005, (k, phi[k], covered)

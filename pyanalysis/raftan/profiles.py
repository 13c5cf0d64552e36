"""Azimuthally averaged packing fraction phi_theta(r, t) from exact disk/annulus areas.

phi_theta(r_k) is the fraction of the annulus r_k <= |x - c| < r_k + dr covered by disks,
where c is the centre of the raft (the surfactant drop, the origin by default).

Each disk's area is split exactly between the annuli it straddles. Let A_i(R) be the
area of disk i (centre at distance rho from c, radius a) inside the circle |x - c| < R:

- A = 0                    when R <= rho - a    (disk wholly outside),
- A = pi a^2               when R >= rho + a    (disk wholly inside),
- A = pi R^2               when R <= a - rho    (circle wholly inside the disk),
- otherwise the lens       A = R^2 acos((R^2 + rho^2 - a^2) / (2 R rho))
                             + a^2 acos((a^2 + rho^2 - R^2) / (2 a rho))
                             - sqrt((-R+rho+a)(R+rho-a)(R-rho+a)(R+rho+a)) / 2.

The cumulative covered area C(r_k) = sum_i A_i(r_k) at the bin edges r_k = k dr needs the
lens formula only at the edges a disk straddles (rho - a < r_k < rho + a: one to three
edges for dr = d/2); every other edge gets 0 or pi a^2, which a cumulative sum of a
histogram supplies. The area in annulus k is C(r_{k+1}) - C(r_k). Overlapping disks (raftbox
keeps overlaps below ~1% of d) are counted twice, i.e. phi is the sum of disk areas.
"""

from __future__ import annotations

import numpy as np

__all__ = ["disk_area_inside", "radial_edges", "phi_theta", "PackingProfile"]


def disk_area_inside(R: np.ndarray, rho: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Area of the disk (centre at distance ``rho`` from the origin, radius ``a``) that lies
    inside the circle of radius ``R`` about the origin.

    All arguments broadcast together; lengths in any common unit (d). Returns the area in
    that unit squared, same shape as the broadcast.
    """
    R, rho, a = np.broadcast_arrays(np.asarray(R, float), np.asarray(rho, float),
                                    np.asarray(a, float))
    out = np.empty(R.shape, dtype=float)
    full = R >= rho + a
    none = R <= rho - a
    inner = R <= a - rho                      # circle wholly inside the disk
    lens = ~(full | none | inner)
    out[full] = np.pi * a[full] ** 2
    out[none] = 0.0
    out[inner] = np.pi * R[inner] ** 2
    if np.any(lens):
        out[lens] = _lens(R[lens], rho[lens], a[lens])
    return out


def _lens(R: np.ndarray, rho: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Lens area for circles that properly intersect (|R - a| < rho < R + a)."""
    R2, rho2, a2 = R * R, rho * rho, a * a
    c1 = np.clip((R2 + rho2 - a2) / (2.0 * R * rho), -1.0, 1.0)
    c2 = np.clip((a2 + rho2 - R2) / (2.0 * a * rho), -1.0, 1.0)
    k = (-R + rho + a) * (R + rho - a) * (R - rho + a) * (R + rho + a)
    return R2 * np.arccos(c1) + a2 * np.arccos(c2) - 0.5 * np.sqrt(np.maximum(k, 0.0))


def radial_edges(r_max: float, dr: float = 0.5) -> np.ndarray:
    """Bin edges 0, dr, 2 dr, ..., covering [0, r_max]; float64 (K + 1,), in d."""
    if dr <= 0:
        raise ValueError(f"bin width must be positive (got {dr})")
    k = int(np.ceil(r_max / dr - 1e-9))
    return np.arange(k + 1, dtype=float) * dr


def phi_theta(positions: np.ndarray, diameters: np.ndarray, dr: float, n_bins: int,
              centre: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Areal packing fraction in the annuli [k dr, (k+1) dr), k = 0..n_bins-1.

    Parameters
    ----------
    positions : (N, 2) float array, d
    diameters : (N,) float array, d
    dr : bin width, d
    n_bins : number of annuli K
    centre : centre of the annuli, d

    Returns
    -------
    phi : (K,) float64, dimensionless; area outside the last edge is dropped.
    """
    pos = np.asarray(positions, dtype=np.float64)
    a = 0.5 * np.asarray(diameters, dtype=np.float64)
    rho = np.hypot(pos[:, 0] - centre[0], pos[:, 1] - centre[1])
    k_last = n_bins                                    # index of the last edge
    # First edge at or beyond rho + a: from there on the whole disk is inside.
    k_full = np.ceil((rho + a) / dr).astype(np.int64)
    np.minimum(k_full, k_last + 1, out=k_full)        # k_last + 1 = never (outside the grid)
    area = np.pi * a * a
    cum = np.bincount(k_full, weights=area, minlength=k_last + 2)[: k_last + 1]
    cum = np.cumsum(cum)
    # Straddled edges: k_first .. k_full - 1, with k_first the first edge beyond rho - a.
    k_first = np.maximum(np.floor((rho - a) / dr).astype(np.int64) + 1, 1)
    count = np.maximum(np.minimum(k_full, k_last + 1) - k_first, 0)
    total = int(count.sum())
    if total:
        owner = np.repeat(np.arange(rho.size), count)
        start = np.cumsum(count) - count
        k = k_first[owner] + (np.arange(total) - start[owner])
        part = disk_area_inside(k * dr, rho[owner], a[owner])
        cum += np.bincount(k, weights=part, minlength=k_last + 1)[: k_last + 1]
    edges = np.arange(k_last + 1, dtype=float) * dr
    ring = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
    return np.diff(cum) / ring


class PackingProfile:
    """phi_theta(r) on a fixed radial grid.

    Parameters
    ----------
    r_max : outer radius of the grid, d (rounded up to a whole number of bins)
    dr : bin width, d (default d/2)
    centre : centre of the annuli, d

    Attributes
    ----------
    edges : (K + 1,) bin edges, d
    r : (K,) bin centres, d
    """

    def __init__(self, r_max: float, dr: float = 0.5,
                 centre: tuple[float, float] = (0.0, 0.0)) -> None:
        self.dr = float(dr)
        self.centre = centre
        self.edges = radial_edges(r_max, self.dr)
        self.r = 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def n_bins(self) -> int:
        return self.r.size

    def compute(self, positions: np.ndarray, diameters: np.ndarray) -> np.ndarray:
        """phi_theta of one configuration: (K,) float64 (positions (N, 2), diameters (N,), d)."""
        return phi_theta(positions, diameters, self.dr, self.n_bins, self.centre)

"""Local packing from the Voronoi tessellation of the disks' centres (lengths in d):
``raftan export``'s ``local_phi`` (:mod:`raftan.export`), the disks' own pressures of the
band's stress (:func:`raftan.stress.disk_pressure`) and the band's packing of the fidelity
study.

The wall closes the cells next to it: every centre at radius r is mirrored to radius
2 R_sys - r, so a wall cell ends on the wall's tangent line at the disk's own angle (a wall
cell spanning an angle w at the centre overshoots the circle by a factor tan(w/2) / (w/2):
below 0.1 % for w < 6 degrees). Cells that stay unbounded (no wall) are NaN. Inside the raft
cells are not cut: a disk facing the central hole or a crack has a large cell. The
tessellation splits the plane at the bisectors of the centres, not the radical planes of the
disks, so with unequal diameters a large disk's cell is slightly too small; for equal disks
in a hexagonal packing in contact it gives pi / (2 sqrt 3) = 0.9069.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import Voronoi

__all__ = ["voronoi_packing"]


def voronoi_packing(positions: np.ndarray, diameters: np.ndarray,
                    wall_radius: float | None = None) -> np.ndarray:
    """Local packing fraction: disk area over Voronoi cell area, float64 (N,).

    positions : (N, 2) d; diameters : (N,) d; wall_radius : radius of a circular wall
    about the origin, d, which closes the cells next to it (mirror images of the centres,
    see the module docstring), or None. Unbounded cells give NaN.
    """
    pts = np.asarray(positions, dtype=float)
    n = len(pts)
    out = np.full(n, np.nan)
    if n == 0:
        return out
    if wall_radius is not None:
        rho = np.hypot(pts[:, 0], pts[:, 1])
        far = rho > 0
        mirrors = pts[far] * ((2.0 * wall_radius - rho[far]) / rho[far])[:, None]
        allpts = np.concatenate([pts, mirrors])
    else:
        allpts = pts
    if len(allpts) < 4:
        return out
    vor = Voronoi(allpts)
    regions = [vor.regions[k] for k in vor.point_region[:n]]
    counts = np.fromiter((len(r) for r in regions), dtype=np.int64, count=n)
    flat = np.fromiter(itertools.chain.from_iterable(regions), dtype=np.int64,
                       count=int(counts.sum()))
    owner = np.repeat(np.arange(n), counts)
    bounded = (counts >= 3) & (np.bincount(owner, weights=flat < 0, minlength=n) == 0)
    keep = bounded[owner]
    owner, flat = owner[keep], flat[keep]
    if owner.size == 0:
        return out
    v = vor.vertices[flat]
    k = np.bincount(owner, minlength=n)
    safe = np.maximum(k, 1)
    cx = np.bincount(owner, weights=v[:, 0], minlength=n) / safe
    cy = np.bincount(owner, weights=v[:, 1], minlength=n) / safe
    # Voronoi cells are convex: ordering the vertices by angle about their mean orders them
    # along the boundary, whatever order Qhull listed them in.
    ang = np.arctan2(v[:, 1] - cy[owner], v[:, 0] - cx[owner])
    order = np.lexsort((ang, owner))
    v, owner = v[order], owner[order]
    start = (np.cumsum(k) - k)[owner]
    nxt = start + (np.arange(owner.size) - start + 1) % k[owner]
    cross = v[:, 0] * v[nxt, 1] - v[nxt, 0] * v[:, 1]
    area = 0.5 * np.abs(np.bincount(owner, weights=cross, minlength=n))
    disk = np.pi * (0.5 * np.asarray(diameters, dtype=float)) ** 2
    ok = bounded & (area > 0)
    out[ok] = disk[ok] / area[ok]
    return out

"""The band away from its cracks, and how much of it the cracks take: the per-frame measures
of the fidelity study (docs/fidelity.md) that ``raftan analyze`` does not give.

Lengths in d. For one frame with band edges R_T (trailing) and R_L (leading), and the cracks
that :class:`raftan.cracks.detector.CrackDetector` finds (primary cracks, whose tips lie
beyond r_cut = R_T + max(1.5 d, 0.2 W)):

- ``phi_band``: the packing of the band's interior by Voronoi cells
  (:func:`raftan.export.voronoi_packing`): the disks with R_T + margin <= r <= R_L - margin
  (margin 1 d keeps out the cells that open onto the hole or the raft ahead), their disk
  area over their cells' area;
- ``phi_uncracked``: the same over the disks of the sectors clear of every crack: a crack's
  sector is the angular span of its cells beyond r_cut, widened on each side by
  (r_cut - R_T + ``clearance``) / R_T radians, which holds the crack's mouth at R_T for faces
  up to 45 deg to the radial line, and ``clearance`` (2 d) of band beside it;
- ``depth_over_W``: the cracks' mean depth (tip radius - R_T) over W = R_L - R_T, NaN
  without a crack;
- ``cracked_fraction``: the fraction of the circle of radius r_cut that lies inside a crack
  (the union of the cracks' angular extents in the detector's first row beyond r_cut, over
  2 pi): how much of the band's perimeter is cut through to r_cut.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..cracks.detector import CrackDetector, CrackResult
from ..export import voronoi_packing

__all__ = ["BandMeasures", "band_measures", "crack_sectors"]


@dataclass
class BandMeasures:
    """The measures of one frame (module docstring); lengths in d."""

    N: int
    phi_band: float
    phi_uncracked: float
    depth_over_W: float
    cracked_fraction: float

    def as_dict(self, suffix: str = "") -> dict[str, float]:
        return {f"{k}{suffix}": v for k, v in asdict(self).items()}


def crack_sectors(res: CrackResult) -> np.ndarray:
    """Angular span [from, to] of each crack's cells beyond r_cut, radians, (n, 2), ``to``
    in (from, from + 2 pi)."""
    spans = np.array([c.span for c in res.cracks]).reshape(-1, 2)
    lo = np.mod(spans[:, 0], 2 * np.pi)
    return np.column_stack([lo, lo + spans[:, 1] - spans[:, 0]])


def _in_sectors(theta: np.ndarray, sectors: np.ndarray) -> np.ndarray:
    """Mask of the angles ``theta`` (radians) inside any of the ``sectors`` (n, 2)."""
    inside = np.zeros(theta.shape, bool)
    for lo, hi in sectors:
        inside |= np.mod(theta - lo, 2 * np.pi) <= hi - lo
    return inside


def _mouths(res: CrackResult) -> np.ndarray:
    """Angular extent [from, to] of each crack in its first row at or beyond r_cut (radians,
    from its outline: the cw edge from the lowest row out to the tip, then the ccw edge
    back), (n, 2): unlike the span of all its rows, not widened by the voids that open onto
    it deeper in, nor by its mouth below r_cut."""
    out = np.zeros((len(res.cracks), 2))
    for k, c in enumerate(res.cracks):
        half = len(c.outline) // 2
        cw, ccw = c.outline[:half], c.outline[half:]
        r = np.hypot(cw[:, 0], cw[:, 1])
        above = np.nonzero(r >= res.r_cut)[0]
        i = int(above[0]) if above.size else int(np.argmax(r))
        a0 = np.arctan2(cw[i, 1], cw[i, 0])
        a1 = np.arctan2(ccw[-1 - i, 1], ccw[-1 - i, 0])
        out[k] = np.mod(a0, 2 * np.pi), np.mod(a0, 2 * np.pi) + np.mod(a1 - a0, 2 * np.pi)
    return out


def _covered(sectors: np.ndarray) -> float:
    """Fraction of the circle covered by the union of ``sectors`` (1/16 384 resolution)."""
    if len(sectors) == 0:
        return 0.0
    grid = (np.arange(16384) + 0.5) * (2 * np.pi / 16384)
    return float(_in_sectors(grid, sectors).mean())


def band_measures(positions: np.ndarray, diameters: np.ndarray, R_T: float, R_L: float, *,
                  detector: CrackDetector | None = None, margin: float = 1.0,
                  clearance: float = 2.0) -> BandMeasures:
    """The measures of the module docstring for one frame: ``positions`` (n, 2) and
    ``diameters`` (n,) in d, band edges R_T < R_L in d, the crack detector of the analysis
    (default settings if None)."""
    det = detector or CrackDetector()
    res = det.compute(positions, diameters, R_T, R_L)
    W = R_L - R_T
    pos = np.asarray(positions, float)
    rho = np.hypot(pos[:, 0], pos[:, 1])
    # Only the cells of the band's interior are used; the disks out to R_L + 3 d bound them.
    near = rho <= R_L + 3.0
    local = np.full(len(pos), np.nan)
    local[near] = voronoi_packing(pos[near], np.asarray(diameters, float)[near])
    area = np.pi * (0.5 * np.asarray(diameters, float)) ** 2
    interior = (rho >= R_T + margin) & (rho <= R_L - margin) & np.isfinite(local)
    sectors = crack_sectors(res)
    widen = (res.r_cut - R_T + clearance) / R_T if res.n else 0.0
    wide = np.column_stack([sectors[:, 0] - widen, sectors[:, 1] + widen])
    theta = np.arctan2(pos[:, 1], pos[:, 0])
    clear = interior & ~_in_sectors(theta, wide)

    def packing(mask: np.ndarray) -> float:
        # Disk area over cell area summed over the disks (cell area = disk area / local phi).
        return float(area[mask].sum() / (area[mask] / local[mask]).sum()) if mask.any() \
            else float("nan")

    depths = np.array([c.depth for c in res.cracks])
    return BandMeasures(N=res.n, phi_band=packing(interior), phi_uncracked=packing(clear),
                        depth_over_W=float(depths.mean() / W) if depths.size else float("nan"),
                        cracked_fraction=_covered(_mouths(res)))

"""Wedge cracks in the compaction band: primary cracks, their branches, N and alpha.

Definitions (lengths in d, angles in degrees unless said otherwise)
-------------------------------------------------------------------
1. Raster. The band is rasterised onto a polar grid about the centre: rows of height
   ``cell`` (default d/4) from r_in = R_T - ``margin`` to r_out = R_L + 1 d, columns of
   angle ``cell / R_T``. A cell is occupied when its centre lies within a_i + ``dilate`` of
   some disk centre (disk radius a_i; the dilation, default 0.15 d, closes the contact gaps
   of a dense packing). The angular axis is periodic.
2. The hole is what a disk could move through: the free cells opened (eroded, then
   dilated) by a disk of diameter ``probe`` (default 1 d), keeping the part connected
   (4-connectivity) to the innermost row, which lies inside the particle-free hole. Pores
   and pore paths narrower than a disk are therefore band, not hole: a narrow path from a
   crack's apex into the band's pores does not extend the crack.
3. The merge tree. Going inwards row by row (the hole's superlevel sets of r), each part of
   the hole beyond a radius is a component; a component appears at its *tip* (its
   outermost row) and ends where it joins a component with a deeper tip: that row is its
   *mouth* (the saddle between it and its neighbour). The deepest component never ends;
   its mouth is the hole itself.
4. Primary cracks and branches. A component is a **primary crack** when its mouth lies at
   the band's trailing edge, mouth radius <= R_T + max(``edge_tol``, ``edge_frac`` W)
   (defaults 1.5 d and 0.15 W: the teeth between the cracks of a wide band end a few d
   apart), and its tip lies at least max(``depth_min``, ``depth_frac`` W) (defaults 1.5 d and 0.2 W)
   beyond the higher of its mouth and R_T: at jamming (W of 6 to 7 d) an opening 1.5 d
   deep counts, late in the run a crack must be deeper than the dents of a trailing edge
   that has grown rough with the band. A component whose mouth lies farther out opens
   from the wall of another crack: it is a **branch** (a notch or shoulder on that
   crack's wall) when its tip lies ``branch_min`` (default 1 d) beyond its mouth,
   reported with the primary crack it opens into, and not counted. N is the number of
   primary cracks. A crack's depth is its tip radius - R_T.
   Sealed splits: a split whose mouth a chain of touching disks has closed again is not
   reached by the hole. A void of the opened free cells (step 2) that the hole does not
   reach is a *sealed* primary crack when it lies within ``seal`` of the hole at the
   trailing edge (below R_T + max(``edge_tol``, ``edge_frac`` W); default 1.3 d: a chain
   one disk thick, the disks dilated by 0.15 d on each side, while a strand two disks thick
   keeps its void apart), its tip passes the depth test above, it is at least
   ``seal_aspect`` (default 2) times deeper than its mean width (a split, not a pore behind
   the edge), and its tip lies in no crack or branch reached by the hole (a void beside an
   open crack's wall is that crack's, not a crack of its own). Its faces are fitted on the
   void alone. Sealed cracks count in N (``Crack.sealed``); ``seal`` = 0 turns this off.
5. Faces. Each primary crack's channel is followed in the hole from its tip row down to
   its mouth, or to R_T + ``face_from`` (default 1 d) when the mouth lies lower: in each
   row the extent of the hole's runs that overlap the row above (widened by a cell) gives
   one point on each face. A face ends where its wall turns, at the first row where it
   steps sideways by more than ``face_jump`` (default 3 d): a roof, a ledge or the next
   tooth is not the face. A wedge only narrows towards its tip, so where the channel
   widens by more than a cell from one row to the next one out, a void opens onto the
   face that moved outwards and that face's point is left out. A line is fitted to each
   face's points by Huber-weighted total least squares (a void opening onto the face
   loses weight instead of tilting the line).
   A face's alpha is its angle to the radial line through the tip, signed: positive when
   the face, followed inwards, turns away from the crack's axis towards its own side
   (an opening wedge), negative for an overhang. For a wedge of half-opening angle a tilted
   by t towards larger theta the cw face gives a - t and the ccw face a + t, so a crack's
   ``alpha`` = (cw + ccw) / 2 is its half-opening angle, its ``tilt`` = (ccw - cw) / 2 and
   its ``asymmetry`` = |ccw - cw|. A face needs ``min_face_points`` rows (default 4).
6. Tracking (:func:`track_cracks`): the primary cracks of successive frames are matched by
   the overlap of their angular spans; a crack exists once it has been seen in
   ``persist`` (default 3) frames, missing at most one frame between two sightings, from
   the first of them until it was last seen. N(t) counts the cracks that exist at t.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["Face", "Crack", "CrackResult", "CrackDetector", "periodic_label", "Track",
           "track_cracks", "DETECTOR_DEFAULTS"]

# The detector's and the tracker's settings, named once: the analysis settings (and so the
# CLI and the studies) read them.
DETECTOR_DEFAULTS = {"cell": 0.25, "dilate": 0.15, "probe": 1.0,
                     "edge_tol": 1.5, "edge_frac": 0.15, "depth_min": 1.5, "depth_frac": 0.2, "branch_min": 1.0,
                     "face_jump": 3.0, "seal": 1.3, "seal_aspect": 2.0, "track_arc": 2.0}


@dataclass
class Face:
    """One crack face: ``side`` is "cw" (smaller theta) or "ccw" (larger theta)."""

    side: str
    alpha: float          # signed angle to the radial line through the tip, degrees
    n_points: int         # grid rows fitted
    rms: float            # rms distance of the points from the fitted line, d
    segment: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    """End points (2, 2) in d of the fitted line over the face points' extent (for drawing)."""


@dataclass
class Crack:
    theta: float          # angular position of the tip, degrees in [0, 360)
    tip_radius: float     # radius of the deepest point, d
    depth: float          # tip_radius - R_T, d
    n_cells: int          # grid cells of the crack's own component (above its mouth)
    faces: list[Face] = field(default_factory=list)
    outline: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """Closed polygon (m, 2) in d around the crack's channel: the cw face inwards from the
    tip... drawn from the lowest row out to the tip on the cw side, then back on the ccw."""
    mouth_radius: float = float("nan")   # d (the hole's inner edge for the deepest crack)
    kind: str = "primary"                # "primary" or "branch"
    span: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """Angular extent [from, to] of the channel, radians, unwrapped (to >= from)."""
    parent: int | None = None            # for a branch: index of its primary crack
    component: int = -1                  # merge-tree component id (within one frame)
    sealed: bool = False                 # found only across a barrier (docstring, step 4)

    def _face(self, side: str) -> Face | None:
        return next((f for f in self.faces if f.side == side), None)

    @property
    def alpha(self) -> float | None:
        """Half-opening angle, the mean of the two faces' signed angles, degrees."""
        cw, ccw = self._face("cw"), self._face("ccw")
        return 0.5 * (cw.alpha + ccw.alpha) if cw and ccw else None

    @property
    def tilt(self) -> float | None:
        """Tilt of the wedge's axis from the radial line, towards larger theta, degrees."""
        cw, ccw = self._face("cw"), self._face("ccw")
        return 0.5 * (ccw.alpha - cw.alpha) if cw and ccw else None

    @property
    def asymmetry(self) -> float | None:
        """|ccw - cw| face angle, degrees."""
        t = self.tilt
        return None if t is None else 2.0 * abs(t)


@dataclass
class CrackResult:
    """Cracks of one frame."""

    n: int                       # number of primary cracks N
    cracks: list[Crack]          # the primary cracks, by theta
    r_cut: float                 # R_T + depth_min, d: the shallowest tip a crack may have
    grid_shape: tuple[int, int]  # (rows, columns)
    branches: list[Crack] = field(default_factory=list)
    mouth_limit: float = float("nan")   # R_T + edge_tol, d

    @property
    def alphas(self) -> np.ndarray:
        """Every fitted face angle of the primary cracks, degrees, shape (n_faces,)."""
        return np.array([f.alpha for c in self.cracks for f in c.faces], dtype=float)

    @property
    def crack_alphas(self) -> np.ndarray:
        """Each primary crack's half-opening angle (mean of its faces), degrees."""
        return np.array([c.alpha for c in self.cracks if c.alpha is not None], dtype=float)


def periodic_label(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components of a 2-D boolean mask, 4-connected, periodic along axis 1.

    Returns (labels int array like ``mask``, 0 = background, 1..n; n).
    """
    lab, n = ndimage.label(mask)
    if n == 0:
        return lab, 0
    a, b = lab[:, 0], lab[:, -1]
    seam = (a > 0) & (b > 0)
    if not seam.any():
        return lab, n
    g = coo_matrix((np.ones(int(seam.sum())), (a[seam], b[seam])), shape=(n + 1, n + 1))
    m, comp = connected_components(g, directed=False)
    # Renumber so that the background stays 0 and labels are 1..m'.
    _, new = np.unique(comp[1:], return_inverse=True)
    lut = np.concatenate([[0], new + 1])
    return lut[lab], int(new.max()) + 1


class CrackDetector:
    """Find the primary cracks and branches of a frame (definitions in the module docstring).

    Parameters (lengths in d)
    ----------
    cell : grid resolution
    dilate : dilation added to every disk radius
    probe : diameter of the disk that must fit through the hole
    edge_tol, edge_frac : a primary crack's mouth lies within R_T + max(edge_tol,
        edge_frac * W)
    depth_min, depth_frac : a primary crack's tip lies max(depth_min, depth_frac * W)
        beyond the higher of its mouth and R_T
    branch_min : a branch's tip lies this far beyond its mouth
    face_jump : a face ends where the wall steps sideways by more than this in one row
    seal : a sealed split lies at most this far from the hole at the trailing edge (0: off)
    seal_aspect : a sealed split is this many times deeper than its mean width
    margin : the grid starts at R_T - margin
    min_face_points : rows needed to fit a face
    face_from : the faces start at R_T + face_from (or at the mouth, if higher)
    """

    def __init__(self, cell: float = DETECTOR_DEFAULTS["cell"],
                 dilate: float = DETECTOR_DEFAULTS["dilate"],
                 probe: float = DETECTOR_DEFAULTS["probe"],
                 edge_tol: float = DETECTOR_DEFAULTS["edge_tol"],
                 edge_frac: float = DETECTOR_DEFAULTS["edge_frac"],
                 depth_min: float = DETECTOR_DEFAULTS["depth_min"],
                 depth_frac: float = DETECTOR_DEFAULTS["depth_frac"],
                 branch_min: float = DETECTOR_DEFAULTS["branch_min"],
                 face_jump: float = DETECTOR_DEFAULTS["face_jump"],
                 seal: float = DETECTOR_DEFAULTS["seal"],
                 seal_aspect: float = DETECTOR_DEFAULTS["seal_aspect"], margin: float = 3.0,
                 min_face_points: int = 4, face_from: float = 1.0):
        self.cell = float(cell)
        self.dilate = float(dilate)
        self.probe = float(probe)
        self.edge_tol = float(edge_tol)
        self.edge_frac = float(edge_frac)
        self.depth_min = float(depth_min)
        self.depth_frac = float(depth_frac)
        self.branch_min = float(branch_min)
        self.face_jump = float(face_jump)
        self.seal = float(seal)
        self.seal_aspect = float(seal_aspect)
        self.margin = float(margin)
        self.min_face_points = int(min_face_points)
        self.face_from = float(face_from)

    # -------------------------------------------------------------- raster
    def rasterise(self, positions: np.ndarray, diameters: np.ndarray, r_in: float,
                  r_out: float, n_theta: int) -> np.ndarray:
        """Occupancy of the polar grid: bool (rows, n_theta); row i covers
        [r_in + i cell, r_in + (i+1) cell), column j covers [j, j+1) * 2 pi / n_theta."""
        dr = self.cell
        n_r = max(1, int(np.ceil((r_out - r_in) / dr)))
        dth = 2.0 * np.pi / n_theta
        occ = np.zeros(n_r * n_theta, dtype=bool)
        pos = np.asarray(positions, dtype=float)
        rho = np.hypot(pos[:, 0], pos[:, 1])
        a = 0.5 * np.asarray(diameters, dtype=float) + self.dilate
        sel = (rho + a > r_in) & (rho - a < r_in + n_r * dr) & (rho > a)
        rho, a = rho[sel], a[sel]
        th = np.mod(np.arctan2(pos[sel, 1], pos[sel, 0]), 2.0 * np.pi)
        if rho.size == 0:
            return occ.reshape(n_r, n_theta)
        i0 = np.floor((rho - a - r_in) / dr).astype(np.int64)
        half = np.arcsin(np.minimum(a / rho, 1.0))
        j0 = np.floor((th - half) / dth).astype(np.int64)
        s_r = int(np.ceil(2 * a.max() / dr)) + 2
        # Chunk by stencil width so a few wide stencils (small radii) do not inflate all.
        s_th_all = np.ceil(2 * half / dth).astype(np.int64) + 2
        order = np.argsort(s_th_all, kind="stable")
        chunk = 16384
        for start in range(0, order.size, chunk):
            idx = order[start:start + chunk]
            s_th = int(s_th_all[idx].max())
            ii = i0[idx, None] + np.arange(s_r)[None, :]                 # (P, s_r)
            jj = j0[idx, None] + np.arange(s_th)[None, :]                # (P, s_th)
            rc = r_in + (ii + 0.5) * dr
            dcos = np.cos((jj + 0.5) * dth - th[idx, None])
            rr = rho[idx, None, None]
            d2 = rc[:, :, None] ** 2 + rr ** 2 - 2.0 * rc[:, :, None] * rr * dcos[:, None, :]
            hit = (d2 < a[idx, None, None] ** 2) & ((ii >= 0) & (ii < n_r))[:, :, None]
            flat = (np.clip(ii, 0, n_r - 1)[:, :, None] * n_theta
                    + np.mod(jj, n_theta)[:, None, :])
            occ[flat[hit]] = True
        return occ.reshape(n_r, n_theta)

    # -------------------------------------------------------------- detection
    def compute(self, positions: np.ndarray, diameters: np.ndarray, R_T: float,
                R_L: float) -> CrackResult:
        """Cracks of one frame.

        positions : (N, 2) d; diameters : (N,) d; R_T, R_L : band edges of this frame, d.
        """
        W = R_L - R_T
        if not (np.isfinite(R_T) and np.isfinite(R_L) and W > 0):
            return CrackResult(0, [], float("nan"), (0, 0))
        r_in = max(R_T - self.margin, 0.5 * R_T)
        r_out = R_L + 1.0
        n_theta = max(16, int(np.ceil(2.0 * np.pi * max(R_T, 1.0) / self.cell)))
        occ = self.rasterise(positions, diameters, r_in, r_out, n_theta)
        return self._detect(occ, r_in, R_T, W)

    def compute_map(self, phi_map: np.ndarray, r_edges: np.ndarray, R_T: float,
                    R_L: float) -> CrackResult:
        """Cracks of one frame from a polar packing-fraction map (camera images,
        :mod:`raftan.imaging.pipeline`) instead of disks.

        phi_map : (M, n) phi(r, theta) in [0, 1], row i on [r_edges[i], r_edges[i+1]) d,
        column j on [j, j+1) * 2 pi / n. The map is sampled bilinearly at the centres of the
        detector's grid (step 1); a cell is occupied where phi >= 1/2, and the occupied
        set is dilated by ``dilate`` (rounded to whole cells, at least one cell when
        ``dilate`` > 0), as the disks are in :meth:`compute`. Steps 2-5 are the same.
        """
        W = R_L - R_T
        if not (np.isfinite(R_T) and np.isfinite(R_L) and W > 0):
            return CrackResult(0, [], float("nan"), (0, 0))
        r_in = max(R_T - self.margin, 0.5 * R_T)
        r_out = min(R_L + 1.0, float(r_edges[-1]))
        n_theta = max(16, int(np.ceil(2.0 * np.pi * max(R_T, 1.0) / self.cell)))
        n_r = max(1, int(np.ceil((r_out - r_in) / self.cell)))
        m_dr = float(r_edges[1] - r_edges[0])
        m_n = phi_map.shape[1]
        rc = r_in + (np.arange(n_r) + 0.5) * self.cell
        tc = (np.arange(n_theta) + 0.5) / n_theta * m_n          # map columns (continuous)
        # One wrapped column on each side makes the bilinear sampling periodic in theta.
        padded = np.concatenate([phi_map[:, -1:], phi_map, phi_map[:, :1]], axis=1)
        rows = np.broadcast_to(((rc - r_edges[0]) / m_dr - 0.5)[:, None], (n_r, n_theta))
        cols = np.broadcast_to((tc - 0.5 + 1.0)[None, :], (n_r, n_theta))
        sample = ndimage.map_coordinates(padded, [rows.ravel(), cols.ravel()], order=1,
                                         mode="nearest").reshape(n_r, n_theta)
        occ = sample >= 0.5
        grow = max(1, int(round(self.dilate / self.cell))) if self.dilate > 0 else 0
        if grow:
            wrap = np.concatenate([occ[:, -grow:], occ, occ[:, :grow]], axis=1)
            wrap = ndimage.binary_dilation(wrap, iterations=grow)
            occ = wrap[:, grow:-grow]
        return self._detect(occ, r_in, R_T, W)

    def _detect(self, occ: np.ndarray, r_in: float, R_T: float, W: float) -> CrackResult:
        """Steps 2-5 of the module docstring on the occupancy grid ``occ`` (rows of
        ``cell`` from ``r_in``, columns over 2 pi)."""
        n_r, n_theta = occ.shape
        dr, dth = self.cell, 2.0 * np.pi / n_theta
        r_rows = r_in + (np.arange(n_r) + 0.5) * dr
        opened = _opened(~occ, r_rows, dr, dth, 0.5 * self.probe)
        hole = _connected_to_inner(opened)
        edge = R_T + max(self.edge_tol, self.edge_frac * W)
        need = max(self.depth_min, self.depth_frac * W)
        first_row = max(0, int(np.ceil((R_T + self.face_from - r_in) / dr - 0.5)))
        runs = _Runs(hole)
        tree = _merge_tree(runs)
        primaries: list[Crack] = []
        branches: list[tuple[Crack, int | None]] = []
        for comp, kind, mouth_r in self._classify(tree, r_in, R_T, edge, need):
            crack = self._crack(hole, runs, comp, r_in, r_rows, R_T, mouth_r, first_row, kind)
            if kind == "primary":
                primaries.append(crack)
            else:
                branches.append((crack, comp.merged_into))
        if self.seal > 0:
            primaries += self._sealed(opened, hole, r_in, r_rows, R_T, edge, need,
                                      primaries + [b for b, _ in branches])
        primaries.sort(key=lambda k: k.theta)
        # A branch belongs to the primary crack its mouth opens into: the component it
        # merged into, followed down the tree to the first one counted as primary.
        by_comp = {c.component: i for i, c in enumerate(primaries) if not c.sealed}
        parent_of = {comp.id: comp.merged_into for comp in tree}
        out_branches = []
        for crack, into in branches:
            while into is not None and into not in by_comp:
                into = parent_of.get(into)
            crack.parent = by_comp.get(into) if into is not None else None
            out_branches.append(crack)
        out_branches.sort(key=lambda k: k.theta)
        return CrackResult(len(primaries), primaries, float(R_T + need), occ.shape,
                           branches=out_branches, mouth_limit=float(edge))

    def _classify(self, tree: list["_Component"], r_in: float, R_T: float, edge: float,
                  need: float) -> list[tuple["_Component", str, float]]:
        """The components of the merge tree that are primary cracks or branches (module
        docstring, step 4), each with its kind and mouth radius (d)."""
        out = []
        for comp in tree:
            tip_r = r_in + (comp.tip_row + 1) * self.cell
            mouth_r = r_in + (comp.mouth_row + 1) * self.cell if comp.mouth_row >= 0 else r_in
            if mouth_r <= edge:
                if tip_r - max(mouth_r, R_T) >= need:
                    out.append((comp, "primary", mouth_r))
            elif tip_r - mouth_r >= self.branch_min:
                out.append((comp, "branch", mouth_r))
        return out

    def _sealed(self, opened: np.ndarray, hole: np.ndarray, r_in: float,
                r_rows: np.ndarray, R_T: float, edge: float, need: float,
                found: list[Crack]) -> list[Crack]:
        """The sealed primary cracks (module docstring, step 4): the voids of ``opened``
        that the hole does not reach, lying within ``seal`` of the hole at the trailing
        edge, deep and narrow enough, their tips in none of ``found``."""
        dr, dth = self.cell, 2.0 * np.pi / opened.shape[1]
        voids, n = periodic_label(opened & ~hole)
        if n == 0:
            return []
        near = _polar_dilate(hole, r_rows, dr, dth, self.seal, True, False)
        near[r_rows > edge] = False
        pad = 0.5 * self.seal / max(R_T, 1.0)
        out = []
        for v in np.unique(voids[near & (voids > 0)]):
            mask = voids == v
            runs = _Runs(mask)
            comp = next(c for c in _merge_tree(runs) if c.mouth_row < 0)
            low = int(np.nonzero(mask.any(axis=1))[0][0])
            tip_r = r_in + (comp.tip_row + 1) * dr
            height = tip_r - max(r_in + low * dr, R_T)
            width = mask.sum() * dr * dr / max(height, dr)
            if tip_r - R_T < need or height < self.seal_aspect * width:
                continue
            crack = self._crack(mask, runs, comp, r_in, r_rows, R_T, r_in + low * dr, low,
                                "primary")
            if any(_in_span(np.radians(crack.theta), c.span, pad) for c in found):
                continue
            crack.sealed = True
            crack.component = -1
            out.append(crack)
        return out

    def _crack(self, hole: np.ndarray, runs: "_Runs", comp: "_Component", r_in: float,
               r_rows: np.ndarray, R_T: float, mouth_r: float, first_row: int,
               kind: str) -> Crack:
        """One crack of the merge tree: its channel from the tip down to its mouth (or to
        R_T + face_from when the mouth lies lower), its faces and outline."""
        n_theta = hole.shape[1]
        dth = 2.0 * np.pi / n_theta
        ref = int(runs.start[comp.tip_run])
        lo0 = 0
        hi0 = int(runs.length[comp.tip_run]) - 1
        stop = max(first_row, comp.mouth_row + 1)
        shifted = np.roll(hole, n_theta // 2 - ref, axis=1)
        rows, lo, hi = _channel(shifted, comp.tip_row, stop, lo0 + n_theta // 2,
                                hi0 + n_theta // 2)
        lo, hi = lo - n_theta // 2, hi - n_theta // 2
        tip_theta = (ref + 0.5 * (lo0 + hi0 + 1)) * dth
        e_r = np.array([np.cos(tip_theta), np.sin(tip_theta)])
        faces = []
        if kind == "primary":
            bulge_lo, bulge_hi = _bulges(lo, hi)
            for side, cols, bulge in (("cw", lo, bulge_lo), ("ccw", hi + 1, bulge_hi)):
                # The face ends where its wall turns: a sideways step of more than
                # face_jump in one row (a roof, a ledge, the next tooth).
                step = np.abs(np.diff(cols)) * dth * r_rows[rows[1:]]
                turn = np.nonzero(step > self.face_jump)[0]
                m = int(turn[0]) + 1 if turn.size else rows.size
                keep = ~bulge[:m]
                if keep.sum() < self.min_face_points:
                    continue
                ang = (ref + cols[:m][keep]) * dth
                rr = r_rows[rows[:m][keep]]
                pts = np.column_stack([rr * np.cos(ang), rr * np.sin(ang)])
                alpha, rms, segment = _face_angle_robust(pts, e_r, side)
                faces.append(Face(side, alpha, int(keep.sum()), rms, segment))
        ang_cw, ang_ccw = (ref + lo) * dth, (ref + hi + 1) * dth
        rad = np.concatenate([r_rows[rows][::-1], r_rows[rows]])
        ang = np.concatenate([ang_cw[::-1], ang_ccw])
        outline = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
        span = np.array([ang_cw.min(), ang_ccw.max()]) if rows.size else np.array(
            [tip_theta, tip_theta])
        tip_r = r_in + (comp.tip_row + 1) * self.cell
        return Crack(theta=float(np.degrees(tip_theta) % 360.0), tip_radius=float(tip_r),
                     depth=float(tip_r - R_T), n_cells=int(comp.cells), faces=faces,
                     outline=outline, mouth_radius=float(mouth_r), kind=kind, span=span,
                     component=comp.id)


def _channel(hole: np.ndarray, tip_row: int, first_row: int, lo: int, hi: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The crack's channel followed from its tip row down to ``first_row``: in each row
    the extent of the hole's runs that overlap the previous row's extent widened by one
    cell (so a face may step sideways by a cell a row). ``hole`` (rows, n) is unwrapped so
    that the crack does not cross its edges; [lo, hi] is the tip row's extent (columns).
    Returns (rows, lo, hi), each (m,), from the tip down; the walk stops at a row with no
    overlapping hole cell."""
    n = hole.shape[1]
    rows, los, his = [], [], []
    for i in range(tip_row, first_row - 1, -1):
        seg = hole[i, max(lo - 1, 0):min(hi + 2, n)]
        if not seg.any():
            break
        idx = np.nonzero(seg)[0] + max(lo - 1, 0)
        a, b = int(idx[0]), int(idx[-1])
        left, right = hole[i, :a][::-1], hole[i, b + 1:]
        a -= int(np.argmin(left)) if not left.all() else left.size
        b += int(np.argmin(right)) if not right.all() else right.size
        rows.append(i)
        los.append(a)
        his.append(b)
        lo, hi = a, b
    return np.array(rows, dtype=np.int64), np.array(los), np.array(his)


def _bulges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows (ordered from the tip inwards) where a face bulges out: going from the
    channel's lowest row towards its tip a wedge only narrows, so a row where the channel
    widens by more than a cell has a void opening onto the face that moved outwards; that
    face's point is left out (and the row below stays the reference)."""
    n = lo.size
    out_lo, out_hi = np.zeros(n, bool), np.zeros(n, bool)
    if n == 0:
        return out_lo, out_hi
    ref_lo, ref_hi = lo[-1], hi[-1]
    for i in range(n - 2, -1, -1):
        if lo[i] < ref_lo - 1 and hi[i] - lo[i] > ref_hi - ref_lo + 1:
            out_lo[i] = True
        else:
            ref_lo = lo[i]
        if hi[i] > ref_hi + 1 and hi[i] - lo[i] > ref_hi - ref_lo + 1:
            out_hi[i] = True
        else:
            ref_hi = hi[i]
    return out_lo, out_hi


def _face_angle_robust(pts: np.ndarray, e_r: np.ndarray, side: str
                       ) -> tuple[float, float, np.ndarray]:
    """Signed angle (degrees) between the face line through ``pts`` (m, 2), ordered from
    the tip inwards, and the radial line ``e_r`` through the tip (sign: module docstring,
    step 5); the weighted rms distance of the points from the line, d; and the line's
    segment (2, 2) over the points' projections. The line is a Huber-weighted total least
    squares fit (iteratively reweighted; scale 1.4826 times the median absolute distance, at
    least a quarter of a disk diameter; Huber constant 1.345)."""
    w = np.ones(len(pts))
    for _ in range(20):
        m = (w[:, None] * pts).sum(axis=0) / w.sum()
        q = pts - m
        cov = (w[:, None, None] * q[:, :, None] * q[:, None, :]).sum(axis=0)
        u = np.linalg.eigh(cov)[1][:, 1]
        dist = np.abs(q @ np.array([-u[1], u[0]]))
        scale = max(1.4826 * float(np.median(dist)), 0.25)
        w_new = np.minimum(1.0, 1.345 * scale / np.maximum(dist, 1e-12))
        if np.allclose(w_new, w, atol=1e-4):
            break
        w = w_new
    rms = float(np.sqrt((w * dist ** 2).sum() / w.sum()))
    inward = -e_r
    if float(u @ (pts[-1] - pts[0])) < 0:
        u = -u                                   # u now points from the tip inwards
    if float(u @ inward) < 0:
        u = -u
    e_theta = np.array([-e_r[1], e_r[0]])        # towards larger theta
    towards_side = e_theta if side == "ccw" else -e_theta
    angle = float(np.degrees(np.arctan2(u @ towards_side, u @ inward)))
    t = q @ u
    segment = m + np.outer([t.min(), t.max()], u)
    return angle, rms, segment


def _polar_dilate(mask: np.ndarray, r_rows: np.ndarray, dr: float, dth: float,
                  radius: float, pad_below: bool, pad_above: bool) -> np.ndarray:
    """Dilation of a polar-grid mask (rows of height dr at radii r_rows, periodic columns of
    angle dth) by a Euclidean disk of ``radius`` d; rows beyond the grid count as set when
    ``pad_below`` / ``pad_above``. A row offset k takes the disk's chord at k dr, converted
    to columns at the source row's radius (rows sharing a chord width are filtered at once)."""
    n_r, n = mask.shape
    K = int(np.floor(radius / dr + 1e-9))
    padded = np.concatenate([np.full((K, n), pad_below), mask, np.full((K, n), pad_above)])
    r_pad = np.concatenate([np.full(K, r_rows[0]), r_rows, np.full(K, r_rows[-1])])
    out = np.zeros_like(mask)
    for k in range(-K, K + 1):
        half = np.sqrt(max(radius ** 2 - (k * dr) ** 2, 0.0))
        src = padded[K + k:K + k + n_r]
        w = np.minimum(np.floor(half / (np.maximum(r_pad[K + k:K + k + n_r], dr) * dth)),
                       n // 2).astype(np.int64)
        for width in np.unique(w):
            rows = w == width
            out[rows] |= ndimage.maximum_filter1d(src[rows].view(np.uint8), 2 * width + 1,
                                                  axis=1, mode="wrap").astype(bool)
    return out


def _opened(free: np.ndarray, r_rows: np.ndarray, dr: float, dth: float,
            radius: float) -> np.ndarray:
    """The free cells a disk of ``radius`` d fits in: the opening of ``free`` by that disk
    (the grid's inside counts as free, its outside as band)."""
    if radius <= 0:
        return free
    eroded = ~_polar_dilate(~free, r_rows, dr, dth, radius, False, True)
    return _polar_dilate(eroded, r_rows, dr, dth, radius, True, False) & free


def _connected_to_inner(mask: np.ndarray) -> np.ndarray:
    """The part of ``mask`` connected (4-connectivity, periodic) to its innermost row."""
    lab, _ = periodic_label(mask)
    inner = np.unique(lab[0][lab[0] > 0])
    return np.isin(lab, inner) if inner.size else np.zeros_like(mask)


def _in_span(theta: float, span: np.ndarray, pad: float) -> bool:
    """Whether the angle ``theta`` (radians) lies in ``span`` (unwrapped, radians) widened
    by ``pad`` radians on each side."""
    shift = 2.0 * np.pi * np.round((0.5 * (span[0] + span[1]) - theta) / (2.0 * np.pi))
    return bool(span[0] - pad <= theta + shift <= span[1] + pad)


class _Runs:
    """The runs (maximal intervals of set cells) of each row of a periodic mask: ``ids``
    (rows, n) the run of each cell (0 = none, runs 1..m), and per run its ``row``, its
    ``start`` column and ``length`` (a run may wrap past the last column)."""

    def __init__(self, mask: np.ndarray):
        n_r, n = mask.shape
        starts = mask & ~np.roll(mask, 1, axis=1)
        full = mask.all(axis=1)
        starts[full, 0] = True
        idx = np.cumsum(starts, axis=1)
        per_row = idx[:, -1]
        # Cells before a row's first start belong to the run that wraps past its end.
        idx = np.where(mask & (idx == 0), per_row[:, None], idx)
        offset = np.concatenate([[0], np.cumsum(per_row)[:-1]])
        self.ids = np.where(mask, idx + offset[:, None], 0)
        m = int(per_row.sum())
        self.count = m
        self.row = np.repeat(np.arange(n_r), per_row)
        si, sj = np.nonzero(starts)
        self.start = np.zeros(m + 1, np.int64)
        self.start[self.ids[si, sj]] = sj
        self.length = np.bincount(self.ids.ravel(), minlength=m + 1)
        self.length[0] = 0


@dataclass
class _Component:
    """A component of the hole's merge tree (module docstring, step 3); rows are grid
    rows, ``mouth_row`` -1 for a component that never joins a deeper one."""

    id: int
    tip_row: int
    tip_run: int
    mouth_row: int = -1
    merged_into: int | None = None
    cells: int = 0


def _merge_tree(runs: _Runs) -> list[_Component]:
    """Every component of the hole's superlevel sets of r (module docstring, step 3), from
    the runs of its rows, swept from the outermost row inwards with a union-find."""
    m = runs.count
    if m == 0:
        return []
    ids = runs.ids
    a, b = ids[:-1].ravel(), ids[1:].ravel()          # row i and the row above it
    both = (a > 0) & (b > 0)
    codes = np.unique(a[both].astype(np.int64) * (m + 1) + b[both])
    above: dict[int, list[int]] = {}
    for lo, hi in zip((codes // (m + 1)).tolist(), (codes % (m + 1)).tolist()):
        above.setdefault(lo, []).append(hi)
    uf = np.arange(m + 1)

    def find(x: int) -> int:
        while uf[x] != x:
            uf[x] = uf[uf[x]]
            x = int(uf[x])
        return x

    comps: dict[int, _Component] = {}
    for run in range(m, 0, -1):               # runs are numbered row by row, inwards last
        roots = {find(u) for u in above.get(run, [])}
        row = int(runs.row[run - 1])
        if not roots:
            comps[run] = _Component(run, row, run, cells=int(runs.length[run]))
            continue
        keep = max(roots, key=lambda c: (comps[c].tip_row, -c))
        for c in roots - {keep}:
            comps[c].mouth_row = row
            comps[c].merged_into = keep
            uf[c] = keep
        uf[run] = keep
        comps[keep].cells += int(runs.length[run])
    return list(comps.values())


@dataclass
class Track:
    """One crack followed through frames (:func:`track_cracks`): ``frames`` the indices (in
    the list of results) where it was seen, ``cracks`` its Crack there."""

    frames: list[int]
    cracks: list[Crack]

    @property
    def born(self) -> int:
        return self.frames[0]


def track_cracks(results: list[CrackResult], R_T: np.ndarray, persist: int = 3,
                 max_arc: float = DETECTOR_DEFAULTS["track_arc"], gap: int = 1) -> tuple[list[Track], np.ndarray]:
    """Follow the primary cracks forwards through the frames of ``results`` (time order).

    R_T : (F,) trailing edge of those frames, d. A crack of frame k continues the track
    whose last span (within the last ``gap`` + 1 frames) overlaps its own most, spans widened
    by ``max_arc`` d of arc at R_T on each side; each track takes at most one crack a frame
    (a crack that splits continues as its larger part, two that meet continue as the older
    track). A track *exists* once it has been seen in ``persist`` frames with no more than
    ``gap`` frames missed between two sightings, from the first of them on, until it was
    last seen; tracks that never do are dropped (flicker at the depth threshold, and
    cracks first seen in the last ``persist`` - 1 frames).
    Returns (the existing tracks, N(t): int (F,) existing tracks alive at each frame).
    """
    tracks: list[Track] = []
    last_seen: list[int] = []
    for k, res in enumerate(results):
        spans = np.array([c.span for c in res.cracks]).reshape(-1, 2)
        tol = max_arc / max(float(R_T[k]), 1.0) if np.isfinite(R_T[k]) else 0.0
        live = [i for i, s in enumerate(last_seen) if k - s <= gap + 1]
        taken: set[int] = set()
        order = np.argsort([-(s[1] - s[0]) for s in spans]) if len(spans) else []
        for ci in order:
            best, best_ov = None, -np.inf
            for ti in live:
                if ti in taken:
                    continue
                t_span = tracks[ti].cracks[-1].span
                shift = 2 * np.pi * np.round((t_span.mean() - spans[ci].mean()) / (2 * np.pi))
                ov = (min(t_span[1] + tol, spans[ci][1] + shift)
                      - max(t_span[0] - tol, spans[ci][0] + shift))
                if ov >= 0 and (ov > best_ov or (ov == best_ov and ti < best)):
                    best, best_ov = ti, ov
            if best is None:
                tracks.append(Track([k], [res.cracks[ci]]))
                last_seen.append(k)
                taken.add(len(tracks) - 1)
            else:
                tracks[best].frames.append(k)
                tracks[best].cracks.append(res.cracks[ci])
                last_seen[best] = k
                taken.add(best)
    existing = [t for t in tracks if _first_persistent(t.frames, persist, gap) is not None]
    counts = np.zeros(len(results), np.int64)
    for t in existing:
        counts[_first_persistent(t.frames, persist, gap):t.frames[-1] + 1] += 1
    return existing, counts


def _first_persistent(frames: list[int], persist: int, gap: int) -> int | None:
    """The first frame of the first stretch of ``persist`` sightings in which no two
    successive ones lie more than ``gap`` frames apart; None when there is none."""
    start, seen = 0, 1
    for i in range(1, len(frames)):
        if frames[i] - frames[i - 1] > gap + 1:
            start, seen = i, 1
        else:
            seen += 1
        if seen >= persist:
            return frames[start]
    return frames[0] if frames and persist <= 1 else None

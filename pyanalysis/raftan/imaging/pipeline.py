"""Camera frames of a raft (dark particles on a bright background) to packing-fraction maps.

Pipeline (``raftan image``), lengths in d (the particle diameter) unless said otherwise
--------------------------------------------------------------------------------------
1. Frames are read one at a time (imageio; a folder of PNG/TIFF files in name order, a
   multi-page TIFF, or a video file) and turned into grey levels in [0, 1] (integer
   images divided by their type's full scale, colour averaged over channels).
2. Background: with ``background`` (a frame of the dish before the particles went in) each
   frame is divided by it, giving the transmission (1 on the bare dish, whatever the
   illumination gradient); without one the grey levels are used as they are.
3. Threshold and levels: pixels darker than the threshold are particle. The threshold is
   Otsu's (skimage.filters.threshold_otsu) of the first frame, fixed for the whole
   sequence, or given. The background level is 1 with a background frame (the bare dish,
   by definition of the transmission), else the median of the pixels above the threshold
   after a one-pixel erosion; the particle level is given (``particle_level``: 0 for
   opaque particles, 1 - contrast otherwise), else the median of the eroded pixels below
   the threshold (biased upwards when blur is not small against d: give it then).
   Per-pixel packing fraction: ``estimate`` "linear" (default) is (background - T) /
   (background - particle), not clipped, so that the blur (which keeps the mean) and the
   noise average out of annulus means; "binary" is 1 below the threshold and 0 above.
4. Hole and centre: each frame's empty pixels are opened by a disk of radius
   ``HOLE_OPENING`` (1 d; scipy.ndimage, on blocks of pixels at most 0.4 d wide, for speed),
   which removes the interstices of the packing and cuts the narrow channels through a
   loose band. The hole is the empty region touching no image edge with the largest
   inscribed disk (a taxicab distance transform; the voids of a dilute packing can hold
   more area but not a wider disk); the widest hole over all frames gives the centre,
   unless given (pixels): the centre of the circle fitted to its edge pixels by
   skimage.measure.ransac with CircleModel (edge pixels more than 1 d off the circle, the
   cracks opening from the hole, are left out) (:func:`hole_centre`).
5. Time origin, unless given: t0 is the first frame from which, for two frames in a row,
   the region holding the centre is a hole (touching no edge) of at least ``HOLE_MIN_AREA``
   d^2; frames before it are dropped. The hole's opening (the drop's arrival) is found
   between frames by extrapolating area^(2/3) (linear in time for a radius growing as
   t^(3/4), ``HOLE_GROWTH``) against the frames' times over frames t0..t0 + 2 to zero
   (:func:`hole_onset`; it may be before the first frame), and frame k is at
   t = t_start + time_k - onset (onset = time_t0 when t0 is given; 0 on a simulation's
   clock, whose zero is the release, given t0 or not). The frames' times
   come from their sidecar or from a fixed rate (:mod:`raftan.imaging.frametimes`); a frame set
   without either is refused.
6. Per frame, about the centre: phi_theta(r) on annuli [k dr, (k + 1) dr) out to R_obs,
   the distance from the centre to the nearest image edge (or the dish radius when
   smaller), from the exact areas of the pixels in each annulus (:func:`annulus_weights`,
   one sparse product per frame). With ``blur`` (the optics' Gaussian blur, pixels) the
   profile is measured on sub-annuli half a pixel wide and deblurred radially: the annulus
   means of a blurred image are a known matrix times those of the sharp image
   (:func:`blur_matrix`), inverted with a Tikhonov smoothness term (see
   :class:`_Geometry`). The polar map phi(r, theta) is sampled on rows of ``cell`` d and
   columns of ``cell / R_obs`` rad, bilinearly (scipy.ndimage.map_coordinates), stored as
   uint8 (phi * 255); it is not deblurred.

The result file (HDF5) is described in :class:`raftan.io.image.ImageRecord`;
:func:`raftan.io.open_trajectory` opens it, and :class:`raftan.analysis.Analysis` runs on its
stored profiles and polar maps. Every problem with the input raises :class:`raftan.errors.TrajectoryError` (one line).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Iterator

import h5py
import numpy as np
from scipy import ndimage, sparse, special
from tqdm import tqdm

from .. import __version__
from ..errors import TrajectoryError, one_line
from .frametimes import frame_times
from ..io.image import FORMAT_NAME, FORMAT_VERSION
from .levels import class_level_bias, class_levels, pixel_phi
from ..raster import corner_area

__all__ = ["ImageSettings", "FrameSource", "process", "HOLE_MIN_AREA"]

IMAGE_EXTENSIONS = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp")
HOLE_MIN_AREA = 4.0          # d^2: smallest particle-free region counted as the hole
HOLE_OPENING = 1.0           # d: radius of the disk opening the empty pixels
HOLE_GROWTH = 0.75           # the hole's radius grows as t^HOLE_GROWTH (docs/model.md: R_T)
MAX_MAP_COLUMNS = 8192
# Weight of the smoothness term of the deblurring (phi_theta is O(1), M near the identity).
DEBLUR_LAMBDA = 1e-2
_RICE_NORMAL = 30.0
_CALIBRATION = ("pixel_size_m", "dish_diameter_px", "dish_diameter_m")
MAX_SUB_ANNULI = 4096


@dataclass
class ImageSettings:
    """How frames become maps.

    pixel : pixel size, d per pixel (from the pixel size or dish calibration in metres and
        the particle diameter; see :meth:`calibrated`).
    particle_diameter_m : d in metres (the length unit of the results).
    fps : frames per second of a recording at a fixed rate, or None: the times come from
        the frames' sidecar (:mod:`raftan.imaging.frametimes`).
    background : path of the background frame, or None.
    threshold : transmission (or grey level) below which a pixel is particle; None: Otsu.
    centre : (column, row) of the surfactant origin in pixels, or None (found).
    t0 : first frame kept and of t = t_start, or None (found from the hole, step 5).
    t_start : time given to the hole's opening (or to frame t0 when given), in the frames'
        time unit (s, or tau for a render's frames; e.g. to share a simulation's clock).
    dr : radial bin width of phi_theta, d.
    cell : polar-map resolution, d (raised to the pixel size when pixels are larger).
    dish_radius : radius of the dish, d, or None.
    estimate : per-pixel packing fraction, "linear" (grey level) or "binary" (threshold).
    particle_level : transmission of a particle's interior, or None (measured).
    blur : standard deviation of the optics' Gaussian blur, pixels (from a calibration);
        phi_theta is deblurred radially when > 0 (step 6).
    progress : show a progress bar.
    """

    pixel: float
    particle_diameter_m: float
    fps: float | None = None
    background: str | None = None
    threshold: float | None = None
    centre: tuple[float, float] | None = None
    t0: int | None = None
    dr: float = 0.5
    cell: float = 0.25
    dish_radius: float | None = None
    t_start: float = 0.0
    estimate: str = "linear"
    particle_level: float | None = None
    blur: float = 0.0
    progress: bool = False

    @staticmethod
    def calibrated(particle_diameter_m: float, pixel_size_m: float | None = None,
                   dish_diameter_px: float | None = None,
                   dish_diameter_m: float | None = None) -> tuple[float, float | None]:
        """(pixel size in d, dish radius in d or None) from either the pixel size or the dish
        diameter in pixels and in metres."""
        if not particle_diameter_m > 0:
            raise TrajectoryError("{particle_diameter_m} must be positive",
                                  params=["particle_diameter_m"])
        if pixel_size_m is not None:
            if dish_diameter_px is not None or dish_diameter_m is not None:
                raise TrajectoryError("give {pixel_size_m} or {dish_diameter_px} with "
                                      "{dish_diameter_m}, not both", params=_CALIBRATION)
            if not pixel_size_m > 0:
                raise TrajectoryError("{pixel_size_m} must be positive", params=_CALIBRATION)
            return pixel_size_m / particle_diameter_m, None
        if dish_diameter_px is None or dish_diameter_m is None:
            raise TrajectoryError("give {pixel_size_m}, or {dish_diameter_px} and "
                                  "{dish_diameter_m}", params=_CALIBRATION)
        if not (dish_diameter_px > 0 and dish_diameter_m > 0):
            raise TrajectoryError("{dish_diameter_px} and {dish_diameter_m} must be positive",
                                  params=_CALIBRATION)
        pixel = dish_diameter_m / dish_diameter_px / particle_diameter_m
        return pixel, 0.5 * dish_diameter_m / particle_diameter_m


def _grey(img: np.ndarray, where: str) -> np.ndarray:
    """An image as float32 grey levels in [0, 1], shape (rows, columns)."""
    a = np.asarray(img)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = a[:, :, :3].mean(axis=2) if a.dtype.kind == "f" else a[:, :, :3].mean(axis=2) \
            / np.iinfo(a.dtype).max
        return a.astype(np.float32)
    if a.ndim != 2 or a.size == 0:
        raise TrajectoryError(f"{where}: not a 2-D grey or colour image (shape {a.shape})")
    if a.dtype.kind in "ui":
        return a.astype(np.float32) / np.float32(np.iinfo(a.dtype).max)
    if a.dtype.kind == "b":
        return a.astype(np.float32)
    return a.astype(np.float32)


def read_image(path: str) -> np.ndarray:
    """One image file as float32 grey levels (raises TrajectoryError)."""
    import imageio.v3 as iio

    # The plugin named by the extension: left to guess, imageio tries every plugin on an
    # unreadable file, deprecated ones (DICOM) included, and reports only the last.
    plugin = "tifffile" if path.lower().endswith((".tif", ".tiff")) else "pillow"
    try:
        return _grey(iio.imread(path, plugin=plugin), path)
    except TrajectoryError:
        raise
    except Exception as exc:  # imageio raises many types for unreadable files
        raise TrajectoryError(f"{path}: cannot read image ({one_line(exc)})") from None


class FrameSource:
    """The frames of ``path``: a folder of images, a multi-page TIFF or a video file.

    ``count`` is the number of frames (None when a video does not say); iterating yields
    (index, float32 grey image) one frame at a time.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = os.fspath(path)
        if not os.path.exists(self.path):
            raise TrajectoryError(f"{self.path}: no such file or folder")
        self.files: list[str] | None = None
        if os.path.isdir(self.path):
            names = sorted(n for n in os.listdir(self.path)
                           if n.lower().endswith(IMAGE_EXTENSIONS) and not n.startswith("."))
            if not names:
                raise TrajectoryError(f"{self.path}: folder holds no PNG/TIFF/JPEG/BMP frame")
            self.files = [os.path.join(self.path, n) for n in names]
            self.count: int | None = len(self.files)
        elif os.path.getsize(self.path) == 0:
            raise TrajectoryError(f"{self.path}: empty file")
        elif self.path.lower().endswith((".tif", ".tiff")):
            import tifffile

            try:
                with tifffile.TiffFile(self.path) as tf:
                    self.count = len(tf.pages)
            except Exception as exc:
                raise TrajectoryError(f"{self.path}: cannot read TIFF ({one_line(exc)})") \
                    from None
        else:
            import imageio.v3 as iio

            try:
                n = iio.improps(self.path).n_images
            except Exception as exc:
                raise TrajectoryError(f"{self.path}: cannot read frames ({one_line(exc)})") \
                    from None
            self.count = int(n) if n else None
        if self.count == 0:
            raise TrajectoryError(f"{self.path}: no frame")

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        if self.files is not None:
            for k, f in enumerate(self.files):
                yield k, read_image(f)
            return
        if self.path.lower().endswith((".tif", ".tiff")):
            import tifffile

            with tifffile.TiffFile(self.path) as tf:
                for k, page in enumerate(tf.pages):
                    try:
                        a = page.asarray()
                    except Exception as exc:
                        raise TrajectoryError(f"{self.path}: cannot read page {k} "
                                              f"({one_line(exc)})") from None
                    yield k, _grey(a, f"{self.path} page {k}")
            return
        import imageio.v3 as iio

        try:
            for k, a in enumerate(iio.imiter(self.path)):
                yield k, _grey(a, f"{self.path} frame {k}")
        except TrajectoryError:
            raise
        except Exception as exc:
            raise TrajectoryError(f"{self.path}: cannot read frames ({one_line(exc)})") \
                from None


def _checked(frames: Iterator[tuple[int, np.ndarray]], shape: tuple[int, int] | None,
             where: str) -> Iterator[tuple[int, np.ndarray]]:
    for k, img in frames:
        if shape is None:
            shape = img.shape
        elif img.shape != shape:
            raise TrajectoryError(f"{where}: frame {k} is {img.shape[1]} x {img.shape[0]} "
                                  f"pixels, frame 0 is {shape[1]} x {shape[0]}")
        yield k, img


def _coarse(mask: np.ndarray, f: int) -> np.ndarray:
    """``mask`` on blocks of f x f pixels (a block is set when most of it is); the last
    partial rows and columns are dropped."""
    if f == 1:
        return mask
    H, W = (mask.shape[0] // f) * f, (mask.shape[1] // f) * f
    blocks = mask[:H, :W].reshape(H // f, f, W // f, f)
    return blocks.mean(axis=(1, 3), dtype=np.float32) >= 0.5


def _empty(mask: np.ndarray, open_px: float) -> np.ndarray:
    """The particle-free pixels of ``mask`` (True: particle) after an opening by a disk of
    radius ``open_px`` pixels, which removes the interstices of the packing."""
    r = max(1, int(round(open_px)))
    y, x = np.ogrid[-r:r + 1, -r:r + 1]
    return ndimage.binary_opening(~mask, structure=x * x + y * y <= r * r)


def _widest_hole(empty: np.ndarray) -> tuple[np.ndarray | None, float]:
    """The empty region touching no image edge with the largest inscribed disk, and that
    disk's radius (pixels, taxicab distance transform: only compared); (None, 0) when
    there is none. The inscribed radius, not the area, tells the surfactant hole from the
    voids of a dilute packing, which can hold more area in a ragged shape."""
    lab, n = ndimage.label(empty)
    if n == 0:
        return None, 0.0
    depth = ndimage.distance_transform_cdt(empty, metric="taxicab")
    deep = depth > 1
    widest = np.zeros(n + 1)
    np.maximum.at(widest, lab[deep], depth[deep])
    edge = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
    widest[0] = 0.0
    widest[edge] = 0.0
    best = int(np.argmax(widest))
    return ((lab == best), float(widest[best])) if widest[best] > 0 else (None, 0.0)


def _region_at(empty: np.ndarray, point: tuple[float, float]) -> np.ndarray | None:
    """The empty region holding ``point`` ((column, row), pixels) when it touches no image
    edge, else None."""
    j, i = int(point[0]), int(point[1])
    if not (0 <= i < empty.shape[0] and 0 <= j < empty.shape[1]) or not empty[i, j]:
        return None
    lab, _ = ndimage.label(empty)
    region = lab == lab[i, j]
    if region[0].any() or region[-1].any() or region[:, 0].any() or region[:, -1].any():
        return None
    return region


def hole_centre(hole: np.ndarray, tolerance: float) -> tuple[float, float]:
    """(column, row) in pixels of the centre of the circle fitted to the edge of ``hole``
    (skimage.measure.ransac with CircleModel: edge pixels farther than ``tolerance``
    pixels from the circle, the cracks opening from the hole and its rough parts, are left
    out of the least-squares fit)."""
    from skimage.measure import CircleModel, ransac

    rim = hole & ~ndimage.binary_erosion(hole)
    rows, cols = np.nonzero(rim)
    pts = np.column_stack([cols + 0.5, rows + 0.5]).astype(float)
    if len(pts) >= 8:
        model, inliers = ransac(pts, CircleModel, min_samples=3, residual_threshold=tolerance,
                                max_trials=200, rng=0)
        if model is not None and inliers is not None and inliers.sum() >= 0.5 * len(pts):
            return float(model.center[0]), float(model.center[1])
    rows, cols = np.nonzero(hole)
    return float(cols.mean()) + 0.5, float(rows.mean()) + 0.5


def hole_onset(areas: np.ndarray, k0: int, times: np.ndarray) -> float:
    """Time at which the hole opened, from its areas (any unit) in the frames at ``times``:
    the hole's radius grows as t^(3/4) (the trailing edge R_T in docs/model.md), so area^(2/3)
    grows linearly in time; its straight-line fit over the first (up to) three frames from
    ``k0`` on is extrapolated to zero. At most times[k0]; times[k0] when the fit does not
    grow. May be before the first frame."""
    k = np.arange(k0, min(k0 + 3, areas.size))
    lin = np.maximum(areas[k], 0.0) ** (1.0 / (2.0 * HOLE_GROWTH))
    t0 = float(times[k0])
    if k.size < 2 or not np.all(np.isfinite(lin)):
        return t0
    slope, icpt = np.polyfit(times[k], lin, 1)
    if not slope * np.ptp(times[k]) > 1e-9 * float(lin.max()):     # not growing (to rounding)
        return t0
    return float(min(-icpt / slope, t0))


def annulus_weights(shape: tuple[int, int], centre: tuple[float, float], width: float,
                    n: int) -> sparse.csr_matrix:
    """Exact pixel areas in annuli: (n, H*W) sparse, entry (k, p) the area (px^2) of pixel p
    inside the annulus [k width, (k + 1) width) about ``centre`` ((column, row), px; pixel
    (i, j) spans [j, j + 1) x [i, i + 1)). Each pixel is split between the annuli whose
    edges cut it with the corner-area formula of :mod:`raftan.raster` (a pixel of side 1
    meets at most ceil(sqrt(2) / width) + 1 annuli). Built in blocks of rows to bound the
    temporaries."""
    H, W = shape
    cx, cy = centre
    rows, cols, vals = [], [], []
    step = max(1, (1 << 18) // max(W, 1))
    for i0 in range(0, H, step):
        h = min(step, H - i0)
        x0 = np.broadcast_to(np.arange(W, dtype=float) - cx, (h, W)).ravel()
        y0 = np.broadcast_to((np.arange(i0, i0 + h, dtype=float) - cy)[:, None],
                             (h, W)).ravel()
        x1, y1 = x0 + 1.0, y0 + 1.0
        near_x = np.where(x0 > 0, x0, np.where(x1 < 0, -x1, 0.0))
        near_y = np.where(y0 > 0, y0, np.where(y1 < 0, -y1, 0.0))
        k_lo = np.floor(np.hypot(near_x, near_y) / width).astype(np.int64)
        far = np.hypot(np.maximum(np.abs(x0), np.abs(x1)), np.maximum(np.abs(y0), np.abs(y1)))
        k_hi = np.minimum(np.floor(far / width).astype(np.int64), n)
        pix = i0 * W + np.arange(h * W)
        below = np.zeros(h * W)              # area inside the current annulus' inner edge
        for m in range(int((k_hi - k_lo).max()) + 1):
            k = k_lo + m
            live = (k <= k_hi) & (k < n)
            if not live.any():
                break
            cut = live & (k + 1 <= k_hi)     # the outer edge of annulus k cuts the pixel
            inside = np.where(live, 1.0, 0.0)
            if cut.any():
                a = (k[cut] + 1) * width
                inside[cut] = (corner_area(x1[cut], y1[cut], a)
                               - corner_area(x0[cut], y1[cut], a)
                               - corner_area(x1[cut], y0[cut], a)
                               + corner_area(x0[cut], y0[cut], a))
            w = inside - below
            ok = live & (w > 1e-12)
            rows.append(k[ok])
            cols.append(pix[ok])
            vals.append(w[ok].astype(np.float32))
            below = np.where(live, inside, below)
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                     np.concatenate(cols))), shape=(n, H * W))


def blur_matrix(edges: np.ndarray, sigma: float) -> np.ndarray:
    """M (n, n): M[k, j] is the mean over annulus k (edges[k], edges[k+1]) of the image of
    the uniform annulus j blurred by an isotropic Gaussian of standard deviation ``sigma``
    (same unit as ``edges``). The annulus means of a blurred image are M times those of the
    sharp one (exactly, whatever the image's azimuthal structure, when the sharp profile
    is constant within each annulus): a point at distance r lands within radius b with
    probability P(ncx2(2, r^2 / sigma^2) < b^2 / sigma^2) (scipy.special.chndtr), or
    Phi((b - sqrt(r^2 + sigma^2)) / sigma) beyond r = ``_RICE_NORMAL`` sigma (error below
    1e-4; the series of chndtr grows with r)."""
    n = edges.size - 1
    band = min(n, int(np.ceil(6.0 * sigma / float(edges[1] - edges[0]))) + 1)
    g, gw = np.polynomial.legendre.leggauss(8)
    a, b = edges[:-1, None], edges[1:, None]
    r = (0.5 * (a + b) + 0.5 * (b - a) * g[None, :]) / sigma        # (n, 8) nodes, sigma
    w = 0.5 * (b - a) * gw[None, :] * 2.0 * np.pi * r * sigma        # area weights
    j_edge = np.clip(np.arange(n)[:, None] + np.arange(-band, band + 2)[None, :], 0, n)
    e = np.broadcast_to((edges[j_edge] / sigma)[:, :, None], (n, 2 * band + 2, 8))
    rr = np.broadcast_to(r[:, None, :], e.shape)
    near = rr < _RICE_NORMAL
    P = special.ndtr(e - np.sqrt(rr * rr + 1.0))
    P[near] = special.chndtr(e[near] ** 2, 2, rr[near] ** 2)
    part = ((P[:, 1:] - P[:, :-1]) * w[:, None, :]).sum(axis=2)       # (n, 2 band + 1)
    M = np.zeros((n, n))
    k = np.repeat(np.arange(n), 2 * band + 1)
    j = j_edge[:, :-1].ravel()
    keep = j_edge[:, 1:].ravel() > j                                  # drop clipped repeats
    np.add.at(M, (k[keep], j[keep]), part.ravel()[keep])
    return M / (np.pi * (b * b - a * a))


class _Geometry:
    """Pixel-to-annulus weights, the deblurring of phi_theta and polar sampling coordinates
    about a centre.

    phi_theta on bins of ``dr`` is measured on q sub-annuli per bin (half a pixel or half
    the blur wide, whichever is wider, at most ``MAX_SUB_ANNULI`` in all; one per bin
    without blur) from exact pixel areas
    (:func:`annulus_weights`). With a blur of ``blur`` px the sub-annulus means are m = M f
    (:func:`blur_matrix`), and the bins are the area-weighted means of the sub-annuli of
    the Tikhonov solution f = (M^T M + lambda D^T D)^-1 M^T m, D the second difference,
    lambda = ``DEBLUR_LAMBDA`` (one precomputed (K, n) matrix, applied per frame).
    """

    def __init__(self, shape: tuple[int, int], centre: tuple[float, float], pixel: float,
                 dr: float, cell: float, dish_radius: float | None,
                 blur: float = 0.0) -> None:
        self.shape = shape
        H, W = shape
        cx, cy = centre
        edge_px = min(cx, W - cx, cy, H - cy)
        self.R_obs = edge_px * pixel
        if dish_radius:
            self.R_obs = min(self.R_obs, dish_radius)
        self.n_bins = int(np.floor(self.R_obs / dr + 1e-9))
        if self.n_bins < 4:
            raise TrajectoryError(f"centre ({cx:g}, {cy:g}) px leaves less than 4 radial bins "
                                  "inside the image")
        self.r_edges = np.arange(self.n_bins + 1) * dr
        # Sub-annuli half a pixel (or half the blur, when wider) wide, at most
        # MAX_SUB_ANNULI in all (the deblurring solves a dense system of that size).
        q = 1
        if blur > 0:
            q = int(np.ceil(2.0 * dr / (pixel * max(1.0, blur))))
            q = max(1, min(q, MAX_SUB_ANNULI // self.n_bins))
        n_sub = self.n_bins * q
        S = annulus_weights(shape, centre, dr / q / pixel, n_sub)
        area = np.asarray(S.sum(axis=1)).ravel()
        self.weights = (sparse.diags((1.0 / np.maximum(area, 1e-12)).astype(np.float32))
                        @ S).tocsr()
        if blur > 0:
            sub = np.arange(n_sub + 1) * (dr / q)
            M = blur_matrix(sub, blur * pixel)
            D = np.diff(np.eye(n_sub), 2, axis=0)
            ring = np.pi * (sub[1:] ** 2 - sub[:-1] ** 2)
            agg = np.zeros((self.n_bins, n_sub))
            for m in range(q):                       # area-weighted mean of q sub-annuli
                agg[np.arange(self.n_bins), np.arange(self.n_bins) * q + m] = ring[m::q]
            agg /= agg.sum(axis=1, keepdims=True)
            self.deblur = agg @ np.linalg.solve(M.T @ M + DEBLUR_LAMBDA * (D.T @ D), M.T)
        else:
            self.deblur = None
        cell = max(cell, pixel)
        self.cell = cell
        n_r = int(np.floor(self.R_obs / cell))
        self.map_r_edges = np.arange(n_r + 1) * cell
        self.n_theta = int(min(MAX_MAP_COLUMNS, np.ceil(2 * np.pi * self.R_obs / cell)))
        rc = (np.arange(n_r) + 0.5) * cell / pixel
        th = (np.arange(self.n_theta) + 0.5) * 2 * np.pi / self.n_theta
        # theta counterclockwise from +x with y up: rows grow downwards.
        self.map_coords = np.stack([
            (cy - rc[:, None] * np.sin(th)[None, :] - 0.5).ravel(),
            (cx + rc[:, None] * np.cos(th)[None, :] - 0.5).ravel()]).astype(np.float32)
        self.map_shape = (n_r, self.n_theta)

    def profile(self, phi_px: np.ndarray) -> np.ndarray:
        """phi_theta (K,) of a per-pixel packing-fraction image."""
        sub = self.weights @ phi_px.ravel()
        return (self.deblur @ sub) if self.deblur is not None else sub.astype(float)

    def polar(self, phi_px: np.ndarray) -> np.ndarray:
        m = ndimage.map_coordinates(phi_px, self.map_coords, order=1, mode="nearest")
        return np.rint(np.clip(m, 0.0, 1.0) * 255.0).astype(np.uint8).reshape(self.map_shape)


def process(frames: str | os.PathLike, out: str | os.PathLike, s: ImageSettings) -> dict:
    """Run the pipeline of the module docstring on ``frames`` and write ``out`` (HDF5,
    :class:`raftan.io.image.ImageRecord` layout) under a temporary name renamed when complete.
    Returns the file's top-level attributes."""
    src = FrameSource(frames)
    clock = frame_times(src.path, None if src.files is None else
                        [os.path.basename(f) for f in src.files], src.count, s.fps)
    bg = None
    if s.background:
        if not os.path.isfile(s.background):
            raise TrajectoryError(f"{s.background}: no such background file")
        bg = read_image(s.background)
    frames_t = _Transmissions(src, bg, s)
    first = next(iter(frames_t), (0, None))[1]
    if first is None:
        raise TrajectoryError(f"{src.path}: no frame")
    H, W = first.shape
    if s.centre is not None and not (0 <= s.centre[0] <= W and 0 <= s.centre[1] <= H):
        raise TrajectoryError(f"centre ({s.centre[0]:g}, {s.centre[1]:g}) px is outside the "
                              f"{W} x {H} image")
    threshold = _threshold(first, s, src.path)
    dark, bright = class_levels(first, threshold)

    centre, t0 = s.centre, s.t0
    if t0 is not None and src.count is not None and not t0 < src.count:
        raise TrajectoryError(f"{{t0}} {t0} is not a frame (0..{src.count - 1})",
                              params=["t0"])
    # A simulation's clock starts at the release; a camera's at frame t0 when it is given,
    # else at the hole's opening (found below).
    onset = 0.0 if clock.zero_is_release else None if t0 is None else float(clock.at(t0))
    if centre is None or t0 is None:
        centre, t0, onset = _find_hole(frames_t, threshold, clock, centre, t0, onset)
    if bg is not None:
        bright = 1.0          # the bare dish, by definition of the transmission
    bias = 0.0
    if s.particle_level is not None:
        dark = s.particle_level
    elif s.estimate == "linear":
        bias = class_level_bias(s.pixel, s.blur, bg is not None)
    if not bright - dark > 1e-3:
        raise TrajectoryError(f"{src.path}: no contrast between particles ({dark:.3g}) and "
                              f"background ({bright:.3g})")
    levels = {"threshold": threshold, "dark": dark, "bright": bright, "bias": bias}
    return _write_record(os.fspath(out), frames_t, clock, levels, centre, t0, onset)


class _Transmissions:
    """The frames of ``src`` as transmissions (divided by the background ``bg`` when
    given), read afresh at every iteration; ``bar(desc)`` is a progress bar over them."""

    def __init__(self, src: FrameSource, bg: np.ndarray | None, s: ImageSettings) -> None:
        self.src, self.bg, self.s = src, bg, s

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        bg = self.bg
        for k, img in _checked(iter(self.src), None, self.src.path):
            if bg is not None and img.shape != bg.shape:
                raise TrajectoryError(f"{self.s.background}: background is {bg.shape[1]} x "
                                      f"{bg.shape[0]} pixels, the frames {img.shape[1]} x "
                                      f"{img.shape[0]}")
            yield k, (img / np.maximum(bg, 1e-3)) if bg is not None else img

    def bar(self, desc: str) -> tqdm:
        return tqdm(total=self.src.count, desc=desc, unit="frame", file=sys.stderr,
                    leave=False, disable=not self.s.progress)


def _threshold(first: np.ndarray, s: ImageSettings, where: str) -> float:
    """The given threshold, else Otsu's on the first frame."""
    if s.threshold is not None:
        return s.threshold
    from skimage.filters import threshold_otsu

    if float(first.max() - first.min()) < 1e-3:
        raise TrajectoryError(f"{where}: first frame is uniform, no threshold can be "
                              "found (give {threshold})", params=["threshold"])
    return float(threshold_otsu(first))


def _find_hole(frames_t: _Transmissions, threshold: float, clock, centre, t0,
               onset) -> tuple[tuple[float, float], int, float]:
    """(centre px, t0 frame, onset time) where the settings leave the centre or t0 open.

    The hole is looked for on blocks of block x block pixels, the largest that keep a block
    at most 0.4 d wide (the opening only needs the disks resolved). Pass 1 keeps each
    frame's empty mask (bit-packed) and the widest hole seen; the centre is the circle
    fitted to that hole's edge, and t0 the first frame from which the region holding the
    centre is a hole of HOLE_MIN_AREA up to that frame.
    """
    s, where = frames_t.s, frames_t.src.path
    block = max(1, int(0.4 / s.pixel))
    open_px = HOLE_OPENING / s.pixel
    hole_min_px = HOLE_MIN_AREA / s.pixel ** 2
    packed: list[np.ndarray] = []
    widest, widest_k, widest_r = None, -1, 0.0
    with frames_t.bar("holes") as b:
        for k, T in frames_t:
            empty = _empty(_coarse(T < threshold, block), open_px / block)
            shape_c = empty.shape
            packed.append(np.packbits(empty, axis=None))
            h, r = _widest_hole(empty)
            if h is not None and r > widest_r:
                widest, widest_k, widest_r = h, k, r
            b.update()
    if widest is None or widest.sum() * block ** 2 < hole_min_px:
        raise TrajectoryError(f"{where}: no particle-free hole appears in any frame "
                              "(give {centre} and {t0})", params=["centre", "t0"])
    if centre is None:
        centre = tuple(block * c for c in hole_centre(widest, 1.0 / s.pixel / block))
    if t0 is None:
        # Cracks may join the hole to the outside in later frames, so the first frame
        # is looked for forwards: two frames in a row (a lone void at the centre of a
        # dilute packing is not the hole) up to the widest hole's frame.
        areas = np.zeros(widest_k + 1)
        c_block = (centre[0] / block, centre[1] / block)
        for k in range(widest_k + 1):
            empty = np.unpackbits(packed[k], count=shape_c[0] * shape_c[1]).reshape(
                shape_c).astype(bool)
            region = _region_at(empty, c_block)
            areas[k] = 0.0 if region is None else region.sum() * block ** 2
        big = areas >= hole_min_px
        ok = np.nonzero(big & np.append(big[1:], True))[0]
        if not ok.size:
            raise TrajectoryError(f"{where}: no particle-free hole of {HOLE_MIN_AREA:g} "
                                  "d^2 about the centre appears in any frame (give {t0})",
                                  params=["t0"])
        t0 = int(ok[0])
        if onset is None:
            onset = hole_onset(areas, t0, clock.at(np.arange(areas.size)))
    return centre, t0, onset


def _write_record(out: str, frames_t: _Transmissions, clock, levels: dict, centre, t0: int,
                  onset: float) -> dict:
    """Pass 2: measure frames t0 on and write them to ``out`` through a temporary file;
    returns the file's top-level attributes."""
    s, where = frames_t.s, frames_t.src.path
    dark, bright, threshold = levels["dark"], levels["bright"], levels["threshold"]
    geo = None
    tmp = os.path.join(os.path.dirname(os.path.abspath(out)),
                       f".{os.path.basename(out)}.{os.getpid()}.part")
    n_written = 0
    try:
        with h5py.File(tmp, "w") as f, frames_t.bar("maps") as b:
            for k, T in frames_t:
                if geo is None:
                    geo = _Geometry(T.shape, centre, s.pixel, s.dr, s.cell, s.dish_radius,
                                    s.blur)
                    prof, pmap, tim, idx = _create_datasets(f, geo)
                if k >= t0:
                    phi_px = pixel_phi(T, dark, bright) if s.estimate == "linear" \
                        else (T < threshold).astype(np.float32)
                    n = n_written + 1
                    for ds in (prof, pmap, tim, idx):
                        ds.resize(n, axis=0)
                    prof[n_written] = geo.profile(phi_px)
                    pmap[n_written] = geo.polar(phi_px)
                    tim[n_written] = s.t_start + float(clock.at(k)) - onset
                    idx[n_written] = k
                    n_written = n
                b.update()
            if n_written == 0:
                raise TrajectoryError(f"{where}: no frame at or after t0 = frame {t0}")
            attrs = _record_attrs(s, where, clock, levels, geo, centre, t0, onset)
            attrs.update({"frames_read": int(k + 1), "frames_written": n_written})
            attrs.update({"image_width": int(geo.shape[1]), "image_height": int(geo.shape[0])})
            f.attrs.update(attrs)
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return attrs


def _create_datasets(f: h5py.File, geo: _Geometry) -> tuple[h5py.Dataset, ...]:
    """The growing datasets of a result file: (profile/phi, map/phi, time, frame_index)."""
    f.create_dataset("profile/r_edges", data=geo.r_edges)
    prof = f.create_dataset("profile/phi", shape=(0, geo.n_bins), maxshape=(None, geo.n_bins),
                            dtype="f8", chunks=(64, geo.n_bins))
    f.create_dataset("map/r_edges", data=geo.map_r_edges)
    pmap = f.create_dataset("map/phi", shape=(0, *geo.map_shape),
                            maxshape=(None, *geo.map_shape), dtype="u1",
                            chunks=(1, *geo.map_shape), compression="gzip", compression_opts=1)
    tim = f.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8")
    idx = f.create_dataset("frame_index", shape=(0,), maxshape=(None,), dtype="i8")
    return prof, pmap, tim, idx


def _record_attrs(s: ImageSettings, where: str, clock, levels: dict, geo: _Geometry, centre,
                  t0: int, onset: float) -> dict:
    """The top-level attributes of a result file but the frame counts and image size."""
    return {
        "format": FORMAT_NAME, "format_version": FORMAT_VERSION,
        "raftan_version": __version__, "source": os.path.abspath(where),
        "background": os.path.abspath(s.background) if s.background else "",
        "fps": clock.fps or 0.0, "time_unit": clock.unit,
        "seconds_per_time_unit": clock.seconds_per_unit or 0.0,
        "times_from": clock.origin, "pixel_d": s.pixel,
        "particle_diameter_m": s.particle_diameter_m,
        "pixel_m": s.pixel * s.particle_diameter_m,
        "estimate": s.estimate, "blur_px": s.blur, "level_particle": levels["dark"],
        "level_background": levels["bright"], "level_method": "given" if s.particle_level
        is not None else "class medians", "phi_bias_expected": levels["bias"],
        "threshold": levels["threshold"], "threshold_method": "given" if s.threshold is not None
        else "otsu", "centre_px": np.array(centre, dtype=float), "t0_frame": int(t0),
        "onset_time": onset,
        "t_start": s.t_start,
        "R_obs_d": geo.R_obs, "dish_radius_d": s.dish_radius or 0.0,
        "dr_d": s.dr, "map_cell_d": geo.cell, "map_n_theta": geo.n_theta,
    }

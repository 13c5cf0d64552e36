"""Disks rasterised to pixels (exact covered area per pixel) and camera-like images.

Lengths in d unless said otherwise; image arrays are (rows, columns) with row 0 at the top
(the image convention; y grows upwards in the plane, downwards in the rows).

Coverage
--------
:func:`coverage` gives, for every pixel, the fraction of its area covered by disks, exactly
(no supersampling). For a disk of radius a centred at the origin, the area of its part in
the rectangle [0, x] x [0, y] (x, y >= 0, clipped to a) is

    g(x, y) = x y                                  if x^2 + y^2 <= a^2,
    g(x, y) = x_c y + P(x) - P(x_c)                otherwise, x_c = sqrt(a^2 - y^2),

with P(t) = (t sqrt(a^2 - t^2) + a^2 asin(t / a)) / 2 the primitive of sqrt(a^2 - t^2).
Extended as an odd function of x and of y, g turns the area of the disk inside any pixel
[x0, x1] x [y0, y1] into the four-corner difference g(x1, y1) - g(x0, y1) - g(x1, y0) +
g(x0, y0) (the half-plane terms of the full corner function cancel in that difference). Each
disk evaluates g on the corners of its own (s + 1) x (s + 1) stencil, vectorised over disks in
chunks, and the pixel areas are accumulated with one ``np.bincount`` per chunk. Disks that
overlap count their shared area twice; the sum is clipped to 1 (raftbox's overlaps stay
below 0.004 d, so the error is negligible).

Camera
------
:func:`camera` turns coverage into the grey image of a transmitted-light camera: a bright
background, particles darker by ``contrast`` (I = background * L(x, y) * (1 - contrast *
coverage)), a Gaussian blur of the optics (scipy.ndimage, sigma in pixels), a smooth linear
illumination gradient L, and Gaussian sensor noise with a seed. :func:`quantize` turns the
[0, 1] image into 8- or 16-bit integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["View", "coverage", "coverage_mean", "camera", "quantize", "Camera", "corner_area"]

# Corner evaluations per chunk: bounds the temporaries to a few hundred MB at any resolution.
_CHUNK_CORNERS = 1 << 22


@dataclass(frozen=True)
class View:
    """A pixel grid over the plane.

    Pixel (row i, column j) covers x in [x0 + j p, x0 + (j + 1) p) and
    y in [y_top - (i + 1) p, y_top - i p), with p = ``pixel`` (d per pixel) and
    y_top = y0 + height p.

    Attributes
    ----------
    x0, y0 : lower-left corner of the grid, d
    pixel : pixel size, d per pixel
    width, height : columns and rows
    """

    x0: float
    y0: float
    pixel: float
    width: int
    height: int

    @classmethod
    def fit(cls, xmin: float, ymin: float, xmax: float, ymax: float, *,
            size: int | None = None, pixel: float | None = None, even: bool = False) -> "View":
        """The grid over [xmin, xmax] x [ymin, ymax] (d) with either ``size`` pixels along the
        longer side or pixels of ``pixel`` d (exactly one of them). The grid starts at
        (xmin, ymin) and may end up to one pixel beyond (xmax, ymax). ``even`` rounds
        width and height up to even numbers (as H.264 video needs)."""
        if (size is None) == (pixel is None):
            raise ValueError("give exactly one of size and pixel")
        wx, wy = float(xmax - xmin), float(ymax - ymin)
        if not (wx > 0 and wy > 0):
            raise ValueError(f"empty view ({xmin}, {ymin}) .. ({xmax}, {ymax})")
        if pixel is None:
            if size < 1:
                raise ValueError(f"size must be at least 1 pixel (got {size})")
            pixel = max(wx, wy) / size
        if not pixel > 0:
            raise ValueError(f"pixel size must be positive (got {pixel})")
        # The small tolerance keeps an exact fit (size pixels) from growing by one.
        width = max(1, math.ceil(wx / pixel - 1e-9))
        height = max(1, math.ceil(wy / pixel - 1e-9))
        if even:
            width += width % 2
            height += height % 2
        return cls(float(xmin), float(ymin), float(pixel), int(width), int(height))

    @classmethod
    def disk(cls, radius: float, *, size: int | None = None, pixel: float | None = None,
             even: bool = False) -> "View":
        """The square grid around the disk of ``radius`` (d) centred at the origin."""
        return cls.fit(-radius, -radius, radius, radius, size=size, pixel=pixel, even=even)

    @property
    def y_top(self) -> float:
        return self.y0 + self.height * self.pixel

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) in d, as matplotlib's ``imshow(extent=...)`` takes."""
        return (self.x0, self.x0 + self.width * self.pixel, self.y0, self.y_top)

    def to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Plane points (n, 2) in d -> (column, row) coordinates (n, 2) in pixels, continuous
        (pixel (i, j) spans [j, j + 1) x [i, i + 1))."""
        xy = np.asarray(xy, dtype=float)
        return np.column_stack([(xy[:, 0] - self.x0) / self.pixel,
                                (self.y_top - xy[:, 1]) / self.pixel])


def corner_area(x: np.ndarray, y: np.ndarray, a: np.ndarray) -> np.ndarray:
    """g(x, y): signed area of the disk of radius ``a`` at the origin inside [0, x] x [0, y]
    (see the module docstring); arrays broadcast together."""
    ax = np.minimum(np.abs(x), a)
    ay = np.minimum(np.abs(y), a)
    a2 = a * a
    xc = np.sqrt(np.maximum(a2 - ay * ay, 0.0))

    def prim(t):
        return 0.5 * (t * np.sqrt(np.maximum(a2 - t * t, 0.0))
                      + a2 * np.arcsin(np.minimum(t / a, 1.0)))

    inside = ax * ax + ay * ay <= a2
    area = np.where(inside, ax * ay, xc * ay + prim(ax) - prim(xc))
    return np.sign(x) * np.sign(y) * area


def coverage(positions: np.ndarray, diameters: np.ndarray | float, view: View) -> np.ndarray:
    """Fraction of each pixel covered by disks: float32 (view.height, view.width) in [0, 1].

    positions : (N, 2) centres, d; diameters : (N,) or a scalar, d. Exact areas (see the
    module docstring); disks partly outside the view contribute their inside part.
    """
    cover, _ = _cover(positions, diameters, view, None)
    np.minimum(cover, 1.0, out=cover)
    return cover.astype(np.float32)


def coverage_mean(positions: np.ndarray, diameters: np.ndarray | float, view: View,
                  values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`coverage` (float32, in [0, 1]) and each pixel's area-weighted mean of the
    ``values`` (N,) of the disks that cover it (float64; NaN where no disk does, and where
    a covering disk's value is NaN)."""
    cover, weighted = _cover(positions, diameters, view, np.asarray(values, dtype=np.float64))
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(cover > 0, weighted / cover, np.nan)
    np.minimum(cover, 1.0, out=cover)
    return cover.astype(np.float32), mean


def _cover(positions: np.ndarray, diameters: np.ndarray | float, view: View,
           values: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    """Each pixel's covered area (float64 (H, W), not clipped: overlaps add) and, with
    ``values``, the covered area weighted by the covering disk's value."""
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    rad = np.broadcast_to(0.5 * np.asarray(diameters, dtype=np.float64), (len(pos),))
    W, H, p = view.width, view.height, view.pixel
    # Continuous pixel coordinates of the centres: u along columns, v along rows.
    u = (pos[:, 0] - view.x0) / p
    v = (view.y_top - pos[:, 1]) / p
    ra = rad / p
    sel = (u + ra > 0) & (u - ra < W) & (v + ra > 0) & (v - ra < H) & (ra > 0)
    u, v, ra = u[sel], v[sel], ra[sel]
    val = values[sel] if values is not None else None
    out = np.zeros(H * W, dtype=np.float64)
    wout = np.zeros(H * W, dtype=np.float64) if values is not None else None
    if u.size == 0:
        return out.reshape(H, W), None if wout is None else wout.reshape(H, W)
    s = int(math.ceil(2.0 * ra.max())) + 1              # pixels a stencil spans
    offs = np.arange(s + 1, dtype=np.float64)
    chunk = max(256, _CHUNK_CORNERS // (s + 1) ** 2)
    j0_all = np.floor(u - ra).astype(np.int64)
    i0_all = np.floor(v - ra).astype(np.int64)
    for start in range(0, u.size, chunk):
        sl = slice(start, start + chunk)
        j0, i0, a = j0_all[sl], i0_all[sl], ra[sl, None, None]
        cx = (j0[:, None] + offs[None, :] - u[sl, None])[:, None, :]    # (P, 1, s+1)
        cy = (i0[:, None] + offs[None, :] - v[sl, None])[:, :, None]    # (P, s+1, 1)
        g = corner_area(cx, cy, a)                                      # (P, s+1, s+1)
        area = g[:, 1:, 1:] - g[:, :-1, 1:] - g[:, 1:, :-1] + g[:, :-1, :-1]
        ii = i0[:, None, None] + np.arange(s)[None, :, None]
        jj = j0[:, None, None] + np.arange(s)[None, None, :]
        ok = (ii >= 0) & (ii < H) & (jj >= 0) & (jj < W) & (area > 0)
        flat = (ii * W + jj)[ok]
        out += np.bincount(flat, weights=area[ok], minlength=H * W)
        if wout is not None:
            wv = np.broadcast_to(val[sl, None, None], area.shape)[ok]
            wout += np.bincount(flat, weights=area[ok] * wv, minlength=H * W)
    return out.reshape(H, W), None if wout is None else wout.reshape(H, W)


def camera(cover: np.ndarray, *, contrast: float = 1.0, background: float = 1.0,
           blur: float = 0.0, noise: float = 0.0, gradient: float = 0.0,
           gradient_angle: float = 0.0, seed: int | np.random.SeedSequence | None = None
           ) -> np.ndarray:
    """A transmitted-light camera image of a coverage map: float32 like ``cover``, in [0, 1].

    cover : (H, W) covered fraction per pixel (:func:`coverage`).
    contrast : fraction of the light a particle blocks (1: black particles).
    background : grey level of the uncovered, evenly lit background (1: full scale).
    blur : standard deviation of the Gaussian blur of the optics, pixels (0: none).
    noise : standard deviation of the additive Gaussian sensor noise, in full-scale units.
    gradient : illumination varies linearly across the image by this fraction of its mean,
        from 1 - gradient/2 to 1 + gradient/2 along ``gradient_angle``.
    gradient_angle : direction of increasing illumination, degrees counterclockwise from +x.
    seed : seed of the noise (anything ``np.random.default_rng`` takes); the same seed gives
        the same image.

    Order: transmission 1 - contrast * cover, times the illumination, blurred (optics act on
    the light reaching the sensor), plus noise, clipped to [0, 1].
    """
    cover = np.asarray(cover, dtype=np.float32)
    if cover.ndim != 2:
        raise ValueError(f"coverage must be 2-D (got shape {cover.shape})")
    img = 1.0 - np.float32(contrast) * cover
    if gradient:
        H, W = cover.shape
        th = math.radians(gradient_angle)
        # Unit ramp across the image along the gradient direction, in [-1/2, 1/2].
        x = (np.arange(W, dtype=np.float32) + 0.5) / W - 0.5
        y = 0.5 - (np.arange(H, dtype=np.float32) + 0.5) / H
        ramp = math.cos(th) * x[None, :] + math.sin(th) * y[:, None]
        span = abs(math.cos(th)) * (W - 1) / W + abs(math.sin(th)) * (H - 1) / H
        img = img * (1.0 + np.float32(gradient) * ramp / np.float32(max(span, 1e-12)))
    img = img * np.float32(background)
    if blur > 0:
        img = ndimage.gaussian_filter(img, sigma=float(blur), mode="nearest")
    if noise > 0:
        rng = np.random.default_rng(seed)
        img = img + rng.normal(0.0, noise, img.shape).astype(np.float32)
    return np.clip(img, 0.0, 1.0).astype(np.float32, copy=False)


def quantize(image: np.ndarray, bits: int = 8) -> np.ndarray:
    """[0, 1] image -> uint8 (bits 8) or uint16 (bits 16), rounded to the nearest level."""
    if bits not in (8, 16):
        raise ValueError(f"bits must be 8 or 16 (got {bits})")
    top = (1 << bits) - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    return np.rint(np.clip(image, 0.0, 1.0) * top).astype(dtype)


@dataclass(frozen=True)
class Camera:
    """The :func:`camera` settings as one object; :meth:`image` applies them to a frame.

    The noise of frame k is seeded with (``seed``, k), so every frame has its own noise
    and a seed reproduces the whole sequence.
    """

    contrast: float = 1.0
    background: float = 1.0
    blur: float = 0.0
    noise: float = 0.0
    gradient: float = 0.0
    gradient_angle: float = 0.0
    seed: int = 0

    def image(self, cover: np.ndarray, frame: int = 0) -> np.ndarray:
        """Camera image (float32 in [0, 1]) of coverage ``cover`` for frame ``frame``."""
        return camera(cover, contrast=self.contrast, background=self.background,
                      blur=self.blur, noise=self.noise, gradient=self.gradient,
                      gradient_angle=self.gradient_angle,
                      seed=np.random.SeedSequence([self.seed, frame]))

"""Trajectory frames as images: one PNG, an MP4 or GIF movie, a folder of PNG frames or a
multi-page TIFF.

Each frame is rasterised exactly (:func:`raftan.raster.coverage`) on a fixed
:class:`~raftan.raster.View` and turned into grey levels by a
:class:`~raftan.raster.Camera` (by default ideal: white background, black particles). With
the overlay on, the frame becomes RGB with the surfactant front R_s drawn as a circle and the
time and R_s written in the top-left corner; without it, it stays a greyscale image as a
camera would record it (8 or 16 bits). The output kind follows the output path:

========================  ===========  ===============================================
output                    overlay      writer
========================  ===========  ===============================================
``*.mp4``                 on           ffmpeg (H.264, yuv420p), frames piped raw
``*.gif``                 on           Pillow (fixed 256-colour palette, loops)
``*.png``                 on           Pillow, one frame (``frame`` must be given)
``*.tif``, ``*.tiff``     off          tifffile, one page per frame
a folder                  off          Pillow, ``frame_KKKKK.png`` (K the frame index)
========================  ===========  ===============================================

Folders and TIFF files get a JSON sidecar (``frames.json`` in the folder, ``NAME.tif.json``
beside the TIFF) with the view (origin, pixel size in d, shape), the camera settings and
each frame's index, time (tau) and front radius (d): what is needed to turn pixels back
into lengths. Single files are written under a temporary name and renamed when complete,
so a failed render leaves an existing file as it was.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import sys
import time as _time
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from tqdm import tqdm

from .errors import RaftanError
from .io import Trajectory
from .jsonfile import write_json
from .raster import Camera, View, coverage, coverage_mean, quantize
from .scales import length_scale, time_scale
from .stress import disk_pressure

__all__ = ["RenderError", "RenderSettings", "FrameRenderer", "output_kind", "output_files",
           "frame_file", "render", "default_bounds", "FFMPEG_PACKAGE", "COLOURS"]

FFMPEG_PACKAGE = "ffmpeg"
DEFAULT_SIZE = 1080
DEFAULT_GIF_SIZE = 640
KINDS = ("mp4", "gif", "png", "tiff", "folder")
COLOURS = ("grey", "pressure")
# Okabe-Ito blue, distinguishable by colour-blind readers.
FRONT_RGB = (0, 114, 178)


class RenderError(RaftanError):
    """Rendering cannot be done as asked; the message is one line."""


def output_kind(path: str) -> str:
    """The output kind of ``path``: "mp4", "gif", "png", "tiff", or "folder" (an existing
    directory, a path ending in a separator, or a name without an extension)."""
    if os.path.isdir(path) or path.endswith(os.sep) or path.endswith("/"):
        return "folder"
    ext = os.path.splitext(path)[1].lower()
    kinds = {".mp4": "mp4", ".gif": "gif", ".png": "png", ".tif": "tiff", ".tiff": "tiff"}
    if ext in kinds:
        return kinds[ext]
    if ext == "":
        return "folder"
    raise RenderError(f"{path}: unknown output kind {ext!r} (expected .mp4, .gif, .png, "
                      ".tif, .tiff or a folder)")


@dataclass
class RenderSettings:
    """How frames become images.

    size : pixels along the longer side of the view (default 1080; 640 for GIF), ignored
        when ``pixel`` is given.
    pixel : pixel size, d per pixel.
    bounds : (xmin, ymin, xmax, ymax) of the view, d (default: the domain's square,
        :func:`default_bounds`).
    camera : grey levels (:class:`raftan.raster.Camera`).
    bits : 8 or 16 bits per grey pixel (16 only without overlay, for PNG and TIFF).
    overlay : draw R_s and the caption (default: on for mp4, gif, png; off otherwise).
    fps : frames per second of a movie.
    colour : "grey" (the camera's grey levels) or "pressure": each disk coloured by its own
        pressure p_i = tr W_i / (2 A_i), k/d (:func:`raftan.stress.disk_pressure`: its contact
        and attraction virials over its Voronoi cell; compression red, tension blue, on a
        white background), for files written with ``run.stress`` and RGB outputs (mp4, gif,
        png).
    pressure_range : the colour scale runs from -pressure_range to +pressure_range, k/d
        (default: the 98th percentile of |p_i| at the run's last frame, the same for every
        frame).
    """

    size: int | None = None
    pixel: float | None = None
    bounds: tuple[float, float, float, float] | None = None
    camera: Camera = field(default_factory=Camera)
    bits: int = 8
    overlay: bool | None = None
    fps: float = 20.0
    colour: str = "grey"
    pressure_range: float | None = None


def default_bounds(traj: Trajectory) -> tuple[float, float, float, float]:
    """The square [-R, R]^2 about the centre, R = R_sys (or, when the file does not give it,
    the extent of the first frame's disks)."""
    R = traj.system_radius
    if not R:
        pos = traj.positions(0)
        R = float(np.max(np.hypot(pos[:, 0], pos[:, 1]) + traj.diameter / 2)) if len(pos) else 1.0
    return (-R, -R, R, R)


class FrameRenderer:
    """Images of the frames of ``traj`` for one output ``kind`` (see :func:`output_kind`)."""

    def __init__(self, traj: Trajectory, settings: RenderSettings, kind: str = "png"):
        if kind not in KINDS:
            raise RenderError(f"unknown output kind {kind!r}")
        s = settings
        self.traj, self.settings, self.kind = traj, s, kind
        self.overlay = s.overlay if s.overlay is not None else kind in ("mp4", "gif", "png")
        if s.bits not in (8, 16):
            raise RenderError(f"{{bits}} must be 8 or 16 (got {s.bits})", params=["bits"])
        if s.bits == 16 and (self.overlay or kind in ("mp4", "gif")):
            raise RenderError("16-bit images need greyscale output without overlay "
                              "(.png, .tif or a folder, with --no-overlay)")
        if s.colour not in COLOURS:
            raise RenderError(f"unknown {{colour}} {s.colour!r} (expected one of "
                              f"{', '.join(COLOURS)})", params=["colour"])
        if s.colour == "pressure" and (kind not in ("mp4", "gif", "png") or s.bits == 16):
            raise RenderError("{colour} pressure makes RGB images: render to .mp4, .gif or "
                              ".png, 8 bits", params=["colour"])
        if s.colour == "pressure" and not traj.has_stress:
            raise RenderError(f"{traj.path}: no stress in this file for {{colour}} pressure "
                              "(run raftbox with run.stress = true)", params=["colour"])
        bounds = s.bounds or default_bounds(traj)
        size = None if s.pixel else (s.size or (DEFAULT_GIF_SIZE if kind == "gif" else
                                                DEFAULT_SIZE))
        try:
            self.view = View.fit(*bounds, size=size, pixel=s.pixel, even=kind == "mp4")
        except ValueError as exc:
            raise RenderError(f"bad view: {exc}") from None
        if self.view.width * self.view.height > 100_000_000:
            raise RenderError(f"image of {self.view.width} x {self.view.height} pixels is too "
                              "large (at most 1e8 pixels): raise {pixel} or lower {size}",
                              params=["pixel", "size"])
        self.pressure_range = self._pressure_range() if s.colour == "pressure" else None
        front = traj.observables.get("front_radius")
        self.front = front
        self.tscale = time_scale(traj.units, float(traj.time[-1]) if traj.n_frames else 1.0)
        self.lscale = length_scale(traj.units, max(abs(b) for b in bounds))
        self._font = None

    # ------------------------------------------------------------------ pixels
    def grey(self, k: int) -> np.ndarray:
        """Camera grey levels of frame ``k``: float32 (height, width) in [0, 1]."""
        cov = coverage(self.traj.positions(k), self.traj.diameter, self.view)
        return self.settings.camera.image(cov, k)

    def pressure(self, k: int) -> np.ndarray:
        """Each disk's pressure at frame ``k``, k/d (N,): NaN where its cell is unbounded."""
        W = self.traj.virial(k, "contact") + self.traj.virial(k, "attraction")
        return disk_pressure(self.traj.positions(k), self.traj.diameter, W,
                             self.traj.system_radius)

    def _pressure_range(self) -> float:
        given = self.settings.pressure_range
        if given is not None:
            if not given > 0:
                raise RenderError(f"{{pressure_range}} must be positive (got {given})",
                                  params=["pressure_range"])
            return float(given)
        p = np.abs(self.pressure(self.traj.n_frames - 1))
        p = p[np.isfinite(p)]
        return float(np.percentile(p, 98)) if p.size and np.percentile(p, 98) > 0 else 1.0

    def pressure_rgb(self, k: int) -> np.ndarray:
        """Frame ``k`` with each disk coloured by its pressure: uint8 (height, width, 3); a
        pixel is white where bare, the covering disks' area-weighted pressure on the
        diverging scale (coolwarm: grey at 0) of +-pressure_range where covered, grey where that is undefined."""
        from matplotlib import colormaps

        cov, p = coverage_mean(self.traj.positions(k), self.traj.diameter, self.view,
                               self.pressure(k))
        x = 0.5 + 0.5 * np.clip(p / self.pressure_range, -1.0, 1.0)
        rgb = colormaps["coolwarm"](np.nan_to_num(x, nan=0.5))[:, :, :3]
        rgb[~np.isfinite(p)] = 0.5
        out = 1.0 - cov[:, :, None] * (1.0 - rgb)
        return np.round(255.0 * out).astype(np.uint8)

    def image(self, k: int) -> Image.Image:
        """Frame ``k`` as a Pillow image: RGB with overlay or coloured by pressure, else
        greyscale ("L" or "I;16")."""
        if self.pressure_range is not None:
            im = Image.fromarray(self.pressure_rgb(k), "RGB")
        else:
            g = quantize(self.grey(k), self.settings.bits)
            if not self.overlay:
                return Image.fromarray(g)
            im = Image.fromarray(np.repeat(g[:, :, None], 3, axis=2), "RGB")
        if self.overlay:
            self._draw_overlay(im, k)
        return im

    def _draw_overlay(self, im: Image.Image, k: int) -> None:
        v = self.view
        draw = ImageDraw.Draw(im)
        lw = max(1, round(max(v.width, v.height) / 500))
        R = float(self.front[k]) if self.front is not None else None
        if R is not None and R > 0:
            (c0, r0), (c1, r1) = v.to_pixel(np.array([[-R, R], [R, -R]]))
            draw.ellipse([c0, r0, c1, r1], outline=FRONT_RGB, width=lw)
        if self._font is None:
            self._font = ImageFont.load_default(size=max(10, round(v.height / 30)))
        t = self.traj.time[k]
        lines = [f"t = {self.tscale(t):.4g} {self.tscale.ascii}"]
        if R is not None:
            lines.append(f"R_s = {self.lscale(R):.4g} {self.lscale.ascii}")
        if self.pressure_range is not None:
            lines.append(f"p: red +{self.pressure_range:.3g}, blue -{self.pressure_range:.3g}"
                         " k/d")
        text = "\n".join(lines)
        pad = max(2, round(v.height / 100))
        box = draw.multiline_textbbox((2 * pad, 2 * pad), text, font=self._font)
        draw.rectangle([box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad],
                       fill=(255, 255, 255))
        draw.multiline_text((2 * pad, 2 * pad), text, font=self._font, fill=(0, 0, 0))
        self._draw_scale_bar(draw, pad)

    def scale_bar(self) -> tuple[float, str, int]:
        """The overlay's scale bar: its length in d, its label ("20 d", "2 mm") and its
        length in pixels. The length is 1, 2 or 5 times a power of ten in the image's
        length unit, the largest such at most a fifth of the view's width."""
        v, ls = self.view, self.lscale
        width = ls(v.width * v.pixel)              # the view's width in the display unit
        target = width / 5.0
        power = 10.0 ** math.floor(math.log10(target))
        shown = max(m * power for m in (1.0, 2.0, 5.0) if m * power <= target)
        length_d = shown / ls.factor
        return length_d, f"{shown:g} {ls.ascii}", max(1, round(length_d / v.pixel))

    def _draw_scale_bar(self, draw: ImageDraw.ImageDraw, pad: int) -> None:
        """A black bar with its length above it, on white, in the bottom-left corner."""
        v = self.view
        _, label, n = self.scale_bar()
        thick = max(2, round(v.height / 150))
        x0, y1 = 2 * pad, v.height - 2 * pad
        box = draw.textbbox((x0, 0), label, font=self._font)
        text_h = box[3] - box[1]
        y0 = y1 - thick
        draw.rectangle([x0 - pad, y0 - text_h - 3 * pad, x0 + max(n, box[2] - box[0]) + pad,
                        y1 + pad], fill=(255, 255, 255))
        draw.rectangle([x0, y0, x0 + n - 1, y1 - 1], fill=(0, 0, 0))
        draw.text((x0, y0 - text_h - 2 * pad - box[1]), label, font=self._font, fill=(0, 0, 0))

    def describe(self) -> dict:
        """The view and camera, for the JSON sidecar."""
        v = self.view
        return {"view": {"x0_d": v.x0, "y0_d": v.y0, "pixel_d": v.pixel, "width": v.width,
                         "height": v.height,
                         "note": "row 0 is the top (y = y0 + height * pixel); column 0 "
                                 "starts at x0"},
                "camera": dataclasses.asdict(self.settings.camera),
                "bits": self.settings.bits, "overlay": self.overlay,
                "scale_bar": ({"length_d": self.scale_bar()[0], "label": self.scale_bar()[1],
                               "pixels": self.scale_bar()[2]} if self.overlay else None),
                "units": self.traj.units.as_dict()}


# ---------------------------------------------------------------------- writers
def _temp_beside(path: str) -> str:
    d, base = os.path.split(os.path.abspath(path))
    return os.path.join(d, f".{base}.{os.getpid()}.part")


class _SingleFile:
    """Writes to a temporary name; :meth:`close` renames it to the target."""

    def __init__(self, path: str):
        self.path = path
        self.tmp = _temp_beside(path)

    def finish(self) -> None:
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        if os.path.exists(self.tmp):
            os.remove(self.tmp)


class _PngWriter(_SingleFile):
    def add(self, im: Image.Image, k: int) -> None:
        im.save(self.tmp, format="PNG")

    def close(self) -> None:
        self.finish()


class _GifWriter(_SingleFile):
    """Pillow writes an animated GIF in one call, so the frames (palette images, one byte
    per pixel) are held until :meth:`close`."""

    def __init__(self, path: str, fps: float):
        super().__init__(path)
        self.frames: list[Image.Image] = []
        self.duration = max(20, round(1000.0 / fps))      # ms; browsers floor at 20
        # Fixed palette: 250 greys and the overlay's blue, so frames share one colour table.
        pal = [c for i in range(250) for c in (round(i * 255 / 249),) * 3] + list(FRONT_RGB)
        self.palette = Image.new("P", (1, 1))
        self.palette.putpalette(pal + [0] * (768 - len(pal)))

    def add(self, im: Image.Image, k: int) -> None:
        self.frames.append(im.convert("RGB").quantize(palette=self.palette,
                                                      dither=Image.Dither.NONE))

    def close(self) -> None:
        first, *rest = self.frames
        first.save(self.tmp, format="GIF", save_all=True, append_images=rest,
                   duration=self.duration, loop=0)
        self.finish()


class _FFmpegWriter(_SingleFile):
    def __init__(self, path: str, width: int, height: int, fps: float):
        super().__init__(path)
        exe = shutil.which("ffmpeg")
        if exe is None:
            raise RenderError(f"{path}: writing .mp4 needs ffmpeg, which is not installed "
                              f"(Debian package '{FFMPEG_PACKAGE}': apt-get install "
                              f"{FFMPEG_PACKAGE}); a .gif needs no ffmpeg")
        cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
               "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-",
               "-c:v", "libx264", "-preset", "fast", "-crf", "20", "-pix_fmt", "yuv420p",
               "-movflags", "+faststart", "-f", "mp4", self.tmp]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE)

    def add(self, im: Image.Image, k: int) -> None:
        try:
            self.proc.stdin.write(im.convert("RGB").tobytes())
        except BrokenPipeError:
            self._fail()

    def _fail(self) -> None:
        err = self.proc.stderr.read().decode(errors="replace").strip().splitlines()
        self.proc.wait()
        raise RenderError(f"{self.path}: ffmpeg failed ({err[-1] if err else 'no message'})")

    def close(self) -> None:
        try:
            self.proc.stdin.close()
        except BrokenPipeError:
            pass
        if self.proc.wait() != 0:
            self._fail()
        self.proc.stderr.close()
        self.finish()

    def abort(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        super().abort()


class _TiffWriter(_SingleFile):
    def __init__(self, path: str):
        super().__init__(path)
        import tifffile

        self.tw = tifffile.TiffWriter(self.tmp)

    def add(self, im: Image.Image, k: int) -> None:
        arr = np.asarray(im)
        self.tw.write(arr, contiguous=True,
                      photometric="rgb" if arr.ndim == 3 else "minisblack")

    def close(self) -> None:
        self.tw.close()
        self.finish()

    def abort(self) -> None:
        self.tw.close()
        super().abort()


class _FolderWriter:
    def __init__(self, path: str):
        self.path = path

    def add(self, im: Image.Image, k: int) -> None:
        im.save(os.path.join(self.path, frame_file(k)), format="PNG")

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def frame_file(k: int) -> str:
    """The name of frame ``k``'s image in a folder output."""
    return f"frame_{k:05d}.png"


def output_files(path: str, kind: str, idx: list[int]) -> list[str]:
    """Every file rendering frames ``idx`` to ``path`` (of ``kind``) writes."""
    if kind == "folder":
        return [os.path.join(path, frame_file(k)) for k in idx] + [os.path.join(path,
                                                                                "frames.json")]
    return [path, path + ".json"] if kind == "tiff" else [path]


def _check_output(path: str, kind: str, idx: list[int]) -> None:
    """Refuse, before any work, an output that cannot be written."""
    target = path.rstrip("/" + os.sep) if kind == "folder" else path
    parent = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(parent):
        raise RenderError(f"{path}: cannot write (folder {parent} does not exist)")
    if not os.access(parent, os.W_OK):
        raise RenderError(f"{path}: cannot write (folder {parent} is not writable)")
    if kind == "folder":
        if os.path.exists(target) and not os.path.isdir(target):
            raise RenderError(f"{path}: exists and is not a folder")
        if os.path.isdir(target):
            if not os.access(target, os.W_OK):
                raise RenderError(f"{path}: cannot write (folder is not writable)")
            # Frames this render would not replace would mix two renders in one folder.
            mine = {frame_file(k) for k in idx}
            old = [n for n in os.listdir(target) if n.startswith("frame_") and n.endswith(".png")
                   and n not in mine]
            if old:
                raise RenderError(f"{path}: holds {len(old)} frame_*.png files of an earlier "
                                  "render that this one would not replace; choose an empty "
                                  "folder")
    elif os.path.isdir(target):
        raise RenderError(f"{path}: is a folder")


@dataclass
class RenderReport:
    """What :func:`render` wrote."""

    path: str
    kind: str
    frames: list[int]
    width: int
    height: int
    pixel: float           # d per pixel
    seconds: float         # wall time


def render(traj: Trajectory, output: str, frames: Iterable[int] | None = None,
           settings: RenderSettings | None = None, progress: bool = False,
           guard: Callable[[list[str]], None] | None = None) -> RenderReport:
    """Render ``frames`` (trajectory frame indices, default all complete frames) of ``traj``
    to ``output`` (kind from the path, see :func:`output_kind`). Raises
    :class:`RenderError` (one line) when the output cannot be written as asked. ``guard``
    gets the list of files the render will write (:func:`output_files`) before any is."""
    t0 = _time.perf_counter()
    settings = settings or RenderSettings()
    kind = output_kind(output)
    F = traj.n_frames
    if F == 0:
        raise RenderError(f"{traj.path}: no complete frame to render")
    idx = list(range(F)) if frames is None else [int(k) for k in frames]
    for k in idx:
        if not -F <= k < F:
            raise RenderError(f"frame {k} out of range (the file has {F} complete frames: "
                              f"0..{F - 1}, or -{F}..-1 from the end)")
    idx = [k % F for k in idx]
    if not idx:
        raise RenderError("no frame to render")
    if kind == "png" and len(idx) != 1:
        raise RenderError(f"{output}: a .png holds one frame: give --frame K, or a folder "
                          "for every frame")
    renderer = FrameRenderer(traj, settings, kind)
    _check_output(output, kind, idx)
    if guard is not None:
        guard(output_files(output, kind, idx))
    v = renderer.view
    if kind == "folder":
        os.makedirs(output, exist_ok=True)
        writer = _FolderWriter(output)
    elif kind == "mp4":
        writer = _FFmpegWriter(output, v.width, v.height, settings.fps)
    elif kind == "gif":
        writer = _GifWriter(output, settings.fps)
    elif kind == "tiff":
        writer = _TiffWriter(output)
    else:
        writer = _PngWriter(output)
    try:
        bar = tqdm(total=len(idx), desc="render", unit="frame", file=sys.stderr, leave=False,
                   disable=not progress)
        with bar:
            for k in idx:
                writer.add(renderer.image(k), k)
                bar.update()
        writer.close()
    except OSError as exc:
        writer.abort()
        raise RenderError(f"{output}: cannot write ({exc.strerror or exc})") from None
    except BaseException:
        writer.abort()
        raise
    if kind in ("folder", "tiff"):
        _write_sidecar(renderer, output, kind, idx)
    return RenderReport(output, kind, idx, v.width, v.height, v.pixel,
                        _time.perf_counter() - t0)


def _write_sidecar(renderer: FrameRenderer, output: str, kind: str, idx: list[int]) -> None:
    traj = renderer.traj
    front = renderer.front
    doc = {"source": traj.path, **renderer.describe(),
           "frames": [{"index": k,
                       **({"file": frame_file(k)} if kind == "folder" else
                          {"page": n}),
                       "time_tau": float(traj.time[k]),
                       "front_radius_d": float(front[k]) if front is not None else None}
                      for n, k in enumerate(idx)]}
    path = output_files(output, kind, idx)[-1]
    try:
        write_json(doc, path)
    except OSError as exc:
        raise RenderError(f"{path}: cannot write ({exc.strerror or exc})") from None

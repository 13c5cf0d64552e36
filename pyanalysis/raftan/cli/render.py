"""``raftan render``: the run as a movie, one frame as a picture, or camera-like frames."""

from __future__ import annotations

import sys

import click

from ..io import open_trajectory
from ..raster import Camera
from ..render import (COLOURS, DEFAULT_GIF_SIZE, DEFAULT_SIZE, RenderError, RenderSettings,
                      render)
from ._util import fail_error, force_option, guard_outputs


@click.command("render")
@click.argument("trajectory", type=click.Path(dir_okay=True))
@click.option("-o", "--output", required=True, type=click.Path(),
              help="movie.mp4 (needs ffmpeg), movie.gif, snap.png (with --frame), "
                   "frames.tif (multi-page TIFF) or a folder (frame_KKKKK.png per frame, "
                   "K the frame index, and frames.json).")
@click.option("--frame", type=int, default=None, show_default="every frame",
              help="Render only this frame (negative counts from the end).")
@click.option("--stride", type=click.IntRange(min=1), default=1, show_default=True,
              help="Render every STRIDE-th frame (the last always included).")
@click.option("--size", type=click.IntRange(min=1), default=None,
              show_default=f"{DEFAULT_SIZE}; {DEFAULT_GIF_SIZE} for .gif",
              help="Pixels along the longer side of the view.")
@click.option("--pixel-size", "pixel", type=click.FloatRange(min=0, min_open=True),
              default=None, show_default="from --size",
              help="Pixel size in d per pixel (overrides --size).")
@click.option("--view", "bounds", type=float, nargs=4, default=None,
              metavar="XMIN YMIN XMAX YMAX", show_default="the domain, -R_sys..R_sys",
              help="Region shown, in d.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=20.0,
              show_default=True, help="Frames per second of a movie.")
@click.option("--overlay/--no-overlay", default=None,
              show_default="on for .mp4, .gif, .png; off for .tif and folders",
              help="Draw the front R_s as a circle and write t and R_s in the top-left "
                   "corner (RGB); off: the greyscale image a camera would record.")
@click.option("--contrast", type=click.FloatRange(0, 1), default=1.0, show_default=True,
              help="Fraction of the transmitted light a particle blocks.")
@click.option("--background", type=click.FloatRange(0, 1), default=1.0, show_default=True,
              help="Grey level of the evenly lit background (full scale 1); lower it when "
                   "adding noise, so that bright pixels do not clip.")
@click.option("--blur", type=click.FloatRange(min=0), default=0.0, show_default=True,
              help="Gaussian blur of the optics: standard deviation in pixels.")
@click.option("--noise", type=click.FloatRange(min=0), default=0.0, show_default=True,
              help="Gaussian sensor noise: standard deviation in full-scale units.")
@click.option("--gradient", type=click.FloatRange(0, 2), default=0.0, show_default=True,
              help="Illumination varies linearly across the image from 1 - GRADIENT/2 to "
                   "1 + GRADIENT/2 of its mean.")
@click.option("--gradient-angle", type=float, default=0.0, show_default=True,
              help="Direction of increasing illumination, degrees counterclockwise from +x.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the noise (frame K gets the stream (SEED, K)).")
@click.option("--bits", type=click.Choice(["8", "16"]), default="8", show_default=True,
              help="Bits per grey pixel; 16 only for greyscale .png, .tif or folders "
                   "(--no-overlay).")
@click.option("--colour", "colour", type=click.Choice(COLOURS), default="grey",
              show_default=True,
              help="pressure: each disk coloured by its own pressure (contact and attraction "
                   "virials over its Voronoi cell, k/d; red compressed, blue in tension) on "
                   "white, for files written with run.stress = true; .mp4, .gif or .png only.")
@click.option("--pressure-range", "pressure_range", type=click.FloatRange(min=0, min_open=True),
              default=None, show_default="98th percentile of |p| at the last frame",
              help="With --colour pressure: the colour scale spans -RANGE..+RANGE k/d in "
                   "every frame.")
@click.option("-q", "--quiet", is_flag=True, default=False, show_default="off",
              help="No progress bar (there is none either when stderr is not a terminal).")
@force_option
def render_cmd(trajectory: str, output: str, frame: int | None, stride: int,
               size: int | None, pixel: float | None, bounds: tuple | None, fps: float,
               overlay: bool | None, contrast: float, background: float, blur: float,
               noise: float, gradient: float, gradient_angle: float, seed: int, bits: str,
               colour: str, pressure_range: float | None, quiet: bool, force: bool) -> None:
    """Render TRAJECTORY (a raftbox .h5 file): every frame as a movie (.mp4, .gif), one
    frame as a picture (--frame K -o snap.png), or greyscale camera-like frames (a folder
    of PNGs or a multi-page TIFF, with a JSON sidecar giving the pixel size and view).

    Disks are drawn to scale with their exact covered area per pixel. The camera options
    (--contrast, --background, --blur, --noise, --gradient, --seed) shape the grey levels
    of every output kind: I = background * illumination * (1 - contrast * coverage),
    blurred, plus noise; --colour pressure colours each disk by its pressure instead (files
    written with run.stress). Exits 2 with a one-line message on bad input (missing file,
    frame out of range, unwritable output, an output file that exists without --force,
    .mp4 without ffmpeg).
    """
    settings = RenderSettings(
        size=size, pixel=pixel, bounds=tuple(bounds) if bounds else None,
        camera=Camera(contrast=contrast, background=background, blur=blur, noise=noise,
                      gradient=gradient, gradient_angle=gradient_angle, seed=seed),
        bits=int(bits), overlay=overlay, fps=fps, colour=colour, pressure_range=pressure_range)
    with open_trajectory(trajectory) as traj:
        if frame is not None:
            frames = [frame]
        else:
            frames = list(range(0, traj.n_frames, stride))
            if frames and frames[-1] != traj.n_frames - 1:
                frames.append(traj.n_frames - 1)
        try:
            rep = render(traj, output, frames, settings,
                         progress=(not quiet) and sys.stderr.isatty(),
                         guard=lambda files: guard_outputs(files, inputs=[trajectory],
                                                           force=force))
        except RenderError as exc:
            fail_error(exc, render_cmd)
    if not quiet:
        click.echo(f"{rep.path}: {len(rep.frames)} frame{'s' if len(rep.frames) != 1 else ''}"
                   f", {rep.width} x {rep.height} px at {rep.pixel:.4g} d/px, "
                   f"{rep.seconds:.1f} s", err=True)

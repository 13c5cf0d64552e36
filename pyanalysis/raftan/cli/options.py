"""Options shared by subcommands: the analysis settings (``analyze``, ``compare``, ...)
and how a study runs (``sweep``, ``reproduce``)."""

from __future__ import annotations

import sys
from typing import Callable

import click

from ..analysis import Settings
from ._util import fail

_D = Settings()

ANALYSIS_OPTIONS = [
    click.option("--dr", type=click.FloatRange(min=0, min_open=True), default=_D.dr,
                 show_default=True, help="Radial bin width of phi_theta(r, t), in d."),
    click.option("--smooth", type=click.FloatRange(min=0), default=_D.smooth, show_default=True,
                 help="Boxcar window (d) smoothing the profiles before locating R_T, R_L "
                      "and the peak."),
    click.option("--min-radius", type=click.FloatRange(min=0), default=_D.min_radius,
                 show_default=True,
                 help="Innermost radius (d) searched for the band peak (also >= R_s/2)."),
    click.option("--wall-margin", type=click.FloatRange(min=0), default=_D.wall_margin,
                 show_default=True, help="The peak is searched up to R_sys minus this (d)."),
    click.option("--min-contrast", type=click.FloatRange(min=0), default=_D.min_contrast,
                 show_default=True,
                 help="Peak minus undisturbed packing fraction needed for a band."),
    click.option("--sat-tol", type=click.FloatRange(min=0, min_open=True),
                 default=_D.sat_tol, show_default=True,
                 help="Smallest rise of the peak packing fraction across one local-slope "
                      "window that counts as a rise (smaller: the peak is flat)."),
    click.option("--jam-window", type=click.FloatRange(min=0, min_open=True),
                 default=_D.jam_window, show_default=True,
                 help="Half-width in ln t of the window of the peak's local slopes, from "
                      "which t* (the end of the peak's last rise) is found."),
    click.option("--jam-still", type=click.FloatRange(min=0, max=1, min_open=True,
                                                      max_open=True),
                 default=_D.jam_still, show_default=True,
                 help="The peak still rises where its local slope exceeds this fraction of "
                      "its steepest (a run whose peak creeps on after t* at 1/4 of it or "
                      "more has not jammed)."),
    click.option("--min-frames-after", type=click.IntRange(min=1),
                 default=_D.min_frames_after, show_default=True,
                 help="Frames needed at or after t* for the run to count as jammed."),
    click.option("--fit-from", type=click.FloatRange(min=0), default=_D.fit_from,
                 show_default=True,
                 help="Power-law fits use the frames with t >= FIT_FROM * t*."),
    click.option("--crack-cell", type=click.FloatRange(min=0, min_open=True),
                 default=_D.crack_cell, show_default=True,
                 help="Polar grid resolution (d) for crack detection."),
    click.option("--crack-dilate", type=click.FloatRange(min=0), default=_D.crack_dilate,
                 show_default=True,
                 help="Added to every disk radius (d) on the crack grid, closing the "
                      "interstices of the packing."),
    click.option("--crack-probe", type=click.FloatRange(min=0), default=_D.crack_probe,
                 show_default=True,
                 help="Diameter (d) of the disk that must fit through the hole: narrower "
                      "pores and pore paths are band, not crack."),
    click.option("--crack-edge-tol", type=click.FloatRange(min=0), default=_D.crack_edge_tol,
                 show_default=True,
                 help="A primary crack's mouth lies within R_T + max(CRACK_EDGE_TOL, 0.15 W) "
                      "(CRACK_EDGE_TOL in d); an opening whose mouth lies farther out is a "
                      "branch of another crack."),
    click.option("--crack-depth", type=click.FloatRange(min=0), default=_D.crack_depth,
                 show_default=True,
                 help="A primary crack's tip lies max(CRACK_DEPTH, CRACK_DEPTH_FRAC * W) "
                      "beyond the higher of its mouth and R_T, CRACK_DEPTH in d."),
    click.option("--crack-depth-frac", type=click.FloatRange(min=0),
                 default=_D.crack_depth_frac, show_default=True,
                 help="See --crack-depth (fraction of the band width W)."),
    click.option("--crack-stride", type=click.IntRange(min=1), default=_D.crack_stride,
                 show_default=True,
                 help="Count the cracks every this many frames from t* on (the last frame "
                      "always)."),
    click.option("--crack-persist", type=click.IntRange(min=1), default=_D.crack_persist,
                 show_default=True,
                 help="A crack exists once seen in this many counted frames, missing at "
                      "most one between two sightings."),
    click.option("--alpha-frame", type=int, default=_D.alpha_frame, show_default=True,
                 help="Frame whose crack faces give alpha (negative counts from the end)."),
    click.option("--hist-bin", type=click.FloatRange(min=0, min_open=True),
                 default=_D.hist_bin, show_default=True,
                 help="Bin width of the alpha histogram, degrees."),
]

_NAMES = ["dr", "smooth", "min_radius", "wall_margin", "min_contrast", "sat_tol",
          "jam_window", "jam_still", "min_frames_after", "fit_from", "crack_cell",
          "crack_dilate", "crack_probe", "crack_edge_tol", "crack_depth", "crack_depth_frac",
          "crack_stride", "crack_persist", "alpha_frame", "hist_bin"]


# The options that find the band edges and the cracks of one frame (raftan export).
FRAME_NAMES = ("dr", "smooth", "min_radius", "wall_margin", "min_contrast", "crack_cell",
               "crack_dilate", "crack_probe", "crack_edge_tol", "crack_depth", "crack_depth_frac")


def analysis_options(f: Callable, names: tuple[str, ...] | list[str] = tuple(_NAMES)
                     ) -> Callable:
    """Decorate a command with the analysis options ``names`` (default: all) and
    ``--quiet``."""
    f = click.option("-q", "--quiet", is_flag=True, default=False, show_default="off",
                     help="No progress bar (there is none either when stderr is not a "
                          "terminal).")(f)
    for name, opt in reversed(list(zip(_NAMES, ANALYSIS_OPTIONS))):
        if name in names:
            f = opt(f)
    return f


def frame_options(f: Callable) -> Callable:
    """Decorate a command with the analysis options of :data:`FRAME_NAMES` and ``--quiet``."""
    return analysis_options(f, FRAME_NAMES)


def settings_from(kwargs: dict, names: tuple[str, ...] | list[str] = tuple(_NAMES)
                  ) -> Settings:
    """Pop ``--quiet`` and the analysis options ``names`` out of a command's kwargs into
    :class:`Settings` (the others keep their defaults)."""
    quiet = kwargs.pop("quiet")
    values = {k: kwargs.pop(k) for k in names}
    return Settings(progress=(not quiet) and sys.stderr.isatty(), **values)


RUN_OPTIONS = [
    click.option("--scheduler", default=None, metavar="tcp://HOST:PORT|FILE",
                 show_default="a LocalCluster on this machine",
                 help="A running Dask scheduler: its address, or the JSON file written by "
                      "dask scheduler --scheduler-file. DIR and raftbox must be at the same "
                      "paths on its workers."),
    click.option("--workers", type=click.IntRange(min=1), default=None,
                 show_default="cores / threads",
                 help="Worker processes of the LocalCluster, each running one point at a "
                      "time."),
    click.option("--threads", type=click.IntRange(min=1), default=1, show_default=True,
                 help="Threads of every raftbox run (raftbox --threads)."),
    click.option("--raftbox", "raftbox_opt", default=None, metavar="PATH",
                 show_default="the wheel's own raftbox, else ./raftbox of this repository, "
                              "else raftbox on PATH",
                 help="The raftbox executable."),
    click.option("-q", "--quiet", is_flag=True, default=False, show_default="off",
                 help="No progress bar (there is none either when stderr is not a terminal: "
                      "one line per finished point instead)."),
]


def run_options(f: Callable) -> Callable:
    """Decorate a command with the options of a study's run (scheduler, workers, threads,
    raftbox, quiet)."""
    for opt in reversed(RUN_OPTIONS):
        f = opt(f)
    return f


def check_run_options(scheduler: str | None, workers: int | None) -> None:
    """--workers belongs to the LocalCluster only (exit 2 otherwise)."""
    if workers is not None and scheduler:
        fail("--workers: only for the LocalCluster (the cluster at --scheduler has its own "
             "workers)")

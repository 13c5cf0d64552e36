"""Options shared by subcommands: the analysis settings (``analyze``, ``compare``, ...)
and how a study runs (``sweep``, ``reproduce``)."""

from __future__ import annotations

import sys
from typing import Callable

import click

from ..measures import Setting, Settings
from ..measures.registry import settings_table
from ._util import fail


def _click_type(s: Setting) -> click.ParamType:
    """A setting's click type: its kind, bounded by its range when it has one."""
    if s.low is None and s.high is None:
        return click.INT if s.kind is int else click.FLOAT
    rng = click.IntRange if s.kind is int else click.FloatRange
    return rng(min=s.low, max=s.high, min_open=s.low_open, max_open=s.high_open)


def _option(s: Setting) -> Callable[[Callable], Callable]:
    return click.option(s.flag, type=_click_type(s), default=s.default, show_default=True,
                        help=s.help)


def _names() -> tuple[str, ...]:
    """Every setting that is a CLI option, in pipeline order."""
    return tuple(n for n, s in settings_table().items() if s.option)


def frame_names() -> tuple[str, ...]:
    """The options that find the band edges and the cracks of one frame (raftan export)."""
    return tuple(n for n in _names() if settings_table()[n].per_frame)


def analysis_options(f: Callable, names: tuple[str, ...] | None = None) -> Callable:
    """Decorate a command with the analysis options ``names`` (default: every registered
    setting that is an option), made from the measures' settings, and ``--quiet``."""
    f = click.option("-q", "--quiet", is_flag=True, default=False, show_default="off",
                     help="No progress bar (there is none either when stderr is not a "
                          "terminal).")(f)
    table = settings_table()
    for name in reversed(_names() if names is None else names):
        f = _option(table[name])(f)
    return f


def frame_options(f: Callable) -> Callable:
    """Decorate a command with the analysis options of :func:`frame_names` and ``--quiet``."""
    return analysis_options(f, frame_names())


def settings_from(kwargs: dict, names: tuple[str, ...] | None = None) -> Settings:
    """Pop ``--quiet`` and the analysis options ``names`` (default: all) out of a command's
    kwargs into :class:`Settings` (the others keep their defaults)."""
    quiet = kwargs.pop("quiet")
    values = {k: kwargs.pop(k) for k in (_names() if names is None else names)}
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

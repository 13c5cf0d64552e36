"""Helpers shared by the subcommands: the one-line error, the output guard, the JSON writer.

Every raftan output obeys one rule (README, "Exit status"): an existing file is replaced
only with ``--force``, and a command's own input is never written over, ``--force`` or not.
Both refusals are bad input: one line on stderr, exit 2, nothing written.
"""

from __future__ import annotations

import os
import stat
import sys
from collections.abc import Iterable
from pathlib import Path

import click

from .. import jsonfile
from ..errors import RaftanError

EXIT_BAD_INPUT = 2

force_option = click.option(
    "-f", "--force", is_flag=True, default=False, show_default="off",
    help="Replace output files that already exist (never one of this command's inputs).")


def fail(message: str) -> None:
    """Print the one-line error and exit with code 2."""
    click.echo(f"raftan: error: {message}", err=True)
    sys.exit(EXIT_BAD_INPUT)


def fail_usage(exc: click.ClickException) -> None:
    """:func:`fail` with what click says of a usage error or a bad option value (instead of
    its usage block), and where the command's help is."""
    ctx = getattr(exc, "ctx", None)
    where = f" (see {ctx.command_path} --help)" if ctx is not None else ""
    fail(" ".join(exc.format_message().split()).rstrip(".") + where)


def option_flags(command: click.Command) -> dict[str, str]:
    """The long flag of each option of ``command`` by its parameter name
    (``pixel`` -> ``--pixel-size``)."""
    return {p.name: max(p.opts, key=len) for p in command.params
            if isinstance(p, click.Option) and p.name}


def fail_error(exc: RaftanError, command: click.Command,
               aliases: dict[str, str] | None = None) -> None:
    """:func:`fail` with the library's message, its parameters named by ``command``'s
    flags (``aliases``: flags of library parameters that bear another name here)."""
    fail(exc.naming({**option_flags(command), **(aliases or {})}))


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _input_written(out: Path, inputs: list[Path]) -> Path | None:
    """The input that writing ``out`` would replace, if any."""
    resolved = out.resolve()
    return next((p for p in inputs if _same_file(out, p) or resolved == p.resolve()), None)


def guard_outputs(outputs: Iterable[str | os.PathLike], *, inputs: Iterable[str | os.PathLike]
                  = (), force: bool = False, option: str = "-o") -> None:
    """Refuse (exit 2, one line) before anything is written: an output that is one of the
    inputs, and, without ``force``, an output that already exists. ``inputs`` are every file
    the command reads (for a folder of frames: each frame, and the folder itself)."""
    ins = [Path(p) for p in inputs]
    for out in (Path(p) for p in outputs):
        if str(out) == "-":
            continue
        hit = _input_written(out, ins)
        if hit is not None:
            fail(f"{option} {out}: is an input of this command ({hit}); choose another "
                 f"output (--force never replaces an input)")
        try:
            mode = os.lstat(out).st_mode
        except OSError:
            continue
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            # os.replace would put a regular file in place of the link, FIFO or device
            fail(f"{option} {out}: exists and is not a regular file (a symbolic link, FIFO, "
                 f"socket or device); --force replaces only regular files")
        if not force:
            kind = "folder" if stat.S_ISDIR(mode) else "file"
            fail(f"{option} {out}: {kind} exists (use --force to replace it)")


def echo_notes(res) -> None:
    """Print the warnings of an analysis (:class:`raftan.analysis.Results`) and what it
    could not measure (a run that did not jam), one line each on stderr: a result, not an
    error."""
    for line in res.warnings:
        click.echo(f"raftan: warning: {line}", err=True)
    for line in res.messages:
        click.echo(f"raftan: note: {res.path}: {line}", err=True)


def write_json(doc: dict, path: str) -> None:
    """Write ``doc`` as indented JSON to ``path`` ('-': stdout); an unwritable path is bad
    input (exit 2). The caller has checked ``path`` with :func:`guard_outputs`."""
    try:
        jsonfile.write_json(doc, path)
    except OSError as exc:
        fail(f"{path}: cannot write ({exc.strerror or exc})")

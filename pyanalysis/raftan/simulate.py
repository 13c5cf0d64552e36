"""Running raftbox from Python: :func:`run_raftbox` is the command line
``raftbox INI -o OUTPUT --set KEY=VALUE ...`` as a function that returns the trajectory's
path, for scripts and notebooks (docs/python-api.md).

Values are in raftbox's natural units (lengths in particle diameters d, forces in k, times
in tau; docs/model.md lists every key with its unit); ``raftbox --print-defaults`` prints
them all.
"""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import RaftanError
from .sweep.file import SweepError, find_raftbox, value_text

__all__ = ["RaftboxError", "run_raftbox"]


class RaftboxError(RaftanError):
    """raftbox refused the run or failed; the message is raftbox's own error line, and
    ``exit_status`` its exit status (1 runtime failure, 2 bad input, 130 interrupted; the
    README's table)."""

    def __init__(self, message: str, exit_status: int) -> None:
        super().__init__(message)
        self.exit_status = exit_status


def run_raftbox(ini: str | os.PathLike, output: str | os.PathLike,
                overrides: Mapping[str, Any] | None = None, *, engine: str | None = None,
                threads: int | None = None, force: bool = False,
                raftbox: str | None = None) -> Path:
    """Simulate the run of ``ini`` into ``output`` (a ``.h5`` file) and return its path.

    ``overrides``: INI values by ``"section.key"`` (``{"system.radius": 30}``: R_sys = 30 d,
    ``{"surfactant.dgamma": 6}``: a surface-tension contrast of 6 k/d), applied after the
    file as ``--set`` does; a bool is written ``true``/``false``. ``engine``: ``"box2d"`` or
    ``"reference"``; ``threads``: worker threads (a seed gives the same trajectory for any
    number); ``force``: replace an existing ``output``. raftbox runs ``--quiet`` (a
    notebook does not show a child's stderr); its messages come back in the error.
    ``raftbox``: the executable (default: the one built at the repository's root, else
    ``raftbox`` on PATH).

    Raises :class:`RaftboxError` with raftbox's one-line message when it exits non-zero
    (bad input: nothing is written). A KeyboardInterrupt (Ctrl-C, or a notebook's
    interrupt) stops raftbox cleanly, as Ctrl-C at a terminal does: the frames written are
    kept, ``raftbox --resume OUTPUT`` continues the run, and the interrupt is raised again.
    """
    try:
        exe = find_raftbox(raftbox)
    except SweepError:
        raise RaftboxError(f"raftbox={raftbox!r}: not an executable file" if raftbox else
                           "raftbox not found (build it with make at the repository's root, "
                           "or give raftbox=PATH)", 2) from None
    cmd = [exe, os.fspath(ini), "-o", os.fspath(output)]
    for key, value in (overrides or {}).items():
        cmd += ["--set", f"{key}={value_text(value)}"]
    if engine is not None:
        cmd += ["--engine", engine]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    if force:
        cmd.append("--force")
    cmd.append("--quiet")
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _, err = proc.communicate()
    except KeyboardInterrupt:
        # A notebook's interrupt reaches this process only: pass it on, so raftbox closes
        # its file with every frame written instead of being killed mid-frame.
        proc.send_signal(signal.SIGINT)
        proc.wait()
        raise
    if proc.returncode != 0:
        lines = [ln.strip() for ln in err.splitlines() if ln.strip()]
        errors = [ln for ln in lines if "error" in ln] or lines
        raise RaftboxError(errors[-1] if errors else f"raftbox exit {proc.returncode}",
                           proc.returncode)
    return Path(output)

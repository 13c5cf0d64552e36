"""Which build of raftan and raftbox is in use, so that a result can be traced to what made it:
``wheel`` (installed by pip from the raftbox wheel: hatch_build.py writes the record
``raftan/_build.json`` into it) or ``checkout`` (raftan run from a git checkout, the commit
read from git); and the places raftan looks for raftbox (raftan.sweep.file.find_raftbox)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

__all__ = ["WHEEL_RAFTBOX", "raftan_build", "raftbox_candidates", "locate_raftbox"]

_RECORD = Path(__file__).with_name("_build.json")
# The executable the wheel carries beside the record (hatch_build.py; raftan._raftbox runs it).
WHEEL_RAFTBOX = Path(__file__).with_name("_bin") / "raftbox"
# The checkout raftan sits in (pyanalysis/raftan/ in it), when it does: make builds ./raftbox there.
_ROOT = Path(__file__).resolve().parents[2]
_CHECKOUT = _ROOT if (_ROOT / "csrc").is_dir() and (_ROOT / "Makefile").is_file() else None


def raftan_build() -> tuple[str, str]:
    """(build, kind): the commit, as ``git describe --always --dirty --abbrev=12`` names it
    (as raftbox's build id), and ``wheel`` or ``checkout``; ("unknown", "unknown") for a
    raftan that is neither (installed from pyanalysis/ alone), and build "unknown" for a
    checkout git cannot read."""
    if _RECORD.is_file():
        return str(json.loads(_RECORD.read_text())["build"]), "wheel"
    if _CHECKOUT is None:
        return "unknown", "unknown"
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=10, cwd=_CHECKOUT)
    except (OSError, subprocess.SubprocessError):
        return "unknown", "checkout"
    return (out.stdout.strip() if out.returncode == 0 else "unknown"), "checkout"


def raftbox_candidates() -> list[tuple[str, Path | None]]:
    """The places raftan looks for raftbox when --raftbox is not given, in order, as (what,
    path): the executable of the wheel raftan came in (``raftan/_bin/raftbox``, which the
    ``raftbox`` command runs), ./raftbox of the checkout raftan sits in (make's), raftbox on
    PATH; path is None where there is no such place (not in a checkout, not on PATH)."""
    on_path = shutil.which("raftbox")
    # The package's own copy rather than the scripts folder: `pip install --user` and
    # `--prefix` put the scripts elsewhere than beside sys.executable, and an older raftbox
    # may sit there (/usr/bin), but the executable is always inside the package.
    return [("the wheel's", WHEEL_RAFTBOX if _RECORD.is_file() else None),
            ("the checkout's", _CHECKOUT / "raftbox" if _CHECKOUT else None),
            ("PATH's", Path(on_path) if on_path else None)]


def locate_raftbox() -> tuple[str, Path] | None:
    """The first executable of :func:`raftbox_candidates`, as (what, path), or None."""
    return next(((what, path) for what, path in raftbox_candidates()
                 if path is not None and path.is_file() and os.access(path, os.X_OK)), None)

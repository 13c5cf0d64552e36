"""The ``raftbox`` command of the raftbox wheel: runs the raftbox executable the wheel carries,
``raftan/_bin/raftbox``, in place of this process (same process id, so signals and the exit
status are raftbox's own). The executable sits in the package rather than in the scripts folder
because auditwheel points it at the libraries the wheel carries (``raftbox.libs`` in
site-packages) by a path relative to itself, and only inside site-packages does that path hold
for every kind of install (a venv, ``--user``, a prefix)."""

from __future__ import annotations

import os
import sys

from .build_info import WHEEL_RAFTBOX as EXECUTABLE


def main() -> None:
    try:
        os.execv(EXECUTABLE, [sys.argv[0], *sys.argv[1:]])
    except OSError as exc:
        # 1: raftbox's exit status for a runtime failure (raftbox --help).
        print(f"raftbox: error: cannot run {EXECUTABLE} ({exc.strerror or exc}); reinstall the "
              f"raftbox wheel", file=sys.stderr)
        sys.exit(1)

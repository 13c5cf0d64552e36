"""The one JSON writer of raftan's outputs (indented, written whole or not at all), and the
reader of the JSON files raftan writes."""

from __future__ import annotations

import errno
import json
import os
import stat
import sys
import uuid
from pathlib import Path
from typing import Any

__all__ = ["write_json", "read_json"]


def write_json(doc: dict[str, Any], path: str | os.PathLike) -> None:
    """Write ``doc`` as JSON (indent 1) to ``path`` ('-': stdout, with a final newline).

    A file is written under a temporary name and renamed, so a reader never sees half of it
    and a failed write leaves an existing file as it was. Raises OSError when ``path``
    cannot be written, or is there and not a regular file (a link, FIFO or device, which the
    rename would replace).
    """
    if os.fspath(path) == "-":
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    path = Path(path)
    if os.path.lexists(path) and not stat.S_ISREG(os.lstat(path).st_mode):
        raise OSError(errno.EEXIST, "exists and is not a regular file", str(path))
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "w") as fh:
            json.dump(doc, fh, indent=1)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def read_json(path: str | os.PathLike) -> dict[str, Any] | None:
    """The JSON object in ``path``; None when it cannot be read, is no JSON, or holds
    something other than an object (a point folder's file half-written or damaged)."""
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None

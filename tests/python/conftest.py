"""Fixtures shared by the raftbox test modules."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def quick(tmp_path_factory) -> Path:
    """params/quick.ini run once per session (2 threads), as it is shipped."""
    out = tmp_path_factory.mktemp("quick") / "quick.h5"
    result = subprocess.run([str(ROOT / "raftbox"), str(ROOT / "params" / "quick.ini"), "-o", str(out),
                             "--threads", "2"], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return out

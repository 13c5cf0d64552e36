"""Fixtures shared by the raftbox test modules."""
from __future__ import annotations

import os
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


def _small_run(tmp_path_factory, name: str, *sets: str) -> Path:
    out = tmp_path_factory.mktemp(name) / f"{name}.h5"
    cmd = [str(ROOT / "raftbox"), str(ROOT / "params" / "quick.ini"), "-o", str(out),
           "--threads", "1", "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="session")
def small_jammed(tmp_path_factory) -> Path:
    """quick.ini at R_sys = 40 d, run to R_s = 0.9 R_sys, 30 frames: about 1 900 disks that
    jam (t* about 35 tau, then about a factor 2 in t of plateau) and crack (N about 5); 2 s
    of CPU. At 30 d the run ends (42 tau) while the peak still rises."""
    return _small_run(tmp_path_factory, "jammed", "system.radius=40",
                      "run.stop_front_fraction=0.9", "run.frames=30")


@pytest.fixture(scope="session")
def small_unjammed(tmp_path_factory) -> Path:
    """quick.ini at R_sys = 20 d, 12 linearly spaced frames: stopped (R_s = 0.78 R_sys)
    while the band's peak still rises, so it does not jam; 0.2 s of CPU."""
    return _small_run(tmp_path_factory, "unjammed", "system.radius=20",
                      "run.frame_spacing=linear", "run.frames=12")


@pytest.fixture
def small_tmpfs(tmp_path):
    """Mounts a tmpfs of the given size ("1M", "4M") under tmp_path and returns its path;
    unmounted afterwards. Skips the test where mounting is not allowed (root only)."""
    mounts: list[Path] = []

    def mount(size: str) -> Path:
        path = tmp_path / f"disk{len(mounts)}"
        path.mkdir()
        if os.geteuid() != 0 or subprocess.run(
                ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                capture_output=True).returncode != 0:
            pytest.skip("needs root and the right to mount a tmpfs")
        mounts.append(path)
        return path

    yield mount
    for path in mounts:
        subprocess.run(["umount", str(path)], check=True)

"""The Makefile's set-up as a newcomer meets it: `make demo` asks only for what building and
running need (the test tools are installed by the test targets), and a successful pip install
prints no setuptools notice.

The system is faked, never touched: a `dpkg-query` that knows no package and an `id` that
says "not root" make `deps` name what it would install and stop; a fake `python` in a
throwaway VENV stands in for pip.
"""
from __future__ import annotations

import os
import stat
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# A notice in the shape setuptools prints for an editable install (its exact text varies).
NOTICE = "*" * 40 + "\nPlease be careful with folders in your working directory\n" + "*" * 40


def _script(path: Path, body: str) -> None:
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


def _nothing_installed(tmp_path: Path) -> dict[str, str]:
    """PATH with a dpkg-query that knows no package and an id that is not root's."""
    fake = tmp_path / "fakebin"
    fake.mkdir()
    _script(fake / "dpkg-query", "exit 1\n")
    _script(fake / "id", 'echo 1000\n')
    return {**os.environ, "PATH": f"{fake}{os.pathsep}{os.environ['PATH']}"}


def _make(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), *args], env=env,
                          capture_output=True, text=True, timeout=120)


def _missing(stderr: str) -> set[str]:
    line = next(ln for ln in stderr.splitlines() if "missing system packages:" in ln)
    return set(line.split("missing system packages:")[1].split("(")[0].split())


def test_demo_set_up_asks_for_no_test_tool(tmp_path):
    """The venv step (which make demo runs first) names the build and run packages only."""
    env = _nothing_installed(tmp_path)
    r = _make("venv", f"VENV={tmp_path / 'venv'}", env=env)
    assert r.returncode != 0
    missing = _missing(r.stderr)
    assert {"libgsl-dev", "libhdf5-dev", "libinih-dev", "ffmpeg"} <= missing
    assert not {"valgrind", "clang", "libclang-rt-dev", "libcmocka-dev"} & missing


def test_ci_and_test_targets_still_ask_for_the_test_tools(tmp_path):
    env = _nothing_installed(tmp_path)
    assert {"valgrind", "clang", "libclang-rt-dev", "libcmocka-dev",
            "libgsl-dev"} <= _missing(_make("deps", env=env).stderr)
    assert {"valgrind", "clang", "libcmocka-dev"} <= _missing(_make("deps-test", env=env).stderr)


def _fake_venv(tmp_path: Path, code: int) -> Path:
    venv = tmp_path / f"venv{code}"
    (venv / "bin").mkdir(parents=True)
    _script(venv / "bin" / "python", f"cat >&2 <<'EOF'\n{NOTICE}\nEOF\nexit {code}\n")
    return venv


def test_a_successful_pip_install_prints_no_setuptools_notice(tmp_path):
    venv = _fake_venv(tmp_path, 0)
    r = _make("venv", f"VENV={venv}", env=dict(os.environ))
    assert r.returncode == 0, r.stderr
    assert "Please be careful" not in r.stdout + r.stderr
    assert "*" * 40 not in r.stdout + r.stderr
    assert (venv / ".raftbox-stamp").exists()


def test_a_failing_pip_install_shows_its_output(tmp_path):
    venv = _fake_venv(tmp_path, 1)
    r = _make("venv", f"VENV={venv}", env=dict(os.environ))
    assert r.returncode != 0
    assert "Please be careful" in r.stderr and "pip failed" in r.stderr
    assert not (venv / ".raftbox-stamp").exists()

"""Synthetic trajectories for the raftan tests, built once per session (pytest fixtures).

Test modules import the fixtures they use from here (not from conftest.py, which holds the
raftbox tests' shared run).

Every file is written by raftan.synthetic in raftbox's layout; the expected answers are the
construction parameters (returned as ground-truth objects), never outputs of the analysis.
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Callable

import h5py
import numpy as np
import pytest

from raftan import synthetic as S

# Ground truth of the crack band used by several tests.
CRACKS = dict(n_cracks=7, crack_alpha_deg=15.0)

# The jamming ramp, shared by the ramp, truncated and physical-units files.
RAMP = dict(R_sys=120.0, R_T0=12.0, exponent=0.75, phi_start=0.45, t_jam=30.0,
            times=np.geomspace(10.0, 100.0, 20), seed=2)


_BUILT: dict = {}

ROOT = Path(__file__).resolve().parents[2]


def kill_while_writing(out: Path, meanwhile: Callable[[subprocess.Popen], None]) -> None:
    """Start raftbox (quick.ini at 40 d, 400 frames) writing ``out``, call ``meanwhile``
    with the process, then SIGKILL it: ``out`` is left as a killed writer leaves it, marked
    as being written. Skips the test when raftbox finished before it could be killed."""
    proc = subprocess.Popen([str(ROOT / "raftbox"), str(ROOT / "params" / "quick.ini"),
                             "--set", "system.radius=40", "--set", "run.frames=400",
                             "-o", str(out), "--threads", "1", "--quiet"])
    try:
        meanwhile(proc)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    if proc.returncode != -signal.SIGKILL:
        pytest.skip("raftbox finished before it could be killed")


def one_line_error(r, *words):
    """A CliRunner result ``r`` is the one-line error with exit 2, naming ``words``."""
    assert r.exit_code == 2, r.output
    assert isinstance(r.exception, SystemExit)          # no traceback
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("raftan: error:"), r.output
    for w in words:
        assert w in lines[0], lines[0]


def _once(request, build):
    """Build a fixture's file once per session, even though several test modules import
    the fixture (each import is a separate fixture definition for pytest)."""
    key = request.fixturename
    if key not in _BUILT:
        _BUILT[key] = build()
    return _BUILT[key]


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory):
    if "data_dir" not in _BUILT:
        _BUILT["data_dir"] = tmp_path_factory.mktemp("raftan_data")
    return _BUILT["data_dir"]


@pytest.fixture(scope="session")
def power_run(request, data_dir):
    """Saturated band from the first frame on; R_T ~ t^0.6; front R_s ~ t^0.75."""
    def build():
        return S.band_run(data_dir / "power.h5", R_sys=140.0, R_T0=25.0, exponent=0.6,
                          front_exponent=0.75, times=np.geomspace(10.0, 100.0, 12), seed=1)
    return _once(request, build)


@pytest.fixture(scope="session")
def ramp_run(request, data_dir):
    """Peak rises from 0.45 to 0.8 (linearly in ln t) until t_jam = 30, then flat."""
    def build():
        return S.band_run(data_dir / "ramp.h5", **RAMP)
    return _once(request, build)


@pytest.fixture(scope="session")
def short_run(request, data_dir):
    """The same ramp, stopped long before jamming (t_jam = 300 > last frame at 40)."""
    def build():
        return S.band_run(data_dir / "short.h5", **{**RAMP, "R_sys": 80.0, "t_jam": 300.0,
                                                    "times": np.geomspace(10.0, 40.0, 8),
                                                    "seed": 3})
    return _once(request, build)


@pytest.fixture(scope="session")
def crack_run(request, data_dir):
    """Disordered (relaxed random) band with 7 wedge cracks of face angle 15 deg in all
    frames; the first crack straddles theta = 0."""
    def build():
        return S.band_run(data_dir / "cracks.h5", R_sys=125.0, phi_0=0.5, R_T0=60.0,
                          exponent=0.75, times=np.array([100.0, 110.0, 121.0]),
                          disorder="random",
                          crack_depth_frac=0.6, crack_theta0=0.0, seed=4, **CRACKS)
    return _once(request, build)


@pytest.fixture(scope="session")
def truncated_run(request, data_dir):
    """A run cut short while being written: 2 frames have positions only."""
    def build():
        return S.band_run(data_dir / "truncated.h5", drop_last=2, **RAMP)
    return _once(request, build)


@pytest.fixture(scope="session")
def units_run(request, data_dir):
    """Physical units given: 1 d = 50 um, 1 tau = 5e-5 s."""
    def build():
        units = {"d": 50e-6, "dgamma": 23.58e-3, "mu": 1e-3, "rho": 1e3, "length_m": 50e-6,
                 "time_s": 5e-5, "force_N": 3.9e-7, "mass_kg": 1.6e-11, "velocity_m_per_s": 1.0}
        return S.band_run(data_dir / "units.h5", units=units, **RAMP)
    return _once(request, build)


@pytest.fixture(scope="session")
def uniform_file(request, data_dir):
    def build():
        path = data_dir / "uniform.h5"
        phi = S.uniform_run(path, R_sys=60.0, phi=0.4, n_frames=2, seed=5)
        return path, phi
    return _once(request, build)


@pytest.fixture(scope="session")
def bad_files(request, data_dir):
    """Files that are not raftbox trajectories, keyed by case."""
    def build():
        out = {}
        p = data_dir / "text.h5"
        p.write_text("this is not HDF5\n")
        out["not_hdf5"] = p
        p = data_dir / "other.h5"
        with h5py.File(p, "w") as f:
            f["data"] = np.arange(10)
        out["not_raftbox"] = p
        p = data_dir / "lammps.h5"
        with h5py.File(p, "w") as f:
            f.create_group("h5md/creator").attrs["name"] = "lammps"
            f["particles/all/position/value"] = np.zeros((1, 3, 3))
        out["other_creator"] = p
        p = data_dir / "nopos.h5"
        with h5py.File(p, "w") as f:
            f.create_group("h5md/creator").attrs["name"] = "raftbox"
            f.create_group("particles/trajectory/box")
        out["no_positions"] = p
        return out
    return _once(request, build)


@pytest.fixture(scope="session")
def cut_file(request, data_dir, ramp_run):
    """The ramp file with its last 40% of bytes cut off (a copy stopped mid-transfer)."""
    def build():
        src = ramp_run.path
        data = open(src, "rb").read()
        p = data_dir / "cut.h5"
        p.write_bytes(data[: int(len(data) * 0.6)])
        return p
    return _once(request, build)


def repo_root() -> str:
    return os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

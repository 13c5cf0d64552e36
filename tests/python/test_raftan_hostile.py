"""raftan against a careless or hostile user (issue 31, items 1, 6 and 9): click's own errors
as one line, outputs that are not regular files, a damaged file whose writer was killed (SWMR
reading), the reader's checks of what it reads (trajectories, ``raftan image`` files, a sweep
point's frame count). The corpus of damaged files is test_raftan_corpus.py."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from raftan.cli import main
from raftan.errors import TrajectoryError
from raftan.io import open_trajectory
from raftan_fixtures import kill_while_writing

ROOT = Path(__file__).resolve().parents[2]


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], terminal_width=200)


def one_line(r, *words):
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("raftan: error: "), r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert "Usage:" not in r.output


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "tiny.h5"
    subprocess.run([str(ROOT / "raftbox"), str(ROOT / "params" / "quick.ini"), "--set",
                    "system.radius=12", "--set", "run.frames=4", "--threads", "1", "--quiet",
                    "-o", str(out)], check=True, timeout=300)
    return out


# --------------------------------------------------------------------------- click's errors
def test_click_usage_errors_are_one_line(tiny, tmp_path):
    folder = tmp_path / "d"
    folder.mkdir()
    one_line(run("analyze", tiny, "-q", "--json", folder), "--json", "is a directory",
             "analyze --help")
    one_line(run("export", folder, "-o", tmp_path / "x.xyz", "--format", "xyz"),
             "is a directory")
    one_line(run("analyze"), "Missing argument")
    one_line(run("nonsense"), "No such command")
    one_line(run("analyze", tiny, "--dr", "-1"), "--dr")
    one_line(run("export", tiny, "-o", tmp_path / "x.xyz", "--format", "pdb"), "--format")


def test_the_executable_prints_one_line_for_a_usage_error(tmp_path):
    raftan = Path(sys.executable).parent / "raftan"
    r = subprocess.run([str(raftan), "analyze", "x.h5", "--json", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("raftan: error: ") and "Usage" not in r.stderr


# --------------------------------------------------------------------------- outputs
@pytest.mark.parametrize("kind", ["fifo", "symlink", "dangling-symlink", "device"])
def test_force_replaces_only_regular_files(tiny, tmp_path, kind):
    target = tmp_path / "keep.json"
    target.write_text("keep me")
    node = tmp_path / "out.json"
    if kind == "fifo":
        os.mkfifo(node)
    elif kind == "symlink":
        node.symlink_to(target)
    elif kind == "dangling-symlink":
        node.symlink_to(tmp_path / "nowhere.json")
    else:
        # a copy of /dev/null's node, never the real one: broken code would replace it
        try:
            os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        except PermissionError:
            pytest.skip("making a device node needs root")
    for force in ([], ["--force"]):
        one_line(run("analyze", tiny, "-q", "--json", node, *force), str(node),
                 "not a regular file")
    assert target.read_text() == "keep me"
    if kind == "fifo":
        assert node.is_fifo()
    elif kind == "device":
        assert node.is_char_device()
    else:
        assert node.is_symlink()


# --------------------------------------------------------------------------- SWMR
def test_damaged_file_of_a_killed_writer_fails_in_seconds(tmp_path):
    """A killed raftbox leaves its file marked as being written, so it is read with SWMR
    access, whose metadata retries (sleeps doubling from 1 ns, 100 times) hung for ever on
    one damaged byte; bounded, the file is refused within seconds. Undamaged, it reads."""
    out = tmp_path / "killed.h5"

    def until_written(proc):
        deadline = time.monotonic() + 120
        while not out.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)

    kill_while_writing(out, until_written)
    assert run("info", out).exit_code == 0
    data = bytearray(out.read_bytes())
    assert data[11] & 0b101, "not marked as being written"
    data[data.index(b"OHDR") + 12] ^= 0xFF        # the root group's object header
    bad = tmp_path / "bad.h5"
    bad.write_bytes(bytes(data))
    worker = ("import sys, faulthandler; faulthandler.dump_traceback_later(60, exit=True)\n"
              "from click.testing import CliRunner\nfrom raftan.cli import main\n"
              "r = CliRunner().invoke(main, ['analyze', sys.argv[1], '-q'])\n"
              "sys.stderr.write(r.stderr); sys.exit(r.exit_code)\n")
    start = time.monotonic()
    r = subprocess.run([sys.executable, "-c", worker, str(bad)], capture_output=True,
                       text=True, timeout=120)
    assert time.monotonic() - start < 30, "not within seconds"
    assert r.returncode == 2 and r.stderr.startswith(f"raftan: error: {bad}: "), r.stderr


# --------------------------------------------------------------------------- values read
def _copy(tiny: Path, tmp_path: Path, edit) -> Path:
    p = tmp_path / "edited.h5"
    p.write_bytes(tiny.read_bytes())
    with h5py.File(p, "r+") as f:
        edit(f)
    return p


def _set(name, index, value):
    def edit(f):
        ds = f[name]
        x = ds[...]
        x[index] = value
        ds[...] = x
    return edit


@pytest.mark.parametrize("edit, words", [
    (_set("particles/trajectory/diameter", 3, 1.7e308), "damaged diameters"),
    (_set("particles/trajectory/diameter", 3, 1e6), "damaged diameters"),
    (_set("particles/trajectory/diameter", 3, np.nan), "not all finite"),
    (_set("particles/trajectory/position/time", 2, np.nan), "damaged times"),
    (lambda f: f["checkpoint"].attrs.__setitem__("frames_complete", -5), "frames_complete"),
    (lambda f: f["parameters/surfactant"].attrs.__setitem__("phi_rcp", "abc"),
     "surfactant.phi_rcp"),
    (lambda f: f["parameters/system"].attrs.__setitem__("radius", np.inf), "system.radius"),
])
def test_damaged_values_are_refused_when_opened(tiny, tmp_path, edit, words):
    p = _copy(tiny, tmp_path, edit)
    with pytest.raises(TrajectoryError, match=words):
        open_trajectory(p)
    one_line(run("analyze", p, "-q"), str(p), words)


def test_damaged_positions_are_refused_when_read(tiny, tmp_path):
    def nan_position(f):
        v = f["particles/trajectory/position/value"]
        x = v[1]
        x[4, 1] = np.nan
        v[1] = x
    p = _copy(tiny, tmp_path, nan_position)
    with open_trajectory(p) as traj:
        traj.positions(0)
        with pytest.raises(TrajectoryError, match="damaged frame 1"):
            traj.positions(1)
    one_line(run("analyze", p, "-q"), "damaged frame 1")


def test_a_declared_size_the_file_does_not_store_is_refused_before_reading(tiny, tmp_path):
    def huge(f):
        n = 400_000_000
        del f["particles/trajectory/diameter"]
        f.create_dataset("particles/trajectory/diameter", shape=(n,), dtype="<f8")
        v = f["particles/trajectory/position/value"]
        frames = v.shape[0]
        del f["particles/trajectory/position/value"]
        f.create_dataset("particles/trajectory/position/value", shape=(frames, n, 3),
                         chunks=(1, 32768, 3), dtype="<f4")
        f["parameters"].attrs["particle_count"] = n
    p = _copy(tiny, tmp_path, huge)
    one_line(run("info", p), "declares shape (400000000,)", "stores 0 bytes")


@pytest.mark.parametrize("how", ["external-storage", "external-link", "virtual"])
def test_files_that_would_read_other_files_are_refused(tiny, tmp_path, how):
    secret = tmp_path / "secret.bin"
    secret.write_bytes(np.ones(10_000).tobytes())

    def edit(f):
        n = f["particles/trajectory/diameter"].shape[0]
        del f["particles/trajectory/diameter"]
        if how == "external-storage":
            f.create_dataset("particles/trajectory/diameter", shape=(n,), dtype="<f8",
                             external=[(str(secret), 0, h5py.h5f.UNLIMITED)])
        elif how == "external-link":
            with h5py.File(tmp_path / "other.h5", "w") as g:
                g["d"] = np.ones(n)
            f["particles/trajectory/diameter"] = h5py.ExternalLink(str(tmp_path / "other.h5"),
                                                                   "/d")
        else:
            with h5py.File(tmp_path / "other.h5", "w") as g:
                g["d"] = np.ones(n)
            layout = h5py.VirtualLayout(shape=(n,), dtype="<f8")
            layout[:] = h5py.VirtualSource(str(tmp_path / "other.h5"), "d", shape=(n,))
            f["particles/trajectory"].create_virtual_dataset("diameter", layout)
    p = _copy(tiny, tmp_path, edit)
    one_line(run("analyze", p, "-q"), "refused", "raftbox never writes")


def _image_file(path: Path, **damage) -> Path:
    """A minimal ``raftan image`` result file (4 frames, 10 bins), with ``damage`` replacing
    its datasets."""
    data = {"time": np.arange(1.0, 5.0), "frame_index": np.arange(4),
            "profile/r_edges": np.arange(11.0), "profile/phi": np.full((4, 10), 0.4),
            "map/r_edges": np.arange(11.0), "map/phi": np.zeros((4, 10, 8), np.uint8)}
    data.update(damage)
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "raftan-image"
        for name, value in data.items():
            f[name] = value
    return path


@pytest.mark.parametrize("damage, words", [
    ({"time": np.array([1.0, np.nan, 3.0, 4.0])}, "frame times"),
    ({"time": np.array([1.0, 3.0, 2.0, 4.0])}, "frame times"),
    ({"profile/r_edges": np.array([0.0, 1.0, np.inf, 3.0, 4, 5, 6, 7, 8, 9, 10])},
     "profile/r_edges"),
    ({"profile/phi": np.full((4, 7), 0.4)}, "profile/phi has shape"),
])
def test_a_damaged_image_result_file_is_refused(tmp_path, damage, words):
    with open_trajectory(_image_file(tmp_path / "clean.h5")) as rec:
        assert rec.n_frames == 4
        assert rec.profiles(1.0)[1].shape == (4, 10)
    with pytest.raises(TrajectoryError, match=words):
        open_trajectory(_image_file(tmp_path / "bad.h5", **damage))


def test_damaged_image_profiles_are_refused_when_read(tmp_path):
    phi = np.full((4, 10), 0.4)
    phi[2, 3] = np.nan
    with open_trajectory(_image_file(tmp_path / "bad.h5", **{"profile/phi": phi})) as rec:
        with pytest.raises(TrajectoryError, match="not all finite"):
            rec.profiles(1.0)


@pytest.mark.parametrize("where, value", [("run", "six"), ("parameters", "many")])
def test_sweep_takes_a_damaged_frame_count_as_a_point_to_rerun(tiny, tmp_path, where, value):
    from raftan.sweep.file import RaftboxKeys
    from raftan.sweep.run import trajectory_problem

    keys = RaftboxKeys.from_raftbox(str(ROOT / "raftbox"))
    assert trajectory_problem(tiny, {}, keys) is None
    group, key = ("parameters/run", "frames") if where == "run" else ("parameters",
                                                                       "step_count")
    p = _copy(tiny, tmp_path, lambda f: f[group].attrs.__setitem__(key, value))
    kind, why = trajectory_problem(p, {}, keys)
    assert kind == "incomplete" and "damaged run.frames or step_count" in why

"""raftbox against a careless or hostile user (issue 31): two runs on one output, links planted
where raftbox writes, a nearly full disk, extreme values inside the ranges, NUL bytes and FIFOs
as input, a corrupt checkpoint. Each case ends at once with its documented exit status and one
line, never a crash or a hang, and never writes through a link or labels one run's frames with
another run's parameters."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
QUICK = ROOT / "params" / "quick.ini"

# 0.1 s of simulation, 8 frames.
TINY = "[system]\nradius = 25\nseed = 3\n[run]\nstop_time = 6\nstop_front_fraction = 0\nframes = 8\n"


def run(*args: str, timeout: float = 120, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([str(RAFTBOX), *args], capture_output=True, text=True, timeout=timeout, **kwargs)


def one_line(result: subprocess.CompletedProcess) -> str:
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr, result.stderr
    return result.stderr


def leftovers(folder: Path) -> list[str]:
    """Temporary files raftbox left in folder."""
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


# ---------------------------------------------------------------------------- two runs, one path

def race(ini: Path, out: Path, *extra: str) -> list[tuple[str, subprocess.CompletedProcess]]:
    """Two runs of ini that differ in dgamma (3 and 6), started at the same moment on out."""
    procs = []
    for dgamma in ("3", "6"):
        procs.append((dgamma, subprocess.Popen(
            [str(RAFTBOX), str(ini), "-o", str(out), "--quiet", "--threads", "1", "--set",
             f"surfactant.dgamma={dgamma}", *extra], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)))
    results = []
    for dgamma, proc in procs:
        _, stderr = proc.communicate(timeout=120)
        results.append((dgamma, subprocess.CompletedProcess(proc.args, proc.returncode, "", stderr)))
    return results


def check_labelled_by(out: Path, dgamma: str, frames: int) -> None:
    """out is whole (an ordinary HDF5 reader opens it: closed after the run), complete, and the
    frames, /parameters and command line are all the winner's."""
    with h5py.File(out, "r") as f:
        assert f["checkpoint"].attrs["completed"] == 1
        assert f["checkpoint"].attrs["frames_complete"] == frames
        assert f["particles/trajectory/position/value"].shape[0] == frames
        assert f["parameters/surfactant"].attrs["dgamma"] == float(dgamma)
        assert f"surfactant.dgamma={dgamma}" in f["parameters"].attrs["command_line"]
        # The front law R_s ~ dgamma^(1/2) t^(3/4): the frames were made with this dgamma.
        t = f["observables/front_radius/time"][-1]
        front = f["observables/front_radius/value"][-1]
        np.testing.assert_allclose(front, 0.94 * float(dgamma) ** 0.5 * t ** 0.75, rtol=1e-9)


@pytest.mark.parametrize("force", [False, True])
def test_two_runs_on_one_path_one_wins_the_other_exits_2(tmp_path, force):
    """10 races of two writers on one path: exactly one wins, the other exits 2 with one line
    before writing anything, and the file is whole and labelled by the winner's own run. With
    --force the path holds an old trajectory, which the winner replaces; the winner's run lasts
    0.5 s, so that the loser always finds it running."""
    text = TINY if not force else TINY.replace("stop_time = 6", "stop_time = 40")
    ini = tmp_path / "race.ini"
    ini.write_text(text)
    extra = ("--force",) if force else ()
    for k in range(10):
        folder = tmp_path / f"race{k}"
        folder.mkdir()
        out = folder / "s.h5"
        if force:
            assert run(str(ini), "-o", str(out), "--quiet", "--set", "surfactant.dgamma=1").returncode == 0
        results = race(ini, out, *extra)
        codes = sorted(r.returncode for _, r in results)
        assert codes == [0, 2], [(d, r.returncode, r.stderr) for d, r in results]
        winner = next(d for d, r in results if r.returncode == 0)
        loser = next(r for _, r in results if r.returncode == 2)
        message = one_line(loser)
        assert message.startswith("-o: error: run.output: ") and f'(got "{out}"' in message, message
        check_labelled_by(out, winner, 8)
        assert sorted(p.name for p in folder.iterdir()) == ["s.h5"]


# ---------------------------------------------------------------------------- links

def test_no_link_planted_where_raftbox_writes_is_followed(tmp_path):
    """Symbolic and hard links to another file, planted at the temporary name of raftbox before
    0.3 (OUT.h5.part) and at the output itself, never make raftbox write that file. (Links at
    the random temporary names are tested in tests/c/test_output.c.)"""
    ini = tmp_path / "tiny.ini"
    ini.write_text(TINY)
    victim = tmp_path / "victim.txt"
    for kind in ("symlink", "hardlink"):
        for at, force in (("part", False), ("out", False), ("out", True)):
            folder = tmp_path / f"{kind}-{at}-{force}"
            folder.mkdir()
            victim.write_text("precious")
            out = folder / "o.h5"
            planted = folder / "o.h5.part" if at == "part" else out
            (planted.symlink_to if kind == "symlink" else planted.hardlink_to)(victim)
            result = run(str(ini), "-o", str(out), "--quiet", *(["--force"] if force else []))
            assert victim.read_text() == "precious", (kind, at, force)
            if at == "out" and not force:
                assert result.returncode == 2 and "run.output: the file exists" in one_line(result)
                continue
            assert result.returncode == 0, (kind, at, force, result.stderr)
            assert not out.is_symlink() and h5py.is_hdf5(out)
            if at == "part":
                assert planted.read_text() == "precious"
            assert leftovers(folder) == (["o.h5.part"] if at == "part" else [])
    # A dangling link at the output: without --force it is a file that exists, with --force it
    # is replaced and its target never created.
    folder = tmp_path / "dangling"
    folder.mkdir()
    out = folder / "o.h5"
    out.symlink_to(tmp_path / "nowhere.txt")
    result = run(str(ini), "-o", str(out), "--quiet")
    assert result.returncode == 2 and "run.output: the file exists" in one_line(result)
    assert run(str(ini), "-o", str(out), "--quiet", "--force").returncode == 0
    assert not out.is_symlink() and not (tmp_path / "nowhere.txt").exists()


# ---------------------------------------------------------------------------- a full disk

def check_full(result: subprocess.CompletedProcess, out: Path, cause: str) -> None:
    """Exit 1 with one line, no crash, no temporary file, and a file left (when the layout was
    written) that opens and does not claim to be complete."""
    assert result.returncode == 1, (result.returncode, result.stderr)
    message = one_line(result)
    assert message.startswith(f"{out}: error: cannot write ") and cause in message, message
    assert leftovers(out.parent) == []
    if out.exists():
        with h5py.File(out, "r", swmr=True) as f:
            assert f["checkpoint"].attrs["completed"] == 0


# File sizes around the layout (about 90 KB for TINY's 550 disks: superblock, parameters,
# checkpoint) and its first frames (20 to 30 KB each).
LIMITS_KB = (0, 1, 4, 16, 40, 64, 90, 120, 150, 170)


def test_files_cut_short_by_a_size_limit_exit_1_without_a_crash(tmp_path):
    """RLIMIT_FSIZE makes every write past the limit fail (EFBIG), as a full disk does, without
    root: at every size, in the layout or in a frame, exit 1 with one line and no temporary file."""
    ini = tmp_path / "tiny.ini"
    ini.write_text(TINY)
    for kb in LIMITS_KB:
        folder = tmp_path / f"limit{kb}"
        folder.mkdir()
        out = folder / "o.h5"

        def limit(size=kb * 1024):
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # else the first write past it kills
            resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))

        result = run(str(ini), "-o", str(out), "--quiet", "--threads", "1", preexec_fn=limit)
        check_full(result, out, "(File too large)")


def test_a_nearly_full_disk_exits_1_without_a_crash(small_tmpfs, tmp_path):
    tiny_disk = small_tmpfs("4M")
    ini = tmp_path / "tiny.ini"
    ini.write_text(TINY)
    out = tiny_disk / "o.h5"
    filler = tiny_disk / "filler"
    for kb in LIMITS_KB:
        for p in tiny_disk.iterdir():
            p.unlink()
        available = os.statvfs(tiny_disk).f_bavail * os.statvfs(tiny_disk).f_frsize
        filler.write_bytes(b"\0" * max(available - kb * 1024, 0))
        result = run(str(ini), "-o", str(out), "--quiet", "--threads", "1")
        check_full(result, out, "(No space left on device)")


# ---------------------------------------------------------------------------- extreme values

EXTREME = {
    # --set: (the key blamed, what the message says)
    "run.dt=1e-300": ("run.dt", "the run would take 5.48e+300 steps"),
    "run.dt=1e-10": ("run.dt", "the run would take 5.48e+10 steps"),
    "run.dt=1e-15": ("run.dt", "the run would take 5.48e+15 steps"),
    "run.dt=1e-19": ("run.dt", "the run would take 5.48e+19 steps"),
    "run.front_step=1e-12": ("run.front_step", "the run would take 5.49e+12 steps"),
    "run.stop_time=1e9": ("run.stop_time", "the run would take"),
    "system.mass=1e-100": ("system.mass", "out of range"),
    "system.mass=1e-200": ("system.mass", "out of range"),
    "system.mass=1e-300": ("system.mass", "out of range"),
}


@pytest.mark.parametrize("engine", ["box2d", "reference"])
@pytest.mark.parametrize("case", sorted(EXTREME))
def test_extreme_values_are_refused_before_the_set_up(tmp_path, case, engine):
    """A 10 d raft (t = 0.52 .. 6 tau) with a step, front step, span or mass that no run can
    take: exit 2 with the key's place, before the set-up (with R_sys = 400 d, whose placement
    takes minutes, within seconds)."""
    key, fragment = EXTREME[case]
    section, name = key.split(".")
    setting = case.split(".", 1)[1].replace("=", " = ")
    lines = ["[system]", "radius = 10", "seed = 3", *([setting] if section == "system" else []),
             "[run]", "stop_front_fraction = 0", "frames = 8", *([] if name == "stop_time" else ["stop_time = 6"]),
             *([setting] if section == "run" else [])]
    ini = tmp_path / "x.ini"
    ini.write_text("\n".join(lines) + "\n")
    line = lines.index(setting) + 1
    out = tmp_path / "x.h5"
    result = run(str(ini), "-o", str(out), "--engine", engine, "--quiet", timeout=30)
    assert result.returncode == 2, result.stderr
    assert one_line(result).startswith(f"{ini}:{line}: error: {key}: {fragment}"), result.stderr
    assert not out.exists() and leftovers(tmp_path) == []
    if name != "mass":
        started = time.monotonic()
        result = run(str(ini), "-o", str(out), "--engine", engine, "--set", "system.radius=400", timeout=30)
        assert result.returncode == 2 and time.monotonic() - started < 10, result.stderr


@pytest.mark.parametrize("engine", ["box2d", "reference"])
def test_the_smallest_mass_in_the_range_moves_the_raft(tmp_path, engine):
    """system.mass = 1e-6, the range's floor, runs and moves the disks (Box2D at 1e-300 moved
    none): at least half as far on average as with the default mass."""
    ini = tmp_path / "x.ini"
    ini.write_text(TINY.replace("radius = 25", "radius = 6").replace("stop_time = 6", "stop_time = 1.5"))
    moved = []
    for mass in ("1", "1e-6"):
        out = tmp_path / f"m{mass}.h5"
        result = run(str(ini), "-o", str(out), "--engine", engine, "--quiet", "--set", f"system.mass={mass}",
                     timeout=300)
        assert result.returncode == 0, result.stderr
        with h5py.File(out, "r") as f:
            position = f["particles/trajectory/position/value"][()]
        assert np.isfinite(position).all()
        moved.append(np.hypot(*(position[-1, :, :2] - position[0, :, :2]).T).mean())
    assert moved[0] > 0.01 and moved[1] > 0.5 * moved[0], moved


# ---------------------------------------------------------------------------- NUL bytes, FIFOs

def test_nul_bytes_in_the_ini_are_an_error_with_file_and_line(tmp_path):
    cases = {
        "leading.ini": (b"[system]\n\0\0\0\0phi_init = 0.9\n", 2, 1),
        "inside.ini": (b"[system]\nradius = 10\0junk\n", 2, 12),
        "zeros.ini": (b"\0" * 100000, 1, 1),
        "last.ini": (b"[system]\nradius = 10\n[run]\nframes = 8\0", 4, 11),
    }
    for name, (data, line, column) in cases.items():
        ini = tmp_path / name
        ini.write_bytes(data)
        result = run(str(ini), "-o", str(tmp_path / "x.h5"), timeout=10)
        assert result.returncode == 2, (name, result.stderr)
        assert one_line(result) == f"{ini}:{line}: error: NUL byte in the line (got one at column {column}, " \
                                   f"expected text)\n", name
    assert not (tmp_path / "x.h5").exists()


def test_devices_and_fifos_are_refused_at_once(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for args, message in (
            (["/dev/zero"], "/dev/zero: error: cannot read the parameter file (not a regular file"),
            ([str(fifo)], f"{fifo}: error: cannot read the parameter file (not a regular file"),
            (["--resume", str(fifo)], f"{fifo}: error: --resume: not a regular file (got a FIFO"),
            (["--resume", "/dev/zero"], "/dev/zero: error: --resume: not a regular file (got a FIFO")):
        result = run(*args, "-o", str(tmp_path / "x.h5"), timeout=10) if args[0] != "--resume" else \
            run(*args, timeout=10)
        assert result.returncode == 2 and one_line(result).startswith(message), (args, result.stderr)
    ini = tmp_path / "tiny.ini"
    ini.write_text(TINY)
    out = tmp_path / "fifo.h5"
    os.mkfifo(out)
    result = run(str(ini), "-o", str(out), "--force", timeout=10)
    assert result.returncode == 2
    assert one_line(result) == f'-o: error: run.output: not a regular file (got "{out}", a FIFO, socket or device)\n'


# ---------------------------------------------------------------------------- a corrupt checkpoint

@pytest.fixture
def interrupted(tmp_path) -> Path:
    """quick.ini at R_sys = 30 d, stopped by SIGINT once 3 frames are written."""
    out = tmp_path / "run.h5"
    proc = subprocess.Popen([str(RAFTBOX), str(QUICK), "--set", "system.radius=30", "--set", "run.frames=200",
                             "--set", "run.frame_spacing=linear", "--threads", "1", "--quiet", "-o", str(out)],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            with h5py.File(out, "r", swmr=True, locking=False) as f:
                if f["checkpoint"].attrs["frames_complete"] >= 3:
                    break
        except (OSError, KeyError):
            pass
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 130
    return out


CORRUPT = {
    # name: (dataset under the last frame's slot, or a trajectory path; index; value; message)
    "all positions NaN": ("position", slice(None), np.nan, "got x = nan for particle 0, expected a finite value"),
    "one position NaN": ("position", (7, 1), np.nan, "got y = nan for particle 7, expected a finite value"),
    "an infinite velocity": ("velocity", (5, 0), np.inf, "got vx = inf for particle 5, expected a finite value"),
    "a NaN angle": ("angle", 2, np.nan, "got angle = nan for particle 2"),
    "a negative diameter": ("/particles/trajectory/diameter", 4, -1.0,
                            "got diameter = -1 for particle 4, expected a finite positive value"),
    "a zero mass": ("/particles/trajectory/mass", 9, 0.0, "got mass = 0 for particle 9, expected a finite positive"),
}


def test_resume_of_a_corrupt_state_is_exit_2_at_load(interrupted, tmp_path):
    with h5py.File(interrupted, "r") as f:
        frames = int(f["checkpoint"].attrs["frames_complete"])
    for name, (dataset, index, value, message) in CORRUPT.items():
        copy = tmp_path / f"{name.replace(' ', '_')}.h5"
        copy.write_bytes(interrupted.read_bytes())
        with h5py.File(copy, "r+") as f:
            target = f[dataset] if dataset.startswith("/") else f[f"checkpoint/slot{(frames - 1) % 2}/{dataset}"]
            data = target[()]
            data[index] = value
            target[...] = data
        before = copy.read_bytes()
        result = run("--resume", str(copy), "--quiet", timeout=60)
        assert result.returncode == 2, (name, result.returncode, result.stderr)
        assert one_line(result).startswith(
            f"{copy}: error: --resume: the state of frame {frames - 1} is corrupt ({message}"), (name, result.stderr)
        assert copy.read_bytes() == before, name
    assert run("--resume", str(interrupted), "--quiet").returncode == 0


# ---------------------------------------------------------------------------- where run.output is

def test_run_output_errors_name_the_key_s_file_and_line(tmp_path):
    """WHERE is the INI line, -o or --set that gave run.output; the path is what was got."""
    ini = tmp_path / "x.ini"
    ini.write_text(TINY + "\n\noutput = /dev/null\n")
    line = ini.read_text().splitlines().index("output = /dev/null") + 1
    result = run(str(ini))
    assert result.returncode == 2
    assert one_line(result) == (f'{ini}:{line}: error: run.output: not an HDF5 file name (got "/dev/null", '
                                f'expected a name ending in .h5, .hdf5 or .h5md)\n')
    existing = tmp_path / "old.h5"
    existing.write_bytes(b"old")
    for args, where in (([f"--set", f"run.output={existing}"], "--set"), (["-o", str(existing)], "-o")):
        result = run(str(ini), *args)
        assert result.returncode == 2
        assert one_line(result).startswith(f'{where}: error: run.output: the file exists (got "{existing}"')
    ini.write_text(TINY + f"output = {tmp_path / 'missing' / 'x.h5'}\n")
    result = run(str(ini))
    assert result.returncode == 2
    assert one_line(result).startswith(f"{ini}:8: error: run.output: cannot create the file in {tmp_path / 'missing'}")
    assert existing.read_bytes() == b"old"

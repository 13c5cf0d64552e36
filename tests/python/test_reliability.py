"""Reliability of raftbox: bad input never runs or touches a file, interruptions lose nothing,
interrupted runs resume, and a seed gives the same bytes for any thread count.

Kills, signals and resumes act on tiny runs with frequent frames; the physical comparison of a
resumed run uses params/quick.ini and raftan compare with the cross-model tolerances."""
from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from raftan.io import open_trajectory

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
RAFTAN = ROOT / ".venv" / "bin" / "raftan"
QUICK = ROOT / "params" / "quick.ini"

TINY = "[system]\nradius = 25\nseed = 3\n[run]\nstop_time = 6\nstop_front_fraction = 0\nframes = 8\n"
# About 0.3 s of simulation with a frame every 2 steps: signals and kills land between frames,
# inside frames and during flushes alike.
BUSY = ["--set", "system.radius=30", "--set", "run.frames=200", "--set", "run.frame_spacing=linear",
        "--threads", "1", "--quiet"]
# The cross-model tolerances (tests/cross/cross_runs.py); t*, N and alpha are judged there, not
# here: on one seed of a raft this small they scatter by more than the tolerance with the seed.
COMPARE = ["--fit-from", "1", "--tol-phi", "0.05", "--tol-front", "0.03", "--tol-phi-star", "0.03",
           "--tol-t-star", "1e9", "--tol-n", "1e9", "--tol-alpha", "1e9"]

SERIES = ("particles/trajectory/position", "particles/trajectory/velocity", "observables/front_radius",
          "observables/drag_coefficient", "observables/max_overlap")


def run(*args: str, timeout: float = 600, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([str(RAFTBOX), *args], capture_output=True, text=True, timeout=timeout, **kwargs)


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([str(RAFTBOX), *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def write_ini(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def frames_complete(path: Path) -> int:
    """/checkpoint@frames_complete as a reader sees it now (0 before the file exists)."""
    try:
        with h5py.File(path, "r", swmr=True, locking=False) as f:
            return int(f["checkpoint"].attrs["frames_complete"])
    except (OSError, KeyError):
        return 0


def wait_for_frames(proc: subprocess.Popen, path: Path, count: int) -> None:
    deadline = time.monotonic() + 120
    while frames_complete(path) < count:
        assert proc.poll() is None, f"raftbox ended before frame {count}: {proc.stderr.read()}"
        assert time.monotonic() < deadline
        time.sleep(0.01)


def interrupt(args: list[str], path: Path, after_frames: int, signum: int) -> subprocess.CompletedProcess:
    """Runs raftbox with args and sends signum once after_frames frames are complete."""
    proc = start(*args)
    wait_for_frames(proc, path, after_frames)
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, "", stderr)


def series(path: Path, name: str = "particles/trajectory/position") -> dict[str, np.ndarray]:
    with h5py.File(path, "r", swmr=True) as f:
        return {k: f[f"{name}/{k}"][()] for k in ("step", "time", "value")}


def checkpoint_status(path: Path) -> dict:
    with h5py.File(path, "r", swmr=True) as f:
        attrs = dict(f["checkpoint"].attrs)
    attrs["stop_reason"] = attrs["stop_reason"].decode()
    return attrs


# ---------------------------------------------------------------------------- bad input

BAD_INPUT = {
    # name: (INI text, extra options, expected fragment: file:line: error: key)
    "double_type": ("[system]\nradius = big\n", [], ":2: error: system.radius: not a number"),
    "double_range": ("[forces]\n\nattraction = -1\n", [], ":3: error: forces.attraction: out of range"),
    "int_type": ("[run]\nframes = 2.5\n", [], ":2: error: run.frames: not an integer"),
    "int_range": ("[run]\nframes = 1\n", [], ":2: error: run.frames: out of range"),
    "seed_range": ("[system]\nseed = 4294967296\n", [], ":2: error: system.seed: out of range"),
    "bool": ("[box2d]\nsleep = sometimes\n", [], ":2: error: box2d.sleep: not a boolean"),
    "choice": ("[run]\nframe_spacing = cubic\n", [], ":2: error: run.frame_spacing: unknown choice"),
    "engine": ("[run]\nengine = physx\n", [], ":2: error: run.engine: unknown engine"),
    "path": ("[run]\noutput = ;x.h5\n", [], ":2: error: run.output: invalid path"),
    "unknown_key": ("[system]\nradios = 100\n", [], ":2: error: system.radios: unknown key"),
    "unknown_section": ("[sistem]\nradius = 100\n", [], ":2: error: [sistem] radius: unknown section"),
    "duplicate_key": ("[system]\nseed = 1\n[run]\n[system]\nseed = 2\n", [], ":5: error: system.seed: key given twice"),
    "syntax": ("[system]\nradius 100\n", [], ":2: error: syntax error"),
    "long_line": ("[run]\noutput = " + "a" * 300 + "\n", [], ":2: error: line too long"),
    "nan": ("[system]\nphi_init = nan\n", [], ":2: error: system.phi_init: not a number"),
    "phi_too_high": ("[system]\nphi_init = 0.95\n", [], ":2: error: system.phi_init: out of range"),
    "phi_above_rcp": ("[system]\nphi_init = 0.6\n[surfactant]\nphi_rcp = 0.55\n", [],
                      ":2: error: system.phi_init: at or above close packing"),
    "radius_too_small": ("[system]\nradius = 4\n", [], ":2: error: system.radius: out of range"),
    "front_too_small": ("[system]\nradius = 10\n[run]\nstop_front_fraction = 0.05\n", [],
                        ":4: error: run.stop_front_fraction: the run would end before it starts"),
    "unstable_dt": ("[system]\nradius = 10\n[run]\nengine = reference\ndt = 0.05\n", [],
                    ":5: error: run.dt: unstable for the reference engine"),
    "no_stop": ("[run]\nstop_front_fraction = 0\n", [], ":2: error: run.stop_time, run.stop_front_fraction"),
    "set": (TINY, ["--set", "system.phi_init=0.75"], "--set: error: system.phi_init: out of range"),
    "set_malformed": (TINY, ["--set", "phi_init=0.3"], "--set: error: phi_init=0.3: malformed override"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUT))
def test_bad_input_exits_2_names_file_line_key_and_touches_nothing(tmp_path, case):
    text, extra, fragment = BAD_INPUT[case]
    ini = write_ini(tmp_path / "bad.ini", text)
    out = tmp_path / "precious.h5"
    out.write_bytes(b"precious results")
    # --force: even a run allowed to replace the file must not touch it when the input is bad.
    result = run(str(ini), "-o", str(out), "--force", "--threads", "1", *extra)
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    if fragment.startswith(":"):
        assert f"{ini}{fragment}" in result.stderr
    else:
        assert fragment in result.stderr
    assert out.read_bytes() == b"precious results"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ini", "precious.h5"]


def test_missing_and_unreadable_parameter_files(tmp_path):
    for path, message in ((tmp_path / "none.ini", "cannot open the parameter file (No such file"),
                          (tmp_path, "cannot read the parameter file (Is a directory)")):
        result = run(str(path), "-o", str(tmp_path / "x.h5"))
        assert result.returncode == 2 and f"{path}: error: {message}" in result.stderr
        assert result.stderr.count("\n") == 1
    assert not (tmp_path / "x.h5").exists()


# ---------------------------------------------------------------------------- signals

@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_finishes_the_frame_closes_and_exits_128_plus_n(tmp_path, signum, code):
    out = tmp_path / "run.h5"
    result = interrupt([str(QUICK), *BUSY, "-o", str(out)], out, 5, signum)
    assert result.returncode == code, result.stderr
    name = signal.Signals(signum).name
    assert result.stderr.count("\n") == 1
    assert f"run: interrupted by {name}" in result.stderr and f"raftbox --resume {out}" in result.stderr
    # Closed cleanly: an ordinary HDF5 reader (no SWMR) opens it.
    with h5py.File(out, "r") as f:
        status = f["checkpoint"].attrs
        frames = int(status["frames_complete"])
        assert status["completed"] == 0
        assert status["stop_reason"].decode().startswith(f"interrupted by {name} at step ")
        for name_ in SERIES:
            for key in ("step", "time", "value"):
                assert f[f"{name_}/{key}"].shape[0] == frames
        assert frames >= 5
        position = f["particles/trajectory/position/value"][()]
        step = f["particles/trajectory/position/step"][()]
        time_ = f["particles/trajectory/position/time"][()]
        t_start, t_end = f["parameters"].attrs["t_start"], f["parameters"].attrs["t_end"]
    # Every frame written is there and whole: at its scheduled time (linear spacing over the
    # 200 frames of BUSY), no fill values.
    np.testing.assert_allclose(time_, t_start + (t_end - t_start) * np.arange(frames) / 199, rtol=1e-12)
    assert np.all(np.diff(step) > 0)
    assert np.all(np.abs(position[:, :, :2]).max(axis=(1, 2)) > 1.0)


def test_interrupted_run_reports_the_time_split_of_the_steps_it_made(tmp_path):
    out = tmp_path / "run.h5"
    result = interrupt([str(QUICK), *[a for a in BUSY if a != "--quiet"], "-o", str(out)], out, 5, signal.SIGTERM)
    assert result.returncode == 143, result.stderr
    lines = result.stderr.splitlines()
    split = [line for line in lines if line.startswith("raftbox: time split: steps ")]
    assert len(split) == 1 and lines[-1].startswith("run: interrupted by SIGTERM"), result.stderr
    steps, solver = (float(v) for v in re.match(r"raftbox: time split: steps (\S+) s = contact solver (\S+) s",
                                                  split[0]).groups())
    assert 0.0 < solver < steps


def test_sigkill_at_20_random_moments_leaves_readable_files(tmp_path):
    rng = random.Random(20)
    reference = tmp_path / "uninterrupted.h5"
    started = time.monotonic()
    assert run(str(QUICK), *BUSY, "-o", str(reference)).returncode == 0
    duration = time.monotonic() - started
    expected = series(reference)
    killed = []
    for k in range(20):
        out = tmp_path / f"killed{k}.h5"
        proc = start(str(QUICK), *BUSY, "-o", str(out))
        while not out.exists() and proc.poll() is None:
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, duration))
        proc.kill()
        proc.communicate()
        finished = proc.returncode == 0  # the kill came after the end
        # The documented rule: the first frames_complete frames of every series are whole.
        with h5py.File(out, "r", swmr=True) as f:
            n = int(f["checkpoint"].attrs["frames_complete"])
            for name in SERIES:
                for key in ("step", "time", "value"):
                    assert f[f"{name}/{key}"].shape[0] >= n, (k, name, key)
            got = {key: f[f"particles/trajectory/position/{key}"][:n] for key in ("step", "time", "value")}
            if n:
                slot = f[f"checkpoint/slot{(n - 1) % 2}"]
                assert slot.attrs["frame"] == n - 1
                np.testing.assert_array_equal(slot["position"][()].astype(np.float32), got["value"][-1, :, :2])
        np.testing.assert_array_equal(got["step"], expected["step"][:n])
        np.testing.assert_array_equal(got["time"], expected["time"][:n])
        assert np.all(np.abs(got["value"][:, :, :2]).max(axis=(1, 2)) > 1.0) if n else True
        with open_trajectory(out) as trajectory:
            assert trajectory.n_frames == n
            # A kill that lands between the last flush and the exit leaves a complete file.
            assert trajectory.completed is finished or (trajectory.completed and n == expected["step"].size)
        killed.append((n, out))
    # The kills spread over the run: on a loaded machine the start-up takes a larger share of the
    # time and more kills land before the first frame, but several must land between frames.
    counts = sorted(n for n, _ in killed)
    assert len({n for n in counts if 0 < n < 200}) >= 5, counts

    # A killed file resumes (its writer's mark cleared) to the uninterrupted run's frames and times.
    n, out = next((n, path) for n, path in killed if 0 < n < 200)
    result = run("--resume", str(out), "--threads", "1", "--quiet")
    assert result.returncode == 0, result.stderr
    resumed = series(out)
    np.testing.assert_array_equal(resumed["step"], expected["step"])
    np.testing.assert_array_equal(resumed["time"], expected["time"])
    np.testing.assert_array_equal(resumed["value"][:n], expected["value"][:n])
    assert checkpoint_status(out)["completed"] == 1


# ---------------------------------------------------------------------------- resume

@pytest.fixture(scope="module")
def quick_pair(quick, tmp_path_factory):
    """quick.ini uninterrupted (the session's run, 2 threads), and interrupted before jamming
    (t ~ 20 tau, t* ~ 32 tau) on 1 thread, then resumed on 2."""
    full, resumed = quick, tmp_path_factory.mktemp("resume") / "resumed.h5"
    result = interrupt([str(QUICK), "-o", str(resumed), "--threads", "1", "--quiet"], resumed, 38, signal.SIGINT)
    assert result.returncode == 130, result.stderr
    interrupted_at = frames_complete(resumed)
    result = run("--resume", str(resumed), "--threads", "2")
    assert result.returncode == 0, result.stderr
    assert f"raftbox: resuming {resumed}" in result.stderr
    return full, resumed, interrupted_at


def test_resumed_run_has_the_frames_and_times_of_an_uninterrupted_one(quick_pair):
    full, resumed, interrupted_at = quick_pair
    assert 38 <= interrupted_at < 60
    for name in SERIES:
        a, b = series(full, name), series(resumed, name)
        np.testing.assert_array_equal(a["step"], b["step"])
        np.testing.assert_array_equal(a["time"], b["time"])
        assert a["value"].shape == b["value"].shape
    # Up to the interruption the frames are the same bytes.
    a, b = series(full), series(resumed)
    assert a["value"][:interrupted_at].tobytes() == b["value"][:interrupted_at].tobytes()
    status = checkpoint_status(resumed)
    assert status["completed"] == 1 and status["resume_count"] == 1 and status["stop_reason"] == "completed"
    # SWMR as the readers above: a handle that HDF5 keeps from a failed open of the watcher
    # (frames_complete, while raftbox wrote) refuses an open with another SWMR flag.
    with h5py.File(full, "r", swmr=True) as f, h5py.File(resumed, "r", swmr=True) as g:
        for key in ("t_start", "t_end", "dt", "step_count", "particle_count"):
            assert f["parameters"].attrs[key] == g["parameters"].attrs[key]
        # The same run but for its file name.
        configs = [h["parameters"].attrs["config"].replace(str(h.filename), "OUT") for h in (f, g)]
        assert configs[0] == configs[1]


def test_resumed_run_agrees_physically_within_the_cross_model_tolerances(quick_pair):
    full, resumed, _ = quick_pair
    result = subprocess.run([str(RAFTAN), "compare", "-q", "--json", "-", *COMPARE, str(full), str(resumed)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = {row["quantity"]: row for row in json.loads(result.stdout)["rows"]}
    for quantity in ("phi_final", "R_L", "R_T", "phi_star"):
        assert rows[quantity]["ok"] is True, rows[quantity]


def test_reference_engine_resumes_to_the_same_trajectory(tmp_path):
    """The reference engine's state is all in the checkpoint (float64): the resumed run follows
    the uninterrupted one to float32 resolution (its storage order, re-sorted by cell on resume,
    could only change the last bits of the force sums)."""
    ini = write_ini(tmp_path / "ref.ini", "[system]\nradius = 25\nseed = 3\n[run]\nengine = reference\n"
                    "stop_time = 8\nstop_front_fraction = 0\nframes = 40\nframe_spacing = linear\n")
    full, resumed = tmp_path / "full.h5", tmp_path / "resumed.h5"
    assert run(str(ini), "-o", str(full), "--threads", "1", "--quiet").returncode == 0
    result = interrupt([str(ini), "-o", str(resumed), "--threads", "1", "--quiet"], resumed, 15, signal.SIGTERM)
    assert result.returncode == 143, result.stderr
    assert run("--resume", str(resumed), "--threads", "2", "--quiet").returncode == 0
    a, b = series(full), series(resumed)
    np.testing.assert_array_equal(a["step"], b["step"])
    np.testing.assert_array_equal(a["time"], b["time"])
    np.testing.assert_allclose(b["value"], a["value"], rtol=0, atol=1e-4)


def test_resume_refuses_what_it_cannot_continue(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    done = tmp_path / "done.h5"
    assert run(str(ini), "-o", str(done), "--quiet").returncode == 0
    before = done.read_bytes()
    cases = [
        (["--resume", str(done)], "the run completed; there is nothing to resume"),
        (["--resume", str(ini)], "not an HDF5 file"),
        (["--resume", str(tmp_path / "none.h5")], "cannot open the trajectory"),
        (["--resume", str(done), str(ini)], "--resume takes no RUN.ini"),
        (["--resume", str(done), "--set", "system.seed=2"], "--resume takes no RUN.ini, --set"),
    ]
    for args, message in cases:
        result = run(*args)
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
        assert result.stderr.count("\n") == 1
    assert done.read_bytes() == before


def test_resume_refuses_a_run_that_is_still_going(tmp_path):
    out = tmp_path / "live.h5"
    proc = start(str(QUICK), "--threads", "1", "--quiet", "-o", str(out))  # several seconds
    try:
        wait_for_frames(proc, out, 2)
        result = run("--resume", str(out))
        assert result.returncode == 2 and "still running" in result.stderr
    finally:
        proc.kill()
        proc.communicate()


# ---------------------------------------------------------------------------- reproducibility

@pytest.mark.parametrize("engine", ["box2d", "reference"])
def test_same_seed_gives_the_same_bytes_for_any_thread_count(tmp_path, engine):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    values = []
    for k, threads in enumerate(("1", "2", "2")):
        out = tmp_path / f"run{k}.h5"
        result = run(str(ini), "-o", str(out), "--quiet", "--engine", engine, "--threads", threads)
        assert result.returncode == 0, result.stderr
        with h5py.File(out, "r") as f:
            values.append(f["particles/trajectory/position/value"][()].tobytes())
            assert f["particles/trajectory/position/value"].shape[0] == 8
    assert values[0] == values[1] == values[2]
    other = tmp_path / "seed.h5"
    assert run(str(ini), "-o", str(other), "--quiet", "--engine", engine, "--set", "system.seed=4").returncode == 0
    with h5py.File(other, "r") as f:
        assert f["particles/trajectory/position/value"][()].tobytes() != values[0]


# ---------------------------------------------------------------------------- disk and paths

def test_unwritable_output_path_is_exit_2_before_any_set_up(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    # R_sys = 400 d takes minutes to place and relax: the refusal must come before that.
    for out, cause in ((tmp_path / "no" / "such" / "dir.h5", "No such file or directory"),
                       (ini / "below_a_file.h5", "Not a directory")):
        result = run(str(ini), "-o", str(out), "--set", "system.radius=400", timeout=20)
        assert result.returncode == 2, result.stderr
        assert result.stderr == f'-o: error: run.output: cannot create the file in {out.parent} (got "{out}": {cause})\n'


def test_output_that_is_an_input_or_not_hdf5_is_refused_even_with_force(tmp_path):
    ini = write_ini(tmp_path / "run.ini", TINY)
    named_h5 = write_ini(tmp_path / "run.h5", TINY)  # an INI whatever its name
    for args, message in (([str(ini), "-o", str(ini)], "not an HDF5 file name"),
                          ([str(named_h5), "-o", str(named_h5)], f"it is the input {named_h5}"),
                          ([str(ini), "-o", str(tmp_path / "run.txt")], "not an HDF5 file name"),
                          ([str(ini), "--set", f"run.output={tmp_path / 'noext'}"], "not an HDF5 file name")):
        result = run(*args, "--force")
        assert result.returncode == 2 and message in result.stderr, (args, result.stderr)
        assert result.stderr.count("\n") == 1
    assert ini.read_text() == TINY and named_h5.read_text() == TINY
    assert not (tmp_path / "run.txt").exists() and not (tmp_path / "noext").exists()
    for name in ("a.h5", "b.hdf5", "c.H5MD"):
        assert run(str(ini), "-o", str(tmp_path / name), "--quiet").returncode == 0


def test_set_without_equals_names_set_and_its_form(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    result = run(str(ini), "-o", str(tmp_path / "x.h5"), "--set", "system.radius", "40")
    assert result.returncode == 2
    assert result.stderr.startswith('raftbox: error: --set: got "system.radius", expected --set section.key=value')
    assert result.stderr.count("\n") == 1 and not (tmp_path / "x.h5").exists()


def started_and_stopped(path: Path, *args: str) -> subprocess.Popen:
    """A raftbox writing path, frozen (SIGSTOP) once two frames are in it."""
    proc = start(str(QUICK), "--set", "system.radius=40", "--threads", "1", "-o", str(path), *args)
    wait_for_frames(proc, path, 2)
    proc.send_signal(signal.SIGSTOP)
    return proc


def test_force_refuses_a_file_whose_writer_runs(tmp_path):
    out = tmp_path / "live.h5"
    first = started_and_stopped(out)
    try:
        second = run(str(QUICK), "--set", "system.radius=30", "-o", str(out), "--force", "--quiet")
        assert second.returncode == 2, second.stderr
        assert f"raftbox (pid {first.pid}) is writing this file" in second.stderr
        assert second.stderr.count("\n") == 1
    finally:
        first.send_signal(signal.SIGCONT)
    _, stderr = first.communicate(timeout=600)
    assert first.returncode == 0, stderr
    with h5py.File(out, "r") as f:
        assert f["parameters/system"].attrs["radius"] == 40 and f["checkpoint"].attrs["completed"] == 1
    # Once its writer is gone, --force replaces it.
    assert run(str(QUICK), "--set", "system.radius=20", "-o", str(out), "--force", "--quiet").returncode == 0


@pytest.mark.parametrize("replace", ["renamed", "removed"])
def test_writer_whose_file_was_replaced_fails_at_close(tmp_path, replace):
    out = tmp_path / "run.h5"
    proc = started_and_stopped(out)
    other = tmp_path / "other.h5"
    other.write_bytes(b"another run")
    try:
        if replace == "renamed":
            os.replace(other, out)  # what a second writer's rename of its PATH.part does
        else:
            out.unlink()
    finally:
        proc.send_signal(signal.SIGCONT)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 1, stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith(f"{out}: error: run.output: the file was replaced or removed while this run wrote it")
    assert "raftbox: wrote " not in stderr and "frames kept" not in stderr
    assert out.read_bytes() == b"another run" if replace == "renamed" else not out.exists()


def test_disk_full_is_exit_1_and_the_file_is_not_claimed_complete(small_tmpfs):
    out = small_tmpfs("1M") / "full.h5"
    result = run(str(QUICK), *BUSY, "-o", str(out))
    assert result.returncode == 1, result.stderr
    assert result.stderr.count("\n") == 1
    assert f"{out}: error: cannot write frame" in result.stderr and "No space left on device" in result.stderr
    status = checkpoint_status(out)
    assert status["completed"] == 0 and status["stop_reason"].startswith("failed: ")
    with open_trajectory(out) as trajectory:
        assert trajectory.completed is False and trajectory.n_frames == status["frames_complete"] > 0
        assert "incomplete run" in trajectory.incomplete_warning


# ---------------------------------------------------------------------------- raftan

def test_raftan_reports_an_incomplete_run(tmp_path):
    out = tmp_path / "run.h5"
    assert interrupt([str(QUICK), *BUSY, "-o", str(out)], out, 60, signal.SIGINT).returncode == 130
    info = subprocess.run([str(RAFTAN), "info", "--json", str(out)], capture_output=True, text=True)
    assert info.returncode == 0
    document = json.loads(info.stdout)
    assert document["run"]["completed"] is False
    assert document["run"]["stop_reason"].startswith("interrupted by SIGINT")
    assert info.stderr.startswith(f"raftan: warning: {out}: incomplete run (interrupted by SIGINT")
    assert info.stderr.count("\n") == 1
    text = subprocess.run([str(RAFTAN), "info", str(out)], capture_output=True, text=True)
    assert "run          INCOMPLETE (interrupted by SIGINT" in text.stdout
    analysis = subprocess.run([str(RAFTAN), "analyze", "-q", "--json", "-", str(out)], capture_output=True,
                              text=True)
    document = json.loads(analysis.stdout)
    assert document["run"]["completed"] is False and document["warnings"]
    assert "raftan: warning:" in analysis.stderr and "raftbox --resume" in analysis.stderr

    assert run("--resume", str(out), "--quiet").returncode == 0
    info = subprocess.run([str(RAFTAN), "info", "--json", str(out)], capture_output=True, text=True)
    assert json.loads(info.stdout)["run"] == {"completed": True, "stop_reason": "completed"}
    assert info.stderr == ""

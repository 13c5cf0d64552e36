"""Integration tests of raftbox: a quick run end to end, the H5MD layout, the MDAnalysis read,
the physical checks of docs/model.md, --set overrides and bad input (more of it, with signals,
resume and reproducibility, in test_reliability.py)."""
from __future__ import annotations

import configparser
import math
import os
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from raftbox_checks import measure, save_frame_png

ROOT = Path(__file__).resolve().parents[2]
RAFTBOX = ROOT / "raftbox"
QUICK = ROOT / "params" / "quick.ini"


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(RAFTBOX), *args], capture_output=True, text=True, cwd=cwd, timeout=600)


def read_ini(text: str) -> configparser.ConfigParser:
    parser = configparser.ConfigParser(inline_comment_prefixes=(";",))
    parser.optionxform = str  # keys are case sensitive (surfactant.K)
    parser.read_string(text)
    return parser


def write_ini(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# A short, small run for tests that need a trajectory but no physics.
TINY = "[system]\nradius = 25\nseed = 3\n[run]\nstop_time = 6\nstop_front_fraction = 0\nframes = 8\n"


@pytest.fixture(scope="session")
def quick_final(quick):
    return measure(str(quick))


def test_quick_run_reports_and_writes(quick):
    assert quick.stat().st_size > 0
    with h5py.File(quick, "r") as f:
        frames = f["particles/trajectory/position/value"].shape[0]
    config = read_ini(QUICK.read_text())
    assert frames == int(config["run"]["frames"])


def test_h5md_layout(quick):
    config = read_ini(QUICK.read_text())
    radius = float(config["system"]["radius"])
    with h5py.File(quick, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "raftbox"
        assert f["h5md/creator"].attrs["version"]
        assert "name" in f["h5md/author"].attrs
        box = f["particles/trajectory/box"]
        assert box.attrs["dimension"] == 3
        assert [str(b) for b in box.attrs["boundary"]] == ["none", "none", "none"]
        n = int(f["parameters"].attrs["particle_count"])
        trajectory = f["particles/trajectory"]
        for name in ("position", "velocity"):
            group = trajectory[name]
            frames = group["value"].shape[0]
            assert group["value"].shape == (frames, n, 3)
            assert group["value"].chunks is not None and group["value"].compression == "gzip"
            assert group["step"].shape == group["time"].shape == (frames,)
            assert np.all(np.diff(group["step"][:]) > 0)
            assert np.all(group["value"][:, :, 2] == 0.0)
        np.testing.assert_array_equal(trajectory["position/time"][:], trajectory["velocity/time"][:])
        diameter = trajectory["diameter"][:]
        assert diameter.shape == (n,) and diameter.min() >= 0.8 and diameter.max() <= 1.2
        # Initial packing fraction: sum of disk areas over pi R_sys^2.
        phi = np.sum(diameter ** 2) / (4 * radius ** 2)
        assert abs(phi - float(config["system"]["phi_init"])) < 1e-3
        # Mean mass 1 (docs/model.md, "Units"), masses proportional to areas.
        mass = trajectory["mass"][:]
        assert abs(mass.mean() - 1.0) < 1e-12
        np.testing.assert_allclose(mass / diameter ** 2, mass[0] / diameter[0] ** 2, rtol=1e-12)

        time = trajectory["position/time"][:]
        for name in ("front_radius", "drag_coefficient", "max_overlap"):
            np.testing.assert_array_equal(f[f"observables/{name}/time"][:], time)
            np.testing.assert_array_equal(f[f"observables/{name}/step"][:], trajectory["position/step"][:])
        # The model's laws, evaluated here from docs/model.md with the defaults K = 0.94, dgamma = 3,
        # phi_rcp = 0.84 (mu rho = 1).
        np.testing.assert_allclose(f["observables/front_radius/value"][:], 0.94 * math.sqrt(3) * time ** 0.75,
                                   rtol=1e-12)
        np.testing.assert_allclose(f["observables/drag_coefficient/value"][:], np.sqrt(0.84 / (0.3 * time)),
                                   rtol=1e-12)
        assert time[0] == pytest.approx((0.94 * math.sqrt(3)) ** (-4 / 3), rel=1e-12)
        # The run stops when R_s = 0.78 R_sys (to within one step).
        assert f["observables/front_radius/value"][-1] == pytest.approx(0.78 * radius, abs=0.05)

        parameters = f["parameters"]
        assert parameters.attrs["dimension"] == 2
        assert parameters.attrs["engine"] == "box2d"
        assert parameters.attrs["box2d_version"] == "Box2D 3.1.1"
        assert parameters.attrs["engine_version"] == "Box2D 3.1.1"
        assert parameters.attrs["seed"] == int(config["system"]["seed"])
        assert parameters["system"].attrs["radius"] == radius
        # Every key raftbox knows is recorded, defaults included.
        defaults = read_ini(run("--print-defaults").stdout)
        for section in defaults.sections():
            for key in defaults[section]:
                assert key in parameters[section].attrs, f"{section}.{key} missing"
        # No unit attributes: readers must take the natural units as they are.
        units = []
        f.visititems(lambda name, obj: units.append(name) if "unit" in obj.attrs else None)
        assert units == []


def test_mdanalysis_reads_every_frame(quick):
    mda = pytest.importorskip("MDAnalysis")
    with h5py.File(quick, "r") as f:
        positions = f["particles/trajectory/position/value"][:]
        times = f["particles/trajectory/position/time"][:]
    universe = mda.Universe.empty(positions.shape[1], trajectory=False)
    universe.load_new(str(quick), format="H5MD", convert_units=False)
    assert len(universe.trajectory) == positions.shape[0]
    for k, ts in enumerate(universe.trajectory):
        np.testing.assert_allclose(ts.positions, positions[k], rtol=0, atol=1e-6)
        assert ts.time == pytest.approx(times[k])


def test_quick_hole_is_swept_clean(quick_final):
    assert quick_final.hole_intruders == 0


def test_quick_band_is_jammed(quick_final):
    assert quick_final.peak_phi >= 0.72
    # The peak sits between the hole and the front, not at the wall.
    assert 0.5 * quick_final.front_radius < quick_final.peak_radius < quick_final.wall_radius - 2


def test_quick_contacts_conservation_and_wall(quick_final):
    assert quick_final.max_overlap < 0.02
    assert quick_final.particle_count == quick_final.initial_count
    assert quick_final.max_edge_radius <= quick_final.wall_radius + 1e-3


def test_quick_band_fractures_into_wedges(quick, quick_final, tmp_path):
    assert quick_final.crack_count >= 5
    assert quick_final.crack_spacing_cv < 0.7   # roughly periodic
    assert quick_final.wedge_fraction >= 0.7    # narrower further out: they open from the hole
    png = tmp_path / "final.png"
    save_frame_png(str(quick), str(png))
    assert png.stat().st_size > 10_000


def test_max_overlap_observable_matches_positions(quick, quick_final):
    with h5py.File(quick, "r") as f:
        recorded = f["observables/max_overlap/value"][-1]
    # Positions are stored in float32: 1e-5 d at r = 80 d.
    assert recorded == pytest.approx(quick_final.max_overlap, abs=2e-5)


def test_set_overrides_any_key(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    out = tmp_path / "o.h5"
    result = run(str(ini), "-o", str(out), "--quiet", "--set", "system.seed=11", "--set", "surfactant.dgamma=6",
                 "--set", "run.frames=5")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    with h5py.File(out, "r") as f:
        assert f["parameters/system"].attrs["seed"] == 11
        assert f["parameters"].attrs["seed"] == 11
        assert f["parameters/surfactant"].attrs["dgamma"] == 6.0
        assert f["particles/trajectory/position/value"].shape[0] == 5
        time = f["observables/front_radius/time"][:]
        np.testing.assert_allclose(f["observables/front_radius/value"][:], 0.94 * math.sqrt(6) * time ** 0.75)


def test_uncompressed_frames_hold_the_same_trajectory(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    files = {}
    for compress in ("true", "false"):
        files[compress] = tmp_path / f"{compress}.h5"
        result = run(str(ini), "-o", str(files[compress]), "--quiet", "--threads", "1", "--set", "run.frames=8",
                     "--set", f"run.compress={compress}")
        assert result.returncode == 0, result.stderr
    with h5py.File(files["true"], "r") as deflated, h5py.File(files["false"], "r") as plain:
        for series in ("position", "velocity"):
            a, b = (f[f"particles/trajectory/{series}/value"] for f in (deflated, plain))
            assert a.compression == "gzip" and a.shuffle
            assert b.compression is None and not b.shuffle
            np.testing.assert_array_equal(a[()], b[()])
            assert np.count_nonzero(b[()]) > 0
        assert plain["parameters/run"].attrs["compress"] == 0 and deflated["parameters/run"].attrs["compress"] == 1


def _first_frame(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    with h5py.File(path, "r") as f:
        return (f["particles/trajectory/position/value"][0, :, :2].astype(float),
                f["particles/trajectory/diameter"][()].astype(float),
                float(f["particles/trajectory/position/time"][0]))


@pytest.mark.parametrize("engine", ["box2d", "reference"])
def test_relaxation_closes_the_pairs_in_range_only(tmp_path, engine):
    """system.relax_time: with the fluid at rest, the attraction closes every pair placed
    within its range (here pairs with no third disk near) and moves no disk with nothing in
    range, and the front still starts at t_hat."""
    frames = []
    for relax in ("0", "3"):
        out = tmp_path / f"relax{relax}.h5"
        result = run(str(QUICK), "-o", str(out), "--quiet", "--threads", "1", "--engine", engine,
                     "--set", "system.radius=30", "--set", f"system.relax_time={relax}",
                     "--set", "run.stop_front_fraction=0", "--set", "run.stop_time=1",
                     "--set", "run.frames=2")
        assert result.returncode == 0, result.stderr
        frames.append(_first_frame(out))
    (placed, diameter, t0), (relaxed, _, t1) = frames
    assert t0 == t1
    from scipy.spatial import cKDTree
    pairs = cKDTree(placed).query_pairs(diameter.max() + 0.5, output_type="ndarray")
    gap = (np.linalg.norm(placed[pairs[:, 0]] - placed[pairs[:, 1]], axis=1)
           - 0.5 * (diameter[pairs[:, 0]] + diameter[pairs[:, 1]]))
    near = np.zeros(len(placed), int)  # neighbours within 0.5 d
    np.add.at(near, pairs[gap < 0.5].ravel(), 1)
    alone = near == 0
    moved = np.linalg.norm(relaxed - placed, axis=1)
    assert alone.sum() >= 20 and moved[alone].max() < 1e-5
    couples = pairs[(gap < 0.1) & (near[pairs[:, 0]] == 1) & (near[pairs[:, 1]] == 1)]
    after = (np.linalg.norm(relaxed[couples[:, 0]] - relaxed[couples[:, 1]], axis=1)
             - 0.5 * (diameter[couples[:, 0]] + diameter[couples[:, 1]]))
    assert len(couples) >= 5 and np.abs(after).max() < 0.01


def test_physical_units_are_recorded(tmp_path):
    ini = write_ini(tmp_path / "units.ini", TINY + "[units]\nd = 50e-6\ndgamma = 23.58e-3\n")
    out = tmp_path / "u.h5"
    assert run(str(ini), "-o", str(out), "--quiet").returncode == 0
    with h5py.File(out, "r") as f:
        units = f["parameters/units"].attrs
        k = 23.58e-3 * 50e-6 / 3
        tau = (1e-3 * 1e3 * (50e-6) ** 6 / k ** 2) ** (1 / 3)
        assert units["time_s"] == pytest.approx(tau, rel=1e-12)
        assert units["length_m"] == 50e-6
        assert units["velocity_m_per_s"] == pytest.approx(50e-6 / tau, rel=1e-12)


BAD_INI = {
    "range": ("[system]\nphi_init = 0.95\n", ":2: error: system.phi_init: out of range"),
    "type": ("[run]\n\nframes = ten\n", ":3: error: run.frames: not an integer"),
    "key": ("[system]\nradios = 100\n", ":2: error: system.radios: unknown key"),
    "section": ("[sistem]\nradius = 100\n", ":2: error: [sistem] radius: unknown section"),
    "syntax": ("[system\nradius = 100\n", ":1: error: syntax error"),
    "engine": ("[run]\nengine = physx\n", ":2: error: run.engine: unknown engine"),
    "stop": ("[run]\nstop_front_fraction = 0\n", "no stop condition"),
    "law": ("[forces]\nattraction_law = cubic\n", ":2: error: forces.attraction_law: unknown choice"),
    "relax": ("[system]\nrelax_time = -1\n", ":2: error: system.relax_time: out of range"),
    "region": ("[surfactant]\ndrag_region = band\n", ":2: error: surfactant.drag_region: unknown choice"),
}


@pytest.mark.parametrize("case", sorted(BAD_INI))
def test_bad_ini_exits_2_with_one_line_and_no_file(tmp_path, case):
    text, message = BAD_INI[case]
    ini = write_ini(tmp_path / "bad.ini", text)
    out = tmp_path / "bad.h5"
    result = run(str(ini), "-o", str(out))
    assert result.returncode == 2
    assert message in result.stderr
    assert result.stderr.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["--set", "system.seed"], "expected --set section.key=value"),
    (["--set", "system.seed=-1"], "system.seed: out of range"),
    (["--threads", "0"], "--threads"),
    (["--engine", "nope"], "unknown engine"),
    (["--bogus"], "unknown option --bogus"),
])
def test_bad_options_exit_2(tmp_path, args, message):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    out = tmp_path / "x.h5"
    result = run(str(ini), "-o", str(out), *args)
    assert result.returncode == 2
    assert message in result.stderr and result.stderr.count("\n") == 1
    assert not out.exists()


def test_missing_ini_and_missing_argument(tmp_path):
    result = run(str(tmp_path / "nothere.ini"))
    assert result.returncode == 2 and "cannot open the parameter file" in result.stderr
    result = run()
    assert result.returncode == 2 and "missing RUN.ini" in result.stderr


def test_existing_output_is_never_destroyed(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    out = tmp_path / "keep.h5"
    out.write_bytes(b"precious")
    result = run(str(ini), "-o", str(out))
    assert result.returncode == 2 and "--force" in result.stderr
    assert out.read_bytes() == b"precious"
    bad = write_ini(tmp_path / "bad.ini", BAD_INI["range"][0])
    assert run(str(bad), "-o", str(out), "--force").returncode == 2
    assert out.read_bytes() == b"precious"
    assert run(str(ini), "-o", str(out), "--force", "--quiet").returncode == 0
    assert h5py.is_hdf5(out)


def test_print_defaults_is_a_complete_valid_ini(tmp_path):
    text = run("--print-defaults").stdout
    ini = write_ini(tmp_path / "defaults.ini", text.replace("radius = 400", "radius = 20")
                    .replace("frames = 200", "frames = 4").replace("stop_front_fraction = 0.78", "stop_front_fraction = 0.3"))
    out = tmp_path / "d.h5"
    result = run(str(ini), "-o", str(out), "--quiet")
    assert result.returncode == 0, result.stderr
    parser = read_ini(text)
    assert parser["system"]["radius"] == "400" and parser["surfactant"]["dgamma"] == "3"
    # Every key is preceded by a comment giving its unit in brackets.
    lines = text.splitlines()
    for k, line in enumerate(lines):
        if "=" in line and not line.startswith(";"):
            assert lines[k - 1].startswith("; ") and "[" in lines[k - 1], line


def _git_describe() -> str:
    """The build id as git names this checkout now, independently of the Makefile's rule."""
    try:
        described = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                                   capture_output=True, text=True, cwd=ROOT, timeout=60)
    except FileNotFoundError:
        return "unknown"
    return described.stdout.strip() if described.returncode == 0 else "unknown"


def test_trajectory_names_the_commit_it_was_built_from(quick):
    with h5py.File(quick, "r") as f:
        build = str(f["parameters"].attrs["raftbox_build"])
        kind = str(f["parameters"].attrs["raftbox_build_kind"])
    assert build == _git_describe()
    assert kind == "checkout"  # make's build (the wheel's is tests/python/test_wheel.py's)
    assert f"(build {build}, checkout)" in run("--version").stdout


def test_help_and_version():
    result = run("--help")
    assert result.returncode == 0 and "--set SECTION.KEY=VALUE" in result.stdout and "Exit status" in result.stdout
    result = run("--version")
    assert result.returncode == 0 and "Box2D 3.1.1" in result.stdout


def test_progress_lines_when_not_a_terminal(tmp_path):
    ini = write_ini(tmp_path / "tiny.ini", TINY)
    result = run(str(ini), "-o", str(tmp_path / "p.h5"))
    assert result.returncode == 0
    lines = result.stderr.strip().splitlines()
    assert all(line.startswith("raftbox: ") for line in lines)
    assert "\r" not in result.stderr and "elapsed" in result.stderr and "R_s = " in result.stderr

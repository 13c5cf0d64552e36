"""make bench-lammps's pieces (tests/bench/lammps): the binary dump to H5MD converter on a
synthetic dump with known positions, and, where Debian's LAMMPS or the PyPI wheel is
installed, in.raft's forces after one step against the model's equations (docs/model.md) in
each way the bench's set-ups compute them. LAMMPS is a benchmark dependency, not CI's: those
tests are skipped without it."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from raftan.io import open_trajectory
from raftan.synthetic import write_trajectory

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "tests" / "bench" / "lammps"
sys.path.insert(0, str(BENCH))

from bench_lammps import (FASTEST, MEASURED, RECORDED, SETUPS as BENCH_SETUPS, WHEEL_LMP, WHEEL_MPIRUN,  # noqa: E402
                          Setup, lammps_command)
from dump2h5md import COLUMNS, convert, read_dump  # noqa: E402
from inputs import write_attraction  # noqa: E402

LMP = shutil.which("lmp")
MPIRUN = shutil.which("mpirun")
T_HAT = 0.522  # tau
DT = 0.003  # tau
SURFACTANT = {"dgamma": 3.0, "K": 0.94, "phi_rcp": 0.84}


def binary_frame(step: int, chunks: list[np.ndarray], columns: tuple[str, ...] = COLUMNS) -> bytes:
    """One frame of LAMMPS's binary dump custom (revision 2, tools/binary2txt.cpp), each
    chunk (n, len(columns)) as one rank's block."""
    magic = b"DUMPCUSTOM"
    names = " ".join(columns).encode()
    count = sum(len(c) for c in chunks)
    head = (np.array([-len(magic)], "<i8").tobytes() + magic + np.array([1, 2], "<i4").tobytes()
            + np.array([step, count], "<i8").tobytes() + np.array([0, 1, 1, 1, 1, 0, 0], "<i4").tobytes()
            + np.array([-5, 5, -5, 5, -0.5, 0.5], "<f8").tobytes()
            + np.array([len(columns), 0], "<i4").tobytes() + b"\x00"
            + np.array([len(names)], "<i4").tobytes() + names + np.array([len(chunks)], "<i4").tobytes())
    return head + b"".join(np.array([c.size], "<i4").tobytes() + np.ascontiguousarray(c, "<f8").tobytes()
                           for c in chunks)


@pytest.fixture
def template(tmp_path):
    """A raftbox-layout trajectory of four disks (the run LAMMPS would have started from)."""
    diameter = np.array([1.0, 1.0, 0.8, 1.2])
    start = np.array([[-3.0, 0.0], [0.0, 3.0], [3.0, 0.0], [0.0, -3.0]])
    path = tmp_path / "raftbox.h5"
    write_trajectory(path, np.array([T_HAT]), [start], diameter, front_radius=np.array([1.0]),
                     system={"radius": 5.0, "phi_init": 0.3, "seed": 1}, surfactant=SURFACTANT)
    return path


def test_converter_orders_atoms_by_id_and_recomputes_the_observables(tmp_path, template):
    # Step 10: disks 1 and 2 overlap by 0.05 d (centres 0.95 d apart), 3 and 4 are apart;
    # the ranks hold ids {3, 1} and {4, 2}, in that order.
    position = {1: (1.0, 0.0), 2: (1.95, 0.0), 3: (-2.0, 1.0), 4: (-2.0, -1.5)}
    velocity = {i: (0.1 * i, -0.2 * i) for i in position}

    def rows(ids):
        return np.array([[i, *position[i], *velocity[i]] for i in ids])

    dump = tmp_path / "lammps.bin"
    start = np.array([[1, -3.0, 0.0, 0, 0], [2, 0.0, 3.0, 0, 0], [3, 3.0, 0.0, 0, 0], [4, 0.0, -3.0, 0, 0]])
    dump.write_bytes(binary_frame(0, [start]) + binary_frame(10, [rows([3, 1]), rows([4, 2])]))
    out = tmp_path / "lammps.h5"
    deepest = convert(dump, template, out, dt=DT, ranks=2, engine_version="LAMMPS test")
    assert deepest == pytest.approx(0.05, abs=1e-12)
    with open_trajectory(out) as traj:
        assert traj.n_frames == 2
        np.testing.assert_allclose(traj.time, [T_HAT, T_HAT + 10 * DT], rtol=1e-14)
        np.testing.assert_allclose(traj.positions(1), [position[i] for i in range(1, 5)], rtol=1e-7)
        np.testing.assert_allclose(traj.velocities(1), [velocity[i] for i in range(1, 5)], rtol=1e-7)
        np.testing.assert_allclose(traj.positions(0), start[:, 1:3])
        assert traj.parameters["engine"] == "lammps"
        obs = traj.observables
        np.testing.assert_allclose(obs["front_radius"], 0.94 * math.sqrt(3.0) * traj.time ** 0.75, rtol=1e-12)
        np.testing.assert_allclose(obs["drag_coefficient"], np.sqrt(0.84 / 0.3 / traj.time), rtol=1e-12)
        np.testing.assert_allclose(obs["max_overlap"], [0.0, 0.05], atol=1e-12)


def test_converter_refuses_other_columns_and_a_cut_frame(tmp_path, template):
    dump = tmp_path / "lammps.bin"
    dump.write_bytes(binary_frame(0, [np.zeros((4, 3))], ("id", "x", "y")))
    with pytest.raises(ValueError, match="columns id x y"):
        list(read_dump(dump))
    whole = binary_frame(0, [np.column_stack([np.arange(1, 5), np.zeros((4, 4))])])
    dump.write_bytes(whole[:-8])
    with pytest.raises(ValueError, match="ends inside a frame"):
        list(read_dump(dump))


def write_data(path: Path, position: np.ndarray, diameter: float) -> None:
    """A data file for in.raft: disks of one type, mass 1 (read_data: mass = density pi d^3 / 6)."""
    density = 1.0 / (math.pi / 6.0 * diameter ** 3)
    atoms = "".join(f"{i + 1} 1 {diameter!r} {density!r} {x!r} {y!r} 0\n" for i, (x, y) in enumerate(position.tolist()))
    path.write_text(f"in.raft test\n\n{len(position)} atoms\n1 atom types\n\n-11 11 xlo xhi\n-11 11 ylo yhi\n"
                    f"-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n{atoms}")


SETUPS = {
    "debian-python": Setup("", lammps="debian", ranks=1, flow="python"),
    "debian-addforce": Setup("", lammps="debian", ranks=1, flow="addforce"),
    "debian-external": Setup("", lammps="debian", ranks=1, flow="external"),
    "debian-rim-wall": Setup("", lammps="debian", ranks=1, wall="rim"),
    "wheel-addforce": Setup("", lammps="wheel", ranks=1, flow="addforce"),
    "wheel-external": Setup("", lammps="wheel", ranks=1, flow="external"),
    "wheel-omp-external": Setup("", lammps="wheel", ranks=1, threads=2, flow="external", wall="none"),
    "wheel-lepton": Setup("", lammps="wheel", ranks=1, flow="external", attraction="lepton", classes=1),
}


@pytest.mark.parametrize("name", SETUPS)
def test_in_raft_forces_after_one_step(tmp_path, name):
    # At rest at t_hat (R_s = 1 d): a pair at gap 0.05 d (attracted), a pair at gap 0.15 d
    # (beyond the range), and a lone disk at r = 0.5 d inside the front, where the drag pulls
    # it towards the flow u = U(t) = (3/4) R_s / t outward. Velocity Verlet gives after one step
    # v = dt F / m to first order in dt (the pairs barely move; drag on the half-step velocity
    # changes v by c dt / 2 = 0.35 %). LAMMPS does not call fix python/invoke when it sets up a
    # run, so there the first half-kick has no drag: half the drag's change of v, in the first
    # step only (its 0.0015 tau are 1e-5 of the benchmark's run); fix addforce and fix
    # external act from the set-up on.
    setup = SETUPS[name]
    if setup.lammps == "debian" and (LMP is None or MPIRUN is None):
        pytest.skip("Debian's LAMMPS (lammps, lmp) or mpirun is not installed")
    if setup.lammps == "wheel" and not (WHEEL_LMP.exists() and WHEEL_MPIRUN.exists()):
        pytest.skip("the lammps and mpich wheels (tests/bench/lammps/requirements.txt) are not installed")
    position = np.array([[-5.0, 0.0], [-3.95, 0.0], [5.0, 0.0], [6.15, 0.0], [0.0, 0.5]])
    write_data(tmp_path / "state.data", position, 1.0)
    write_attraction(tmp_path / "attraction.table", tmp_path / "attraction.coeffs", np.array([1.0]), 1.0, 0.1)
    (tmp_path / "frames.steps").write_text("1\n2\n")
    front_prefactor = 0.94 * math.sqrt(3.0)
    t_hat = (1.0 / front_prefactor) ** (4.0 / 3.0)
    variables = {"data": str(tmp_path / "state.data"), "coeffs": str(tmp_path / "attraction.coeffs"),
                 "steps": str(tmp_path / "frames.steps"), "bench": str(BENCH), "t_hat": repr(t_hat),
                 "step": repr(DT), "nsteps": "1", "rsys": "10.0", "kn": "5000.0", "gn": "40.0",
                 "front_prefactor": repr(front_prefactor), "drag_prefactor": repr(math.sqrt(0.84 / 0.3)),
                 "k_attraction": "1.0", "range": "0.1", "reach": "1.1"}
    command = lammps_command(setup, variables, tmp_path / "out.bin")
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    frames = dict(read_dump(tmp_path / "out.bin"))
    velocity = frames[1][:, 2:]
    np.testing.assert_allclose(velocity[:2], [[DT, 0.0], [-DT, 0.0]], rtol=0.01, atol=1e-12)
    np.testing.assert_array_equal(velocity[2:4], 0.0)
    c = math.sqrt(0.84 / 0.3 / (t_hat + DT))
    speed = 0.75 / (t_hat + DT) * front_prefactor * (t_hat + DT) ** 0.75
    first_kicks = 0.5 if setup.flow == "python" else 1.0
    np.testing.assert_allclose(velocity[4], [0.0, first_kicks * DT * c * speed], rtol=0.01, atol=1e-12)


def test_recorded_rows_name_runnable_set_ups_and_the_fastest_is_the_fastest_recorded():
    # The rows printed instead of a rerun must be runnable by --setup NAME, say where they
    # were measured, and the default race must be the fastest of those measured quiet (the
    # loaded rows' walls are not comparable with them).
    assert set(RECORDED) <= set(BENCH_SETUPS)
    assert {row[3] for row in RECORDED.values()} <= set(MEASURED)
    quiet = {name: row for name, row in RECORDED.items() if row[3] == "quiet"}
    assert FASTEST in quiet
    faithful = {name: row for name, row in quiet.items() if "not faithful" not in row[2]}
    assert min(faithful, key=lambda name: faithful[name][0]) == FASTEST

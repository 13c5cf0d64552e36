"""LAMMPS's dump of in.raft to a trajectory raftan reads (docs/output-format.md).

The binary dump (``dump custom ... id x y vx vy``, atoms in any order) holds positions and
velocities; everything else comes from the raftbox trajectory the LAMMPS run started from
(its frame 0 through ``raftan export --format lammps-data``, ids 1..N in raftbox's order):
the diameters, masses and ``/parameters`` (copied, with ``engine`` = ``lammps``,
``engine_version``, ``dt``, ``step_count``, ``t_end`` and ``thread_count`` = the MPI ranks
set to the LAMMPS run's). The observables are recomputed per frame: R_s(t) and c(t) from the
model's laws with the copied parameters, and the deepest pair overlap from the positions.
The file has no ``/h5md/creator`` (raftan refuses a creator other than raftbox; its
``author`` names this converter).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO, Iterator

import h5py
import numpy as np
from scipy.spatial import cKDTree

COLUMNS = ("id", "x", "y", "vx", "vy")
MAGIC = b"DUMPCUSTOM"


def _read(fh: BinaryIO, dtype: str, count: int = 1) -> np.ndarray:
    data = fh.read(np.dtype(dtype).itemsize * count)
    if len(data) != np.dtype(dtype).itemsize * count:
        raise ValueError(f"{fh.name}: ends inside a frame")
    return np.frombuffer(data, dtype=dtype, count=count)


def read_dump(path: Path) -> Iterator[tuple[int, np.ndarray]]:
    """(step, array (N, 4) of x, y, vx, vy in id order) for each frame of a binary
    ``dump custom`` file (a name ending in .bin) whose columns are :data:`COLUMNS`: LAMMPS's
    format since 2019 (tools/binary2txt.cpp), revision 2, little-endian."""
    with open(path, "rb") as fh:
        while True:
            head = fh.read(8)
            if not head:
                return
            magic = -int(np.frombuffer(head, dtype="<i8")[0])
            if fh.read(magic) != MAGIC or tuple(_read(fh, "<i4", 2)) != (1, 2):
                raise ValueError(f"{path}: not a little-endian revision-2 binary dump custom file")
            step, count = (int(v) for v in _read(fh, "<i8", 2))
            _read(fh, "<i4", 7)  # triclinic flag and the boundary flags
            _read(fh, "<f8", 6)  # box bounds
            size_one, unit_style = (int(v) for v in _read(fh, "<i4", 2))
            fh.read(unit_style)
            if _read(fh, "u1")[0]:
                _read(fh, "<f8")  # the time, when dump_modify time yes
            columns = fh.read(int(_read(fh, "<i4")[0])).decode().split()
            if tuple(columns) != COLUMNS or size_one != len(COLUMNS):
                raise ValueError(f"{path}: columns {' '.join(columns)}, expected {' '.join(COLUMNS)}")
            chunks = [_read(fh, "<f8", int(_read(fh, "<i4")[0])) for _ in range(int(_read(fh, "<i4")[0]))]
            rows = np.concatenate(chunks).reshape(-1, len(COLUMNS))
            order = np.argsort(rows[:, 0])
            if not np.array_equal(rows[order, 0], np.arange(1, count + 1)):
                raise ValueError(f"{path}: step {step}: ids are not 1..{count}")
            yield step, rows[order, 1:]


def deepest_overlap(xy: np.ndarray, diameter: np.ndarray) -> float:
    """The largest (d_i + d_j) / 2 - |x_i - x_j| over all pairs, 0 without overlap (d)."""
    pairs = cKDTree(xy).query_pairs(float(diameter.max()), output_type="ndarray")
    if len(pairs) == 0:
        return 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    overlap = 0.5 * (diameter[i] + diameter[j]) - np.hypot(*(xy[i] - xy[j]).T)
    return float(max(overlap.max(), 0.0))


def convert(dump: Path, template: Path, output: Path, *, dt: float, ranks: int, engine_version: str) -> float:
    """Writes ``output`` from the LAMMPS ``dump`` (time step ``dt`` in tau, step 0 at the
    ``template`` trajectory's t_start) and returns the deepest overlap over its frames (d)."""
    with h5py.File(template, "r") as src:
        diameter = src["particles/trajectory/diameter"][:]
        mass = src["particles/trajectory/mass"][:]
        t_start = float(src["parameters"].attrs["t_start"])
        frames = list(read_dump(dump))
        if not frames or len(frames[0][1]) != len(diameter):
            raise ValueError(f"{dump}: no frame or not {len(diameter)} atoms")
        steps = np.array([s for s, _ in frames], dtype=np.int64)
        times = t_start + steps * dt
        tmp = Path(output).with_name(f".{Path(output).name}.partial")
        with h5py.File(tmp, "w") as out:
            out.create_group("h5md").attrs["version"] = np.array([1, 1], dtype=np.int32)
            out["h5md"].create_group("author").attrs["name"] = np.bytes_("tests/bench/lammps/dump2h5md.py")
            src.copy(src["parameters"], out, "parameters")
            attrs = out["parameters"].attrs
            attrs["engine"], attrs["engine_version"] = np.bytes_("lammps"), np.bytes_(engine_version)
            attrs["dt"], attrs["step_count"], attrs["t_end"] = dt, int(steps[-1]), float(times[-1])
            attrs["thread_count"] = ranks
            trajectory = out.create_group("particles/trajectory")
            src.copy(src["particles/trajectory/box"], trajectory, "box")
            trajectory["diameter"], trajectory["mass"] = diameter, mass
            for name, columns in (("position", slice(0, 2)), ("velocity", slice(2, 4))):
                group = trajectory.create_group(name)
                group["step"], group["time"] = steps, times
                value = np.zeros((len(frames), len(diameter), 3), dtype=np.float32)
                for k, (_, rows) in enumerate(frames):
                    value[k, :, :2] = rows[:, columns]
                group.create_dataset("value", data=value, chunks=(1, len(diameter), 3), compression="gzip",
                                     shuffle=True)
            surfactant = out["parameters/surfactant"].attrs
            phi_init = float(out["parameters/system"].attrs["phi_init"])
            overlaps = np.array([deepest_overlap(rows[:, :2], diameter) for _, rows in frames])
            # Natural units: mu rho = 1 (docs/model.md, "Units").
            observables = {
                "front_radius": float(surfactant["K"]) * np.sqrt(float(surfactant["dgamma"])) * times ** 0.75,
                "drag_coefficient": np.sqrt(float(surfactant["phi_rcp"]) / phi_init / times),
                "max_overlap": overlaps,
            }
            for name, value in observables.items():
                group = out.create_group(f"observables/{name}")
                group["step"], group["time"], group["value"] = steps, times, value
            checkpoint = out.create_group("checkpoint").attrs
            checkpoint["frames_complete"], checkpoint["completed"] = len(frames), 1
            checkpoint["stop_reason"] = np.bytes_("completed")
        os.replace(tmp, output)
    return float(overlaps.max())

"""The files in.raft reads besides the data file: the attraction's table and pair
coefficients, and the steps to dump.

The attraction (docs/model.md, force 2) acts on pairs whose surface gap is below the range,
a reach (d_i + d_j) / 2 + range that depends on both diameters; a LAMMPS table pair has one
cutoff per pair of atom types. The data file's types are diameter classes
(``raftan export --size-classes``), and each pair of classes gets the reach of the classes'
mean diameters: with classes 0.01 d wide a pair's reach is off by at most 0.01 d (a tenth of
the range), by 0.004 d on average.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# Inner end of the tables (d): a pair closer than this stops LAMMPS ("Pair distance < table
# inner cutoff"); it would be an overlap of 0.5 d and more, fifty times the largest allowed.
TABLE_INNER = 0.3


def read_data_atoms(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(type, diameter in d) of every atom of a LAMMPS data file for ``atom_style sphere``
    (``Atoms # sphere`` lines ``id type diameter density x y z``), in id order."""
    lines = Path(path).read_text().splitlines()
    start = lines.index("Atoms # sphere") + 2
    rows = []
    for line in lines[start:]:
        if not line.strip():
            break
        rows.append(line.split()[:3])
    table = np.array(rows, dtype=float)
    order = np.argsort(table[:, 0])
    return table[order, 1].astype(int), table[order, 2]


def class_diameters(types: np.ndarray, diameter: np.ndarray) -> np.ndarray:
    """Mean diameter (d) of each type 1..max(types); the diameter range's middle for an
    empty class, which no pair uses."""
    count = int(types.max())
    means = np.full(count, 0.5 * (diameter.min() + diameter.max()))
    for k in range(count):
        members = diameter[types == k + 1]
        if members.size:
            means[k] = members.mean()
    return means


def write_attraction(table_path: Path, coeffs_path: Path, means: np.ndarray, attraction: float,
                     attraction_range: float) -> None:
    """The table (force ``attraction`` in k towards each other, energy attraction (r - reach))
    of every pair of classes I <= J up to its reach, and the ``pair_coeff`` lines using it."""
    tables, coeffs = [], []
    for i in range(len(means)):
        for j in range(i, len(means)):
            reach = float(0.5 * (means[i] + means[j]) + attraction_range)
            key = f"A_{i + 1}_{j + 1}"
            tables.append(f"{key}\nN 2 R {TABLE_INNER!r} {reach!r}\n\n"
                          f"1 {TABLE_INNER!r} {attraction * (TABLE_INNER - reach)!r} {-attraction!r}\n"
                          f"2 {reach!r} 0.0 {-attraction!r}\n")
            coeffs.append(f"pair_coeff {i + 1} {j + 1} table {table_path} {key}\n")
    Path(table_path).write_text("# The attraction of docs/model.md, one table per pair of diameter "
                                "classes (tests/bench/lammps/inputs.py)\n\n" + "\n".join(tables))
    Path(coeffs_path).write_text("".join(coeffs))


def frame_steps(times: np.ndarray, t_start: float, dt: float) -> np.ndarray:
    """The LAMMPS steps nearest to the frame times (tau) after the first, increasing and
    distinct (``dump_modify every`` with a file variable needs increasing steps); the step
    of the first frame, 0, is dumped by ``first yes``."""
    steps = np.rint((np.asarray(times) - t_start) / dt).astype(np.int64)
    return np.unique(steps[steps > 0])

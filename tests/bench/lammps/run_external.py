"""in.raft with the drag through ``fix external`` (flow = external), LAMMPS driven from its
Python module: for a LAMMPS without the PYTHON package (the PyPI wheel), where ``fix
python/invoke`` does not exist. Run as LAMMPS itself would be, on every MPI rank:

    mpirun -np 2 python run_external.py in.raft [LAMMPS's command-line arguments]

It reads in.raft (which defines ``fix flow all external pf/callback 1 1`` and leaves the
run to this script), sets drag.py's external_force as the fix's callback and runs
``${nsteps}`` steps."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lammps import lammps  # noqa: E402

import drag  # noqa: E402


def main() -> None:
    lmp = lammps(cmdargs=sys.argv[2:])
    lmp.file(sys.argv[1])
    lmp.set_fix_external_callback("flow", drag.external_force, lmp)
    lmp.command("run ${nsteps}")
    lmp.finalize()


if __name__ == "__main__":
    main()

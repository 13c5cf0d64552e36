"""Atheris (libFuzzer for Python) on raftan's trajectory reader: any bytes as a trajectory file.

    python tests/fuzz/fuzz_reader.py [libFuzzer flags] CORPUS_DIR... (`make check-fuzz-reader`)

Each input is written to a file and opened with raftan.io.open_trajectory; what opens is read
as the commands read it (info's summary, every frame's positions and velocities, at most
MAX_FRAMES). The reader must either succeed or raise TrajectoryError (raftan's one-line
bad-input error): any other exception is a crash, and libFuzzer's -timeout a hang (HDF5's
SWMR retries once hung on one flipped byte), -rss_limit_mb an allocation a damaged size asked
for. The seed corpus is a small raftbox trajectory (the Makefile runs one); raftan's Python
is instrumented for coverage, HDF5 (C, in h5py's wheel) is not.
"""

import os
import sys
import tempfile

import atheris

with atheris.instrument_imports(include=["raftan"]):
    from raftan.errors import TrajectoryError
    from raftan.io import base, open_trajectory
    from raftan.report import info_dict

# Waits for a live writer, of which there is none here: a file marked as being written that
# is shorter than its superblock says waits 3 s for it, and a damaged piece of its metadata
# is read 30 times over 1.07 s. The fuzzer finds that mark at once, and would spend its time
# asleep; with 10 reads (1 us) the bound is still what keeps SWMR reading finite.
base.LIVE_WRITER_WAIT_S = 0.0
base.SWMR_READ_ATTEMPTS = 10

MAX_FRAMES = 8
_PATH = os.path.join(tempfile.mkdtemp(prefix="fuzz_reader."), "input.h5")


def TestOneInput(data: bytes) -> None:
    with open(_PATH, "wb") as fh:
        fh.write(data)
    try:
        with open_trajectory(_PATH) as traj:
            info_dict(traj)
            if traj.has_positions:
                for k in range(min(traj.n_frames, MAX_FRAMES)):
                    traj.positions(k)
                    try:
                        traj.velocities(k)
                    except TrajectoryError:
                        pass            # a file without velocities reads the same
    except TrajectoryError:
        pass


def main() -> None:
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()


if __name__ == "__main__":
    main()

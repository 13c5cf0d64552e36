"""A corpus of damaged and hostile raftbox trajectories, for raftan's reader (issue 31).

    python tests/corrupt/make_corpus.py OUT_DIR [--raftbox ./raftbox] [--stride 8]
        [--random 60] [--seed 31]

builds a small clean trajectory (raftbox, R_sys = 20 d, 6 frames, about 480 disks, 125 kB)
and from it, in OUT_DIR:

- ``flip-OFFSET.h5``: one byte of the first :data:`METADATA_BYTES` bytes (the superblock,
  the root group and most object headers) inverted, every ``stride``-th offset;
- ``random-K.h5``: seeded random damage over the whole file: 1, 5 or 100 bytes, each
  XORed with a random non-zero mask;
- ``crafted-NAME.h5``: one file for each damaged value or hostile HDF5 feature of
  :data:`CRAFTED` (written with h5py into a copy of the clean file);
- ``swmr-flip-OFFSET.h5`` (:func:`swmr_flips`): the same single-byte damage, every 128th
  offset, to the file of a raftbox killed while it wrote (marked as being written, so read
  with SWMR access, whose retries once hung on such damage).

:func:`build` returns the cases; :func:`unchecksummed_regions` the byte ranges of the clean
file that HDF5 stores without a checksum (raw data, global heaps), where damage can change
what is read without any reader being able to tell. tests/python/test_raftan_corpus.py runs
raftan's info, analyze and export on every case.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
METADATA_BYTES = 4096
# The clean run: small enough to analyse in a fraction of a second, big enough to hold
# every part of raftbox's layout (two frames' chunks, observables, checkpoint).
CLEAN_RUN = ("--set", "system.radius=20", "--set", "run.frames=6", "--set",
             "run.frame_spacing=linear", "--threads", "1", "--quiet", "--force")


@dataclass
class Case:
    """One corpus file: ``kind`` is flip, swmr-flip, random or crafted; ``offsets`` the
    damaged bytes (flips and random); ``why`` what a crafted file holds."""
    name: str
    path: Path
    kind: str
    offsets: list[int] = field(default_factory=list)
    why: str = ""


def clean_run(raftbox: Path, folder: Path) -> Path:
    """The clean trajectory, run by ``raftbox`` into ``folder``/clean.h5."""
    out = folder / "clean.h5"
    subprocess.run([str(raftbox), str(ROOT / "params" / "quick.ini"), *CLEAN_RUN, "-o",
                    str(out)], check=True, capture_output=True, timeout=300)
    return out


def _write(path: Path, data: bytes | bytearray) -> Path:
    path.write_bytes(bytes(data))
    return path


def killed_run(raftbox: Path, folder: Path) -> Path | None:
    """A trajectory whose raftbox was killed while it wrote (its superblock marked as being
    written), in ``folder``/killed.h5; None when the run ended before it could be killed."""
    out = folder / "killed.h5"
    proc = subprocess.Popen([str(raftbox), str(ROOT / "params" / "quick.ini"), "--set",
                             "system.radius=20", "--set", "run.frames=400", "--threads", "1",
                             "--quiet", "--force", "-o", str(out)])
    try:
        deadline = time.monotonic() + 120
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        time.sleep(0.3)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    marked = out.exists() and out.read_bytes()[11] & 0b101
    return out if proc.returncode == -signal.SIGKILL and marked else None


def flips(clean: Path, folder: Path, stride: int, prefix: str = "flip") -> list[Case]:
    data = clean.read_bytes()
    cases = []
    for off in range(0, min(METADATA_BYTES, len(data)), stride):
        x = bytearray(data)
        x[off] ^= 0xFF
        p = _write(folder / f"{prefix}-{off:05d}.h5", x)
        cases.append(Case(p.stem, p, prefix, [off]))
    return cases


def swmr_flips(killed: Path, folder: Path, stride: int = 128) -> list[Case]:
    return flips(killed, folder, stride, "swmr-flip")


def random_damage(clean: Path, folder: Path, count: int, seed: int) -> list[Case]:
    data = clean.read_bytes()
    rng = random.Random(seed)
    cases = []
    for k in range(count):
        x = bytearray(data)
        offsets = sorted(rng.sample(range(len(data)), (1, 5, 100)[k % 3]))
        for off in offsets:
            x[off] ^= rng.randrange(1, 256)
        p = _write(folder / f"random-{k:03d}.h5", x)
        cases.append(Case(p.stem, p, "random", offsets))
    return cases


# ----------------------------------------------------------------------------- crafted
def _replace(f: h5py.File, name: str, **kwargs) -> None:
    """Dataset ``name`` replaced by ``create_dataset(name, **kwargs)``."""
    del f[name]
    f.create_dataset(name, **kwargs)


def _first_ohdr(data: bytes) -> int:
    """The offset of the first object header (the root group's) in ``data``."""
    return data.index(b"OHDR")


def _root_header(f: h5py.File, path: Path) -> None:
    """Nothing through h5py: :func:`crafted` damages the header's bytes."""


def _edit(**attrs):
    def edit(f: h5py.File, path: Path) -> None:
        for name, (obj, value) in attrs.items():
            f[obj].attrs[name] = value
    return edit


def _diameter(value):
    def edit(f: h5py.File, path: Path) -> None:
        d = f["particles/trajectory/diameter"]
        x = d[...]
        x[7] = value
        d[...] = x
    return edit


def _position(value, frame: int = 2):
    def edit(f: h5py.File, path: Path) -> None:
        v = f["particles/trajectory/position/value"]
        x = v[frame]
        x[5, 0] = value
        v[frame] = x
    return edit


def _time(frame: int, value: float):
    def edit(f: h5py.File, path: Path) -> None:
        t = f["particles/trajectory/position/time"]
        x = t[...]
        x[frame] = value
        t[...] = x
    return edit


def _huge_declared(f: h5py.File, path: Path) -> None:
    """400 million disks declared, nothing stored: a reader that believes the shape
    allocates gigabytes."""
    n = 400_000_000
    frames = f["particles/trajectory/position/value"].shape[0]
    _replace(f, "particles/trajectory/position/value", shape=(frames, n, 3),
             maxshape=(None, n, 3), chunks=(1, 32768, 3), dtype="<f4")
    _replace(f, "particles/trajectory/diameter", shape=(n,), dtype="<f8")
    _replace(f, "particles/trajectory/mass", shape=(n,), dtype="<f8")
    f["parameters"].attrs["particle_count"] = n


def _huge_frames(f: h5py.File, path: Path) -> None:
    """A frame count of 2^40 declared for the times, nothing stored."""
    _replace(f, "particles/trajectory/position/time", shape=(1 << 40,), maxshape=(None,),
             chunks=(64,), dtype="<f8")
    f["checkpoint"].attrs["frames_complete"] = 1 << 40


def _target(path: Path, target: str) -> str:
    """``target``, or for "FIFO" the corpus folder's FIFO; "other.h5" is made whole."""
    if target == "FIFO":
        return str(path.parent / FIFO_NAME)
    other = path.parent / target
    with h5py.File(other, "w") as g:
        g["diameter"] = np.ones(1000)
    return str(other)


def _external_storage(target: str):
    def edit(f: h5py.File, path: Path) -> None:
        n = f["particles/trajectory/diameter"].shape[0]
        where = target if target.startswith("/") else _target(path, target)
        _replace(f, "particles/trajectory/diameter", shape=(n,), dtype="<f8",
                 external=[(where, 0, h5py.h5f.UNLIMITED)])
    return edit


def _external_link(target: str):
    def edit(f: h5py.File, path: Path) -> None:
        del f["particles/trajectory/diameter"]
        f["particles/trajectory/diameter"] = h5py.ExternalLink(_target(path, target),
                                                               "/diameter")
    return edit


def _virtual(f: h5py.File, path: Path) -> None:
    n = f["particles/trajectory/diameter"].shape[0]
    other = path.with_suffix(".source.h5")
    with h5py.File(other, "w") as g:
        g["diameter"] = np.ones(n)
    layout = h5py.VirtualLayout(shape=(n,), dtype="<f8")
    layout[:] = h5py.VirtualSource(str(other), "diameter", shape=(n,))
    del f["particles/trajectory/diameter"]
    f["particles/trajectory"].create_virtual_dataset("diameter", layout)


def _filter(f: h5py.File, path: Path) -> None:
    d = f["particles/trajectory/diameter"][...]
    _replace(f, "particles/trajectory/diameter", data=d, chunks=(len(d),), compression="lzf")


def _huge_chunk(f: h5py.File, path: Path) -> None:
    v = f["particles/trajectory/position/value"][...]
    _replace(f, "particles/trajectory/position/value", data=v, maxshape=(None, None, 3),
             chunks=(1, 1 << 23, 3))


def _text_diameter(f: h5py.File, path: Path) -> None:
    n = f["particles/trajectory/diameter"].shape[0]
    _replace(f, "particles/trajectory/diameter", data=np.array([b"abc"] * n))


def _flat_positions(f: h5py.File, path: Path) -> None:
    v = f["particles/trajectory/position/value"][...]
    _replace(f, "particles/trajectory/position/value", data=v.reshape(v.shape[0], -1))


def _short_diameter(f: h5py.File, path: Path) -> None:
    d = f["particles/trajectory/diameter"][...]
    _replace(f, "particles/trajectory/diameter", data=d[:-3])


def _observable(f: h5py.File, path: Path) -> None:
    v = f["observables/front_radius/value"]
    x = v[...]
    x[3] = np.nan
    v[...] = x


def _mass(f: h5py.File, path: Path) -> None:
    m = f["particles/trajectory/mass"]
    x = m[...]
    x[0] = -1.0
    m[...] = x


# name: (what it holds, how it is made). Every one must be refused.
CRAFTED = {
    "root-header": ("the root group's object header damaged", _root_header),
    "diameter-1.7e308": ("one diameter 1.7e308", _diameter(1.7e308)),
    "diameter-1e6": ("one diameter 1e6 d", _diameter(1e6)),
    "diameter-nan": ("one diameter NaN", _diameter(np.nan)),
    "diameter-zero": ("one diameter 0", _diameter(0.0)),
    "diameter-text": ("diameters as text", _text_diameter),
    "diameter-short": ("three diameters fewer than particles", _short_diameter),
    "position-nan": ("one position NaN", _position(np.nan)),
    "position-inf": ("one position infinite", _position(np.inf)),
    "position-outside": ("one position 1e6 d, far beyond the wall", _position(1e6)),
    "positions-flat": ("positions of rank 2", _flat_positions),
    "mass-negative": ("one mass -1", _mass),
    "front-nan": ("one front radius NaN", _observable),
    "time-nan": ("one frame time NaN", _time(3, np.nan)),
    "time-backwards": ("one frame time before the previous", _time(3, 1.0)),
    "frames-complete-negative": ("frames_complete = -5",
                                 _edit(frames_complete=("checkpoint", -5))),
    "frames-complete-text": ("frames_complete as text",
                             _edit(frames_complete=("checkpoint", "six"))),
    "completed-7": ("completed = 7", _edit(completed=("checkpoint", 7))),
    "phi-rcp-text": ("phi_rcp as text", _edit(phi_rcp=("parameters/surfactant", "abc"))),
    "phi-rcp-nan": ("phi_rcp NaN", _edit(phi_rcp=("parameters/surfactant", np.nan))),
    "phi-init-zero": ("phi_init = 0", _edit(phi_init=("parameters/system", 0.0))),
    "radius-huge": ("R_sys = 1e300", _edit(radius=("parameters/system", 1e300))),
    "radius-text": ("R_sys as text", _edit(radius=("parameters/system", "wide"))),
    "units-negative": ("units.length_m = -1", _edit(length_m=("parameters/units", -1.0))),
    "particle-count": ("particle_count not the particles stored",
                       _edit(particle_count=("parameters", 12))),
    "declared-400M-disks": ("400 M disks declared, none stored", _huge_declared),
    "declared-2^40-frames": ("2^40 frame times declared, six stored", _huge_frames),
    "external-storage": ("diameters kept in /etc/hostname (H5D external storage)",
                         _external_storage("/etc/hostname")),
    "external-storage-fifo": ("diameters kept in a FIFO (H5D external storage)",
                              _external_storage("FIFO")),
    "external-link": ("diameter an external link to another file",
                      _external_link("other.h5")),
    "external-link-fifo": ("diameter an external link to a FIFO", _external_link("FIFO")),
    "virtual-dataset": ("diameter a virtual dataset of another file", _virtual),
    "unknown-filter": ("diameter compressed by a filter raftbox never writes (lzf)", _filter),
    "huge-chunk": ("position chunks of 96 MiB", _huge_chunk),
}


FIFO_NAME = "corpus.fifo"


def crafted(clean: Path, folder: Path) -> list[Case]:
    fifo = folder / FIFO_NAME
    if not fifo.exists():
        os.mkfifo(fifo)
    cases = []
    for name, (why, make) in CRAFTED.items():
        p = folder / f"crafted-{name}.h5"
        p.write_bytes(clean.read_bytes())
        with h5py.File(p, "r+") as f:
            make(f, p)
        if name == "root-header":
            x = bytearray(p.read_bytes())
            x[_first_ohdr(x) + 12] ^= 0xFF
            p.write_bytes(bytes(x))
        cases.append(Case(p.stem, p, "crafted", why=why))
    fifo_case = Case("crafted-input-fifo", fifo, "crafted", why="the input itself a FIFO")
    return cases + [fifo_case]


def build(clean: Path, folder: Path, stride: int = 8, random_cases: int = 60,
          seed: int = 31) -> list[Case]:
    """Every corpus file, written into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    return (flips(clean, folder, stride) + random_damage(clean, folder, random_cases, seed)
            + crafted(clean, folder))


def unchecksummed_regions(path: Path) -> list[tuple[int, int]]:
    """[start, end) byte ranges of ``path`` that HDF5 keeps without a checksum: every
    dataset's raw data (contiguous storage, chunks) and the global heap collections
    (variable-length strings)."""
    regions = []
    with h5py.File(path, "r", swmr=True, locking=False) as f:
        def visit(name: str, obj) -> None:
            if not isinstance(obj, h5py.Dataset):
                return
            if obj.chunks:
                for i in range(obj.id.get_num_chunks()):
                    info = obj.id.get_chunk_info(i)
                    regions.append((info.byte_offset, info.byte_offset + info.size))
            elif obj.id.get_offset() is not None:
                start = obj.id.get_offset()
                regions.append((start, start + obj.id.get_storage_size()))
        f.visititems(visit)
    data = path.read_bytes()
    at = data.find(b"GCOL")
    while at >= 0:
        size = int.from_bytes(data[at + 8:at + 16], "little")
        regions.append((at, at + size))
        at = data.find(b"GCOL", at + 4)
    return sorted(regions)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--raftbox", type=Path, default=ROOT / "raftbox")
    parser.add_argument("--stride", type=int, default=8)
    parser.add_argument("--random", type=int, default=60)
    parser.add_argument("--seed", type=int, default=31)
    a = parser.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    clean = clean_run(a.raftbox, a.out)
    cases = build(clean, a.out, a.stride, a.random, a.seed)
    killed = killed_run(a.raftbox, a.out)
    if killed is not None:
        cases += swmr_flips(killed, a.out)
    for c in cases:
        print(f"{c.kind}\t{c.path}\t{c.why or ','.join(map(str, c.offsets[:8]))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

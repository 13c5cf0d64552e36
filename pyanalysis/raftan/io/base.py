"""The core of raftan's readers: what every reader shares, and the registry that finds one.

A reader is a module of this package that registers, under the name its files carry in
the root attribute ``format``, a function that reads such a file opened by
:func:`open_hdf5` (:func:`register_reader`); a file without that attribute is a raftbox
trajectory (H5MD, :mod:`raftan.io.h5md`). Readers import this module, never the other way
round; :mod:`raftan.io` imports them all.

:func:`open_hdf5` refuses, before anything is read, a file that is missing, not a regular
file, empty, not HDF5 or cut short (:func:`check_whole`), and one holding what would make
HDF5 read other files or load code (:func:`refuse_hostile`); it bounds HDF5's retries of
damaged metadata. Readers check the declared size of what they read whole
(:func:`check_stored`) and turn h5py's errors into one line (:func:`hdf5_errors`). Every
problem with the input raises :class:`TrajectoryError` with a one-line message.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import stat
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import h5py
import numpy as np

from ..errors import RaftanError, TrajectoryError, one_line

__all__ = ["PHI_RCP", "H5MD", "Units", "register_reader", "open_trajectory", "open_hdf5",
           "check_whole", "check_stored", "hdf5_errors", "refuse_hostile"]

SI_KEYS = ("length_m", "time_s", "force_N", "mass_kg", "velocity_m_per_s")
# raftbox's default surfactant.phi_rcp, for files (and sweep rows) that do not record it.
PHI_RCP = 0.84
H5MD = "h5md"       # the format of a file without a ``format`` attribute

_READERS: dict[str, Callable[[str, h5py.File], Any]] = {}


def register_reader(fmt: str, reader: Callable[[str, h5py.File], Any]) -> None:
    """Let :func:`open_trajectory` read files whose root ``format`` attribute is ``fmt``
    with ``reader(path, file)`` (the file opened by :func:`open_hdf5`; the reader closes it
    when it raises), which raises :class:`TrajectoryError` on bad input."""
    _READERS[fmt] = reader


def open_trajectory(path: str | os.PathLike) -> Any:
    """Open ``path`` with the reader its format names: a raftbox trajectory
    (:class:`raftan.io.h5md.Trajectory`), or a ``raftan image`` result file
    (:class:`raftan.io.image.ImageRecord`: the same attributes, with stored packing-fraction
    maps instead of positions, ``has_positions`` False). An unknown format is read as a
    trajectory, which refuses it."""
    p = os.fspath(path)
    f = open_hdf5(p)
    try:
        with hdf5_errors(p):
            fmt = plain_value(f.attrs.get("format", H5MD))
        return _READERS.get(str(fmt), _READERS[H5MD])(p, f)
    except BaseException:
        f.close()
        raise


def open_hdf5(path: str) -> h5py.File:
    """``path`` opened for reading, after :func:`check_whole` and before anything of it is
    read: a file no writer has open with HDF5's plain reader, a file marked as being
    written (by a live raftbox, or a killed one) with SWMR read access and at most
    :data:`SWMR_READ_ATTEMPTS` reads of each piece of metadata; then :func:`refuse_hostile`.
    Raises :class:`TrajectoryError`.

    HDF5's SWMR reader takes a metadata checksum that does not match for a writer caught
    mid-write and reads again, sleeping twice as long each time, 100 times by default:
    2^100 ns, so one flipped byte would hang the reader for ever."""
    writing = check_whole(path)
    try:
        try:
            f = _open_swmr(path) if writing else h5py.File(path, "r", locking=False)
        except OSError:
            if not writing:
                raise
            # not SWMR (an older format, a killed plain writer): HDF5 says what is wrong
            f = h5py.File(path, "r", locking=False)
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        msg = one_line(exc)
        if "already open for write" in msg:
            raise TrajectoryError(
                f"{path}: marked as open for writing by a process that is gone (run "
                f"`raftbox --resume {path}`, or `h5clear -s {path}`)"
            ) from None
        raise TrajectoryError(f"{path}: cannot open HDF5 file ({msg})") from None
    try:
        refuse_hostile(path, f)
    except BaseException:
        f.close()
        raise
    return f


# SWMR reads of a piece of metadata before its checksum counts as wrong: the sleeps between
# them double from 1 ns, so 30 tries wait at most 1.07 s in all, ample for a writer to finish
# the block it is writing.
SWMR_READ_ATTEMPTS = 30


@functools.lru_cache(maxsize=1)
def _hdf5_library() -> ctypes.CDLL | None:
    """The HDF5 library h5py runs on (dlopen of a loaded library returns its handle: the same
    library state), or None when it cannot be found."""
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "/" in line}
    except OSError:
        return None
    for path in sorted(paths):
        name = os.path.basename(path)
        if name.startswith("libhdf5") and "_hl" not in name and ".so" in name:
            lib = ctypes.CDLL(path)
            if hasattr(lib, "H5Pset_metadata_read_attempts"):
                return lib
    return None


def _open_swmr(path: str) -> h5py.File:
    """``path`` opened with SWMR read access, without file locking (raftbox may hold it open
    for writing) and with :data:`SWMR_READ_ATTEMPTS` reads of each piece of metadata.
    h5py has no call for the attempts: HDF5's own H5Pset_metadata_read_attempts sets them."""
    lib = _hdf5_library()
    if lib is None:     # no bound can be set: the plain reader, which says the file is open
        return h5py.File(path, "r", locking=False)
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fclose_degree(h5py.h5f.CLOSE_STRONG)
    fapl.set_file_locking(False, True)
    lib.H5Pset_metadata_read_attempts.argtypes = (ctypes.c_int64, ctypes.c_uint)
    if lib.H5Pset_metadata_read_attempts(fapl.id, SWMR_READ_ATTEMPTS) < 0:
        raise OSError("cannot bound HDF5's metadata read attempts")
    fid = h5py.h5f.open(os.fsencode(path), h5py.h5f.ACC_RDONLY | h5py.h5f.ACC_SWMR_READ,
                        fapl=fapl)
    return h5py.File(fid)


# The filters raftbox and raftan write (deflate, shuffle) and HDF5's checksum: any other
# would be loaded as a plugin from HDF5's plugin path, and bounds no compression ratio.
SAFE_FILTERS = {h5py.h5z.FILTER_DEFLATE: "deflate", h5py.h5z.FILTER_SHUFFLE: "shuffle",
                h5py.h5z.FILTER_FLETCHER32: "fletcher32"}
# deflate's largest compression ratio (one 258-byte match in a 2-bit code, at best).
DEFLATE_MAX_RATIO = 1032
MAX_CHUNK_BYTES = 64 << 20      # raftbox's chunks are 384 KiB, h5py's at most 1 MiB


def refuse_hostile(path: str, f: h5py.File) -> None:
    """Raise :class:`TrajectoryError` when the file holds what would make a reader read
    other files, load code, or allocate beyond reason: an external or user-defined link, a
    dataset with external raw storage or a virtual one (both read other files, a FIFO among
    them), a filter other than :data:`SAFE_FILTERS`, a chunk larger than
    :data:`MAX_CHUNK_BYTES`. Only metadata is read."""
    names: list[bytes] = []
    raw: list[tuple[int, int]] = []
    with hdf5_errors(path):
        # names only: an error raised inside HDF5's visit comes out garbled (SystemError)
        f.id.links.visit(names.append)
        for name in (n.decode("utf-8", "replace") for n in names):
            link = f.get(name, getlink=True)
            why = None
            if isinstance(link, h5py.ExternalLink):
                why = f"/{name} is an external link (to {link.filename}:{link.path})"
            elif not isinstance(link, (h5py.HardLink, h5py.SoftLink)):
                why = f"/{name} is a user-defined link"
            elif isinstance(link, h5py.HardLink):   # a soft link's target has its own
                obj = f.get(name)
                hazard = _dataset_hazard(obj) if isinstance(obj, h5py.Dataset) else None
                why = hazard and f"dataset /{name} {hazard}"
                if isinstance(obj, h5py.Dataset) and not hazard:
                    raw += _raw_extents(obj)
            if why:
                raise TrajectoryError(f"{path}: refused: {why}, which raftbox never writes")
    _check_global_heaps(path, raw)


def _dataset_hazard(ds: h5py.Dataset) -> str | None:
    """Why reading ``ds`` is unsafe, or None."""
    dcpl = ds.id.get_create_plist()
    layout = dcpl.get_layout()
    if layout == h5py.h5d.VIRTUAL:
        return "is a virtual dataset (its data is in other files)"
    if dcpl.get_external_count() > 0:
        name = dcpl.get_external(0)[0].decode("utf-8", "replace")
        return f"keeps its data in the external file {name!r}"
    for i in range(dcpl.get_nfilters()):
        code = dcpl.get_filter(i)[0]
        if code not in SAFE_FILTERS:
            return f"uses HDF5 filter {code}"
    if layout == h5py.h5d.CHUNKED:
        chunk = float(np.prod(dcpl.get_chunk(), dtype=np.float64)) * ds.dtype.itemsize
        if chunk > MAX_CHUNK_BYTES:
            return f"has chunks of {chunk:.0f} bytes"
    return None


def _raw_extents(ds: h5py.Dataset) -> list[tuple[int, int]]:
    """[start, end) of the bytes holding ``ds``'s raw data."""
    if ds.id.get_create_plist().get_layout() == h5py.h5d.CHUNKED:
        extents: list[tuple[int, int]] = []
        ds.id.chunk_iter(lambda c: extents.append((c.byte_offset, c.byte_offset + c.size)))
        return extents
    start = ds.id.get_offset()
    return [] if start is None else [(start, start + ds.id.get_storage_size())]


_GCOL = b"GCOL\x01"


def _check_global_heaps(path: str, raw: list[tuple[int, int]]) -> None:
    """Raise :class:`TrajectoryError` for a global heap collection (where HDF5 keeps
    variable-length strings, without a checksum) whose objects do not tile it: HDF5 walks
    them by their recorded sizes, and one damaged size sends it round for ever (seen with
    HDF5 2.0). The collections are searched outside the datasets' raw data ``raw``, which
    holds the bulk of a trajectory."""
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        start = 0
        for a, b in sorted(raw) + [(size, size)]:
            if a > start:
                fh.seek(start)
                gap = fh.read(a - start)
                at = gap.find(_GCOL)
                while at >= 0:
                    fh.seek(start + at)
                    length = _heap_length(fh.read(16))
                    fh.seek(start + at)
                    heap = fh.read(length) if 16 <= length <= min(size - start - at,
                                                                  MAX_CHUNK_BYTES) else b""
                    if not _heap_tiles(heap):
                        raise TrajectoryError(f"{path}: damaged HDF5 global heap at byte "
                                              f"{start + at} (its objects do not tile it)")
                    at = gap.find(_GCOL, at + max(length, 4))
            start = max(start, b)


def _heap_length(head: bytes) -> int:
    return int.from_bytes(head[8:16], "little") if len(head) == 16 else 0


def _heap_tiles(heap: bytes) -> bool:
    """Whether the objects of global heap collection ``heap`` (8-byte lengths) end exactly
    at its end, each advancing: HDF5's own walk (H5HG__cache_heap_deserialize)."""
    p, end = 16, len(heap)
    if end < 16:
        return False
    while p < end:
        if p + 16 > end:
            return True                     # a tail too short for an object: free space
        index = int.from_bytes(heap[p:p + 2], "little")
        size = int.from_bytes(heap[p + 8:p + 16], "little")
        need = 16 + (size + 7) // 8 * 8 if index > 0 else size
        if need <= 0 or p + need > end:
            return False
        p += need
    return True


def check_stored(path: str, ds: h5py.Dataset, name: str, slack_chunks: int = 0) -> None:
    """Raise :class:`TrajectoryError` unless the file holds the data ``ds`` declares, before
    it is read whole: its stored bytes times the largest compression ratio of its filters,
    plus ``slack_chunks`` chunks (a writer may have extended a series by a frame it has not
    written yet), reach its size. A damaged shape would otherwise allocate what it says."""
    with hdf5_errors(path):
        declared = float(np.prod(ds.shape, dtype=np.float64)) * ds.dtype.itemsize
        dcpl = ds.id.get_create_plist()
        if declared == 0 or dcpl.get_layout() == h5py.h5d.COMPACT:
            return                          # nothing, or held in its object header
        stored = ds.id.get_storage_size()
        deflated = any(dcpl.get_filter(i)[0] == h5py.h5z.FILTER_DEFLATE
                       for i in range(dcpl.get_nfilters()))
        chunk = (float(np.prod(ds.chunks, dtype=np.float64)) * ds.dtype.itemsize
                 if ds.chunks else 0.0)
    ratio = DEFLATE_MAX_RATIO if deflated else 1
    if stored * ratio + slack_chunks * chunk < declared:
        raise TrajectoryError(f"{path}: {name} declares shape {ds.shape} ({declared:.0f} "
                              f"bytes) but the file stores {stored} bytes of it")


@contextlib.contextmanager
def hdf5_errors(path: str, what: str = "unreadable trajectory") -> Iterator[None]:
    """Turn what h5py and numpy raise on damaged content (OSError, KeyError, RuntimeError,
    ValueError, TypeError, ...) into :class:`TrajectoryError`: ``PATH: WHAT (message)``."""
    try:
        yield
    except RaftanError:
        raise
    except (OSError, KeyError, RuntimeError, ValueError, TypeError, IndexError,
            OverflowError, MemoryError, UnicodeError, AttributeError) as exc:
        raise TrajectoryError(f"{path}: {what} ({one_line(exc)})") from None


def plain_value(value: Any) -> Any:
    """Turn an HDF5 attribute value into a plain Python value (str, int, float, list)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return plain_value(value[()])
        if value.size == 1 and value.dtype.kind not in "SUO":
            return plain_value(value.reshape(())[()])
        return [plain_value(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True)
class Units:
    """Physical units of a run, from ``/parameters/units``.

    ``d``, ``dgamma``, ``mu``, ``rho`` are the values the user gave (0 when not given).
    The conversion factors (multiply a natural-unit value to get SI) are None unless the
    file carries them.
    """

    d: float = 0.0
    dgamma: float = 0.0
    mu: float = 0.0
    rho: float = 0.0
    length_m: float | None = None
    time_s: float | None = None
    force_N: float | None = None
    mass_kg: float | None = None
    velocity_m_per_s: float | None = None

    @property
    def physical(self) -> bool:
        """True when lengths and times can be given in metres and seconds."""
        return self.length_m is not None and self.time_s is not None

    def as_dict(self) -> dict[str, Any]:
        return {
            "physical": self.physical,
            "d": self.d,
            "dgamma": self.dgamma,
            "mu": self.mu,
            "rho": self.rho,
            **{k: getattr(self, k) for k in SI_KEYS},
        }



_SIGNATURE = b"\x89HDF\r\n\x1a\n"
# A live writer's file may lag the end-of-file address it records by a chunk for a moment
# (32 kB seen, reading a 40 d run while it wrote): how long to wait for it to catch up.
LIVE_WRITER_WAIT_S = 3.0


def _superblock(head: bytes) -> tuple[int | None, bool]:
    """(end-of-file address or None, marked as open for writing) of a superblock ``head``
    (read from its signature on); None when ``head`` is too short or the address undefined."""
    version = head[8] if len(head) > 8 else None
    if version in (0, 1):           # offsets: base, free space, end of file, driver info
        size, first = (head[13] if len(head) > 13 else 0), 24 + 4 * version
        flags = int.from_bytes(head[20:24], "little")
    elif version in (2, 3):         # offsets: base, superblock extension, end of file, root
        size, first = (head[9] if len(head) > 9 else 0), 12
        flags = head[11] if len(head) > 11 else 0
    else:
        return None, False
    start = first + 2 * size
    if size not in (2, 4, 8) or len(head) < start + size:
        return None, False
    eof = int.from_bytes(head[start:start + size], "little")
    # flags: bit 0 open for writing, bit 2 SWMR writing (kept by a writer that was killed)
    return (None if eof == (1 << (8 * size)) - 1 else eof), bool(flags & 0b101)


def _read_superblock(path: str) -> tuple[int, bytes]:
    """(file size, bytes from the superblock's signature on) of a regular file."""
    try:
        # O_NONBLOCK: a FIFO put in the file's place would block the open
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with open(fd, "rb") as fh:
            info = os.fstat(fh.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise TrajectoryError(f"{path}: not a regular file (a FIFO, socket or "
                                      f"device), not a trajectory file")
            size = info.st_size
            if size == 0:
                raise TrajectoryError(f"{path}: empty file (0 bytes)")
            # The superblock is at 0 or, after a user block, at 512, 1024, 2048, ...
            offset = 0
            while offset < size:
                fh.seek(offset)
                head = fh.read(96)
                if head.startswith(_SIGNATURE):
                    return size, head
                offset = 512 if offset == 0 else 2 * offset
    except OSError as exc:
        raise TrajectoryError(f"{path}: cannot read ({exc.strerror or one_line(exc)})") from None
    raise TrajectoryError(f"{path}: not an HDF5 file")


def check_whole(path: str) -> bool:
    """Raise :class:`TrajectoryError` unless ``path`` is a whole HDF5 file: it exists, is a
    regular file, is not empty, holds an HDF5 superblock and is at least as long as the
    end-of-file address that superblock records. Returns whether the superblock marks the
    file as open for writing (a live writer's, or a killed one's).

    A file opened with SWMR read access escapes HDF5's own end-of-file check (a writer may
    be extending it), and reading a truncated one then retries its metadata reads without
    end, so a file cut short (a copy stopped or still under way, a full disk) must be
    refused before it is opened. A file marked as being written may lag its address while
    its writer extends it: it gets LIVE_WRITER_WAIT_S to catch up (a killed writer's file
    never does).
    """
    if not os.path.exists(path):
        raise TrajectoryError(f"{path}: no such file")
    if os.path.isdir(path):
        raise TrajectoryError(f"{path}: is a directory, not a trajectory file")
    deadline = time.monotonic() + LIVE_WRITER_WAIT_S
    while True:
        size, head = _read_superblock(path)
        eof, writing = _superblock(head)
        if eof is None:
            raise TrajectoryError(f"{path}: truncated: {size} bytes end inside the HDF5 "
                                  f"superblock")
        if size >= eof:
            return writing
        if not writing or time.monotonic() > deadline:
            raise TrajectoryError(f"{path}: truncated: {size} of the {eof} bytes its HDF5 "
                                  f"superblock records (a copy cut short or still under "
                                  f"way, or a full disk)")
        time.sleep(0.05)

"""Scan files: HDF5 through h5py, appendable shot by shot, read lazily.

Layout (format ``pdm2learn-scan`` version 1): one dataset per per-shot array,
all of the same length n, chunked and extensible along the first axis —
``waveforms`` (n, n_samples) and whatever the writer records (the
:class:`~pdm2learn.hardware.Scanner` writes ``shot``, ``point``, ``repeat``,
``frame``, ``kind``, ``target``, ``position``, ``angle``, ``target_angle``,
``seq``, ``t_trigger``, ``t_host``, ``n_average``, ``clipped``) — plus
``lost_frames`` (sequence numbers of frames lost on the link) and metadata as
file attributes (``fs``, ``waveform_scale``, ``temperature``, ``plan`` …;
JSON for structured values).

Version 2 adds ``crc32``: per shot, the CRC32 of that row's bytes in every
per-shot dataset, written with the row, so a torn or zeroed shot is found.

Files are written in HDF5's single-writer/multiple-reader (SWMR) mode and
flushed after every shot, so a writer killed at any moment leaves a file that
opens and holds every flushed shot; :func:`load_scan` can read a scan while it
is being acquired. A writer holds an exclusive lock (:class:`ScanLock`) for as
long as it writes, so a second writer is refused instead of destroying the
first one's shots.
"""

import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from pdm2learn.datasets import _scan_check
from pdm2learn.datasets._scan_check import CHECKSUM, LOST_FRAMES, row_checksums
from pdm2learn.exceptions import SalvageWarning, ScanFileDamaged, ScanFileInUse

__all__ = [
    "ScanLock",
    "ScanWaveforms",
    "ScanWriter",
    "load_scan",
    "save_scan",
    "shot_table",
]

# Keys of load_scan's Bunch that no dataset or attribute of the file replaces.
_RESERVED = ("DESCR", "attrs", "file", "integrity", "shots", "time")
FORMAT = "pdm2learn-scan"
FORMAT_VERSION = 2
_CHUNK_BYTES = 256 * 1024
# Deadline of the integrity check: a fixed allowance for starting the child
# process plus a reading rate far below any disk's, so only a hang exceeds it.
_CHECK_SECONDS = 10.0
_CHECK_BYTES_PER_S = 20e6


class ScanLock:
    """Exclusive, advisory write lock on a scan file, taken at once or refused.

    The lock is ``flock`` on a sidecar file ``<name>.lock`` next to the scan
    (not on the scan itself: HDF5 takes its own ``flock`` on the file, which
    would conflict with ours inside one process). The sidecar is left in place
    on release: deleting it would let a later writer lock a new inode while an
    earlier one still holds the old.

    Parameters
    ----------
    path : str or Path
        The scan file.

    Raises
    ------
    ScanFileInUse
        If another writer holds the lock (its process id is in the message).
    """

    def __init__(self, path):
        self.path = Path(path)
        self.lock_path = _lock_path(self.path)
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ScanFileInUse(
                f"{self.path} is being written by another process (pid {holder}); "
                "wait for that scan to end or stop it first: two writers would "
                "destroy each other's shots."
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def release(self):
        """Release the lock (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _lock_path(path):
    return path.with_name(path.name + ".lock")


def _writer_active(path):
    """Whether some process holds ``path``'s write lock right now."""
    try:
        fd = os.open(_lock_path(Path(path)), os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def _chunks(shape, dtype):
    row = int(np.prod(shape[1:], dtype=int)) * np.dtype(dtype).itemsize
    return (max(1, min(1024, _CHUNK_BYTES // max(1, row))), *shape[1:])


def _attr(value):
    """An HDF5 attribute value; containers as JSON (numpy arrays as lists).

    Raises TypeError for a container holding anything else JSON cannot hold.
    """
    if isinstance(value, dict | list | tuple):
        return json.dumps(value, default=_json_default)
    return value


def _json_default(value):
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _read_attr(value):
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str) and value[:1] in "[{":
        try:
            return json.loads(value)
        except (ValueError, RecursionError):  # not JSON, or nested too deep
            return value
    if isinstance(value, np.generic):
        return value.item()
    return value


class ScanWriter:
    """Append shots to a scan file, flushing after each.

    Parameters
    ----------
    path : str or Path
    fields : dict
        ``{name: (dtype, row_shape)}`` of the per-shot datasets (the ``crc32``
        checksum dataset is added).
    attrs : dict
        File attributes (dicts and lists are stored as JSON).
    lock : ScanLock or None, default=None
        The file's write lock if the caller already holds it (it then stays
        the caller's to release); otherwise the writer takes it and releases
        it on :meth:`close`.

    Use :meth:`open` to append to an existing file.
    """

    def __init__(self, path, fields, attrs, lock=None):
        self.path = Path(path)
        self._take_lock(lock)
        try:
            self._file = h5py.File(self.path, "w", libver="latest")
        except BaseException:
            self._release_lock()
            raise
        for name, (dtype, row) in {**fields, CHECKSUM: ("u4", ())}.items():
            shape = (0, *row)
            self._file.create_dataset(
                name, shape=shape, maxshape=(None, *row), dtype=dtype,
                chunks=_chunks((1, *row), dtype),
            )  # fmt: skip
        self._file.create_dataset(
            "lost_frames", shape=(0,), maxshape=(None,), dtype="u4", chunks=(1024,)
        )
        self._file.attrs["format"] = FORMAT
        self._file.attrs["format_version"] = FORMAT_VERSION
        self._file.attrs["created"] = datetime.now(UTC).isoformat()
        for key, value in attrs.items():
            if value is not None:
                self._file.attrs[key] = _attr(value)
        self._fields = list(fields)
        self._checksummed = True
        self._file.swmr_mode = True
        self._file.flush()
        self._keep_handles()

    def _keep_handles(self):
        # h5py looks datasets up by name and counts rows by walking the file:
        # at one shot per call that was most of a scan's time, so the writer
        # keeps its datasets and its row count.
        f = self._file
        self._datasets = {name: f[name] for name in self._written}
        self._lost = f[LOST_FRAMES]
        self._n = _n_rows(f)

    @property
    def _written(self):
        """The datasets that get a row per shot (a version-1 file has no checksums)."""
        return self._fields + [CHECKSUM] * self._checksummed

    def _take_lock(self, lock):
        self._owns_lock = lock is None
        self._lock = ScanLock(self.path) if lock is None else lock

    def _release_lock(self):
        if self._owns_lock:
            self._lock.release()

    @classmethod
    def open(cls, path, lock=None, salvage=False):
        """Open an existing scan file for appending.

        The file is checked first (see :func:`load_scan`); a damaged file is
        refused, so no shot is ever appended after damage. A file whose writer
        was killed still carries HDF5's "open for writing" mark; it is then
        rewritten from its content (checked intact) under the write lock,
        keeping its permissions.

        Parameters
        ----------
        path : str or Path
        lock : ScanLock or None, default=None
            As for :class:`ScanWriter`.
        salvage : bool, default=False
            Rewrite a damaged file with only its intact shots (checksums
            verified; a warning says how many were dropped) and append to
            that. The rewrite goes to a new file in the same folder, is
            synced to disk and renamed over the old one under the write lock,
            keeping its permissions: whenever the process dies, either the
            old file or the new one is complete.

        Raises
        ------
        ScanFileDamaged
            If the file is truncated, unreadable or holds a shot that fails
            its checksum, and ``salvage`` is false, or it cannot be salvaged
            (its structures are lost).
        ScanFileInUse
            If another process is writing it.
        """
        self = cls.__new__(cls)
        self.path = Path(path)
        self._take_lock(lock)
        try:
            self._file = _open_for_append(self.path, salvage)
        except BaseException:
            self._release_lock()
            raise
        f = self._file
        self._fields = [k for k in f if k not in (LOST_FRAMES, CHECKSUM)]
        self._checksummed = CHECKSUM in f
        n = _n_rows(f)
        for name in self._written:
            f[name].resize(n, axis=0)  # drop a row left half-written
        f.swmr_mode = True
        self._keep_handles()
        return self

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __len__(self):
        return self._n

    @property
    def fields(self):
        """Names of the per-shot datasets rows are appended to."""
        return list(self._fields)

    @property
    def attrs(self):
        """The file attributes, decoded."""
        return {k: _read_attr(v) for k, v in self._file.attrs.items()}

    def column(self, name):
        """All values of one per-shot dataset (in memory)."""
        return self._file[name][()]

    def append(self, row, lost_frames=()):
        """Append one shot (a mapping with every field) and flush.

        All or nothing: if anything fails (or Ctrl-C arrives) half way, the
        shot is removed again before the exception propagates.
        """
        self.extend({name: [row[name]] for name in self._fields}, lost_frames)

    def extend(self, arrays, lost_frames=()):
        """Append many shots: ``{name: array with one row per shot}``; flush.

        Each row's checksum is written with it.
        """
        datasets, lost = self._datasets, self._lost
        n, m = self._n, len(lost)
        try:
            rows = {name: _as_field(arrays[name], datasets[name].dtype)
                    for name in self._fields}  # fmt: skip
            lengths = {name: len(v) for name, v in rows.items()}
            if len(set(lengths.values())) > 1:
                raise ValueError(
                    f"every per-shot array needs the same number of rows, got "
                    f"{lengths}; pass one row per shot for each field."
                )
            if self._checksummed:
                rows[CHECKSUM] = np.array(row_checksums(rows), dtype="u4")
            for name, ds in datasets.items():
                ds.resize(n + len(rows[name]), axis=0)
                ds[n:] = rows[name]
            if len(lost_frames):
                lost.resize(m + len(lost_frames), axis=0)
                lost[m:] = lost_frames
        except BaseException:
            for ds in datasets.values():
                ds.resize(n, axis=0)
            lost.resize(m, axis=0)
            raise
        self._n = n + next(iter(lengths.values()), 0)
        self._file.flush()

    def close(self):
        """Flush and close the file and release the lock (idempotent)."""
        if self._file:
            self._file.close()
        self._release_lock()


def _n_rows(f):
    """Shots in a scan file: rows that every per-shot dataset holds."""
    return min((len(ds) for name, ds in f.items() if name != LOST_FRAMES), default=0)


def _open_for_append(path, salvage=False):
    """The checked file opened for appending (the caller holds the lock)."""
    report = _inspect(path, locked=True)
    problem = _damage(report)
    if problem and (not salvage or _unsalvageable(report)):
        how = (
            "no shot can be read from it safely, so it cannot be salvaged either; "
            "restore it from a copy or record the scan into a new file"
            if salvage
            else "resume with salvage=True (pdm2 scan --resume --salvage) to "
            "rewrite it with them and record the rest, or read them with "
            "load_scan(path, salvage=True)"
        )
        raise ScanFileDamaged(
            f"{path} is damaged ({problem}); it cannot be continued. "
            f"{report.n_intact} shot(s) are intact: {how}."
        )
    if problem:
        rows = np.setdiff1d(np.arange(report.n_rows), report.damaged)
        _rewrite(path, rows)
        warnings.warn(
            f"{path} was damaged ({problem}): rewritten with its {len(rows)} "
            f"intact shot(s), {report.n_rows - len(rows)} dropped.",
            SalvageWarning,
            stacklevel=3,
        )
    try:
        f = h5py.File(path, "a", libver="latest")
    except OSError:
        _rewrite(path)
        f = h5py.File(path, "a", libver="latest")
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise ValueError(
            f"{path} is not a pdm2learn scan file (no format='{FORMAT}' "
            "attribute); choose another path."
        )
    return f


def _unsalvageable(report):
    """Whether no shot of a damaged file can be told intact."""
    return bool(report.error) or (report.truncated and not report.checksummed)


def _rewrite(path, rows=None):
    """Replace ``path`` by a copy holding only ``rows`` (default all) of each shot.

    Only under the write lock: no other writer can be using the file
    replaced. Used for a file left marked open by a killed writer (read
    through SWMR) and to salvage a damaged one. The copy is written to a new
    file in the same folder, synced, then renamed over the old one (atomic),
    and the folder synced: at every moment one complete file is at ``path``.
    """
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(path, "r", swmr=True) as src:
            n = _n_rows(src)
            keep = np.arange(n) if rows is None else np.asarray(rows, dtype=int)
            with h5py.File(tmp, "w", libver="latest") as dst:
                for key, value in src.attrs.items():
                    dst.attrs[key] = value
                for name, ds in src.items():
                    data = ds[()] if name == LOST_FRAMES else ds[:n][keep]
                    dst.create_dataset(
                        name, data=data, maxshape=(None, *ds.shape[1:]),
                        chunks=ds.chunks,
                    )  # fmt: skip
        shutil.copymode(path, tmp)  # mkstemp makes it 0600
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync(path.parent)


def _fsync(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _inspect(path, locked=False):
    """Integrity report of a scan file, with a deadline (never a hang).

    Compares the file's size with the end-of-file address its superblock
    records (SWMR reading skips that check), then runs the checksum walk of
    :mod:`._scan_check` in a child process that is killed at the deadline.
    ``locked``: the caller holds the write lock, so no writer is live.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such scan file.")
    size = path.stat().st_size
    stored = _scan_check.superblock_eof(path)
    if stored is None and size and _scan_check.cut_in_superblock(path):
        raise ScanFileDamaged(
            f"{path} is damaged (truncated: {size} bytes on disk, inside its "
            "HDF5 superblock); no shot can be read from it; restore it from a copy."
        )
    if stored is None:
        raise ValueError(
            f"{path} is not a pdm2learn scan file (not HDF5: no superblock at "
            "its start); write scans with pdm2learn.datasets.save_scan."
        )
    live = not locked and _writer_active(path)
    timeout = _CHECK_SECONDS + size / _CHECK_BYTES_PER_S
    command = [sys.executable, _scan_check.__file__, str(path), "swmr"]
    try:
        run = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        report = {"n_rows": 0, "n_in_flight": 0, "damaged": [],
                  "checksummed": False,
                  "error": f"HDF5 did not finish reading it within {timeout:.0f} s, "
                           "so its internal structures are damaged"}  # fmt: skip
    else:
        if run.returncode:
            raise RuntimeError(f"the scan file check failed to run: {run.stderr}")
        report = json.loads(run.stdout)
    n_intact = 0 if report["error"] else report["n_rows"] - len(report["damaged"])
    return Bunch(
        **report, n_intact=n_intact, size=size, stored_size=stored, live=live,
        truncated=not live and size < stored,
    )  # fmt: skip


def _damage(report):
    """What is wrong with a file, in words, or "" if nothing."""
    problems = []
    if report.truncated:
        problems.append(
            f"truncated: {report.size} bytes on disk, {report.stored_size} "
            "recorded in its HDF5 superblock"
        )
    if report.error:
        problems.append(f"unreadable: {report.error}")
    elif report.damaged:
        shown = ", ".join(str(i) for i in report.damaged[:5])
        more = ", …" if len(report.damaged) > 5 else ""
        problems.append(
            f"{len(report.damaged)} of {report.n_rows} shots fail their checksum "
            f"(rows {shown}{more})"
        )
    return "; ".join(problems)


class ScanWaveforms:
    """Lazy view of a scan's waveforms: indexing reads only what is asked.

    Indexing returns float64 arrays in sensor units (stored ADC codes times
    the file's ``waveform_scale``); ``np.asarray`` reads everything. ``raw``
    is the underlying :class:`h5py.Dataset`; ``rows`` (ascending indices into
    it, or None for all) are the shots shown, e.g. the intact ones.
    """

    def __init__(self, dataset, scale=1.0, rows=None):
        self.raw = dataset
        self.scale = float(scale)
        self.rows = rows

    def __repr__(self):
        return f"{type(self).__name__}(shape={self.shape}, scale={self.scale:g})"

    @property
    def shape(self):
        """``(n_shots, n_samples)``."""
        n = self.raw.shape[0] if self.rows is None else len(self.rows)
        return (n, *self.raw.shape[1:])

    @property
    def ndim(self):
        """2."""
        return self.raw.ndim

    @property
    def dtype(self):
        """float64: what indexing returns."""
        return np.dtype(float)

    def __len__(self):
        return self.shape[0]

    def __getitem__(self, key):
        if self.rows is None:
            return np.asarray(self.raw[key], dtype=float) * self.scale
        key = key if isinstance(key, tuple) else (key,)
        first, rest = (key[0], key[1:]) if key else (slice(None), ())
        if first is Ellipsis:
            first, rest = slice(None), (Ellipsis, *rest)
        picked = self.rows[first]
        if np.ndim(picked) == 0:
            block = self.raw[int(picked)][rest]
        else:  # h5py reads ascending, distinct rows: read those, then reorder
            unique, order = np.unique(picked, return_inverse=True)
            block = self.raw[unique.tolist()] if len(unique) else self.raw[0:0]
            block = block[order][(slice(None), *rest)]
        return np.asarray(block, dtype=float) * self.scale

    def __array__(self, dtype=None, copy=None):
        out = self[()]
        return out if dtype is None else out.astype(dtype)

    def iter_chunks(self, size=256):
        """Yield consecutive blocks of at most ``size`` waveforms."""
        for start in range(0, len(self), size):
            yield self[start : start + size]


def load_scan(path, salvage=False) -> Bunch:
    """Read a scan file lazily, after checking its integrity.

    The check compares the file's size with the size its HDF5 superblock
    records (a truncated file), reads every structure, and compares each
    shot's bytes with the checksum written with it (a torn or zeroed shot). It
    runs in a child process with a deadline, so a damaged file can never hang
    the caller; it reads the whole file once.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`save_scan` or ``Scanner.acquire`` (also while
        it is being written, or after its writer was killed).
    salvage : bool, default=False
        Return the intact shots of a damaged file (with a warning saying how
        many were dropped) instead of refusing it. Files without checksums
        (format version 1) cannot be salvaged when truncated: their intact
        shots cannot be told from the lost ones.

    Returns
    -------
    data : Bunch
        ``waveforms`` — a :class:`ScanWaveforms`, read on indexing — every
        other per-shot dataset as an in-memory array (``position`` (n, 3) mm,
        ``angle`` (n,) rad, …), ``lost_frames``, ``time`` (n_samples,) in s,
        ``attrs`` (all metadata) with ``fs``, ``temperature``, ``plan`` etc.
        also as keys, ``integrity`` (``n_intact``, ``n_dropped``, ``damaged``
        rows, ``n_in_flight`` (a shot being appended when its writer stopped:
        never acknowledged, not returned), ``checksummed``, ``truncated``),
        ``file`` (the open :class:`h5py.File`; call ``data.file.close()`` when
        done) and ``DESCR``.

    Raises
    ------
    ScanFileDamaged
        A damaged file without ``salvage``, or one that cannot be salvaged; the
        message names the damage and the intact shots.
    """
    report = _inspect(path)
    problem = _damage(report)
    unsalvageable = _unsalvageable(report)
    if problem and (not salvage or unsalvageable):
        how = (
            "no shot can be read from it safely; restore it from a copy"
            if unsalvageable
            else "load_scan(path, salvage=True) returns them"
        )
        raise ScanFileDamaged(
            f"{path} is damaged ({problem}); {report.n_intact} shot(s) are "
            f"intact; {how}."
        )
    f = h5py.File(path, "r", swmr=True)
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise ValueError(
            f"{path} is not a pdm2learn scan file (no format='{FORMAT}' attribute); "
            "write it with pdm2learn.datasets.save_scan."
        )
    waveforms = f.get("waveforms")
    if not isinstance(waveforms, h5py.Dataset) or waveforms.ndim != 2:
        f.close()
        raise ValueError(
            f"{path} has no 'waveforms' dataset of shape (n, n_samples); a scan "
            "file needs one (pdm2learn.datasets.save_scan writes it)."
        )
    n = report.n_rows
    rows = np.setdiff1d(np.arange(n), report.damaged)
    if problem:
        warnings.warn(
            f"{path} is damaged ({problem}): returning its {len(rows)} intact "
            f"shot(s), {len(report.damaged)} dropped.",
            SalvageWarning,
            stacklevel=2,
        )
    attrs = {k: _read_attr(v) for k, v in f.attrs.items()}
    data = Bunch(attrs=attrs, file=f)
    for key, value in attrs.items():
        if key not in _RESERVED:
            data.setdefault(key, value)
    data.integrity = Bunch(
        n_intact=len(rows), n_dropped=len(report.damaged),
        damaged=np.asarray(report.damaged, dtype=int),
        n_in_flight=report.n_in_flight, checksummed=report.checksummed,
        truncated=report.truncated,
    )  # fmt: skip
    shown = None if len(rows) == len(f["waveforms"]) else rows
    columns = []
    for name, ds in f.items():
        if name in _RESERVED:
            warnings.warn(
                f"{path}: the per-shot dataset '{name}' has the name of a key "
                f"load_scan sets itself; read it as data.file['{name}'].",
                stacklevel=2,
            )
        elif name == "waveforms":
            scale = attrs.get("waveform_scale", 1.0)
            data.waveforms = ScanWaveforms(ds, scale, rows=shown)
        elif name != CHECKSUM:
            values = ds[()] if name == LOST_FRAMES else ds[:n][rows]
            if values.dtype.kind == "S":
                values = np.char.decode(values, "utf-8")
            data[name] = values
            if name != LOST_FRAMES:
                columns.append(name)
    data.shots = shot_table({name: data[name] for name in columns})
    fs = attrs.get("fs")
    if fs:
        data.time = np.arange(f["waveforms"].shape[1]) / fs
    data.DESCR = (
        f"PDM² scan {Path(path).name}: {len(rows)} shots of "
        f"{f['waveforms'].shape[1]} samples" + (f" at {fs:g} Hz" if fs else "") + "."
    )
    return data


# Scanners before the one shot table (docs/shots.md) wrote the pose as arrays.
_OLD_POSE = {
    "position": ("sx", "sy", "sz"),
    "target": ("target_sx", "target_sy", "target_sz"),
    "angle": ("theta",),
    "target_angle": ("target_theta",),
}


# The shot table's columns in their documented order (docs/shots.md).
SHOT_COLUMNS = (
    "shot", "point", "repeat", "kind", "frame", "row", "slice", "sx", "sy", "sz",
    "theta", "target_sx", "target_sy", "target_sz", "target_theta", "distance",
    "label", "seq", "t_trigger", "t_host", "n_average", "clipped",
)  # fmt: skip


def shot_table(columns):
    """The shot table (docs/shots.md) of a scan's per-shot arrays.

    One-dimensional arrays become columns as they are; the pose arrays of
    files written before the shot table (``position``, ``target`` (n, 3),
    ``angle``, ``target_angle``) are renamed to its columns.
    """
    table = {}
    for name, values in columns.items():
        names = _OLD_POSE.get(name, (name,))
        values = np.asarray(values)
        if values.ndim == 1 and len(names) == 1:
            table[names[0]] = values
        elif values.ndim == 2 and values.shape[1] == len(names):
            table.update(zip(names, values.T, strict=True))
    others = sorted(set(table) - set(SHOT_COLUMNS))
    order = [c for c in SHOT_COLUMNS if c in table] + others
    return pd.DataFrame({c: table[c] for c in order})


def _as_field(values, dtype):
    """Rows for a dataset of ``dtype``; text goes into byte fields as UTF-8."""
    if dtype.kind == "S":
        values = [v.encode() if isinstance(v, str) else v for v in values]
    return np.asarray(values, dtype=dtype)


def _stored(array):
    """``array`` as HDF5 stores it: text (str or object arrays) as UTF-8 bytes."""
    if array.dtype.kind in "UO":
        return np.char.encode(array.astype(str), "utf-8")
    return array


def save_scan(path, data, **attrs) -> Path:
    """Write shots to a scan file in one go.

    Parameters
    ----------
    path : str or Path
    data : mapping
        Must contain ``waveforms`` (n, n_samples). Every other array with n
        rows becomes a per-shot dataset, and each column of a DataFrame with
        n rows one too; other arrays (e.g. a contour), scalars, strings, dicts
        and lists become attributes (numpy arrays in containers as lists) — so
        a ``make_*`` Bunch saves as is; other values, containers of non-data
        objects and the keys :func:`load_scan` derives itself (``time``,
        ``DESCR``, ``file``, ``attrs``, ``integrity``) are skipped. Per-shot
        names must not contain ``/`` (HDF5 reads it as a group path).
    **attrs
        More attributes (e.g. ``fs=10e6``, ``temperature=20.0``).

    Returns
    -------
    path : Path
    """
    if "waveforms" not in data:
        raise ValueError("data needs 'waveforms' of shape (n, n_samples).")
    waveforms = np.asarray(data["waveforms"])
    if waveforms.ndim != 2:
        raise ValueError(
            f"waveforms must have shape (n, n_samples), got {waveforms.shape}."
        )
    n = len(waveforms)
    arrays, meta = {}, {}
    for key, value in data.items():
        if isinstance(value, pd.DataFrame) and len(value) == n:
            # A per-shot table (e.g. ``shots``): one dataset per column.
            for column in value.columns:
                arrays.setdefault(str(column), _stored(value[column].to_numpy()))
            continue
        if key in _RESERVED:
            continue
        if isinstance(value, str | int | float | bool | np.generic | dict | list):
            try:
                meta[key] = _attr(value)
            except TypeError:  # e.g. a list of scene objects: not data
                pass
            continue
        array = np.asarray(value) if hasattr(value, "__len__") else None
        if array is None or array.ndim == 0:
            continue
        array = _stored(array)
        if len(array) == n:
            arrays[key] = array
        else:  # not one row per shot: kept whole, as an attribute
            meta[key] = array
    for key in arrays:
        if "/" in key:
            raise ValueError(
                f"per-shot array name {key!r} contains '/', which HDF5 reads as "
                "a group path; rename it (e.g. with '_')."
            )
    meta.update(attrs)
    fields = {k: (v.dtype, v.shape[1:]) for k, v in arrays.items()}
    path = Path(path)
    with ScanWriter(path, fields, meta) as writer:
        writer.extend(arrays)
    return path

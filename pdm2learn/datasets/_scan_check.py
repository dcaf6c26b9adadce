"""Integrity check of a scan file, run as a script in a child process.

HDF5 can loop forever on damaged internal structures (a zeroed object header
or chunk index), and nothing interrupts it from inside the process. The
reader therefore runs this check in a child process with a deadline; once the
check has walked every structure the reader needs, the parent's own open of
the same bytes cannot hang. The script imports only h5py and numpy, so it
starts in a fraction of a second.

Prints one JSON object: ``n_rows`` (shots every per-shot dataset holds),
``n_in_flight`` (rows some datasets hold and others do not: a shot being
appended when the writer stopped), ``damaged`` (row indices whose stored
checksum does not match their bytes), ``checksummed`` and ``error`` (why the
file could not be read, or null).
"""

import json
import struct
import sys
import zlib

CHECKSUM = "crc32"
LOST_FRAMES = "lost_frames"
_BLOCK_BYTES = 8 * 1024 * 1024
_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def superblock_eof(path):
    """The end-of-file address the HDF5 superblock records, in bytes.

    Returns None if the file does not start with an HDF5 superblock (HDF5 also
    looks at offsets 512, 1024, …, where a user block would put it; scan files
    have none). Superblock versions 0 and 1 put the address after two more
    fields than versions 2 and 3.
    """
    with open(path, "rb") as f:
        head = f.read(64)
    if len(head) < 48 or head[:8] != _SIGNATURE or head[8] > 3:
        return None
    version = head[8]
    offset_size = head[9] if version >= 2 else head[13]
    base_at = {0: 24, 1: 28}.get(version, 12)  # base address, then two fields
    eof_at = base_at + 2 * offset_size
    if offset_size not in (2, 4, 8) or eof_at + offset_size > len(head):
        return None
    fmt = {2: "<H", 4: "<I", 8: "<Q"}[offset_size]
    base = struct.unpack(fmt, head[base_at : base_at + offset_size])[0]
    eof = struct.unpack(fmt, head[eof_at : eof_at + offset_size])[0]
    return base + eof


def cut_in_superblock(path):
    """Whether the file is an HDF5 file cut before its superblock ended."""
    with open(path, "rb") as f:
        head = f.read(64)
    n = min(len(head), len(_SIGNATURE))
    return len(head) < 48 and head[:n] == _SIGNATURE[:n]


def row_bytes(values):
    """The bytes a row's checksum covers: little-endian, C order."""
    dtype = values.dtype
    if dtype.byteorder == ">" or (dtype.byteorder == "=" and sys.byteorder == "big"):
        values = values.astype(dtype.newbyteorder("<"))
    return values.tobytes(order="C")


def row_checksums(columns):
    """CRC32 of each row over all per-shot columns in name order.

    ``columns`` maps names to arrays with one row per shot.
    """
    names = sorted(columns)
    n = len(columns[names[0]]) if names else 0
    out = []
    for i in range(n):
        crc = 0
        for name in names:
            crc = zlib.crc32(row_bytes(columns[name][i]), crc)
        out.append(crc)
    return out


def check(path, swmr):
    """Walk the file and compare each row with its checksum; a report dict."""
    import h5py

    report = {"n_rows": 0, "n_in_flight": 0, "damaged": [], "checksummed": False,
              "error": None}  # fmt: skip
    try:
        with h5py.File(path, "r", swmr=swmr) as f:
            names = [k for k in f if k != LOST_FRAMES]
            for name in [*names, LOST_FRAMES]:
                link = f.get(name, getlink=True)
                if isinstance(link, h5py.ExternalLink | h5py.SoftLink):
                    # Never followed: a scan file holds its own data.
                    raise ValueError(f"'{name}' is a link, not a dataset of this file")
            for name in names:
                if not isinstance(f[name], h5py.Dataset) or f[name].ndim < 1:
                    raise ValueError(f"'{name}' is not a per-shot dataset")
            lengths = [len(f[k]) for k in names]
            n = min(lengths, default=0)
            report["n_rows"], report["n_in_flight"] = n, max(lengths, default=0) - n
            if LOST_FRAMES in f:
                f[LOST_FRAMES][()]
            fields = [k for k in names if k != CHECKSUM]
            list(f.attrs.values())  # decoding every attribute walks their storage
            if CHECKSUM not in f:
                for name in fields:  # no checksums: still read every byte once
                    _read_blocks(f[name], n)
                return report
            report["checksummed"] = True
            stored = f[CHECKSUM][:n]
            step = max(1, _BLOCK_BYTES // max(1, _row_size(f, fields)))
            for start in range(0, n, step):
                stop = min(n, start + step)
                block = {k: f[k][start:stop] for k in fields}
                for i, crc in enumerate(row_checksums(block), start):
                    if crc != int(stored[i]):
                        report["damaged"].append(i)
    except Exception as exc:  # any failure is what the report says
        report["error"] = f"{type(exc).__name__}: {exc}"
    return report


def _row_size(f, fields):
    return sum(f[k].dtype.itemsize * _items(f[k]) for k in fields)


def _items(ds):
    size = 1
    for dim in ds.shape[1:]:
        size *= dim
    return size


def _read_blocks(ds, n):
    step = max(1, _BLOCK_BYTES // max(1, ds.dtype.itemsize * _items(ds)))
    for start in range(0, n, step):
        ds[start : min(n, start + step)]


if __name__ == "__main__":
    print(json.dumps(check(sys.argv[1], swmr=sys.argv[2] == "swmr")))

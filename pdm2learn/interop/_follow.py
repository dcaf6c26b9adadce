"""Following a scan file while its writer appends shots (HDF5 SWMR reading)."""

import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Iterator

__all__ = ["follow_scan"]


def follow_scan(path, interval=0.2, stop=None) -> "Iterator[tuple]":
    """Yield the shots of a scan file as they are written, until its writer ends.

    The file may not exist yet (the scanner creates it at the first shot). A
    shot is yielded once its checksum matches, so a row caught half written
    waits for the next look. Works on a finished file too: it yields every
    shot and returns.

    Parameters
    ----------
    path : str or Path
        The scan file (``pdm2 scan -o``).
    interval : float, default=0.2
        Seconds between two looks at the file.
    stop : threading.Event or None
        Set it to end the generator at the next look.

    Yields
    ------
    record, attrs : dict, dict
        The shot's row of the shot table with its ``waveforms`` (ADC codes),
        as ``Shot.record()`` gives it, and the file's metadata.
    """
    import h5py

    from pdm2learn.datasets._scan import FORMAT, _read_attr, _writer_active
    from pdm2learn.datasets._scan_check import CHECKSUM, LOST_FRAMES, row_checksums

    path = Path(path)

    def stopped():
        return stop is not None and stop.is_set()

    f = None
    while f is None:
        if stopped():
            return
        try:  # until the writer has created it and switched to SWMR mode
            f = h5py.File(path, "r", swmr=True)
        except OSError as exc:
            if path.exists() and not _writer_active(path):
                raise ValueError(
                    f"{path} is not a readable scan file ({exc}); give the file "
                    "pdm2 scan -o writes."
                ) from None
            time.sleep(interval)
            continue
        if f.attrs.get("format") != FORMAT or not len(f):
            # A file caught while its writer creates it has no metadata or
            # datasets yet; only a finished one without them is no scan.
            f.close()
            f = None
            if not _writer_active(path):
                raise ValueError(f"{path} is not a pdm2learn scan file (no "
                                 f"format='{FORMAT}' attribute).")  # fmt: skip
            time.sleep(interval)
    with f:
        attrs = {k: _read_attr(v) for k, v in f.attrs.items()}
        datasets = {name: ds for name, ds in f.items() if name != LOST_FRAMES}
        fields = [name for name in datasets if name != CHECKSUM]
        done = 0
        while not stopped():
            writing = _writer_active(path)  # before reading: the last look is whole
            for ds in datasets.values():
                ds.refresh()
            n = min(len(ds) for ds in datasets.values())
            while done < n:
                row = {name: datasets[name][done : done + 1] for name in fields}
                if CHECKSUM in datasets and (row_checksums(row)[0]
                                             != datasets[CHECKSUM][done]):  # fmt: skip
                    break  # caught mid-write: look again
                yield {name: _value(values[0]) for name, values in row.items()}, attrs
                done += 1
            if not writing and done == n:
                return
            time.sleep(interval)


def _value(value):
    """A stored field as the shot table holds it (text decoded)."""
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, bytes):
        return value.decode()
    return value.item() if isinstance(value, np.generic) else value

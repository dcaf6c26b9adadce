"""Reading the shots a workflow step needs from a scan (file or virtual dataset)."""

from pathlib import Path

import numpy as np
from sklearn.utils import Bunch

__all__ = ["as_scan", "check_same_rate", "select"]


def as_scan(scan):
    """A scan Bunch: ``scan`` itself, or the file it names read by ``load_scan``."""
    if isinstance(scan, str | Path):
        from pdm2learn.datasets import load_scan

        return load_scan(scan)
    missing = [key for key in ("waveforms", "shots", "fs") if key not in scan]
    if missing:
        raise ValueError(
            f"A scan needs {', '.join(missing)}: pass a scan file's path, "
            "load_scan(path), or a virtual dataset such as make_ranging(...)."
        )
    return scan if isinstance(scan, Bunch) else Bunch(**scan)


def select(scan, kinds, what):
    """Shot-table rows of ``kinds`` and their waveforms (float array).

    Parameters
    ----------
    scan : Bunch
        From :func:`as_scan`.
    kinds : tuple of str
        The ``kind`` values wanted.
    what : str
        What the shots are for, for the error message (e.g. "a ranging fit").

    Returns
    -------
    shots : pandas.DataFrame
        The selected rows, re-indexed from 0.
    waveforms : ndarray of shape (n, n_samples)
    """
    shots = scan.shots
    if "kind" not in shots.columns:
        raise ValueError(
            "The scan's shot table has no 'kind' column (docs/shots.md); record "
            "it with a ScanPlan (pdm2 scan --plan NAME)."
        )
    mask = shots["kind"].isin(kinds).to_numpy()
    if not mask.any():
        found = ", ".join(sorted(map(str, shots["kind"].unique()))) or "none"
        raise ValueError(
            f"{what} needs shots of kind {' or '.join(kinds)}, but the scan holds "
            f"{found}; record one with pdm2 scan --plan "
            f"{_PLAN_OF_KIND.get(kinds[0], kinds[0])}."
        )
    index = np.flatnonzero(mask)
    if mask.all():
        waveforms = np.asarray(scan.waveforms, dtype=float)
    else:
        waveforms = np.asarray(scan.waveforms[index.tolist()], dtype=float)
    return shots.iloc[index].reset_index(drop=True), waveforms


_PLAN_OF_KIND = {"ranging": "ranging", "material": "materials", "tip": "calibration",
                 "edge": "calibration", "object": "object"}  # fmt: skip


def check_same_rate(scan, model, what):
    """Refuse a model whose steps were built for another sampling rate (``fs``)."""
    params = model.get_params(deep=True) if hasattr(model, "get_params") else {}
    rates = {
        float(value) for key, value in params.items()
        if (key == "fs" or key.endswith("__fs")) and isinstance(value, int | float)
    }  # fmt: skip
    other = sorted(r for r in rates if not np.isclose(r, float(scan.fs)))
    if other:
        raise ValueError(
            f"The {what} was built for waveforms sampled at {other[0]:g} Hz but "
            f"the scan is sampled at {float(scan.fs):g} Hz; fit it on a scan "
            "recorded at the same rate."
        )

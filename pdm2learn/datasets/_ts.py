"""Read and write equal-length univariate ``.ts`` files (the UCR/UEA archive format)."""

from pathlib import Path

import numpy as np

__all__ = ["load_ts", "save_ts"]


def load_ts(path, dtype=np.float64) -> tuple:
    """Read a univariate, equal-length ``.ts`` file.

    The format (sktime/aeon, UCR/UEA archive): ``#`` comment lines, ``@`` header
    lines (``@problemName``, ``@univariate``, ``@equalLength``,
    ``@classLabel true a b …``, …), then after ``@data`` one series a line,
    comma-separated values and, with class labels, ``:label`` at the end.

    Parameters
    ----------
    path : str or path-like
    dtype : numpy dtype, default=float64

    Returns
    -------
    X : ndarray of shape (n_series, n_timepoints)
    y : ndarray of str of shape (n_series,) or None
        The labels, or ``None`` when the file has no class labels.

    Examples
    --------
    >>> import sktime, pathlib
    >>> from pdm2learn.datasets import load_ts
    >>> data = pathlib.Path(sktime.__file__).parent / "datasets" / "data"
    >>> X, y = load_ts(data / "GunPoint" / "GunPoint_TRAIN.ts")
    >>> X.shape, sorted(set(y.tolist()))
    ((50, 150), ['1', '2'])
    """
    try:
        return _read_ts(path, dtype)
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{path}: not a .ts file: it is not UTF-8 text (byte "
            f"{exc.object[exc.start]:#04x} is not valid there); check the path."
        ) from None


def _read_ts(path, dtype):
    header, rows, labels = {}, [], []
    in_data = False
    # utf-8-sig: files saved by Windows tools start with a byte-order mark.
    with open(path, encoding="utf-8-sig") as handle:
        for number, raw in enumerate(handle, start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            if not in_data:
                if not line.startswith("@"):
                    raise ValueError(
                        f"{path}:{number}: expected a '@' header line before @data."
                    )
                key, _, value = line[1:].partition(" ")
                key = key.lower()
                if key == "data":
                    in_data = True
                    declared = _declared_labels(path, header.get("classlabel"))
                else:
                    header[key] = value.strip()
                continue
            fields = line.split(":")
            if len(fields) != 1 + (declared is not None):
                raise ValueError(
                    f"{path}:{number}: expected one univariate series"
                    f"{' and a :label' if declared is not None else ''} per line; "
                    "multivariate .ts files are not supported."
                )
            rows.append((number, fields[0]))
            if declared is not None:
                label = fields[1].strip()
                if declared and label not in declared:
                    raise ValueError(
                        f"{path}:{number}: label {label!r} is not one of the "
                        f"@classLabel labels {sorted(declared)}."
                    )
                labels.append(label)
    if not in_data:
        raise ValueError(f"{path}: no @data section; is this a .ts file?")
    series = [_values(path, number, row, dtype) for number, row in rows]
    lengths = {s.size for s in series}
    if len(lengths) > 1:
        raise ValueError(
            f"{path}: series of unequal lengths {sorted(lengths)}; pad or "
            "resample them to one length first."
        )
    X = np.array(series, dtype=dtype).reshape(len(series), -1)
    return X, (np.array(labels) if labels else None)


def _declared_labels(path, value):
    """The ``@classLabel`` labels: ``None`` for ``false`` (or no such line)."""
    if value is None:
        return None
    words = value.split()
    if not words or words[0].lower() not in ("true", "false"):
        raise ValueError(
            f"{path}: @classLabel must be 'true <label> …' or 'false', got "
            f"{value!r}."
        )
    return set(words[1:]) if words[0].lower() == "true" else None


def _values(path, number, row, dtype):
    """One series' comma-separated values, with a message naming the line."""
    fields = row.split(",")
    if "?" in (f.strip() for f in fields):
        raise ValueError(
            f"{path}:{number}: missing values ('?') are not supported; fill or "
            "drop those series first."
        )
    try:
        return np.array(fields, dtype=dtype)
    except ValueError:
        raise ValueError(
            f"{path}:{number}: a value is not a number ({row[:40]!r}…)."
        ) from None


def save_ts(path, X, y=None, problem_name="pdm2learn") -> Path:
    """Write univariate, equal-length series (and labels) as a ``.ts`` file.

    Parameters
    ----------
    path : str or path-like
    X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
    y : array-like of shape (n_series,) or None, default=None
        Class labels (written with ``str``); must not contain ``:`` or
        whitespace (spaces, tabs, line breaks).
    problem_name : str, default="pdm2learn"

    Returns
    -------
    path : pathlib.Path
    """
    X = np.asarray(X, dtype=np.float64)
    if X.ndim == 3 and X.shape[1] == 1:
        X = X[:, 0]
    if X.ndim != 2 or X.shape[0] == 0:
        raise ValueError(
            "X must be univariate series of shape (n_series, n_timepoints) or "
            f"(n_series, 1, n_timepoints), got shape {X.shape}."
        )
    if not np.all(np.isfinite(X)):
        raise ValueError("X contains NaN or inf; .ts missing values are not written.")
    lines = [
        f"@problemName {problem_name}",
        "@timeStamps false",
        "@missing false",
        "@univariate true",
        "@equalLength true",
        f"@seriesLength {X.shape[1]}",
    ]
    if y is None:
        lines.append("@classLabel false")
        labels = [""] * X.shape[0]
    else:
        y = np.asarray(y).astype(str)
        if y.shape != (X.shape[0],):
            raise ValueError(
                f"y must hold one label per series ({X.shape[0]}), got shape {y.shape}."
            )
        if any(":" in v or not v or any(c.isspace() for c in v) for v in y):
            raise ValueError(
                "Labels must be non-empty and contain no ':' or whitespace "
                "(spaces, tabs, line breaks)."
            )
        classes = " ".join(sorted(set(y)))
        lines.append(f"@classLabel true {classes}")
        labels = [f":{v}" for v in y]
    lines.append("@data")
    lines += [
        ",".join(repr(float(v)) for v in row) + label
        for row, label in zip(X, labels, strict=True)
    ]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path

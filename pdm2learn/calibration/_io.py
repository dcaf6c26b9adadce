"""A fitted turntable calibration as a JSON file (``rig.json``)."""

import json
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.utils.validation import check_is_fitted

from pdm2learn.calibration._turntable import TurntableCalibrator

__all__ = ["load_calibration", "save_calibration"]

FORMAT = "pdm2learn-calibration"
FORMAT_VERSION = 1


def _list(value):
    return None if value is None else np.asarray(value, dtype=float).tolist()


def _number(value):
    return None if value is None else float(value)


def save_calibration(calibrator, path, **info) -> Path:
    """Write a fitted :class:`TurntableCalibrator` to a JSON file.

    The file holds the beam direction ``v``, the turntable axis ``n`` and
    its centre ``center`` (3-vectors, mm for the centre), their 9 × 9
    ``covariance`` (order v, n, center), the ``fit_check`` (χ², degrees of
    freedom and p-value of the joint fit), the ``gauge`` (the centre is where
    the axis crosses the plane ``z = center_z``), whether the data admit the
    half-turn second solution (``ambiguous`` and that ``alternative``), the
    linear solution, the tip, the estimated angle of each edge frame, the
    calibrator's parameters, and ``info`` (e.g. the scan it came from).

    Parameters
    ----------
    calibrator : TurntableCalibrator
        Fitted.
    path : str or Path
    **info
        JSON-serialisable facts to record (e.g. ``scan="cal.h5"``).

    Returns
    -------
    path : Path
    """
    if not isinstance(calibrator, TurntableCalibrator):
        raise TypeError(
            f"save_calibration writes a TurntableCalibrator, got "
            f"{type(calibrator).__name__}."
        )
    check_is_fitted(calibrator)
    from pdm2learn import __version__

    alternative = calibrator.alternative_
    record = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "v": _list(calibrator.v_),
        "n": _list(calibrator.n_),
        "center": _list(calibrator.center_),
        "covariance": _list(calibrator.covariance_),
        "covariance_order": [f"{p}_{c}" for p in ("v", "n", "center") for c in "xyz"],
        "gauge": {
            "center_z": float(calibrator.center_z),
            "meaning": "center is where the axis n crosses the plane "
            "z = center_z (mm): a centre anywhere on the axis is equivalent",
        },
        "ambiguous": bool(calibrator.ambiguous_),
        "alternative": None
        if alternative is None
        else {key: _list(value) for key, value in alternative.items()},
        "linear": {key: _list(value) for key, value in calibrator.linear_.items()},
        "tip": _list(calibrator.tip_),
        "theta": {str(k): float(v) for k, v in calibrator.theta_.items()},
        "cost": None if calibrator.cost_ is None else float(calibrator.cost_),
        "fit_check": {
            "chi2": _number(calibrator.chi2_),
            "dof": None if calibrator.dof_ is None else int(calibrator.dof_),
            "p_value": _number(calibrator.p_value_),
            "meaning": "chi-square of the joint fit's whitened residuals under "
            "the stated noise model, its degrees of freedom and p-value",
        },
        "n_edge_frames": int(calibrator.n_edge_frames_),
        "params": {
            key: list(value) if isinstance(value, tuple) else value
            for key, value in calibrator.get_params().items()
        },
        "software_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "info": info,
    }
    path = Path(path)
    path.write_text(json.dumps(record, indent=2) + "\n")
    return path


def load_calibration(path) -> TurntableCalibrator:
    """Read a calibration written by :func:`save_calibration`.

    Returns
    -------
    calibrator : TurntableCalibrator
        Fitted (its ``transform`` maps shots to the object frame); the file's
        ``info`` is in ``calibrator.info_``.
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"{path} is not a calibration file (not JSON: {exc})."
        ) from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ValueError(
            f"{path} is not a pdm2learn calibration file (no format='{FORMAT}'); "
            "write one with pdm2 calibrate or save_calibration."
        )
    missing = [k for k in ("v", "n", "center", "params") if record.get(k) is None]
    if missing:
        raise ValueError(f"{path} lacks {', '.join(missing)}; calibrate again.")
    params = dict(record["params"])
    if "axis_prior" in params:
        params["axis_prior"] = tuple(params["axis_prior"])
    calibrator = TurntableCalibrator(**params)
    vectors = {}
    for key in ("v", "n", "center"):
        value = np.asarray(record[key], dtype=float)
        if value.shape != (3,) or not np.all(np.isfinite(value)):
            raise ValueError(f"{path}: {key} must be a finite 3-vector, got {value}.")
        vectors[key] = value
    calibrator.v_, calibrator.n_, calibrator.center_ = (
        vectors["v"], vectors["n"], vectors["center"]
    )
    cov = record.get("covariance")
    calibrator.covariance_ = None if cov is None else np.asarray(cov, dtype=float)
    calibrator.linear_ = {
        k: np.asarray(v, dtype=float) for k, v in record.get("linear", {}).items()
    }
    calibrator.tip_ = np.asarray(record.get("tip") or np.full(3, np.nan), dtype=float)
    theta = record.get("theta", {})
    calibrator.theta_ = pd.Series(
        list(theta.values()), index=[int(k) for k in theta], name="theta", dtype=float
    )
    calibrator.ambiguous_ = bool(record.get("ambiguous", False))
    alternative = record.get("alternative")
    calibrator.alternative_ = None if alternative is None else {
        k: np.asarray(v, dtype=float) for k, v in alternative.items()
    }  # fmt: skip
    calibrator.cost_ = record.get("cost")
    check = record.get("fit_check") or {}
    calibrator.chi2_ = check.get("chi2")
    calibrator.dof_ = check.get("dof")
    calibrator.p_value_ = check.get("p_value")
    calibrator.residuals_ = None  # per point: in the fit, not in the file
    calibrator.n_edge_frames_ = int(record.get("n_edge_frames", 0))
    calibrator.info_ = record.get("info", {})
    return calibrator

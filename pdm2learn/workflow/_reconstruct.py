"""Object contours from a recorded turntable scan (paper §V-E)."""

import warnings

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from pdm2learn.exceptions import MissingModalityWarning
from pdm2learn.reconstruction import contour_error
from pdm2learn.workflow._choose import choose
from pdm2learn.workflow._scans import as_scan, check_same_rate, select

__all__ = ["reconstruct"]


# Shots ranged per call, so a progress callback hears of a long scan often.
_BATCH = 256


def reconstruct(scan, ranging, calibrator, contour=None, reconstructor="default",
                progress=None, **params) -> Bunch:  # fmt: skip
    """Object-frame points and contours of the ``object`` shots of a scan.

    Parameters
    ----------
    scan : str, Path or Bunch
        A scan file, ``load_scan(path)`` or ``make_object_scan(...)``.
    ranging : Pipeline
        A fitted ranging pipeline (:func:`fit_ranging`) at the scan's rate.
    calibrator : TurntableCalibrator
        Fitted (:func:`calibrate`, or ``load_calibration("rig.json")``).
    contour : array-like of shape (m, 2) or None
        The true cross-section (mm, object frame) to score against; ``None``
        takes the one a simulated scan carries (``scene`` truth or
        ``contour``), if any.
    reconstructor : str or estimator, default="default"
        A plugin name of the ``reconstructors`` stage (``pdm2 plugins``), or
        an unfitted reconstructor (cloned); its ``calibrator`` parameter is
        set to ``calibrator``.
    progress : callable or None, default=None
        Called as ``progress(done, total)`` as the shots are ranged.
    **params
        Parameters of the reconstructor, e.g. ``modalities=("us",)``.

    Returns
    -------
    result : Bunch
        ``shots`` (the object shots with ``d_oa``, ``d_us``, ``d`` in mm),
        ``points`` (``shot``, ``modality``, ``slice``, ``x``, ``y``, ``z`` in
        mm, and ``error``: the distance in mm to the true contour after
        registration, ``NaN`` without one), ``contours`` (``{(modality,
        slice): (n, 3) array}``), ``contour`` (the true cross-section or
        None), ``errors`` (per responding modality: ``n_points``, ``mean``,
        ``std``, ``max`` of ``error`` in mm; empty without a true contour),
        ``axis_std`` (mm: :meth:`TurntableCalibrator.axis_std` at the mean
        scan height, the calibration's share of the error — a steady radial
        bias of about that size; ``None`` when the calibrator has no
        ``covariance_``, e.g. ``refine=False``) and ``reconstructor``.
    """
    scan = as_scan(scan)
    check_same_rate(scan, ranging, "ranging pipeline")
    shots, waveforms = select(scan, ("object",), "A reconstruction")
    with warnings.catch_warnings():
        # A modality the object does not answer (glass: no OA) is expected;
        # it shows as a missing row of ``errors``, not as a warning.
        warnings.simplefilter("ignore", MissingModalityWarning)
        distances = _ranged(ranging, waveforms, progress)
    shots = shots.join(pd.DataFrame(distances, columns=ranging.get_feature_names_out()))
    reconstructor = choose("reconstructors", reconstructor, **params)
    reconstructor = reconstructor.set_params(calibrator=calibrator).fit(shots)
    points = reconstructor.transform(shots)
    points["error"] = np.nan
    truth = _true_contour(scan) if contour is None else np.asarray(contour, float)
    errors = []
    for modality, group in points.groupby("modality") if truth is not None else ():
        e = contour_error(group[["x", "y"]].to_numpy(float), truth)
        points.loc[group.index, "error"] = e
        errors.append((modality, len(group), e.mean(), e.std(), e.max()))
    columns = ["modality", "n_points", "mean", "std", "max"]
    return Bunch(
        shots=shots,
        points=points,
        contours=reconstructor.contours(points),
        contour=truth,
        errors=pd.DataFrame(errors, columns=columns).set_index("modality"),
        axis_std=_axis_std(calibrator, shots["sz"].mean()),
        reconstructor=reconstructor,
    )


def _ranged(ranging, waveforms, progress):
    """``ranging.transform(waveforms)`` in batches (each shot is ranged alone)."""
    total = len(waveforms)
    parts = []
    for start in range(0, total, _BATCH):
        parts.append(ranging.transform(waveforms[start:start + _BATCH]))
        if progress is not None:
            progress(min(start + _BATCH, total), total)
    return np.vstack(parts)


def _true_contour(scan):
    """The true cross-section a simulated scan carries, or None."""
    scene = scan.get("scene")
    if isinstance(scene, dict) and scene.get("truth", {}).get("contour") is not None:
        return np.asarray(scene["truth"]["contour"], dtype=float)
    if scan.get("contour") is not None:
        return np.asarray(scan["contour"], dtype=float)
    return None


def _axis_std(calibrator, height):
    """The calibrated axis's σ at ``height`` (mm), or None without a covariance."""
    if getattr(calibrator, "covariance_", None) is None:
        return None
    return calibrator.axis_std(height)

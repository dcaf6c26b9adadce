"""Object contours from a recorded turntable scan (paper §V-E)."""

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from pdm2learn.reconstruction import Reconstructor, contour_error
from pdm2learn.workflow._scans import as_scan, check_same_rate, select

__all__ = ["reconstruct"]


def reconstruct(scan, ranging, calibrator, contour=None):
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

    Returns
    -------
    result : Bunch
        ``shots`` (the object shots with ``d_oa``, ``d_us``, ``d`` in mm),
        ``points`` (``shot``, ``modality``, ``slice``, ``x``, ``y``, ``z`` in
        mm), ``contours`` (``{(modality, slice): (n, 3) array}``) and
        ``errors`` (per modality: ``n_points``, ``mean``, ``std`` in mm of the
        distance to the true contour after registration; empty without one).
    """
    scan = as_scan(scan)
    check_same_rate(scan, ranging, "ranging pipeline")
    shots, waveforms = select(scan, ("object",), "A reconstruction")
    distances = pd.DataFrame(
        ranging.transform(waveforms), columns=ranging.get_feature_names_out()
    )
    shots = shots.join(distances)
    reconstructor = Reconstructor(calibrator).fit(shots)
    points = reconstructor.transform(shots)
    truth = _true_contour(scan) if contour is None else np.asarray(contour, float)
    errors = []
    if truth is not None:
        for modality, group in points.groupby("modality"):
            e = contour_error(group[["x", "y"]].to_numpy(float), truth)
            errors.append((modality, len(group), e.mean(), e.std()))
    return Bunch(
        shots=shots,
        points=points,
        contours=reconstructor.contours(points),
        errors=pd.DataFrame(
            errors, columns=["modality", "n_points", "mean", "std"]
        ).set_index("modality"),
        reconstructor=reconstructor,
    )


def _true_contour(scan):
    """The true cross-section a simulated scan carries, or None."""
    scene = scan.get("scene")
    if isinstance(scene, dict) and scene.get("truth", {}).get("contour") is not None:
        return np.asarray(scene["truth"]["contour"], dtype=float)
    if scan.get("contour") is not None:
        return np.asarray(scan["contour"], dtype=float)
    return None

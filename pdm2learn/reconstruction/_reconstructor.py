"""Calibrated points, contours and exports from ranged shots (paper §V-D/E)."""

from collections.abc import Callable
from typing import ClassVar, Self

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import check_is_fitted

from pdm2learn.reconstruction._base import SHOT_POSE, BaseReconstructor
from pdm2learn.utils import HasMethods

__all__ = ["Reconstructor", "contour_error", "contour_scorer", "register_contour"]

class Reconstructor(BaseReconstructor):
    """Turn ranged shots into object-frame points, per modality.

    Each shot's distance per modality, stage position and turntable reading
    are mapped by a fitted calibrator (``X = S + d v``, rotated back about the
    turntable axis) to the object frame. A shot where a modality did not
    respond (``NaN`` distance) is dropped from that modality, never guessed.

    A fitted calibrator is the rig's measurement, not a hyper-parameter:
    ``fit`` never refits it, and :func:`sklearn.base.clone` keeps it (the
    same object, as :class:`sklearn.frozen.FrozenEstimator` does) instead of
    returning an unfitted copy, so a reconstruction can sit in
    ``cross_validate`` or ``GridSearchCV``. For the same reason its
    parameters cannot be set through ``calibrator__<name>``; refit a
    calibrator and pass it as ``calibrator`` (which a grid may choose).

    Parameters
    ----------
    calibrator : TurntableCalibrator
        A fitted calibrator (anything with ``transform(table) → x, y, z``),
        e.g. ``load_calibration("rig.json")``.
    modalities : tuple of str, default=("oa", "us")
        Modalities to reconstruct; their distances are the columns ``d_<m>``.

    Attributes
    ----------
    modalities_ : list of str
        Modalities present in the data given to ``fit``.
    """

    _parameter_constraints: ClassVar[dict] = {
        "calibrator": [HasMethods(["transform"]), None],
        "modalities": ["array-like"],
    }

    def __init__(self, calibrator=None, modalities=("oa", "us")):
        self.calibrator = calibrator
        self.modalities = modalities

    def _fit(self, X):
        """Check the calibrator and the shot table's distance columns."""
        if self.calibrator is None:
            raise ValueError(
                "Reconstructor needs a fitted calibrator: "
                "Reconstructor(calibrator=TurntableCalibrator().fit(points))."
            )
        check_is_fitted(self.calibrator)
        self.modalities_ = [m for m in self.modalities if f"d_{m}" in X.columns]
        if not self.modalities_:
            raise ValueError(
                f"The shot table has no distance column among "
                f"{', '.join('d_' + m for m in self.modalities)}."
            )
        return self

    def _transform(self, X):
        parts = []
        for m in self.modalities_:
            distance = X[f"d_{m}"].to_numpy(float)
            keep = np.isfinite(distance)
            shots = X.loc[keep, list(SHOT_POSE)].assign(d=distance[keep])
            xyz = self.calibrator.transform(shots)
            part = xyz.assign(
                shot=shots.index,
                modality=m,
                slice=X.loc[keep, "slice"].to_numpy() if "slice" in X else 0,
            )
            parts.append(part[["shot", "modality", "slice", "x", "y", "z"]])
        return pd.concat(parts, ignore_index=True)

    def __sklearn_clone__(self):
        cloned = super().__sklearn_clone__()
        if _is_fitted(self.calibrator):
            cloned.calibrator = self.calibrator
        return cloned

    def set_params(self, **params) -> Self:
        """Set the parameters; a calibrator's own are refused (see the class)."""
        nested = sorted(key for key in params if key.startswith("calibrator__"))
        if nested:
            raise ValueError(
                f"Reconstructor does not refit its calibrator, so {', '.join(nested)} "
                "would not change the calibration: fit a TurntableCalibrator with "
                "those parameters and pass it as calibrator=."
            )
        return super().set_params(**params)


def _is_fitted(estimator):
    """Whether ``estimator`` is a fitted estimator (False for anything else)."""
    if isinstance(estimator, type) or not hasattr(estimator, "fit"):
        return False
    try:
        check_is_fitted(estimator)
    except NotFittedError:
        return False
    return True


def _polygon_offset(points, contour):
    """Vector from the nearest point of the closed polygon to each 2-D point."""
    ax, ay = contour[:, 0], contour[:, 1]
    abx, aby = np.roll(ax, -1) - ax, np.roll(ay, -1) - ay
    rx = points[:, :1] - ax
    ry = points[:, 1:2] - ay
    t = np.clip((rx * abx + ry * aby) / (abx * abx + aby * aby), 0.0, 1.0)
    ox, oy = rx - t * abx, ry - t * aby
    rows = np.arange(len(points))
    nearest = (ox * ox + oy * oy).argmin(axis=1)
    return np.column_stack([ox[rows, nearest], oy[rows, nearest]])


def _segment_distance(points, contour):
    """Distance from each 2-D point to the closed polygon ``contour``."""
    return np.linalg.norm(_polygon_offset(points, contour), axis=1)


def _check_contour_input(points, contour):
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] < 2:
        raise ValueError("points must be an (n, 2) or (n, 3) array of coordinates.")
    points = points[:, :2]
    contour = np.asarray(contour, dtype=float)
    if len(points) == 0 or not np.all(np.isfinite(points)):
        raise ValueError("points must be a non-empty array of finite coordinates.")
    if contour.ndim != 2 or contour.shape[1] != 2:
        raise ValueError("contour must be an (m, 2) array of polygon vertices.")
    if not np.all(np.isfinite(contour)):
        raise ValueError("contour must hold finite coordinates (mm), no NaN or inf.")
    # A polygon may be given closed (its last vertex repeating the first), or
    # with repeated vertices: zero-length edges measure nothing, so drop them.
    keep = np.any(contour != np.roll(contour, -1, axis=0), axis=1)
    contour = contour[keep]
    if contour.shape[0] < 2:
        raise ValueError(
            "contour must have at least 2 distinct polygon vertices, got "
            f"{contour.shape[0]}."
        )
    return points, contour


def register_contour(points, contour) -> np.ndarray:
    """Place a ground-truth contour (2-D rotation and translation) on the points.

    A caliper gives an object's cross-section shape, not where it stands on
    the turntable; the pose is the one that brings the contour closest to the
    reconstructed points (robust ``soft_l1`` loss, four starting rotations
    from each of two starting shifts).

    Parameters
    ----------
    points : array-like of shape (n, 2) or (n, 3)
        Reconstructed points in mm; only ``x`` and ``y`` are used.
    contour : array-like of shape (m, 2)
        Vertices of the closed ground-truth polygon in mm.

    Returns
    -------
    placed : ndarray of shape (m, 2)
        The contour's vertices at the fitted pose, in mm.
    """
    points, contour = _check_contour_input(points, contour)

    def rotation(angle):
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, s], [-s, c]]), np.array([[-s, c], [-c, -s]])

    def residuals(p):
        # Distance of each point to the contour moved by (angle, shift): that of
        # the point moved back, u = (x − shift) Rᵀ, to the contour itself.
        rot, _ = rotation(p[0])
        return _segment_distance((points - p[1:]) @ rot.T, contour)

    def jacobian(p):
        rot, d_rot = rotation(p[0])
        back = points - p[1:]
        offset = _polygon_offset(back @ rot.T, contour)
        length = np.linalg.norm(offset, axis=1, keepdims=True)
        gradient = np.divide(offset, length, out=np.zeros_like(offset),
                             where=length > 1e-12)  # fmt: skip
        d_angle = np.einsum("nk,nk->n", gradient, back @ d_rot.T)
        return np.column_stack([d_angle, -gradient @ rot])

    # Two starting shifts: none (a contour given in the object frame is
    # nearly in place) and the centroids' difference (one given anywhere) —
    # the latter misleads when the points cover only part of the outline.
    shifts = (np.zeros(2), points.mean(axis=0) - contour.mean(axis=0))
    best = None
    for shift in shifts:
        for start in np.radians([0.0, 45.0, 90.0, 135.0]):
            fit = least_squares(
                residuals,
                np.array([start, *shift]),
                jac=jacobian,
                loss="soft_l1",
                f_scale=0.2,
            )
            if best is None or fit.cost < best.cost:
                best = fit
    rot, _ = rotation(best.x[0])
    return contour @ rot + best.x[1:]


def contour_error(points, contour, register=True) -> np.ndarray:
    """Distance from each reconstructed point to its ground-truth contour line.

    The paper's metric ``e = d(X_ij, E_i)`` (§V-D). The ground truth is what a
    lab measures with a caliper: the object's cross-section shape, not where
    it stands on the turntable, so with ``register=True`` the contour is
    first placed by :func:`register_contour`.

    Parameters
    ----------
    points : array-like of shape (n, 2) or (n, 3)
        Reconstructed points in mm; only ``x`` and ``y`` are used.
    contour : array-like of shape (m, 2)
        Vertices of the closed ground-truth polygon in mm, open or closed (the
        last vertex repeating the first).
    register : bool, default=True
        Fit the contour's pose to the points before measuring.

    Returns
    -------
    errors : ndarray of shape (n,)
        Distances in mm.
    """
    points, contour = _check_contour_input(points, contour)
    if register:
        contour = register_contour(points, contour)
    return _segment_distance(points, contour)


def contour_scorer(contour) -> Callable:
    """A scorer for model selection on reconstructions: minus the mean contour error.

    For ``cross_validate`` or ``GridSearchCV`` over a :class:`Reconstructor`
    (``scoring=contour_scorer(contour)``): the score of a fitted reconstructor
    on a table of ranged shots is ``-mean(contour_error(points, contour))`` in
    mm, so higher is better, as scikit-learn's scorers are.

    Parameters
    ----------
    contour : array-like of shape (m, 2)
        The true cross-section in mm (see :func:`contour_error`).

    Returns
    -------
    scorer : callable
        ``scorer(reconstructor, shots, y=None) -> float``.
    """
    contour = _check_contour_input(np.zeros((1, 2)), contour)[1]

    def score(reconstructor, shots, y=None):
        points = reconstructor.transform(shots)
        return -float(contour_error(points[["x", "y"]].to_numpy(float), contour).mean())

    return score

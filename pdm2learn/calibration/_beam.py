"""Beam direction ``v`` from tip scans (paper §IV-F1 and eq. 13)."""

from numbers import Real
from typing import ClassVar

import numpy as np
from scipy.optimize import least_squares

from pdm2learn.calibration._base import BaseCalibrator
from pdm2learn.calibration._geometry import tangent_basis, unit
from pdm2learn.calibration._table import (
    STAGE,
    check_table,
    measurement_covariance,
    observed,
)
from pdm2learn.utils import Quantity

__all__ = ["BeamCalibrator", "linear_beam_direction", "tip_rows"]

TIP_COLUMNS = ("frame", "d", *STAGE)
# Standard deviations of a centre point: a stage is good to ~10 µm, a depth
# reading to ~15 µm; a value beyond 1 mm is one in µm.
STAGE_STD = Quantity(Real, 0, 1, closed="right", unit="mm", typical=0.01)
DEPTH_STD = Quantity(Real, 0, 1, closed="right", unit="mm", typical=0.015)


def tip_rows(points, what="centre-point table"):
    """The ``tip`` rows of a centre-point table, checked to determine ``v``."""
    tips = check_table(points, TIP_COLUMNS, what, kind="tip")
    if tips["frame"].nunique() < 2:
        raise ValueError(
            f"The beam direction v needs tip centre points from at least two "
            f"frames at different depths; got {tips['frame'].nunique()} tip "
            "frame(s). Scan the filament tip again after a between-frame (Y) "
            "move of the sensor."
        )
    span = np.ptp(tips["d"].to_numpy(float))
    if span <= 1e-6:
        raise ValueError(
            "All tip centre points have the same depth reading d, so the beam "
            "direction v is not observable: move the sensor along Y between tip "
            "frames so that d changes (the paper spans about 6 mm)."
        )
    stage = tips[list(STAGE)].to_numpy(float)
    travel = np.linalg.svd(stage - stage.mean(axis=0), compute_uv=False)[0]
    ratio = travel / np.linalg.norm(tips["d"] - tips["d"].mean())
    if not 0.5 < ratio < 2.0:
        raise ValueError(
            "The tip frames' stage positions S_c do not move with their depth "
            f"readings d_c (stage travel / depth change = {ratio:.3g}, expected "
            "about 1 since S_c + d_c v is the fixed tip): the beam direction v "
            "is not observable. Check that the stage moved between tip frames "
            "and that stage and depth are both in mm."
        )
    return tips


def linear_beam_direction(tips):
    """``v`` as the dominant right singular vector of the centred stage positions.

    ``S_c − S̄ = −(d_c − d̄) v`` (rank one, paper eq. 6); the sign is the one
    for which the sensor moves against ``v`` when the depth grows.
    """
    stage = tips[list(STAGE)].to_numpy(float)
    depth = tips["d"].to_numpy(float)
    centred = stage - stage.mean(axis=0)
    v = np.linalg.svd(centred, full_matrices=False)[2][0]
    if np.sum((centred @ v) * (depth - depth.mean())) > 0:
        v = -v
    return v


class BeamCalibrator(BaseCalibrator):
    """Beam direction of the sensor from scans of a filament tip.

    The tip of a horizontal graphite filament is scanned in frames at several
    depths; each frame gives one centre point ``(d_c, S_c)`` (see
    :func:`center_points`). All centre points image the same tip ``X_C``:
    ``X_C = S_c + d_c v`` (paper eq. 5). ``v`` is first found by SVD (eq. 6)
    and then, with ``refine=True``, by the maximum-likelihood fit of eq. 13:
    ``v`` and ``X_C`` minimise the Mahalanobis residuals
    ``X_C − (S_c + d_c v)`` with covariance ``Σ_S + σ_d² v vᵀ`` per centre
    point, by Levenberg–Marquardt. This is the manipulator case: the sensor
    is on a pre-calibrated positioner and only ``v`` is needed.

    Parameters
    ----------
    refine : bool, default=True
        Run the maximum-likelihood refinement after the linear solution.
    stage_std : float, default=0.01
        Standard deviation in mm of each stage-position coordinate of a centre
        point, used where the table has no ``var_sx``/``var_sy``/``var_sz``.
    depth_std : float, default=0.015
        Standard deviation in mm of a centre point's depth reading, used where
        the table has no ``var_d``.

    Attributes
    ----------
    v_ : ndarray of shape (3,)
        Unit beam direction in the stage frame.
    linear_v_ : ndarray of shape (3,)
        The SVD solution, before refinement.
    tip_ : ndarray of shape (3,)
        Position of the filament tip ``X_C`` in mm.
    covariance_ : ndarray of shape (3, 3)
        Covariance of ``v_`` (rank 2, tangent to the unit sphere), from the
        Jacobian of the whitened residuals; ``trace`` is the expected squared
        angular error in rad². ``None`` when ``refine=False``.
    n_frames_ : int
        Number of tip centre points used.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.datasets import make_calibration
    >>> from pdm2learn.calibration import BeamCalibrator
    >>> data = make_calibration(mode="centers", random_state=0)
    >>> beam = BeamCalibrator().fit(data.points)
    >>> bool(np.degrees(np.arccos(beam.v_ @ data.truth["v"])) < 0.5)
    True
    """

    _parameter_constraints: ClassVar[dict] = {
        "refine": ["boolean"],
        "stage_std": [STAGE_STD],
        "depth_std": [DEPTH_STD],
    }

    def __init__(self, refine=True, stage_std=0.01, depth_std=0.015):
        self.refine = refine
        self.stage_std = stage_std
        self.depth_std = depth_std

    def _fit(self, points):
        """Estimate ``v`` from the ``tip`` rows of a centre-point table.

        ``points`` has columns ``frame``, ``d``, ``sx``, ``sy``, ``sz`` (mm)
        and optionally ``kind`` (only ``"tip"`` rows are used) and ``var_d``,
        ``var_sx``, ``var_sy``, ``var_sz`` (mm²).
        """
        stage_std, depth_std = float(self.stage_std), float(self.depth_std)
        tips = tip_rows(points)
        v = linear_beam_direction(tips)
        self.linear_v_ = v
        self.n_frames_ = len(tips)
        self.covariance_ = None
        self.tip_ = observed(tips, v).mean(axis=0)
        if self.refine:
            v, self.tip_, self.covariance_ = _refine(tips, v, stage_std, depth_std)
        self.v_ = v
        return self

    def _transform(self, points):
        """Points ``S + d·v`` in the stage frame, in mm."""
        table = check_table(points, ("d", *STAGE), "point table")
        return observed(table, self.v_)


def whitening(cov):
    """Lower-triangular ``L⁻¹`` with ``L Lᵀ = cov`` for a stack of matrices."""
    return np.linalg.inv(np.linalg.cholesky(cov))


def _refine(tips, v0, stage_std, depth_std):
    """Maximum-likelihood ``v`` and ``X_C`` (eq. 13) by Levenberg–Marquardt."""
    stage = tips[list(STAGE)].to_numpy(float)
    depth = tips["d"].to_numpy(float)
    white = whitening(measurement_covariance(tips, v0, stage_std, depth_std))
    e1, e2 = tangent_basis(v0)
    tip0 = observed(tips, v0).mean(axis=0)

    def residuals(p):
        v = unit(v0 + p[0] * e1 + p[1] * e2)
        error = tip0 + p[2:5] - stage - depth[:, None] * v
        return np.einsum("nij,nj->ni", white, error).ravel()

    fit = least_squares(residuals, np.zeros(5), method="lm", x_scale=1.0)
    v = unit(v0 + fit.x[0] * e1 + fit.x[1] * e2)
    jac = np.column_stack([e1, e2]) - np.outer(v, v @ np.column_stack([e1, e2]))
    jac /= np.linalg.norm(v0 + fit.x[0] * e1 + fit.x[1] * e2)
    cov_p = np.linalg.pinv(fit.jac.T @ fit.jac)
    return v, tip0 + fit.x[2:5], jac @ cov_p[:2, :2] @ jac.T

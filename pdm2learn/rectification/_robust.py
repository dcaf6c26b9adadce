"""Robust fitting of a rectifier's map: Huber's M-estimator by iterative reweighting.

A calibration can contain a few gross errors: a ToF that locked onto the
neighbouring carrier cycle (one period off: ≈ 0.65 mm in OA, half that in US,
whose ToF is half the round trip), a shot taken while the stage was still
moving. Least squares lets each of them pull the whole map. Huber's loss is
quadratic for residuals up to ``k`` robust standard deviations and linear
beyond, so a gross error pulls with a bounded force; it is minimised by
iteratively reweighted least squares (Holland and Welsch, "Robust regression
using iteratively reweighted least-squares", Communications in Statistics –
Theory and Methods 6(9), 813–827, 1977), the scale being re-estimated at each
step as the median absolute residual / 0.6745 (the standard deviation, for
Gaussian residuals), for the first steps; then it is held, so that the
reweighting converges.

The residuals are compared in mm, not in units of each reading's measurement
noise. A gross error inflates the spread of the shots at its own distance, so
a residual standardised by that spread would pass for noise; and in a ranging
calibration the residual is mostly the map's lack of fit, of a like size at
every distance, rather than shot noise (docs/rectification.md). The measurement
weights still multiply the robust ones in each fit.
"""

import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning

__all__ = ["LOSSES", "fit_robustly"]

LOSSES = ("squared", "huber")
# 95 % efficiency at Gaussian residuals (Huber, Robust Statistics, 1981); the
# same constant as scikit-learn's HuberRegressor(epsilon=1.35).
HUBER_THRESHOLD = 1.345
_MAD_TO_STD = 0.6745
_MAX_ITER = 100
_SCALE_STEPS = 20  # reweighting steps that re-estimate the scale
_TOLERANCE = 1e-6  # largest change of any robust weight at convergence


def fit_robustly(fit, t, d, weight, loss):
    """Fit a map, robustly if asked, and the robust weight of each reading.

    Parameters
    ----------
    fit : callable
        ``fit(t, d, weight, previous)`` → a callable ``map(t)`` → distance,
        the weighted least-squares fit of the rectifier; ``previous`` is the
        map of the previous reweighting step (``None`` at the first fit).
    t, d, weight : ndarray of shape (n,)
        Times of flight (s), true distances (mm) and measurement weights.
    loss : {"squared", "huber"}

    Returns
    -------
    column_map : callable
        The final fit.
    robust_weight : ndarray of shape (n,)
        Huber's weight of each reading in (0, 1], 1 where its residual is
        within ``HUBER_THRESHOLD`` robust standard deviations; all ones for
        the squared loss.
    """
    column_map = fit(t, d, weight, None)
    robust_weight = np.ones_like(t)
    if loss == "squared":
        return column_map, robust_weight
    # Residuals this small are rounding: the map already fits the readings
    # that matter exactly, and reweighting by them would chase the rounding.
    rounding = 1e3 * np.finfo(float).eps * (np.max(np.abs(d)) or 1.0)
    for step in range(_MAX_ITER):
        residual = np.abs(d - column_map(t))
        # The scale follows the fit at first, then stays: with a fixed scale
        # each reweighting step lowers Huber's loss, so the steps converge,
        # whereas a scale that keeps moving with the median can cycle.
        if step < _SCALE_STEPS:
            threshold = HUBER_THRESHOLD * np.median(residual) / _MAD_TO_STD
            if threshold <= rounding:
                return column_map, robust_weight
        updated = np.ones_like(residual)
        beyond = residual > threshold
        updated[beyond] = threshold / residual[beyond]
        change = np.max(np.abs(updated - robust_weight))
        robust_weight = updated
        column_map = fit(t, d, weight * robust_weight, column_map)
        if change < _TOLERANCE:
            return column_map, robust_weight
    warnings.warn(
        f"The Huber fit did not converge in {_MAX_ITER} reweighting steps (largest "
        f"weight change {change:.2g}); its result may depend on the start. Check "
        "the training data for a cluster of gross errors.",
        ConvergenceWarning,
        stacklevel=3,
    )
    return column_map, robust_weight

"""A robust smoothing-spline rectifier: a pdm2learn plugin for the rectify stage."""

from numbers import Real
from typing import ClassVar

import numpy as np
from scipy.interpolate import make_smoothing_spline
from sklearn.utils.validation import check_is_fitted

from pdm2learn.rectification import BaseRectifier
from pdm2learn.utils import Interval

__all__ = ["SplineRectifier"]
__version__ = "0.1.0"

_MIN_DISTANCES = 5  # scipy's smoothing spline needs five points
# Candidate λ on the standardised ToF axis, a quarter decade apart: from all
# but interpolating to all but a straight line.
_SMOOTHING_GRID = np.logspace(-8, 4, 49)


class SplineRectifier(BaseRectifier):
    """Per-modality cubic smoothing spline from time of flight to distance.

    The paper's rectifier is a quadratic in the time of flight. The beam's
    delay bias, which the rectification corrects, need not be one: a smoothing
    spline follows whatever smooth curve the calibration shows, with its
    smoothness chosen from the data. For each modality the shots at each
    commanded distance ``d_g`` are combined into their weighted mean ToF
    ``t_g`` (they differ only by noise), and the spline ``g`` minimises
    ``Σ w_g (d_g − g(x_g))² + λ ∫ g''(x)² dx`` over the standardised ToF
    ``x = (t − mean) / std`` (``scipy.interpolate.make_smoothing_spline``),
    ``w_g`` being the total weight of the distance's shots. Unless given,
    ``λ`` minimises the generalised cross-validation score over a grid, on
    the median ToF at each distance, which a slipped shot cannot move.

    The shots' weights are the measurement weights and, with the default
    ``loss="huber"``, Huber's robust weights (the reweighting keeps ``λ``), so
    a few gross errors such as cycle slips barely pull the curve; the readings
    they down-weighted are in ``downweighted_``. Beyond the calibrated ToF
    range the map continues as a straight line with the end slope (as a
    natural spline does beyond its knots) rather than as a cubic. Inputs,
    weights, temperature compensation and names are those of
    :class:`pdm2learn.rectification.BaseRectifier`.

    Parameters
    ----------
    smoothing : float or None, default=None
        ``λ`` on the standardised ToF axis (larger is smoother); ``None``
        chooses it by generalised cross-validation for each modality.
    variance : {"pooled", "smoothed", "repeats", "none"}, default="pooled"
        How each reading's measurement variance is estimated from the repeated
        shots at its distance (as in ``PolynomialRectifier``).
    loss : {"huber", "squared"}, default="huber"
        Huber's robust loss or plain least squares.
    temperature : float or None, default=None
        Air temperature in °C of the shots given to ``fit`` and ``transform``;
        ``None`` at both means no compensation.
    humidity : float, default=50.0
        Relative humidity in percent assumed for the sound speed.

    Attributes
    ----------
    smoothing_ : ndarray of shape (n_features_in_,)
        ``λ`` of each column's spline (``NaN`` for a column without readings).
    maps_ : list of callable or None, of length n_features_in_
        The fitted map of each column (``None`` for a column without readings).
    downweighted_ : ndarray of bool of shape (n_samples, n_features_in_)
        Training readings the Huber fit down-weighted.
    fit_temperature_ : float or None
        Air temperature in °C of the calibration.
    fit_sound_speed_ : float or None
        Sound speed in m/s at ``fit_temperature_`` and ``humidity``.
    n_features_in_ : int
        Number of input columns (ToF modalities).
    feature_names_in_ : ndarray of shape (n_features_in_,)
        Input column names, when the input had them.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn_spline_rectifier import SplineRectifier
    >>> t = np.linspace(60e-6, 90e-6, 12)[:, None]
    >>> d = 343e3 * t[:, 0] - 16.6
    >>> SplineRectifier().fit(t, d).transform([[75e-6]]).round(3)
    array([[9.125]])
    """

    _parameter_constraints: ClassVar[dict] = {
        **BaseRectifier._parameter_constraints,
        # λ on the standardised ToF axis; None: by cross-validation.
        "smoothing": [Interval(Real, 0, None, closed="left"), None],
    }

    def __init__(
        self,
        smoothing=None,
        variance="pooled",
        loss="huber",
        temperature=None,
        humidity=50.0,
    ):
        self.smoothing = smoothing
        self.variance = variance
        self.loss = loss
        self.temperature = temperature
        self.humidity = humidity

    @property
    def smoothing_(self):
        check_is_fitted(self, "maps_")
        return np.array([np.nan if m is None else m.smoothing for m in self.maps_])

    def _check_column(self, column, t, d):
        distinct = np.unique(d).size
        if distinct < _MIN_DISTANCES:
            raise ValueError(
                f"SplineRectifier needs readings at {_MIN_DISTANCES} or more distinct "
                f"distances, but column {column} has {distinct} distinct "
                f"distance(s) ({t.size} sample(s)); record more distances or use "
                "the polynomial rectifier."
            )

    def _fit_column(self, t, d, weight, previous):
        # One point per commanded distance, the weighted mean ToF of its shots
        # carrying their total weight: shots at one distance differ only by
        # noise, and a spline through near-coincident shots would let the
        # cross-validation chase it. A reading of zero weight says nothing, but
        # every distance needs a positive weight: a vanishing one does the same.
        weight = np.maximum(weight, 1e-12 * (weight.max() or 1.0))
        distance, index = np.unique(d, return_inverse=True)
        total = np.bincount(index, weight)
        mean_tof = np.bincount(index, weight * t) / total
        centre, spread = mean_tof.mean(), mean_tof.std() or 1.0
        if previous is not None:
            smoothing = previous.smoothing
        elif self.smoothing is not None:
            smoothing = float(self.smoothing)
        else:
            smoothing = _cross_validated_smoothing(
                (_median_tof(t, index, distance.size) - centre) / spread, distance
            )
        x = (mean_tof - centre) / spread
        order = np.argsort(x)
        spline = make_smoothing_spline(
            x[order], distance[order], w=total[order] / total.mean(), lam=smoothing
        )
        return _LinearlyExtended(spline, centre, spread, x.min(), x.max(), smoothing)


def _median_tof(t, index, n_distances):
    """Median ToF of the shots at each distance: a slipped shot cannot move it."""
    return np.array([np.median(t[index == g]) for g in range(n_distances)])


def _cross_validated_smoothing(x, y):
    """The ``λ`` of the grid that minimises the generalised cross-validation.

    GCV (Craven and Wahba, "Smoothing noisy data with spline functions",
    Numerische Mathematik 31, 377–403, 1979) is ``n ‖(I − H) y‖² / tr(I − H)²``
    with ``H`` the spline's hat matrix, which is the fit of the identity.
    """
    order = np.argsort(x)
    x, y = x[order], y[order]
    identity = np.eye(x.size)
    best, best_score = _SMOOTHING_GRID[0], np.inf
    for smoothing in _SMOOTHING_GRID:
        hat = make_smoothing_spline(x, identity, lam=smoothing)(x)
        residual = y - hat @ y
        score = x.size * residual @ residual / (x.size - np.trace(hat)) ** 2
        if score < best_score:
            best, best_score = smoothing, score
    return float(best)


class _LinearlyExtended:
    """A spline of the standardised ToF, straight beyond its ends."""

    def __init__(self, spline, centre, spread, first, last, smoothing):
        self.spline = spline
        self.centre, self.spread = centre, spread
        self.ends = np.array([first, last])
        self.values = spline(self.ends)
        self.slopes = spline.derivative()(self.ends)
        self.smoothing = smoothing  # λ, kept through a robust reweighting

    def __call__(self, t):
        x = (t - self.centre) / self.spread
        out = self.spline(x)
        for side, beyond in enumerate((x < self.ends[0], x > self.ends[1])):
            out[beyond] = self.values[side] + self.slopes[side] * (
                x[beyond] - self.ends[side]
            )
        return out

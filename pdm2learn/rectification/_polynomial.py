"""Polynomial rectification of ToFs into distances (paper §III-B, eqs. 3–4)."""

from numbers import Integral
from typing import ClassVar, NamedTuple

import numpy as np
from sklearn.utils.validation import check_is_fitted

from pdm2learn.rectification._base import BaseRectifier
from pdm2learn.utils import Interval

__all__ = ["PolynomialRectifier"]


class PolynomialRectifier(BaseRectifier):
    """Per-modality polynomial map from time of flight to distance.

    The beam's spot grows away from focus, so the time of flight is not exactly
    proportional to distance. The paper fits, for each modality ``m``, a
    polynomial ``d = β₂ t² + β₁ t + β₀`` by weighted least squares (eq. 3),
    each reading weighted by the inverse of its measurement variance. Shots at
    one commanded distance differ only by noise, so their spread measures that
    variance; ``variance`` says how it is estimated from the few shots a
    calibration records. Inputs, robustness, temperature compensation and
    names are those of :class:`BaseRectifier`.

    Parameters
    ----------
    degree : int, default=2
        Degree of the polynomial (2 in the paper).
    variance : {"pooled", "smoothed", "repeats", "none"}, default="pooled"
        Measurement variance behind each reading's weight, from the repeated
        shots at its distance: ``"pooled"`` shrinks each distance's variance
        toward the variance pooled over all distances (empirical Bayes, Smyth
        2004), ``"smoothed"`` fits a quadratic in distance to the log
        variances, ``"repeats"`` takes each distance's own sample variance,
        and ``"none"`` weighs every reading the same (ordinary least squares).
        Ignored when ``fit`` is given ``sample_weight``.
    loss : {"squared", "huber"}, default="squared"
        ``"squared"`` is the paper's least squares; ``"huber"`` is Huber's
        robust loss, for calibrations with a few gross errors (cycle slips).
    temperature : float or None, default=None
        Air temperature in °C of the shots given to ``fit`` and ``transform``
        (set it between them, e.g. ``set_params(rectify__temperature=28.0)``
        on the ranging pipeline); ``None`` at both means no compensation.
    humidity : float, default=50.0
        Relative humidity in percent assumed for the sound speed.

    Attributes
    ----------
    coef_ : ndarray of shape ``(n_features_in_, degree + 1)``
        Coefficients per input column, highest power first (``np.polyval``
        order), in mm/sⁱ for the power ``i``. ``NaN`` for a column that had no
        readings in training.
    coef_covariance_ : ndarray of shape ``(n_features_in_, degree + 1, degree + 1)``
        Covariance of each column's coefficients (that of the final weighted
        least-squares fit, scaled by its residual variance).
    residual_std_ : ndarray of shape ``(n_features_in_,)``
        Weighted RMS training residual per column, in mm.
    maps_ : list of callable or None, of length ``n_features_in_``
        The fitted polynomial of each column.
    downweighted_ : ndarray of bool of shape ``(n_samples, n_features_in_)``
        Training readings the Huber fit down-weighted (all ``False`` for the
        squared loss).
    fit_temperature_ : float or None
        Air temperature in °C the polynomials were fitted at.
    fit_sound_speed_ : float or None
        Sound speed in m/s at ``fit_temperature_`` and ``humidity``.
    n_features_in_ : int
        Number of input columns (ToF modalities).
    feature_names_in_ : ndarray of shape ``(n_features_in_,)``
        Input column names, when the input had them.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.rectification import PolynomialRectifier
    >>> t = np.array([[60e-6], [70e-6], [80e-6], [90e-6]])
    >>> d = 343e3 * t[:, 0] - 16.6
    >>> PolynomialRectifier(degree=1).fit(t, d).transform([[75e-6]]).round(3)
    array([[9.125]])
    """

    _parameter_constraints: ClassVar[dict] = {
        **BaseRectifier._parameter_constraints,
        "degree": [Interval(Integral, 0, None, closed="left")],
    }

    def __init__(
        self,
        degree=2,
        variance="pooled",
        loss="squared",
        temperature=None,
        humidity=50.0,
    ):
        self.degree = degree
        self.variance = variance
        self.loss = loss
        self.temperature = temperature
        self.humidity = humidity

    def _check_column(self, column, t, d):
        n_terms = int(self.degree) + 1
        distinct = np.unique(d).size
        if distinct < n_terms:
            raise ValueError(
                f"A degree-{int(self.degree)} polynomial needs readings at {n_terms} "
                f"or more distinct distances, but column {column} has {distinct} "
                f"distinct distance(s) ({t.size} sample(s)); record more distances "
                "or lower degree."
            )

    def _fit_column(self, t, d, weight, previous):
        # A polynomial has no tuning to carry over from ``previous``.
        return _weighted_polyfit(t, d, weight, int(self.degree))

    @property
    def coef_(self):
        return self._stack("coef", (int(self.degree) + 1,))

    @property
    def coef_covariance_(self):
        n_terms = int(self.degree) + 1
        return self._stack("covariance", (n_terms, n_terms))

    @property
    def residual_std_(self):
        return self._stack("residual_std", ())

    def _stack(self, field, shape):
        """One field of every column's polynomial, ``NaN`` for missing columns."""
        check_is_fitted(self, "maps_")
        return np.array(
            [
                np.full(shape, np.nan) if m is None else getattr(m, field)
                for m in self.maps_
            ]
        )


class _Polynomial(NamedTuple):
    """A fitted polynomial: the map of one column, with its uncertainty."""

    coef: np.ndarray  # highest power first, mm/sⁱ
    covariance: np.ndarray
    residual_std: float  # mm

    def __call__(self, t):
        # Horner's scheme, as np.polyval, in place and on Python floats: on a
        # single shot each numpy call's fixed cost is the whole cost.
        first, *rest = self.coef.tolist()
        out = np.full(t.shape, first)
        for c in rest:
            out *= t
            out += c
        return out


def _weighted_polyfit(t, d, w, degree):
    """Weighted least-squares polynomial with its coefficient covariance."""
    scale = np.max(np.abs(t)) or 1.0  # conditions the Vandermonde matrix
    design = np.vander(t / scale, degree + 1)
    root_w = np.sqrt(w)
    coef, *_ = np.linalg.lstsq(design * root_w[:, None], d * root_w, rcond=None)
    residual = d - design @ coef
    dof = max(t.size - (degree + 1), 1)
    sigma2 = np.sum(w * residual**2) / dof
    normal = design.T @ (design * w[:, None])
    covariance = sigma2 * np.linalg.pinv(normal)
    powers = scale ** -np.arange(degree, -1, -1.0)  # back to physical units
    total = np.sum(w)
    rms = np.sqrt(np.sum(w * residual**2) / total) if total > 0 else np.nan
    return _Polynomial(coef * powers, covariance * np.outer(powers, powers), float(rms))

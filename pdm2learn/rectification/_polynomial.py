"""Rectification of times of flight into distances (paper §III-B, eqs. 3–4)."""

import warnings

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import (
    _check_feature_names_in,
    _check_sample_weight,
    check_is_fitted,
    validate_data,
)

from pdm2learn._validation import validate_for_transform

__all__ = ["PolynomialRectifier"]


def _distance_name(name):
    """``tof_oa`` → ``d_oa``; any other input name ``x`` → ``d_x``."""
    return "d_" + str(name).removeprefix("tof_")


class PolynomialRectifier(TransformerMixin, BaseEstimator):
    """Per-modality polynomial map from time of flight to distance.

    The beam's spot grows away from focus, so the time of flight is not exactly
    proportional to distance. The paper fits, for each modality ``m``, a
    polynomial ``d = β₂ t² + β₁ t + β₀`` by weighted least squares (eq. 3),
    each reading weighted by the inverse of its uncertainty. Here that
    uncertainty is the variance of the repeated shots at the same commanded
    distance (shots at one distance differ only by noise), unless
    ``sample_weight`` is given. Missing readings (``NaN``) are left out of the
    fit of their modality and stay ``NaN`` in the output.

    Parameters
    ----------
    degree : int, default=2
        Degree of the polynomial (2 in the paper).

    Attributes
    ----------
    coef_ : ndarray of shape (n_features_in_, degree + 1)
        Coefficients per input column, highest power first (``np.polyval``
        order), in mm/sⁱ for the power ``i``. ``NaN`` for a column that had no
        readings in training.
    coef_covariance_ : ndarray of shape (n_features_in_, degree + 1, degree + 1)
        Covariance of each column's coefficients (the weighted least-squares
        estimate scaled by the residual variance).
    residual_std_ : ndarray of shape (n_features_in_,)
        Weighted RMS training residual per column, in mm.
    n_features_in_ : int
        Number of input columns (ToF modalities).
    feature_names_in_ : ndarray of shape (n_features_in_,)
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

    def __init__(self, degree=2):
        self.degree = degree

    def fit(self, X, y, sample_weight=None):
        """Fit one polynomial per column of times of flight.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Times of flight in s; ``NaN`` where a modality did not respond.
        y : array-like of shape (n_samples,)
            True distance in mm.
        sample_weight : array-like of shape (n_samples,), default=None
            Weights of the readings; ``None`` uses the inverse variance of the
            repeated shots at each distance.

        Returns
        -------
        self : PolynomialRectifier
        """
        X, y = validate_data(self, X, y, ensure_all_finite="allow-nan", y_numeric=True)
        if int(self.degree) != self.degree or self.degree < 0:
            raise ValueError(
                f"degree must be a non-negative integer, got {self.degree!r}."
            )
        degree = int(self.degree)
        if sample_weight is not None:
            sample_weight = _check_sample_weight(sample_weight, X)
        n_terms = degree + 1
        self.coef_ = np.full((X.shape[1], n_terms), np.nan)
        self.coef_covariance_ = np.full((X.shape[1], n_terms, n_terms), np.nan)
        self.residual_std_ = np.full(X.shape[1], np.nan)
        for j in range(X.shape[1]):
            observed = np.isfinite(X[:, j])
            if not observed.any():
                warnings.warn(
                    f"Column {j} has no readings in the training data (all NaN): that "
                    "modality will be reported as NaN.",
                    UserWarning,
                    stacklevel=2,
                )
                continue
            t, d = X[observed, j], y[observed]
            distinct = np.unique(d).size
            if distinct < n_terms:
                raise ValueError(
                    f"A degree-{degree} polynomial needs readings at {n_terms} or more "
                    f"distinct distances, but column {j} has {distinct} distinct "
                    f"distance(s) ({observed.sum()} sample(s)); record more distances "
                    "or lower degree."
                )
            w = (
                sample_weight[observed]
                if sample_weight is not None
                else _repeat_weights(t, d)
            )
            fit = _weighted_polyfit(t, d, w, degree)
            self.coef_[j], self.coef_covariance_[j], self.residual_std_[j] = fit
        return self

    def transform(self, X):
        """Distances from times of flight.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Times of flight in s; ``NaN`` passes through.

        Returns
        -------
        d : ndarray of shape (n_samples, n_modalities)
            Distance in mm per modality.
        """
        check_is_fitted(self, "coef_")  # named: no attribute scan
        X = validate_for_transform(self, X, allow_nan=True)
        # np.polyval's Horner scheme run on all columns at once, term by term:
        # the same arithmetic per element, one ufunc pair per power.
        out = np.zeros_like(X)
        for coef in self.coef_.T:
            out = out * X + coef
        return out

    def get_feature_names_out(self, input_features=None):
        """``d_oa``, ``d_us`` for ``tof_oa``, ``tof_us`` inputs; ``d_<name>`` else."""
        check_is_fitted(self)
        names = _check_feature_names_in(self, input_features)
        return np.asarray([_distance_name(n) for n in names], dtype=object)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        tags.target_tags.required = True
        return tags


def _repeat_weights(t, d):
    """Inverse variance of the repeated readings at each distance.

    Distances read once take the median variance of the others; with no
    repeats at all, every reading weighs the same.
    """
    labels, index, counts = np.unique(d, return_inverse=True, return_counts=True)
    repeated = counts > 1
    if not repeated.any():
        return np.ones_like(t)
    variance = np.full(labels.size, np.nan)
    for g in np.flatnonzero(repeated):
        variance[g] = np.var(t[index == g], ddof=1)
    typical = np.median(variance[repeated])
    variance[~repeated] = typical
    # A group whose repeats agree exactly must not take all the weight.
    floor = 1e-3 * typical if typical > 0 else 1.0
    return 1.0 / np.maximum(variance, floor)[index]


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
    rms = np.sqrt(np.sum(w * residual**2) / np.sum(w))
    return coef * powers, covariance * np.outer(powers, powers), rms

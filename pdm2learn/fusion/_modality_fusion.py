"""Inverse-variance fusion of the per-modality distances into one reading."""

from typing import ClassVar, Self

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._validation import (
    modality_columns,
    modality_feature_names_in,
    validate_for_transform,
)

__all__ = ["ModalityFusion"]


class ModalityFusion(RegressorMixin, TransformerMixin, BaseEstimator):
    """One distance per shot from whichever modalities responded.

    ``fit`` measures each modality's mean squared error against the true
    distance; ``predict`` averages the modalities present in each shot with
    weights inversely proportional to those errors, so a shot with only one
    modality (glass gives no OA, foam no US) falls back to that one, and a shot
    with none is ``NaN``.

    Parameters
    ----------
    variances : array-like of shape (n_modalities,) or None, default=None
        Error variance of each modality in mm²; ``None`` measures it in ``fit``.

    Attributes
    ----------
    variances_ : ndarray of shape ``(n_features_in_,)``
        Error variance per modality in mm² (``inf`` for one never observed).
    n_features_in_ : int
        Number of modalities.
    feature_names_in_ : ndarray of shape ``(n_features_in_,)``
        Input column names, when the input had them.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.fusion import ModalityFusion
    >>> fusion = ModalityFusion(variances=[0.01, 0.04]).fit([[10.0, 10.0]], [10.0])
    >>> fusion.predict([[10.0, 10.5], [np.nan, 9.0], [np.nan, np.nan]])
    array([10.1,  9. ,  nan])
    """

    _parameter_constraints: ClassVar[dict] = {"variances": ["array-like", None]}

    def __init__(self, variances=None):
        self.variances = variances

    def fit(self, X, y) -> Self:
        """Measure each modality's error variance against the true distances.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Distance per modality in mm; ``NaN`` where it did not respond.
        y : array-like of shape (n_samples,)
            True distance in mm.

        Returns
        -------
        self : ModalityFusion
        """
        self._validate_params()
        X, y = validate_data(self, X, y, ensure_all_finite="allow-nan", y_numeric=True)
        if self.variances is not None:
            variances = np.asarray(self.variances, dtype=float)
            if variances.shape != (X.shape[1],) or np.any(~(variances > 0)):
                raise ValueError(
                    f"variances must be {X.shape[1]} positive numbers (mm²), one per "
                    f"modality, got {self.variances!r}."
                )
        else:
            error = (X - y[:, None]) ** 2
            observed = np.isfinite(error)
            if not observed.any():
                raise ValueError(
                    "No modality responded in any training sample (all NaN); fusion "
                    "needs at least one reading."
                )
            count = observed.sum(axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                variances = np.where(
                    count > 0, np.nansum(error, axis=0) / np.maximum(count, 1), np.inf
                )
            # A perfect modality must not divide by zero.
            variances = np.maximum(variances, np.finfo(float).tiny)
        self.variances_ = variances
        return self

    def predict(self, X) -> np.ndarray:
        """Fused distance per shot.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Distance per modality in mm.

        Returns
        -------
        d : ndarray of shape (n_samples,)
            Inverse-variance weighted distance in mm; ``NaN`` where no modality
            responded.
        """
        check_is_fitted(self, "variances_")  # named: no attribute scan
        return self._fuse(self._validate_distances(X))

    def _validate_distances(self, X):
        """Distances per modality, checked; columns by position are d_oa, d_us."""
        return validate_for_transform(
            self,
            X,
            allow_nan=True,
            positional_names=modality_columns("d", self.n_features_in_),
        )

    def _fuse(self, X):
        """Fused distance of validated readings."""
        # Precisions relative to the best modality, in [0, 1]: 1 / variance
        # overflows the weighted sum for a modality that was exact in training
        # (its variance is floored at the smallest float).
        precision = self.variances_.min() / self.variances_
        observed = np.isfinite(X)
        weights = np.where(observed, precision, 0.0)
        total = weights.sum(axis=1)
        # Missing readings weigh 0 and are zeroed, so a plain sum does what
        # nansum(weights * nan_to_num(X)) did, at a fraction of its cost per shot.
        with np.errstate(invalid="ignore", divide="ignore"):
            fused = (weights * np.where(observed, X, 0.0)).sum(axis=1) / total
        fused[~(total > 0)] = np.nan
        return fused

    def transform(self, X) -> np.ndarray:
        """The modalities and their fusion side by side.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Distance per modality in mm.

        Returns
        -------
        d : ndarray of shape (n_samples, n_modalities + 1)
            The input columns followed by the fused distance ``d`` in mm.
        """
        check_is_fitted(self, "variances_")
        X = self._validate_distances(X)
        return np.column_stack([X, self._fuse(X)])

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """The input names (``d_oa``, ``d_us``) followed by ``d``.

        Columns fitted by position are ``d_oa``, ``d_us``: the rectifier's
        output, in the ToF stage's order.
        """
        check_is_fitted(self)
        names = modality_feature_names_in(self, input_features, "d")
        return np.asarray([*names, "d"], dtype=object)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        # Fusion averages its inputs; it is not meant to regress arbitrary data.
        tags.regressor_tags.poor_score = True
        return tags

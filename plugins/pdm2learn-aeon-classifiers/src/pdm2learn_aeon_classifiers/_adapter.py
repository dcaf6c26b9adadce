"""A scikit-learn classifier of waveforms that delegates to an aeon classifier."""

import numbers
from abc import ABCMeta, abstractmethod

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn.utils import squeeze_channel

__all__ = ["BaseAeonClassifier", "check_positive_int"]


def check_positive_int(value, name, minimum=1):
    """Raise unless ``value`` is an integer of at least ``minimum``."""
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Integral)
        or value < minimum
    ):
        raise ValueError(
            f"{name} must be an integer of at least {minimum}, got {value!r}."
        )


class BaseAeonClassifier(ClassifierMixin, BaseEstimator, metaclass=ABCMeta):
    """Base of the plugins: a classifier of 2-D waveform arrays run by aeon.

    aeon's classifiers take ``(n_cases, n_channels, n_timepoints)`` arrays
    and keep their own label handling; pdm2learn's stages take
    ``(n_records, n_timepoints)`` records as scikit-learn does. A subclass
    stores its parameters in ``__init__`` and says, in
    ``_make_estimator(seed, n_jobs)``, which aeon classifier to build from
    them; this base validates the records and labels in ``fit``, hands aeon
    one channel per record and class indices ``0 … n_classes − 1``, and maps
    aeon's answers back to the labels.

    A subclass has ``n_jobs`` and ``random_state`` parameters, and may
    override ``_check_params()`` (raise ``ValueError`` for a bad parameter),
    ``_min_timepoints()`` (the shortest series its algorithm accepts, in
    samples) and ``_to_aeon(X)`` (the validated 2-D records as the 3-D array
    handed to aeon).

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels, sorted.
    estimator_ : aeon classifier
        The fitted aeon classifier (it knows the classes as their indices in
        ``classes_``).
    n_features_in_ : int
        Samples per record seen in ``fit``.
    """

    def _check_params(self):
        """Raise ``ValueError`` naming a bad parameter; nothing by default."""

    def _min_timepoints(self):
        """Shortest series, in samples, that the algorithm accepts."""
        return 1

    @abstractmethod
    def _make_estimator(self, seed, n_jobs):
        """The unfitted aeon classifier for these parameters."""

    def _to_aeon(self, X):
        """Validated ``(n, n_timepoints)`` records as aeon's one-channel array."""
        return X[:, None, :]

    def fit(self, X, y):
        """Fit the aeon classifier on labelled waveforms.

        Parameters
        ----------
        X : array-like of shape (n_records, n_timepoints) or (n_records, 1, n_t)
            Waveforms, one record per row, equally sampled (any unit).
        y : array-like of shape (n_records,)
            Class labels (e.g. material names).

        Returns
        -------
        self : object
            The fitted classifier.
        """
        X, y = validate_data(self, squeeze_channel(X), y, dtype=np.float64, order="C")
        check_classification_targets(y)
        self._check_params()
        self.classes_, y_index = np.unique(y, return_inverse=True)
        if self.classes_.size < 2:
            raise ValueError(
                f"{type(self).__name__} needs records of 2 or more classes; got "
                f"1 class ({str(self.classes_[0])!r})."
            )
        shortest = self._min_timepoints()
        if X.shape[1] < shortest:
            raise ValueError(
                f"{type(self).__name__} with these parameters needs series of "
                f"{shortest} or more samples, got {X.shape[1]} (n_features = "
                f"{X.shape[1]}); use longer records (a wider time window) or a "
                "shorter min_window."
            )
        seed = self.random_state
        if seed is not None and not isinstance(seed, numbers.Integral):
            # aeon takes a seed; a RandomState instance gives one, and is
            # advanced by it as scikit-learn's estimators advance theirs.
            seed = int(check_random_state(seed).randint(np.iinfo(np.int32).max))
        n_jobs = 1 if self.n_jobs is None else self.n_jobs
        self.estimator_ = self._make_estimator(seed, n_jobs)
        self.estimator_.fit(self._to_aeon(X), y_index)
        return self

    def _series(self, X):
        check_is_fitted(self)
        X = validate_data(self, squeeze_channel(X), dtype=np.float64, order="C",
                          reset=False)  # fmt: skip
        return self._to_aeon(X)

    def predict(self, X):
        """Predict the class of each waveform.

        Parameters
        ----------
        X : array-like of shape (n_records, n_timepoints) or (n_records, 1, n_t)
            Waveforms of the length seen in ``fit``.

        Returns
        -------
        y : ndarray of shape (n_records,)
            Predicted labels, from ``classes_``.
        """
        series = self._series(X)
        return self.classes_[np.asarray(self.estimator_.predict(series), dtype=np.intp)]

    def predict_proba(self, X):
        """Class probabilities as aeon's classifier gives them.

        Parameters
        ----------
        X : array-like of shape (n_records, n_timepoints) or (n_records, 1, n_t)
            Waveforms of the length seen in ``fit``.

        Returns
        -------
        proba : ndarray of shape (n_records, n_classes)
            Columns in the order of ``classes_``; each row sums to 1.
        """
        series = self._series(X)
        return np.asarray(self.estimator_.predict_proba(series))

"""1-nearest-neighbour classification of BOSS histograms (one parameter set)."""

from typing import ClassVar, Self

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn.classification._boss import (
    BOSS,
    count_words,
    nearest,
    query_distances,
)
from pdm2learn.classification._leave_one_out import leave_one_out_accuracy
from pdm2learn.classification._sfa import (
    WORD_CONSTRAINTS,
    check_series,
    coefficient_codes,
    n_coefficients,
    window_coefficients,
)
from pdm2learn.utils import squeeze_channel

__all__ = ["BOSSClassifier"]


def check_targets(estimator, X, y):
    """Validate training series and labels; set ``classes_``; label indices."""
    X = squeeze_channel(X)
    X, y = validate_data(estimator, X, y, dtype=[np.float64, np.float32], order="C")
    check_classification_targets(y)
    estimator.classes_, y_index = np.unique(y, return_inverse=True)
    return X, y_index


class BOSSClassifier(ClassifierMixin, BaseEstimator):
    """Nearest-neighbour classifier on BOSS histograms with the BOSS distance.

    Each series becomes its :class:`BOSS` histogram; a new series gets the
    label of the training series nearest to it by :func:`boss_distance`, which
    counts only the query's words. This is one member of the paper's BOSS
    ensemble (:class:`BOSSEnsemble`), with one fixed parameter set.

    Parameters
    ----------
    window_size : int or float, default=10
        Window length in samples, or a fraction (0, 1] of the series length.
    word_length : int, default=8
        Symbols per word.
    alphabet_size : int, default=4
        Letters of the alphabet.
    norm_mean : bool, default=True
        Remove each window's mean.
    random_state : int, RandomState instance or None, default=None
        Breaks distance ties: the training series are ranked by a random
        permutation drawn in ``fit``, and among equally near ones the
        highest-ranked wins.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    boss_ : BOSS
        The fitted histogram transform.
    histograms_ : scipy.sparse.csr_matrix of shape (n_train, n_words)
        Training histograms.
    y_index_ : ndarray of shape (n_train,)
        Class index of each training series.
    priority_ : ndarray of shape (n_train,)
        Tie-breaking rank of each training series.
    n_features_in_ : int
        Samples per series seen in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.classification import BOSSClassifier
    >>> t = np.linspace(0, 1, 64)
    >>> X = np.array([np.sin(2 * np.pi * f * t + p) for f in (2, 6) for p in (0, 1)])
    >>> clf = BOSSClassifier(window_size=16, word_length=4).fit(X, [0, 0, 1, 1])
    >>> clf.predict(np.sin(2 * np.pi * np.array([[2.0], [6.0]]) * t + 0.5))
    array([0, 1])
    """

    _parameter_constraints: ClassVar[dict] = {
        **WORD_CONSTRAINTS,
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        window_size=10,
        word_length=8,
        alphabet_size=4,
        norm_mean=True,
        random_state=None,
    ):
        self.window_size = window_size
        self.word_length = word_length
        self.alphabet_size = alphabet_size
        self.norm_mean = norm_mean
        self.random_state = random_state

    def fit(self, X, y) -> Self:
        """Build the training histograms.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
            Training series.
        y : array-like of shape (n_series,)
            Class labels.

        Returns
        -------
        self : BOSSClassifier
        """
        self._validate_params()
        X, self.y_index_ = check_targets(self, X, y)
        self.boss_ = BOSS(
            window_size=self.window_size,
            word_length=self.word_length,
            alphabet_size=self.alphabet_size,
            norm_mean=self.norm_mean,
        )
        self.histograms_ = self.boss_.fit_transform(X)
        rng = check_random_state(self.random_state)
        self.priority_ = rng.permutation(X.shape[0])
        return self

    def _words(self, X):
        """SFA word of every window of validated series ``X``."""
        coefficients = window_coefficients(
            X,
            self.boss_.sfa_.window_size_,
            n_coefficients(self.word_length, self.norm_mean),
        )
        return self._words_of(coefficients)

    def _words_of(self, coefficients):
        """SFA words from :func:`window_coefficients` of the series."""
        length = self.word_length
        codes = coefficient_codes(
            coefficients, self.boss_.sfa_.breakpoints_, self.alphabet_size,
            [length], self.norm_mean,
        )  # fmt: skip
        return codes[length]

    def leave_one_out_score(self, X) -> float:
        """Leave-one-out 1-NN accuracy on the training series.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
            The training series given to ``fit`` (they are not stored).

        Returns
        -------
        accuracy : float
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        if X.shape[0] != self.y_index_.size:
            raise ValueError(
                f"X has {X.shape[0]} series but the classifier was fitted on "
                f"{self.y_index_.size}: pass the training series."
            )
        return leave_one_out_accuracy(self._words(X), self.y_index_, self.priority_)

    def _nearest(self, X):
        """Nearest training series of each validated series in ``X``."""
        return self._nearest_words(self._words(X), X.shape[0])

    def _nearest_words(self, words, n_queries):
        """Nearest training series of each query, from its SFA words."""
        _, rows, columns, counts = count_words(words, True, self.boss_.vocabulary_)
        distances, shared = query_distances(rows, columns, counts, n_queries,
                                            self.histograms_)  # fmt: skip
        return nearest(distances, self.priority_, shared)

    def predict_proba(self, X) -> np.ndarray:
        """One-hot class of the nearest training series.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        proba : ndarray of shape (n_series, n_classes)
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        found = self._nearest(X)
        proba = np.zeros((X.shape[0], self.classes_.size))
        proba[np.arange(X.shape[0]), self.y_index_[found]] = 1.0
        return proba

    def predict(self, X) -> np.ndarray:
        """Label of the nearest training series.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        y : ndarray of shape (n_series,)
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        return self.classes_[self.y_index_[self._nearest(X)]]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        # Words of a few-sample "series" cannot separate tabular blobs.
        tags.classifier_tags.poor_score = True
        return tags

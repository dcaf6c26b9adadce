"""Use a pdm2learn (scikit-learn) series classifier where sktime expects one."""

from typing import ClassVar

import numpy as np
from sklearn.base import clone
from sktime.classification.base import BaseClassifier

from pdm2learn._compat import validate_parameter_constraints
from pdm2learn.utils import HasMethods

__all__ = ["SktimeClassifier"]


class SktimeClassifier(BaseClassifier):
    """sktime adapter for a scikit-learn-style classifier of series.

    sktime converts its input (nested DataFrames, multi-index DataFrames,
    3-D numpy, …) to ``(n_cases, 1, n_timepoints)`` numpy and hands it to this
    adapter, which fits a clone of ``estimator`` on ``(n_cases,
    n_timepoints)`` arrays. So a :class:`BOSSEnsemble` (or any pdm2learn
    classifier) can be evaluated, tuned or composed with sktime's tools.

    Parameters
    ----------
    estimator : classifier
        A scikit-learn-compatible classifier of 2-D ``(n_series, n_timepoints)``
        input, e.g. ``BOSSEnsemble()``. Not modified; a clone is fitted.

    Attributes
    ----------
    estimator_ : classifier
        The fitted clone.

    Examples
    --------
    >>> from sktime.datasets import load_unit_test
    >>> from pdm2learn.classification import BOSSClassifier, SktimeClassifier
    >>> X, y = load_unit_test(split="train", return_type="numpy3D")
    >>> clf = SktimeClassifier(BOSSClassifier(window_size=12, random_state=0))
    >>> clf.fit(X, y).predict(X[:3]).shape
    (3,)
    """

    _tags: ClassVar[dict] = {
        "authors": "pdm2learn developers",
        "X_inner_mtype": "numpy3D",
        "y_inner_mtype": "numpy1D",
        "capability:predict_proba": True,
        "capability:multivariate": False,
        "capability:unequal_length": False,
        "capability:missing_values": False,
    }

    _parameter_constraints: ClassVar[dict] = {
        "estimator": [HasMethods(["fit", "predict"])],
    }

    def __init__(self, estimator):
        self.estimator = estimator
        super().__init__()

    def _fit(self, X, y):
        # sktime's base class has no scikit-learn parameter validation.
        validate_parameter_constraints(
            self._parameter_constraints,
            self.get_params(deep=False),
            caller_name=type(self).__name__,
        )
        self.estimator_ = clone(self.estimator).fit(X[:, 0, :], y)
        return self

    def _predict(self, X):
        return np.asarray(self.estimator_.predict(X[:, 0, :]))

    def _predict_proba(self, X):
        proba = self.estimator_.predict_proba(X[:, 0, :])
        # sktime orders the columns by its own sorted classes_.
        columns = np.searchsorted(self.estimator_.classes_, self.classes_)
        return proba[:, columns]

    @classmethod
    def get_test_params(cls, parameter_set="default") -> list:
        """Small parameter sets for sktime's own estimator checks."""
        from pdm2learn.classification._boss_classifier import BOSSClassifier
        from pdm2learn.classification._ensemble import BOSSEnsemble

        return [
            {"estimator": BOSSClassifier(window_size=4, word_length=2)},
            {"estimator": BOSSEnsemble(min_window=4, word_lengths=(2,))},
        ]

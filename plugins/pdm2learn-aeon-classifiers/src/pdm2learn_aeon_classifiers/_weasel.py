"""WEASEL 2.0: dilated SFA words in a bag of patterns and a ridge classifier."""

import numbers

import numpy as np
from aeon.classification.dictionary_based import WEASEL_V2

from pdm2learn_aeon_classifiers._adapter import BaseAeonClassifier, check_positive_int

__all__ = ["WEASEL2Classifier"]

FEATURE_SELECTIONS = ("chi2_top_k", "random", "none")


def _is_word_length(value):
    return (isinstance(value, numbers.Integral) and not isinstance(value, bool)
            and value >= 1)  # fmt: skip


def _is_flag(value):
    return isinstance(value, bool | np.bool_)


def _check_choices(values, name, is_valid, what):
    """Raise unless ``values`` is a non-empty tuple or list of valid values."""
    if (
        not isinstance(values, tuple | list)
        or not values
        or not all(map(is_valid, values))
    ):
        raise ValueError(f"{name} must be a non-empty tuple of {what}, got {values!r}.")


class WEASEL2Classifier(BaseAeonClassifier):
    """WEASEL 2.0 (Schäfer and Leser, DMKD 2023), run by aeon.

    An ensemble of randomly configured SFA transforms — window length,
    dilation, word length, mean normalisation, first differences and binning
    each drawn at random — turns every waveform into one large bag of words
    (with 250 or more training records and short series the ensemble grows
    from 50 to 100 or 150 transforms, as in the paper). Words are kept by a χ²
    test up to ``max_feature_count``, and a ridge regression chooses its
    penalty by leave-one-out cross-validation (``RidgeClassifierCV``).

    Parameters
    ----------
    min_window : int, default=4
        Shortest window, in samples (the longest is 24, 44 or 84 depending on
        the training set's size and series length, as aeon sets it).
    word_lengths : tuple of int, default=(7, 8)
        Word lengths to draw from.
    norm_options : tuple of bool, default=(False,)
        Whether to remove each window's mean, drawn per transform.
    use_first_differences : tuple of bool, default=(True, False)
        Whether to take words of the series' first differences, drawn per
        transform.
    feature_selection : {"chi2_top_k", "random", "none"}, default="chi2_top_k"
        How words are kept: the ``max_feature_count`` most class-dependent by
        χ², as many at random, or all.
    max_feature_count : int, default=30000
        Words kept by the feature selection.
    class_weight : dict, "balanced" or None, default=None
        Class weights of the ridge classifier.
    n_jobs : int or None, default=None
        Threads over the ensemble's transforms; ``None`` means 1, ``-1`` all
        cores.
    random_state : int, RandomState instance or None, default=None
        Seeds the transforms' configurations.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    estimator_ : aeon.classification.dictionary_based.WEASEL_V2
        The fitted aeon classifier.
    n_features_in_ : int
        Samples per record seen in ``fit``.

    Notes
    -----
    ``predict_proba`` is aeon's: the ridge classifier has no probabilities, so
    each row is 1 for the predicted class and 0 elsewhere. Series need at
    least ``min_window`` samples.
    """

    def __init__(self, min_window=4, word_lengths=(7, 8), norm_options=(False,),
                 use_first_differences=(True, False), feature_selection="chi2_top_k",
                 max_feature_count=30_000, class_weight=None, n_jobs=None,
                 random_state=None):  # fmt: skip
        self.min_window = min_window
        self.word_lengths = word_lengths
        self.norm_options = norm_options
        self.use_first_differences = use_first_differences
        self.feature_selection = feature_selection
        self.max_feature_count = max_feature_count
        self.class_weight = class_weight
        self.n_jobs = n_jobs
        self.random_state = random_state

    def _check_params(self):
        # aeon's SFA finds no usable Fourier value in 2-sample windows.
        check_positive_int(self.min_window, "min_window", minimum=3)
        check_positive_int(self.max_feature_count, "max_feature_count")
        _check_choices(
            self.word_lengths, "word_lengths", _is_word_length, "positive integers"
        )
        _check_choices(self.norm_options, "norm_options", _is_flag, "booleans")
        _check_choices(self.use_first_differences, "use_first_differences", _is_flag,
                       "booleans")  # fmt: skip
        if self.feature_selection not in FEATURE_SELECTIONS:
            raise ValueError(
                f"feature_selection must be one of {', '.join(FEATURE_SELECTIONS)}; "
                f"got {self.feature_selection!r}."
            )

    def _min_timepoints(self):
        return self.min_window

    def _make_estimator(self, seed, n_jobs):
        return WEASEL_V2(
            min_window=self.min_window,
            word_lengths=tuple(self.word_lengths),
            norm_options=tuple(self.norm_options),
            use_first_differences=tuple(self.use_first_differences),
            feature_selection=self.feature_selection,
            max_feature_count=self.max_feature_count,
            class_weight=self.class_weight,
            n_jobs=n_jobs,
            random_state=seed,
        )

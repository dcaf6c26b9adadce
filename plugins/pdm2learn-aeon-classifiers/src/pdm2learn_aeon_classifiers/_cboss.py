"""cBOSS: a randomly sampled, weighted BOSS ensemble."""

import numbers

from aeon.classification.dictionary_based import ContractableBOSS

from pdm2learn_aeon_classifiers._adapter import BaseAeonClassifier, check_positive_int

__all__ = ["CBOSSClassifier"]


class CBOSSClassifier(BaseAeonClassifier):
    """Contractable BOSS (Middlehurst, Vickers and Bagnall, IDEAL 2019), by aeon.

    Instead of BOSS's search over every window length, word length and
    normalisation, cBOSS draws ``n_parameter_samples`` of these parameter sets
    at random, fits each BOSS member (1-NN on SFA word histograms with the
    BOSS distance, Schäfer 2015) on a random 70 % of the training records,
    keeps the ``max_ensemble_size`` most accurate by their leave-one-out
    accuracy and weights each member's vote by that accuracy to the fourth
    power. On the UCR archive this matches the BOSS ensemble's accuracy at a
    fraction of its time and memory. Optionally the search is bounded by
    time instead (``time_limit_in_minutes``).

    Parameters
    ----------
    n_parameter_samples : int, default=250
        Parameter sets tried (when no time limit is set).
    max_ensemble_size : int, default=50
        Members kept.
    max_win_len_prop : float, default=1.0
        Longest window as a fraction (0, 1] of the series length.
    min_window : int, default=10
        Shortest window, in samples.
    time_limit_in_minutes : float, default=0.0
        Build-time contract in minutes; 0 means none (``n_parameter_samples``
        sets are tried).
    n_jobs : int or None, default=None
        Threads of the members' transforms and votes; ``None`` means 1,
        ``-1`` all cores.
    random_state : int, RandomState instance or None, default=None
        Seeds the parameter draws and subsamples.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    estimator_ : aeon.classification.dictionary_based.ContractableBOSS
        The fitted aeon classifier.
    n_features_in_ : int
        Samples per record seen in ``fit``.

    Notes
    -----
    ``predict_proba`` is the members' accuracy-weighted vote share. Series
    need at least ``min_window`` samples, and each class must keep records in
    a 70 % subsample: with only a handful of records aeon may fail to draw
    one with two classes and say so.
    """

    def __init__(self, n_parameter_samples=250, max_ensemble_size=50,
                 max_win_len_prop=1.0, min_window=10, time_limit_in_minutes=0.0,
                 n_jobs=None, random_state=None):  # fmt: skip
        self.n_parameter_samples = n_parameter_samples
        self.max_ensemble_size = max_ensemble_size
        self.max_win_len_prop = max_win_len_prop
        self.min_window = min_window
        self.time_limit_in_minutes = time_limit_in_minutes
        self.n_jobs = n_jobs
        self.random_state = random_state

    def _check_params(self):
        check_positive_int(self.n_parameter_samples, "n_parameter_samples")
        check_positive_int(self.max_ensemble_size, "max_ensemble_size")
        check_positive_int(self.min_window, "min_window", minimum=2)
        if not isinstance(self.max_win_len_prop, numbers.Real) or not (
            0 < self.max_win_len_prop <= 1
        ):
            raise ValueError(
                "max_win_len_prop must be a fraction in (0, 1] of the series "
                f"length, got {self.max_win_len_prop!r}."
            )
        if (
            not isinstance(self.time_limit_in_minutes, numbers.Real)
            or self.time_limit_in_minutes < 0
        ):
            raise ValueError(
                "time_limit_in_minutes must be a non-negative number of minutes "
                f"(0 = no limit), got {self.time_limit_in_minutes!r}."
            )

    def _min_timepoints(self):
        return self.min_window

    def _make_estimator(self, seed, n_jobs):
        return ContractableBOSS(
            n_parameter_samples=self.n_parameter_samples,
            max_ensemble_size=self.max_ensemble_size,
            max_win_len_prop=self.max_win_len_prop,
            min_window=self.min_window,
            time_limit_in_minutes=self.time_limit_in_minutes,
            n_jobs=n_jobs,
            random_state=seed,
        )

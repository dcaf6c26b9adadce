"""The BOSS ensemble (Schäfer 2015): many BOSS 1-NN members, majority vote."""

import numbers
from typing import ClassVar, Self

import numpy as np
from joblib import effective_n_jobs
from scipy import sparse
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_random_state
from sklearn.utils.parallel import Parallel, delayed
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

from pdm2learn.classification._boss import BOSS
from pdm2learn.classification._boss_classifier import BOSSClassifier, check_targets
from pdm2learn.classification._leave_one_out import leave_one_out
from pdm2learn.classification._sfa import (
    SFA,
    check_series,
    check_word,
    coefficient_breakpoints,
    coefficient_codes,
    n_coefficients,
    n_fourier_values,
    window_coefficients,
    window_samples,
)
from pdm2learn.utils import Interval, RealNotInt

__all__ = ["BOSSEnsemble"]


# Word sets scored in one leave-one-out batch hold at most this many words
# (or distance entries): the batch's arrays stay within a few hundred MB.
_BATCH_ENTRIES = 1 << 22


def _search(X, y_index, priority, windows, norm_options, word_lengths, alphabet_size,
            threshold):  # fmt: skip
    """:func:`_search_window` for each of ``windows``, candidates concatenated.

    A candidate below ``threshold`` × the best accuracy seen so far cannot be
    a member (the final best is at least as high): its vocabulary and
    histogram arrays are dropped at once, so that memory holds the likely
    members only.
    """
    candidates, best = [], 0.0
    for window in windows:
        candidates += _search_window(X, y_index, priority, window, norm_options,
                                     word_lengths, alphabet_size)  # fmt: skip
        best = max(best, *(c[0] for c in candidates[-len(norm_options) :]))
        candidates = [
            c if c[0] >= threshold * best else (*c[:5], None, None, c[7])
            for c in candidates
        ]
    return candidates


def _search_window(X, y_index, priority, window, norm_options, word_lengths,
                   alphabet_size):  # fmt: skip
    """Best word length, by leave-one-out accuracy, for each norm option.

    Returns one candidate per option, ``(accuracy, norm_index, window,
    word_length, breakpoints, vocabulary, histograms, votes)``, the histograms
    as the ``(data, indices, indptr)`` arrays of a csr matrix (the matrix is
    made for the members only).

    The Fourier coefficients of all windows are computed once, for both
    normalisation options and the longest word; the breakpoints of a value
    position do not depend on the word length, so every shorter word is a
    prefix of the longest one. The word sets (option × length) are then
    scored together (:func:`~._leave_one_out.leave_one_out`).
    """
    lengths = [
        sorted({min(n, n_fourier_values(window, norm)) for n in word_lengths})
        for norm in norm_options
    ]
    need = max(
        n_coefficients(ls[-1], norm)
        for ls, norm in zip(lengths, norm_options, strict=True)
    )
    coefficients = window_coefficients(X, window, need)
    breakpoints, word_sets, labels = [], [], []
    for norm_index, norm in enumerate(norm_options):
        breakpoints.append(coefficient_breakpoints(
            coefficients, lengths[norm_index][-1], norm, alphabet_size))
        codes = coefficient_codes(coefficients, breakpoints[-1], alphabet_size,
                                  lengths[norm_index], norm)  # fmt: skip
        word_sets += [codes[length] for length in lengths[norm_index]]
        labels += [(norm_index, length) for length in lengths[norm_index]]
    del coefficients
    options = [
        [k for k, label in enumerate(labels) if label[0] == norm_index]
        for norm_index in range(len(norm_options))
    ]
    # All lengths in one batch. Schäfer's loop stops at the first perfect
    # length; the choice below is the same (the shortest best one).
    scored = _score(word_sets, y_index, priority)
    n_series = y_index.size
    candidates = []
    for norm_index, sets in enumerate(options):
        # Shortest first, keeping strict improvements (Schäfer's order): the
        # first best, so the shorter, coarser word wins a tie.
        best = max(sets, key=lambda k: (scored[k][0], -k))
        accuracy, votes, bags, index = scored[best]
        length = labels[best][1]
        vocabulary, histograms = _csr_arrays(bags.triplets(index), n_series)
        candidates.append((accuracy, norm_index, window, length,
                           breakpoints[norm_index][:length], vocabulary, histograms,
                           votes))  # fmt: skip
    return candidates


def _score(word_sets, y_index, priority):
    """Leave-one-out accuracy of each word set, in few batches.

    Returns ``[(accuracy, votes, bags, index in the bags)]``, one per set.
    """
    n_series, n_windows = word_sets[0].shape
    per_batch = max(1, _BATCH_ENTRIES // (n_series * max(n_windows, n_series)))
    scored = []
    for low in range(0, len(word_sets), per_batch):
        found, bags = leave_one_out(np.stack(word_sets[low : low + per_batch]),
                                    priority)  # fmt: skip
        votes = y_index[found]
        accuracies = np.mean(votes == y_index, axis=1)
        scored += [(float(accuracies[i]), votes[i], bags, i)
                   for i in range(found.shape[0])]  # fmt: skip
    return scored


def _csr_arrays(triplets, n_series):
    """Vocabulary and csr ``(data, indices, indptr)`` from triplets.

    The triplets (:func:`~._boss.count_words`) are sorted by column, then row;
    a stable sort by row gives the csr order.
    """
    vocabulary, rows, columns, counts = triplets
    order = np.argsort(rows, kind="stable")
    indptr = np.zeros(n_series + 1, dtype=np.int32)
    np.cumsum(np.bincount(rows, minlength=n_series), out=indptr[1:])
    return vocabulary, (counts[order], columns[order].astype(np.int32), indptr)


def _votes(members, X):
    """Class index voted by each member for each series, (n_members, n_series).

    The sliding-window Fourier coefficients of ``X`` are computed once for
    all the members sharing a window length.
    """
    votes, coefficients = [], None
    for member in members:
        window = member.boss_.sfa_.window_size_
        if coefficients is None or coefficients[3] != window:
            need = max(
                n_coefficients(m.word_length, m.norm_mean)
                for m in members
                if m.boss_.sfa_.window_size_ == window
            )
            coefficients = window_coefficients(X, window, need)
        words = member._words_of(coefficients)
        votes.append(member.y_index_[member._nearest_words(words, X.shape[0])])
    return np.array(votes)


def _window_groups(members, n_chunks):
    """Members split into ``n_chunks`` lists, each window length in one list."""
    windows = sorted({m.boss_.sfa_.window_size_ for m in members})
    chunk_of = {w: i % n_chunks for i, w in enumerate(windows)}
    groups = [[] for _ in range(n_chunks)]
    for index, member in enumerate(members):
        groups[chunk_of[member.boss_.sfa_.window_size_]].append((index, member))
    return [sorted(g, key=lambda im: (im[1].boss_.sfa_.window_size_, im[0]))
            for g in groups if g]  # fmt: skip


class BOSSEnsemble(ClassifierMixin, BaseEstimator):
    """The BOSS ensemble classifier of Schäfer (2015).

    For each window length (from ``min_window`` to ``max_window`` in steps of
    ``window_step``) and each mean-normalisation option, the word length with
    the best leave-one-out 1-NN accuracy on the training set is chosen (the
    shortest on ties, as in Schäfer's code); every such :class:`BOSSClassifier`
    whose accuracy is within ``threshold`` of the best one becomes a member,
    and the members vote. The search is parallel over window lengths.

    Parameters
    ----------
    threshold : float, default=0.92
        Members need a leave-one-out accuracy ≥ ``threshold`` × the best one.
    max_ensemble_size : int or None, default=500
        Keep at most this many members, the most accurate first (``None``: all).
    min_window : int, default=10
        Shortest window in samples (at most the series length).
    max_window : float or int, default=1.0
        Longest window: a float is a fraction of the series length, an int a
        number of samples.
    window_step : int or None, default=None
        Step between window lengths in samples; ``None`` spaces about n/4 of
        them over the range, as in the published BOSS experiments.
    word_lengths : tuple of int, default=(16, 14, 12, 10, 8)
        Word lengths to try; one longer than a window's Fourier values is cut
        to their number.
    alphabet_size : int, default=4
        Letters of the alphabet.
    norm_options : tuple of bool, default=(True, False)
        Mean-normalisation settings to try.
    random_state : int, RandomState instance or None, default=None
        Breaks nearest-neighbour ties (see :class:`BOSSClassifier`).
    n_jobs : int or None, default=None
        Threads over window lengths in ``fit`` and over members in
        ``predict`` (no start-up cost; the work is done in large numpy/scipy
        operations that release the GIL); ``None`` means 1 unless in a
        ``joblib.parallel_config`` context, ``-1`` means all processors.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    estimators_ : list of BOSSClassifier
        The fitted members.
    member_accuracies_ : ndarray of shape ``(n_estimators_,)``
        Leave-one-out training accuracy of each member.
    train_accuracy_ : float
        Accuracy of the members' majority vote of their leave-one-out
        predictions on the training set (optimistic: the members were chosen
        by the same predictions); a training-only way to compare settings.
    windows_ : ndarray of int
        The window lengths searched, in samples.
    n_estimators_ : int
        Number of members.
    n_features_in_ : int
        Samples per series seen in ``fit``.

    References
    ----------
    P. Schäfer, "The BOSS is concerned with time series classification in the
    presence of noise", Data Min. Knowl. Disc. 29, 1505–1530 (2015).

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.classification import BOSSEnsemble
    >>> rng = np.random.default_rng(0)
    >>> t = np.linspace(0, 1, 60)
    >>> X = np.array([np.sin(2 * np.pi * f * t) for f in [2] * 6 + [7] * 6])
    >>> X += 0.1 * rng.normal(size=X.shape)
    >>> y = np.repeat(["slow", "fast"], 6)
    >>> clf = BOSSEnsemble(random_state=0).fit(X, y)
    >>> clf.predict(np.sin(2 * np.pi * np.array([[2.0], [7.0]]) * t))
    array(['slow', 'fast'], dtype='<U4')
    """

    _parameter_constraints: ClassVar[dict] = {
        "threshold": [Interval(numbers.Real, 0, 1, closed="right")],
        "max_ensemble_size": [Interval(numbers.Integral, 1, None, closed="left"), None],
        "min_window": [Interval(numbers.Integral, 2, None, closed="left")],
        # Samples, or a fraction of the series length.
        "max_window": [
            Interval(numbers.Integral, 2, None, closed="left"),
            Interval(RealNotInt, 0, 1, closed="right"),
        ],
        "window_step": [Interval(numbers.Integral, 1, None, closed="left"), None],
        "word_lengths": ["array-like"],
        "alphabet_size": [Interval(numbers.Integral, 2, None, closed="left")],
        "norm_options": ["array-like"],
        "random_state": ["random_state"],
        "n_jobs": [numbers.Integral, None],
    }

    def __init__(
        self,
        threshold=0.92,
        max_ensemble_size=500,
        min_window=10,
        max_window=1.0,
        window_step=None,
        word_lengths=(16, 14, 12, 10, 8),
        alphabet_size=4,
        norm_options=(True, False),
        random_state=None,
        n_jobs=None,
    ):
        self.threshold = threshold
        self.max_ensemble_size = max_ensemble_size
        self.min_window = min_window
        self.max_window = max_window
        self.window_step = window_step
        self.word_lengths = word_lengths
        self.alphabet_size = alphabet_size
        self.norm_options = norm_options
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _window_grid(self, n_timepoints):
        # Parameters have passed _parameter_constraints.
        longest = min(window_samples(self.max_window, n_timepoints), n_timepoints)
        if not 2 <= self.min_window <= longest:
            raise ValueError(
                f"min_window={self.min_window!r} must be between 2 and the longest "
                f"window, {longest} samples for {n_timepoints}-sample series; lower "
                "min_window for short series."
            )
        step = self.window_step
        if step is None:
            step = max(1, int((longest - self.min_window) / (n_timepoints / 4)))
        return np.arange(self.min_window, longest + 1, step)

    def _check_params(self, windows):
        if len(self.word_lengths) == 0 or len(self.norm_options) == 0:
            raise ValueError(
                "word_lengths and norm_options must each list at least one value."
            )
        shortest = int(windows[0])
        for norm in self.norm_options:
            available = n_fourier_values(shortest, norm)
            for length in self.word_lengths:
                check_word(min(length, available), self.alphabet_size, shortest, norm)

    def fit(self, X, y) -> Self:
        """Search the parameter space and keep the accurate members.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
            Training series, float64 or float32.
        y : array-like of shape (n_series,)
            Class labels.

        Returns
        -------
        self : BOSSEnsemble
        """
        self._validate_params()
        X, y_index = check_targets(self, X, y)
        n_series, n_timepoints = X.shape
        self.windows_ = self._window_grid(n_timepoints)
        self._check_params(self.windows_)
        priority = check_random_state(self.random_state).permutation(n_series)
        n_threads = min(effective_n_jobs(self.n_jobs), self.windows_.size)
        norms = tuple(bool(n) for n in self.norm_options)
        # Threads share X and release the GIL in the compiled kernels. BLAS (the
        # dense leave-one-out products) is held to one thread (set once here:
        # threadpoolctl's limit is process-wide): on these small products its
        # threads only contend (17x slower on a loaded 2-core machine).
        with threadpool_limits(limits=1, user_api="blas"):
            # One task per thread, the windows interleaved so that the threads'
            # work is alike (fewer, longer tasks: joblib's per-task cost shows).
            found = Parallel(n_jobs=n_threads, prefer="threads")(
                delayed(_search)(X, y_index, priority, self.windows_[i::n_threads],
                                 norms, tuple(self.word_lengths), self.alphabet_size,
                                 self.threshold)
                for i in range(n_threads)
            )  # fmt: skip
        # Search order: norm option, then window.
        candidates = sorted(
            (c for window in found for c in window), key=lambda c: (c[1], c[2])
        )
        accuracy = np.array([c[0] for c in candidates])
        chosen = np.flatnonzero(accuracy >= self.threshold * accuracy.max())
        if self.max_ensemble_size is not None:
            ranked = chosen[np.argsort(-accuracy[chosen], kind="stable")]
            chosen = np.sort(ranked[: self.max_ensemble_size])
        self.estimators_ = [
            self._member(candidates[i], norms, y_index, priority, n_timepoints)
            for i in chosen
        ]
        self.member_accuracies_ = accuracy[chosen]
        # The members' leave-one-out votes give the ensemble's own estimate.
        counts = np.zeros((n_series, self.classes_.size))
        for i in chosen:
            counts[np.arange(n_series), candidates[i][7]] += 1.0
        self.train_accuracy_ = float(np.mean(counts.argmax(axis=1) == y_index))
        self.n_estimators_ = len(self.estimators_)
        return self

    def _member(self, candidate, norms, y_index, priority, n_timepoints):
        """A fitted BOSSClassifier from a search result, without refitting."""
        _, norm_index, window, length, breakpoints, vocabulary, histograms, _ = (
            candidate
        )
        params = {
            "window_size": int(window),
            "word_length": int(length),
            "alphabet_size": self.alphabet_size,
            "norm_mean": norms[norm_index],
        }
        sfa = SFA(**params)
        sfa.window_size_, sfa.breakpoints_ = int(window), breakpoints
        boss = BOSS(**params)
        boss.sfa_, boss.vocabulary_ = sfa, vocabulary
        boss._n_features_out = vocabulary.size
        member = BOSSClassifier(**params, random_state=self.random_state)
        member.boss_ = boss
        member.histograms_ = sparse.csr_matrix(
            histograms, shape=(y_index.size, vocabulary.size)
        )
        member.classes_, member.y_index_, member.priority_ = (
            self.classes_, y_index, priority)  # fmt: skip
        for estimator in (sfa, boss, member):
            estimator.n_features_in_ = n_timepoints
        return member

    def predict_proba(self, X) -> np.ndarray:
        """Fraction of the members voting for each class.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        proba : ndarray of shape (n_series, n_classes)
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        n_chunks = min(effective_n_jobs(self.n_jobs), self.n_estimators_)
        groups = _window_groups(self.estimators_, n_chunks)
        # No BLAS here: the distances are compiled loops.
        found = Parallel(n_jobs=len(groups), prefer="threads")(
            delayed(_votes)([m for _, m in group], X) for group in groups
        )
        # Back in member order (the vote count does not depend on it).
        order = np.argsort([i for group in groups for i, _ in group])
        votes = np.concatenate(found)[order]
        proba = np.zeros((X.shape[0], self.classes_.size))
        for member_votes in votes:
            proba[np.arange(X.shape[0]), member_votes] += 1.0
        return proba / votes.shape[0]

    def predict(self, X) -> np.ndarray:
        """Majority vote of the members (the lowest class label on a tie).

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        y : ndarray of shape (n_series,)
        """
        proba = self.predict_proba(X)
        return self.classes_[proba.argmax(axis=1)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        # Words of a few-sample "series" cannot separate tabular blobs.
        tags.classifier_tags.poor_score = True
        return tags

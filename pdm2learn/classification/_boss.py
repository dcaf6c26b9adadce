"""Bag of SFA Symbols (BOSS): one histogram of words per series (Schäfer 2015)."""

from typing import ClassVar, Self

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from pdm2learn.classification._jit import jit
from pdm2learn.classification._sfa import (
    SFA,
    WORD_CONSTRAINTS,
    check_series,
    word_strings,
)

__all__ = ["BOSS", "boss_distance"]


def numerosity_reduction(words):
    """Mask keeping the first window of every run of identical words.

    Parameters
    ----------
    words : ndarray of shape (..., n_series, n_windows)

    Returns
    -------
    keep : ndarray of bool, same shape
        A run of k equal consecutive words counts once (the paper's definition).
    """
    keep = np.empty(words.shape, dtype=bool)
    keep[..., :1] = True
    np.not_equal(words[..., 1:], words[..., :-1], out=keep[..., 1:])
    return keep


def count_words(words, reduce, vocabulary=None):
    """Word counts of each series as (row, column, count) triplets.

    Parameters
    ----------
    words : ndarray of shape (n_series, n_windows)
    reduce : bool
        Apply numerosity reduction.
    vocabulary : ndarray of int64 or None
        Sorted word codes that index the columns; words outside it are not
        counted. ``None`` uses the words present.

    Returns
    -------
    vocabulary : ndarray of int64
    rows, columns : ndarray of intp
        Sorted by column, then row; each (row, column) once.
    counts : ndarray of float64
    """
    found, rows, columns, counts = count_word_sets(words[None], reduce).triplets(0)
    if vocabulary is None:
        return found, rows, columns, counts
    # Both sorted: each word found is looked up once, and the columns stay sorted.
    position = np.minimum(np.searchsorted(vocabulary, found), vocabulary.size - 1)
    keep = (vocabulary[position] == found)[columns]
    return vocabulary, rows[keep], position[columns[keep]], counts[keep]


class SetCounts:
    """Word counts of several word sets of the same series, as sorted triplets.

    Attributes
    ----------
    sets : ndarray of intp
        Set of each (set, word, series) that occurs, sorted in that order.
    words : ndarray of int64
        Its word code.
    rows : ndarray of intp
        Its series.
    counts : ndarray of float64
        How often the word occurs in the series' bag.
    n_sets, n_series : int
    """

    def __init__(self, sets, words, rows, counts, n_sets, n_series):
        self.sets, self.words, self.rows, self.counts = sets, words, rows, counts
        self.n_sets, self.n_series = n_sets, n_series

    def triplets(self, index):
        """``(vocabulary, rows, columns, counts)`` of set ``index``.

        Sorted by column, then row, as :func:`count_words` returns them.
        """
        low, high = np.searchsorted(self.sets, [index, index + 1])
        words = self.words[low:high]
        first = starts(words)
        return (words[first], self.rows[low:high], np.cumsum(first) - 1,
                self.counts[low:high])  # fmt: skip


def count_word_sets(word_sets, reduce=True):
    """Word counts of several word sets of the same series, in one sort.

    Each window counted (with ``reduce``, those :func:`numerosity_reduction`
    keeps) becomes one integer key, its set, word and series in separate
    bits; the sorted keys are grouped by (set, word, series), and one compiled
    pass counts the runs of equal keys.

    Parameters
    ----------
    word_sets : ndarray of shape (n_sets, n_series, n_windows)
        Non-negative int64 word codes.
    reduce : bool, default=True
        Apply numerosity reduction.

    Returns
    -------
    counts : SetCounts
    """
    n_sets, n_series, _ = word_sets.shape
    row_bits = int(n_series - 1).bit_length()
    set_bits = int(n_sets - 1).bit_length()
    # Word bits: the codes' own when set, word and series fit 62 bits, else
    # their ranks'.
    ids, lookup = _word_ids(word_sets, 2 << (set_bits + row_bits))
    word_bits = int(ids.max(initial=0)).bit_length()
    keys = (np.arange(n_sets)[:, None, None] << (word_bits + row_bits)) | (
        (ids << row_bits) | np.arange(n_series)[None, :, None]
    )
    keys = np.sort(keys[numerosity_reduction(word_sets)] if reduce else keys.ravel())
    sets, words, rows, counts = _runs(keys, word_bits, row_bits)
    if lookup is not None:
        words = lookup[words]
    return SetCounts(sets, words, rows, counts, n_sets, n_series)


@jit
def _runs(keys, word_bits, row_bits):
    """(set, word, series) of each run of equal sorted keys, and its length.

    Scalar loops only (here and in the other kernels): array expressions
    would cost seconds more to compile.
    """
    n_runs = 0
    for x in range(keys.size):
        n_runs += x == 0 or keys[x] != keys[x - 1]
    sets = np.empty(n_runs, dtype=np.intp)
    words = np.empty(n_runs, dtype=np.int64)
    rows = np.empty(n_runs, dtype=np.intp)
    counts = np.zeros(n_runs)
    row_mask, word_mask = (1 << row_bits) - 1, (1 << word_bits) - 1
    r = -1
    for x in range(keys.size):
        key = keys[x]
        if x == 0 or key != keys[x - 1]:
            r += 1
            rows[r] = key & row_mask
            words[r] = (key >> row_bits) & word_mask
            sets[r] = key >> (word_bits + row_bits)
        counts[r] += 1.0
    return sets, words, rows, counts


def _word_ids(words, n_keys):
    """Word codes small enough that ``code · n_keys`` fits int64.

    The codes themselves when they fit (the usual case), else their ranks
    among the words present and the table back to the codes (ranks keep the
    order of the codes).
    """
    if words.size == 0 or int(words.max()) < (2**62) // n_keys:
        return words, None
    lookup, ranks = np.unique(words, return_inverse=True)
    return ranks.reshape(words.shape), lookup


def starts(ordered):
    """Mask of the first element of each run of equal values."""
    first = np.empty(ordered.size, dtype=bool)
    first[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=first[1:])
    return first


def bag_of_words(words, reduce, vocabulary=None):
    """Histograms of word codes (see :func:`count_words`).

    Returns
    -------
    vocabulary : ndarray of int64
    histograms : scipy.sparse.csr_matrix of shape (n_series, len(vocabulary))
    """
    vocabulary, rows, columns, counts = count_words(words, reduce, vocabulary)
    histograms = sparse.csr_matrix(
        (counts, (rows, columns)), shape=(words.shape[0], vocabulary.size)
    )
    return vocabulary, histograms


def query_distances(rows, columns, counts, n_queries, reference):
    """BOSS distances from query triplets to reference histograms (csr).

    Only the query's words count: for each reference series, each of its
    words visits the queries having it (the triplets, sorted by column as
    :func:`count_words` returns them, are the queries' csc layout):
    ``d(a, b) = Σa² + Σ_{w: a(w)>0, b(w)>0} b(w)·(b(w) − 2a(w))``, exact in
    whole numbers. Returns the distances and whether query and reference
    share a word (as :func:`~._leave_one_out.set_distances`).
    """
    query_start = np.searchsorted(columns, np.arange(reference.shape[1] + 1))
    return _query_distances(rows, counts, query_start, n_queries, reference.indptr,
                            reference.indices, reference.data)  # fmt: skip


@jit
def _query_distances(rows, counts, query_start, n_queries, indptr, indices, data):
    n_references = indptr.size - 1
    own = np.zeros(n_queries)
    for x in range(rows.size):
        own[rows[x]] += counts[x] * counts[x]
    distances = np.empty((n_queries, n_references))
    for q in range(n_queries):
        for j in range(n_references):
            distances[q, j] = own[q]
    shared = np.zeros((n_queries, n_references), dtype=np.bool_)
    for j in range(n_references):
        for p in range(indptr[j], indptr[j + 1]):
            b, word = data[p], indices[p]
            for x in range(query_start[word], query_start[word + 1]):
                distances[rows[x], j] += b * (b - 2.0 * counts[x])
                shared[rows[x], j] = True
    return distances, shared


def nearest(distances, priority, shared=None):
    """Index of the nearest reference of each query; ties go to higher priority.

    Parameters
    ----------
    distances : ndarray of shape (..., n_queries, n_references)
    priority : ndarray of shape (n_references,)
        Distinct numbers (a random permutation drawn in ``fit``), so that ties
        are broken at random but reproducibly, and a query's answer does not
        depend on the other queries in the batch.
    shared : ndarray of bool, shape of ``distances``, or None
        Whether query and reference have a word in common. As in Schäfer's
        implementation, a reference sharing no word with the query is not a
        neighbour (unless no reference shares one).

    Returns
    -------
    found : ndarray of shape (..., n_queries)
    """
    n_references = distances.shape[-1]
    flat = np.ascontiguousarray(distances, dtype=np.float64).reshape(-1, n_references)
    if shared is None:
        shared = np.ones(flat.shape, dtype=bool)
    found = _nearest_rows(flat, np.asarray(priority, dtype=np.int64),
                          np.ascontiguousarray(shared).reshape(flat.shape))  # fmt: skip
    return found.reshape(distances.shape[:-1])


@jit
def _nearest_rows(distances, priority, shared):
    """Row by row: the least distance among the references sharing a word
    (all if none shares one), the highest priority among equals."""
    found = np.zeros(distances.shape[0], dtype=np.int64)
    for q in range(distances.shape[0]):
        anyone = False
        for j in range(distances.shape[1]):
            if shared[q, j]:
                anyone = True
                break
        best, rank = np.inf, -1
        for j in range(distances.shape[1]):
            if anyone and not shared[q, j]:
                continue
            d = distances[q, j]
            if d < best or (d == best and priority[j] > rank):
                best, rank, found[q] = d, priority[j], j
    return found


def boss_distance(A, B) -> np.ndarray:
    """BOSS distance from each query histogram to each reference histogram.

    ``d(a, b) = Σ_{w : a(w) > 0} (a(w) − b(w))²``: only the words present in the
    query count, so the distance is not symmetric (a word only the reference
    has adds nothing).

    Parameters
    ----------
    A : array-like or sparse matrix of shape (n_queries, n_words)
        Query histograms.
    B : array-like or sparse matrix of shape (n_references, n_words)
        Reference histograms over the same words.

    Returns
    -------
    distances : ndarray of shape (n_queries, n_references)

    Examples
    --------
    >>> from pdm2learn.classification import boss_distance
    >>> boss_distance([[2, 0, 1]], [[1, 5, 1]])  # the 5 of word 2 is ignored
    array([[1.]])
    """
    A = sparse.csr_matrix(A, dtype=np.float64)
    B = sparse.csr_matrix(B, dtype=np.float64)
    if A.shape[1] != B.shape[1]:
        raise ValueError(
            f"Histograms over {A.shape[1]} and {B.shape[1]} words: both must count "
            "the same vocabulary (transform both with the same fitted BOSS)."
        )
    present = A.copy()
    present.data = np.ones_like(present.data)
    squared = B.multiply(B)
    own = np.asarray(A.multiply(A).sum(axis=1))  # (n_queries, 1)
    cross = (A @ B.T).toarray()
    other = (present @ squared.T).toarray()
    return own - 2.0 * cross + other


class BOSS(TransformerMixin, BaseEstimator):
    """Bag of SFA Symbols: the histogram of a series' window words.

    Every sliding window of a series is turned into an SFA word (see
    :class:`SFA`); with ``numerosity_reduction``, a run of identical words in
    consecutive windows counts once, so that a long smooth stretch does not
    dominate the bag. The vocabulary is the set of words of the training
    series; a new series' words outside it are not counted (this leaves
    1-NN decisions by :func:`boss_distance` unchanged: an unseen query word
    adds the same amount to the distance to every training series).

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
    numerosity_reduction : bool, default=True
        Count a run of identical consecutive words once.
    sparse : bool, default=True
        Return a ``scipy.sparse.csr_matrix`` (else a dense ndarray).

    Attributes
    ----------
    sfa_ : SFA
        The fitted word transform.
    vocabulary_ : ndarray of int64
        Sorted word codes, one per output column.
    n_features_in_ : int
        Samples per series seen in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.classification import BOSS
    >>> X = np.random.default_rng(0).normal(size=(4, 30))
    >>> bags = BOSS(window_size=6, word_length=2, alphabet_size=2).fit_transform(X)
    >>> bags.shape, bags.sum(axis=1).A1 <= 25
    ((4, 4), array([ True,  True,  True,  True]))
    """

    _parameter_constraints: ClassVar[dict] = {
        **WORD_CONSTRAINTS,
        "numerosity_reduction": ["boolean"],
        "sparse": ["boolean"],
    }

    def __init__(
        self,
        window_size=10,
        word_length=8,
        alphabet_size=4,
        norm_mean=True,
        numerosity_reduction=True,
        sparse=True,
    ):
        self.window_size = window_size
        self.word_length = word_length
        self.alphabet_size = alphabet_size
        self.norm_mean = norm_mean
        self.numerosity_reduction = numerosity_reduction
        self.sparse = sparse

    def fit(self, X, y=None) -> Self:
        """Learn the SFA breakpoints and the vocabulary.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
        y : None
            Ignored.

        Returns
        -------
        self : BOSS
        """
        self._fit(X)
        return self

    def fit_transform(self, X, y=None) -> sparse.csr_matrix | np.ndarray:
        """Fit, and return the training histograms (words computed once).

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
        y : None
            Ignored.

        Returns
        -------
        histograms : sparse matrix or ndarray of shape (n_series, n_words)
        """
        return self._output(self._fit(X))

    def _fit(self, X):
        self._validate_params()
        X = check_series(self, X, reset=True)
        self.sfa_ = SFA(
            window_size=self.window_size,
            word_length=self.word_length,
            alphabet_size=self.alphabet_size,
            norm_mean=self.norm_mean,
        ).fit(X)
        words = self.sfa_.transform(X)
        self.vocabulary_, histograms = bag_of_words(words, self.numerosity_reduction)
        self._n_features_out = self.vocabulary_.size
        return histograms

    def transform(self, X) -> sparse.csr_matrix | np.ndarray:
        """Histogram of each series' words over the training vocabulary.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        histograms : sparse matrix or ndarray of shape (n_series, n_words)
            Word counts, float64.
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        words = self.sfa_.transform(X)
        _, histograms = bag_of_words(words, self.numerosity_reduction, self.vocabulary_)
        return self._output(histograms)

    def _output(self, histograms):
        return histograms if self.sparse else histograms.toarray()

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """Each output column's word, in letters ('a' is the lowest bin).

        Parameters
        ----------
        input_features : None
            Ignored (the columns are words, not input features).

        Returns
        -------
        feature_names_out : ndarray of str
        """
        check_is_fitted(self)
        return word_strings(self.vocabulary_, self.alphabet_size, self.word_length)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.transformer_tags.preserves_dtype = []  # counts are float64
        return tags

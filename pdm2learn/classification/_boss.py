"""Bag of SFA Symbols (BOSS): one histogram of words per series (Schäfer 2015)."""

from typing import ClassVar, Self

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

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
    if vocabulary is None:
        return count_word_sets(words[None], reduce).triplets(0)
    n_series = words.shape[0]
    rows = np.broadcast_to(np.arange(n_series)[:, None], words.shape)
    if reduce:
        keep = numerosity_reduction(words)
        words, rows = words[keep], rows[keep]
    else:
        words, rows = words.ravel(), rows.ravel()
    columns = np.minimum(np.searchsorted(vocabulary, words), vocabulary.size - 1)
    known = vocabulary[columns] == words
    keys, counts = unique_counts(columns[known] * n_series + rows[known])
    return vocabulary, keys % n_series, keys // n_series, counts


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
    ids, lookup = _word_ids(word_sets, n_sets * n_series)
    top = int(ids.max()) + 1 if ids.size else 1
    # (set, word, series) keys: one sort gives every set's vocabulary and counts.
    keys = (np.arange(n_sets)[:, None, None] * top + ids) * n_series
    keys += np.arange(n_series)[None, :, None]
    keys, counts = unique_counts(keys[numerosity_reduction(word_sets)] if reduce
                                 else keys.ravel())  # fmt: skip
    groups, rows = np.divmod(keys, n_series)
    sets, words = np.divmod(groups, top)
    if lookup is not None:
        words = lookup[words]
    return SetCounts(sets, words, rows, counts, n_sets, n_series)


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


def unique_counts(keys):
    """``np.unique(keys, return_counts=True)``, counts as float64."""
    keys = np.sort(keys)
    first = np.flatnonzero(starts(keys))
    counts = np.diff(first, append=keys.size).astype(np.float64)
    return keys[first], counts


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


# Blocks with fewer entries are multiplied dense (BLAS); larger ones sparse,
# whose cost grows with the shared words only.
_DENSE_ENTRIES = 1 << 18


def _dense_terms(query, reference):
    """:func:`_terms` of two dense blocks (BLAS products)."""
    present = (query > 0).astype(np.float64)
    cross = query @ reference.T
    return present @ (reference * reference).T - 2.0 * cross, cross


def _terms(query, reference):
    """``Σ_{a>0} b² − 2 a·b`` between the rows of two csr histogram blocks.

    Returns the terms and ``a·b`` (zero exactly when the two share no word).
    """
    if max(query.shape[0], reference.shape[0]) * query.shape[1] <= _DENSE_ENTRIES:
        return _dense_terms(query.toarray(), reference.toarray())
    present = query.copy()
    present.data = np.ones_like(present.data)
    squared = reference.multiply(reference).tocsr()
    cross = (query @ reference.T).toarray()
    return (present @ squared.T).toarray() - 2.0 * cross, cross


def _block(rows, columns, counts, n_rows):
    """Histogram block of the (row, column, count) triplets, sorted by column.

    The columns used are renumbered 0, 1, … in their order; the block is a
    dense ndarray when small (see ``_DENSE_ENTRIES``), else csr.
    """
    new = np.empty(columns.size, dtype=bool)
    new[:1] = True
    np.not_equal(columns[1:], columns[:-1], out=new[1:])
    block_columns = np.cumsum(new) - 1
    n_columns = int(block_columns[-1]) + 1 if columns.size else 0
    if n_rows * n_columns <= _DENSE_ENTRIES:
        block = np.zeros((n_rows, n_columns))
        block[rows, block_columns] = counts
        return block, columns[new]
    block = sparse.csr_matrix((counts, (rows, block_columns)),
                              shape=(n_rows, n_columns))  # fmt: skip
    return block, columns[new]


def query_distances(rows, columns, counts, n_queries, reference):
    """BOSS distances from query triplets to reference histograms (csr).

    Only the query's words count, so only the reference columns that some
    query uses are read. The triplets are sorted by column (as
    :func:`count_words` returns them). Returns the distances and whether
    query and reference share a word (as :func:`~._leave_one_out.set_distances`).
    """
    own = np.bincount(rows, weights=counts**2, minlength=n_queries)
    block, used = _block(rows, columns, counts, n_queries)
    reference = reference[:, used]
    if isinstance(block, np.ndarray) and (
        reference.shape[0] * used.size <= _DENSE_ENTRIES
    ):
        terms, cross = _dense_terms(block, reference.toarray())
    else:
        terms, cross = _terms(sparse.csr_matrix(block), reference)
    return own[:, None] + terms, cross > 0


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
    if shared is not None:
        distances = np.where(shared | ~shared.any(axis=-1, keepdims=True),
                             distances, np.inf)  # fmt: skip
    best = distances.min(axis=-1, keepdims=True)
    return np.where(distances == best, priority, -1).argmax(axis=-1)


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

"""Leave-one-out 1-NN with the BOSS distance, for many word sets at once.

The ensemble's search scores every word length and normalisation option of a
window length on the same training series. Their bags are counted together
(:func:`~._boss.count_word_sets`) and their distance matrices filled in one
compiled pass over the words, each word visiting only the pairs of series
that have it; the words that most series share go to batched BLAS products
instead.
"""

import numpy as np

from pdm2learn.classification._boss import count_word_sets, nearest, starts
from pdm2learn.classification._jit import jit

__all__ = ["leave_one_out", "leave_one_out_accuracy", "set_distances"]

# A word that k series share costs k² multiply-adds in the compiled loop and
# n_series² in a dense product, where BLAS (float32) does each ~10x faster:
# words shared by at least this fraction of the series are multiplied dense.
_DENSE_FRACTION = 0.3
# Unless the loop would spend fewer multiply-adds than this on those words:
# then the dense product's set-up (its blocks) costs more, and they stay in
# the loop (GunPoint's 50 series: ~10⁵, 1.5x slower dense; 200 series sharing
# 64 words: ~10⁷, 4x faster dense).
_SPARSE_MIN = 1 << 20
# At most this many entries in the dense blocks (memory); past it only the
# most shared words are dense.
_DENSE_ENTRIES = 1 << 22


def set_distances(bags):
    """BOSS distances between the series of each set, and their shared words.

    Off the diagonal, exactly ``boss_distance`` of each set's histograms with
    themselves, in whole numbers: ``d(a, b) = Σa² + Σ_{w: a(w)>0, b(w)>0}
    b(w)·(b(w) − 2a(w))``, so a word adds to the pairs of series having it
    only (a word only one series has adds to its ``Σa²``). The diagonal is
    therefore not the self-distance 0 (leave-one-out masks it).

    Parameters
    ----------
    bags : ~._boss.SetCounts

    Returns
    -------
    distances : ndarray of shape (n_sets, n_series, n_series)
    shared : ndarray of bool, same shape
        Whether the two series have a word in common.
    """
    n_sets, n_series = bags.n_sets, bags.n_series
    word_start = starts(bags.words) | starts(bags.sets)
    begin = np.flatnonzero(word_start)
    sharing = np.diff(begin, append=word_start.size)  # series having each word
    dense = sharing >= _dense_threshold(sharing, bags.sets[begin], n_sets, n_series)
    distances = np.zeros((n_sets, n_series, n_series))
    shared = np.zeros(distances.shape, dtype=bool)
    if dense.any():
        part = np.repeat(dense, sharing)
        _dense_products(bags.sets[part], bags.rows[part], bags.counts[part],
                        word_start[part], distances, shared)  # fmt: skip
    _add_words(bags.sets, bags.rows, bags.counts, begin, sharing, dense, distances,
               shared)  # fmt: skip
    return distances, shared


def _dense_threshold(sharing, word_sets, n_sets, n_series):
    """Fewest series sharing a word for its dense product (see above)."""
    threshold = max(2, int(np.ceil(_DENSE_FRACTION * n_series)))
    common = sharing[sharing >= threshold]
    if np.sum(common.astype(np.float64) ** 2) < _SPARSE_MIN:
        return n_series + 1
    while True:
        width = np.bincount(word_sets[sharing >= threshold], minlength=n_sets)
        if n_sets * n_series * int(width.max(initial=0)) <= _DENSE_ENTRIES:
            return threshold
        threshold *= 2


def _dense_products(sets, rows, counts, word_start, distances, shared):
    """Add ``Σ_{a>0} b² − 2 a·b`` over these words, by batched BLAS products.

    The triplets are sorted by (set, word, series); ``word_start`` marks the
    first of each word. Marks the pairs with ``a·b > 0`` in ``shared``.
    """
    n_sets, n_series, _ = distances.shape
    column = np.cumsum(word_start) - 1
    column -= column[np.searchsorted(sets, sets)]  # from 0 within each set
    # Every term and partial sum is a whole number at most (a series' word
    # count)²: below 2²⁴, float32 holds them all exactly, at twice the speed.
    total = np.bincount(sets * n_series + rows, weights=counts).max()
    dtype = np.float32 if total**2 < 2**24 else np.float64
    block = np.zeros((n_sets, n_series, int(column.max()) + 1), dtype=dtype)
    block[sets, rows, column] = counts
    present = np.zeros_like(block)
    present[sets, rows, column] = 1.0
    cross = block @ block.transpose(0, 2, 1)
    shared |= cross > 0
    distances += present @ (block * block).transpose(0, 2, 1)
    distances -= 2.0 * cross.astype(np.float64)


@jit
def _add_words(sets, rows, counts, begin, sharing, dense, distances, shared):
    """Each series' ``Σa²``, and the pair terms of the words not in ``dense``."""
    own = np.zeros(distances.shape[:2])
    for w in range(begin.size):
        low, high = begin[w], begin[w] + sharing[w]
        s = sets[low]
        for x in range(low, high):
            i, a = rows[x], counts[x]
            own[s, i] += a * a
            if dense[w]:
                continue
            for y in range(low, high):
                b = counts[y]
                distances[s, i, rows[y]] += b * (b - 2.0 * a)
                shared[s, i, rows[y]] = True
    for s in range(distances.shape[0]):
        for i in range(distances.shape[1]):
            for j in range(distances.shape[2]):
                distances[s, i, j] += own[s, i]


def leave_one_out(word_sets, priority):
    """Nearest other training series of every series, for each word set.

    Parameters
    ----------
    word_sets : ndarray of shape (n_sets, n_series, n_windows)
        Word codes of the training series, one set per parameter choice.
    priority : ndarray of shape (n_series,)
        Tie-breaking rank (see :func:`~._boss.nearest`).

    Returns
    -------
    found : ndarray of shape (n_sets, n_series)
        Index of each series' nearest neighbour among the others.
    bags : ~._boss.SetCounts
        The reduced bags, for the histograms of the set chosen.
    """
    bags = count_word_sets(word_sets)
    distances, shared = set_distances(bags)
    diagonal = np.arange(bags.n_series)
    distances[:, diagonal, diagonal] = np.inf
    shared[:, diagonal, diagonal] = False
    return nearest(distances, priority, shared), bags


def leave_one_out_accuracy(words, y_index, priority):
    """Accuracy of 1-NN (BOSS distance, reduced bags) leaving each series out.

    Parameters
    ----------
    words : ndarray of shape (n_series, n_windows)
    y_index : ndarray of shape (n_series,)
        Class index of each series.
    priority : ndarray of shape (n_series,)
    """
    found, _ = leave_one_out(words[None], priority)
    return float(np.mean(y_index[found[0]] == y_index))

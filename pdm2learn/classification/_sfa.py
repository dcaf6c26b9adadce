"""Symbolic Fourier Approximation (SFA) of sliding windows (Schäfer 2015)."""

import numbers
from typing import ClassVar, Self

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._validation import check_magnitude
from pdm2learn.classification._jit import jit
from pdm2learn.utils import Interval, RealNotInt, squeeze_channel

__all__ = ["SFA"]

# Windows whose standard deviation is below this fraction of the series' own
# scale are constant up to rounding: they are not divided by their std.
_FLAT = 1e-8
# Normalised Fourier values are O(1) to O(√window); below this fraction of
# √window a value is rounding noise of one that is zero in theory.
_ZERO = 1e-9


def check_series(estimator, X, reset):
    """Validate waveforms, 2-D or single-channel 3-D, as float64 or float32."""
    X = validate_data(
        estimator, squeeze_channel(X), reset=reset,
        dtype=[np.float64, np.float32], order="C",
    )  # fmt: skip
    # Window variances square the samples: beyond 1e150 they would overflow.
    check_magnitude(X, 1e150, "The series")
    return X


# The word parameters of SFA, BOSS and BOSSClassifier.
WORD_CONSTRAINTS = {
    # Samples, or a fraction of the series length.
    "window_size": [
        Interval(numbers.Integral, 2, None, closed="left"),
        Interval(RealNotInt, 0, 1, closed="right"),
    ],
    "word_length": [Interval(numbers.Integral, 1, None, closed="left")],
    "alphabet_size": [Interval(numbers.Integral, 2, None, closed="left")],
    "norm_mean": ["boolean"],
}


def window_samples(value, n_timepoints):
    """Samples from an int (samples) or a float in (0, 1] (fraction of the series).

    ``value`` has passed its parameter constraints. A fraction is rounded to
    whole samples, and to at least 2: the shortest window that has a Fourier
    coefficient beyond the mean.
    """
    if isinstance(value, numbers.Integral):
        return int(value)
    return max(2, round(value * n_timepoints))


def resolve_window(window_size, n_timepoints):
    """Window length in samples of a ``window_size`` parameter, checked."""
    window = window_samples(window_size, n_timepoints)
    if window < 2:
        raise ValueError(f"window_size must be at least 2 samples, got {window}.")
    if window > n_timepoints:
        raise ValueError(
            f"window_size={window} samples is longer than the {n_timepoints}-sample "
            "series; use a shorter window or a float fraction of the length."
        )
    return window


def n_fourier_values(window, norm_mean):
    """Real Fourier values a window of ``window`` samples offers a word.

    As in Schäfer's SFA, a word of length l holds the real and imaginary parts
    of the first l/2 coefficients, ``Re X_0, Im X_0, Re X_1, Im X_1, …`` (the
    layout of a real FFT; ``Im X_0`` is always 0, so its symbol is constant but
    it counts towards l). Mean normalisation drops the first coefficient, both
    of its values. The Nyquist term is not used: coefficients ``k < w/2`` only,
    at most w values (w − 2 with ``norm_mean`` for even w, w − 1 for odd w).
    """
    below_nyquist = (window + 1) // 2  # k = 0 … ⌈w/2⌉ − 1
    if norm_mean:
        return 2 * (below_nyquist - 1)
    return min(2 * below_nyquist, window)


def check_word(word_length, alphabet_size, window, norm_mean):
    """Validate the word parameters against a window length."""
    for name, value, low in (("word_length", word_length, 1),
                             ("alphabet_size", alphabet_size, 2)):  # fmt: skip
        if (
            isinstance(value, bool)
            or not isinstance(value, numbers.Integral)
            or value < low
        ):
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}.")
    if alphabet_size**word_length >= 2**62:
        raise ValueError(
            f"alphabet_size**word_length = {alphabet_size}**{word_length} words do "
            "not fit a 62-bit code; shorten the word or the alphabet."
        )
    available = n_fourier_values(window, norm_mean)
    if word_length > available:
        raise ValueError(
            f"word_length={word_length} needs {word_length} Fourier values, but a "
            f"{window}-sample window has {available} (norm_mean={bool(norm_mean)}); "
            "lower word_length or raise window_size."
        )


def fourier_values(X, window, n_values, norm_mean):
    """Leading Fourier values of every sliding window of every series.

    Each window (stride 1) is divided by its standard deviation (and, with
    ``norm_mean``, its mean is removed, i.e. its DC term dropped), and
    transformed with ``X_k = Σ_j x_j exp(−2πi k j / w)``. All windows are
    computed at once from cumulative sums, in O(n) per series and coefficient
    whatever the window length: with ``y_j = x_j exp(−2πi k j / w)``,
    ``X_k(s) = exp(2πi k s / w) · (Y_{s+w} − Y_s)``, ``Y`` the cumulative sum.

    Parameters
    ----------
    X : ndarray of shape (n_series, n_timepoints)
    window : int
    n_values : int
    norm_mean : bool

    Returns
    -------
    values : ndarray of shape (n_series, n_timepoints - window + 1, n_values)
        Real and imaginary parts interleaved, lowest frequency first, the
        imaginary parts negated (Schäfer's sign convention).
    """
    return select_values(
        window_coefficients(X, window, n_coefficients(n_values, norm_mean)),
        n_values,
        norm_mean,
    )


def n_coefficients(n_values, norm_mean):
    """Coefficients ``X_0 … X_{K−1}`` that ``n_values`` Fourier values need."""
    return int(bool(norm_mean)) + (n_values + 1) // 2


def window_coefficients(X, window, n_coefs):
    """Fourier coefficients ``X_0 … X_{n_coefs−1}`` of every sliding window.

    The part of :func:`fourier_values` shared by every word length and both
    mean-normalisation options of one window length (compute it once, then
    :func:`select_values` for each). Each coefficient is computed on its own,
    so the values do not depend on ``n_coefs``.

    Returns
    -------
    coefficients : tuple
        ``(coefs, std, offset, window)``: the coefficients of the centred
        windows, complex (n_series, n_windows, n_coefs); the windows' standard
        deviations (n_series, n_windows), 1 for flat windows; each series' mean
        (n_series, 1); the window length.
    """
    x = np.asarray(X, dtype=np.float64)
    offset = x.mean(axis=1, keepdims=True)
    x = x - offset  # conditions the cumulative sums
    n = x.shape[1]
    # Phases from the exact integer (j·k mod w), so large j lose no precision.
    turns = (np.arange(n)[:, None] * np.arange(n_coefs)[None, :]) % window
    phase = np.exp(-2j * np.pi * turns / window)  # (n, K)
    coefs, std = _sliding_coefficients(x, phase.real.copy(), phase.imag.copy(), window)
    scale = np.abs(x).max(axis=1, keepdims=True)
    std[std <= _FLAT * scale] = 1.0
    return coefs, std, offset, window


@jit
def _sliding_coefficients(x, phase_re, phase_im, window):
    """Coefficients and standard deviations of the windows, from running sums.

    ``Y`` runs over ``x_j·phase_jk``; window s gets ``(Y_{s+w} − Y_s)·conj(phase_sk)``
    and its variance ``(Σx²)/w − mean²`` from running sums of x and x². In
    real arithmetic: x is real, so ``x·phase`` is two products.
    """
    n_series, n = x.shape
    n_windows, n_coefs = n - window + 1, phase_re.shape[1]
    coefs = np.empty((n_series, n_windows, n_coefs), dtype=np.complex128)
    std = np.empty((n_series, n_windows))
    run_re = np.zeros((n + 1, n_coefs))
    run_im = np.zeros((n + 1, n_coefs))
    sums = np.zeros((n + 1, 2))
    for s in range(n_series):
        for j in range(n):
            value = x[s, j]
            for k in range(n_coefs):
                run_re[j + 1, k] = run_re[j, k] + value * phase_re[j, k]
                run_im[j + 1, k] = run_im[j, k] + value * phase_im[j, k]
            sums[j + 1, 0] = sums[j, 0] + value
            sums[j + 1, 1] = sums[j, 1] + value * value
        for t in range(n_windows):
            for k in range(n_coefs):
                re = run_re[t + window, k] - run_re[t, k]
                im = run_im[t + window, k] - run_im[t, k]
                c, d = phase_re[t, k], phase_im[t, k]
                coefs[s, t, k] = complex(re * c + im * d, im * c - re * d)
            mean = (sums[t + window, 0] - sums[t, 0]) / window
            var = (sums[t + window, 1] - sums[t, 1]) / window - mean * mean
            std[s, t] = np.sqrt(max(var, 0.0))
    return coefs, std


def select_values(coefficients, n_values, norm_mean):
    """:func:`fourier_values` from :func:`window_coefficients` (enough of them)."""
    coefs, std, offset, window = coefficients
    k0 = int(bool(norm_mean))
    if n_coefficients(n_values, norm_mean) > coefs.shape[-1]:
        raise ValueError(f"{n_values} values need more than {coefs.shape[-1]} "
                         "coefficients.")  # fmt: skip
    # Re X_0, Im X_0, Re X_1, … : the memory layout of the complex array.
    parts = coefs.view(np.float64)[:, :, 2 * k0 : 2 * k0 + n_values]
    if not norm_mean:
        # The DC term of the raw window: the centring must be undone.
        parts = parts.copy()
        parts[:, :, 0] += window * offset
    values = parts / std[:, :, None]
    # Schäfer's sign convention (conjugate: imaginary parts negated).
    values[..., 1::2] *= -1.0
    # Values that are zero in theory (the imaginary part of a real window's DC
    # or Nyquist term, say) come out as rounding noise of either sign, and a
    # breakpoint is often exactly 0: make them exactly 0, so that their symbol
    # does not depend on the input's scale or on the order of the sums.
    values[np.abs(values) < _ZERO * np.sqrt(window)] = 0.0
    return values


def coefficient_breakpoints(coefficients, n_values, norm_mean, alphabet_size):
    """:func:`equi_depth` of :func:`select_values` of the coefficients.

    Only the disjoint windows' values are formed.
    """
    coefs, std, offset, window = coefficients
    disjoint = (coefs[:, ::window], std[:, ::window], offset, window)
    return equi_depth(select_values(disjoint, n_values, norm_mean), window,
                      alphabet_size)  # fmt: skip


def equi_depth(disjoint, window, alphabet_size):
    """Equi-depth (multiple coefficient binning) breakpoints of each value.

    As in Schäfer's reference implementation (``SFA.fitWindowing`` and
    ``divideEquiDepthHistogram``): the bins are learned on the disjoint windows
    of the training series (starting at samples 0, w, 2w, …); each value,
    in the lower-bounding scale (÷ √w), is rounded to two decimals; for each
    of the value positions, breakpoint ``a`` (1 … c − 1) is the sorted value
    at 0-based rank ``⌈a·M/c⌉`` of the ``M`` values, or the next larger value
    if it equals breakpoint ``a − 1`` (a breakpoint past the last value is
    +inf). A value ``v`` gets symbol ``#{breakpoints ≤ v}``.

    Parameters
    ----------
    disjoint : ndarray of shape (n_series, n_disjoint_windows, n_values)
        Fourier values of the disjoint windows.
    window : int
        Window length in samples.
    alphabet_size : int

    Returns
    -------
    breakpoints : ndarray of shape (n_values, alphabet_size - 1)
        In the units of the values (the rounding is undone).
    """
    root = np.sqrt(window)
    flat = disjoint.reshape(-1, disjoint.shape[-1])
    # Each position's values in a row, sorted.
    ordered = np.sort(np.round(flat.T / root * 100.0) / 100.0, axis=1)
    first_ranks = np.ceil(np.arange(1, alphabet_size) * ordered.shape[1]
                          / alphabet_size).astype(np.int64)  # fmt: skip
    return _equi_depth_ranks(ordered, first_ranks) * root


@jit
def _equi_depth_ranks(ordered, first_ranks):
    """Breakpoints of each row of sorted values (see :func:`equi_depth`).

    ``first_ranks[a − 1]`` is ``⌈a·M/c⌉``.
    """
    n_positions, n = ordered.shape
    breakpoints = np.empty((n_positions, first_ranks.size))
    for p in range(n_positions):
        rank = 0
        for a in range(first_ranks.size):
            # Past the values equal to the last breakpoint, if the rank is not.
            if a > 0:
                while rank < n and ordered[p, rank] <= breakpoints[p, a - 1]:
                    rank += 1
            rank = max(rank, first_ranks[a])
            # No value left: +inf (no value reaches the symbol).
            breakpoints[p, a] = ordered[p, rank] if rank < n else np.inf
            if rank >= n:
                for rest in range(a + 1, first_ranks.size):
                    breakpoints[p, rest] = np.inf
                break
    return breakpoints


def symbolize(values, breakpoints, dtype=np.int64):
    """Symbols 0 … c−1 of Fourier values, shape ``values.shape``.

    Symbol = ``#{breakpoints ≤ value}`` of the value's position, counted for
    all positions at once against each breakpoint column.
    """
    symbols = np.zeros(values.shape, dtype=dtype)
    for edges in breakpoints.T:  # breakpoint a of every position
        symbols += values >= edges
    return symbols


def coefficient_codes(coefficients, breakpoints, alphabet_size, lengths, norm_mean):
    """Word codes of the windows, from their coefficients, in one pass.

    The Fourier values are formed, window by window, as :func:`select_values`
    forms them and symbolised at once: no array of values is stored.
    """
    coefs, std, offset, window = coefficients
    longest = max(lengths)
    k0 = int(bool(norm_mean))
    if n_coefficients(longest, norm_mean) > coefs.shape[-1]:
        raise ValueError(f"{longest} values need more than {coefs.shape[-1]} "
                         "coefficients.")  # fmt: skip
    # Re X_0, Im X_0, Re X_1, … : the memory layout of the complex array.
    parts = coefs.view(np.float64)
    # The DC term of the raw window: the centring must be undone.
    shift = np.zeros(offset.shape[0]) if norm_mean else window * offset[:, 0]
    edges = np.ascontiguousarray(breakpoints[:longest])
    code = _codes(parts, 2 * k0, longest, std, shift, True, _ZERO * np.sqrt(window),
                  edges, alphabet_size)  # fmt: skip
    return _prefixes(code, alphabet_size, longest, lengths)


@jit
def _codes(parts, first, n_values, scale, shift, conjugate, zero, breakpoints,
           alphabet_size):  # fmt: skip
    """Word code of each window from its Fourier parts.

    Value p < ``n_values`` of window (s, t) is ``(parts[s, t, first + p] +
    shift[s]·[p = 0]) / scale[s, t]``, negated at odd p if ``conjugate``, 0 if
    below ``zero`` in magnitude (the steps of :func:`select_values`); its
    symbol is the number
    of its breakpoints ≤ it, and the code reads the symbols in base
    ``alphabet_size``, the first most significant.
    """
    n_series, n_windows, _ = parts.shape
    codes = np.zeros((n_series, n_windows), dtype=np.int64)
    # Position by position over all windows of a series: simple loops over
    # the windows, which the compiler vectorises.
    value = np.empty(n_windows)
    symbol = np.empty(n_windows, dtype=np.int64)
    for s in range(n_series):
        for p in range(n_values):
            sign = -1.0 if conjugate and p % 2 == 1 else 1.0
            add = shift[s] if p == 0 else 0.0
            for t in range(n_windows):
                v = sign * ((parts[s, t, first + p] + add) / scale[s, t])
                value[t] = v if abs(v) >= zero else 0.0
            for t in range(n_windows):
                symbol[t] = 0
            for a in range(breakpoints.shape[1]):
                edge = breakpoints[p, a]
                for t in range(n_windows):
                    symbol[t] += value[t] >= edge
            for t in range(n_windows):
                codes[s, t] = codes[s, t] * alphabet_size + symbol[t]
    return codes


def _prefixes(code, alphabet_size, longest, lengths):
    """Codes of the shorter words: a prefix is an integer division."""
    return {length: code // alphabet_size ** (longest - length) for length in lengths}


def word_strings(codes, alphabet_size, word_length):
    """Letters ('a' = symbol 0) of word codes, as a 1-D array of str."""
    codes = np.asarray(codes, dtype=np.int64)
    powers = alphabet_size ** np.arange(word_length - 1, -1, -1, dtype=np.int64)
    symbols = (codes[:, None] // powers) % alphabet_size
    letters = np.array([chr(ord("a") + i) for i in range(alphabet_size)])
    return np.array(["".join(row) for row in letters[symbols]], dtype=object)


class SFA(TransformerMixin, BaseEstimator):
    """Symbolic Fourier Approximation: one word per sliding window.

    Each window of ``window_size`` samples (stride 1) is normalised by its
    standard deviation (and, with ``norm_mean``, its mean), and its lowest
    Fourier coefficients give ``word_length`` real values, laid out as in
    Schäfer's code: ``Re X_0, Im X_0, Re X_1, Im X_1, …`` (``Im X_0`` is always
    0, a constant symbol that still counts towards the length), starting at
    ``X_1`` with ``norm_mean`` (the first coefficient is dropped).
    ``fit`` learns, for each value position separately, the equi-depth
    breakpoints over the disjoint windows of the training series (multiple
    coefficient binning, MCB, as in Schäfer's implementation); each value is
    then replaced by its bin, a symbol from an alphabet of ``alphabet_size``
    letters. The Fourier coefficients of all windows are
    computed at once (see :func:`fourier_values`), in float64 whatever the
    input dtype.

    Parameters
    ----------
    window_size : int or float, default=10
        Window length in samples, or, as a float in (0, 1], as a fraction of the
        series length (at least 2 samples).
    word_length : int, default=8
        Symbols per word (Fourier values kept, l in the paper).
    alphabet_size : int, default=4
        Letters of the alphabet (c in the paper).
    norm_mean : bool, default=True
        Remove each window's mean (drop the DC coefficient).

    Attributes
    ----------
    window_size_ : int
        Window length in samples.
    breakpoints_ : ndarray of shape (word_length, alphabet_size - 1)
        MCB breakpoints of each value position, in units of the window std.
    n_features_in_ : int
        Samples per series seen in ``fit`` (n_timepoints, also for 3-D input).

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.classification import SFA
    >>> X = np.sin(np.linspace(0, 6, 40))[None] * [[1.0], [2.0]]
    >>> SFA(window_size=8, word_length=4).fit_transform(X).shape
    (2, 33)
    """

    _parameter_constraints: ClassVar[dict] = WORD_CONSTRAINTS

    def __init__(self, window_size=10, word_length=8, alphabet_size=4, norm_mean=True):
        self.window_size = window_size
        self.word_length = word_length
        self.alphabet_size = alphabet_size
        self.norm_mean = norm_mean

    def fit(self, X, y=None) -> Self:
        """Learn the MCB breakpoints from the disjoint training windows.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)
            Training series.
        y : None
            Ignored.

        Returns
        -------
        self : SFA
        """
        self._validate_params()
        X = check_series(self, X, reset=True)
        self.window_size_ = resolve_window(self.window_size, X.shape[1])
        check_word(self.word_length, self.alphabet_size, self.window_size_,
                   self.norm_mean)  # fmt: skip
        self.breakpoints_ = coefficient_breakpoints(
            self._coefficients(X), self.word_length, self.norm_mean,
            self.alphabet_size,
        )  # fmt: skip
        return self

    def _coefficients(self, X):
        return window_coefficients(X, self.window_size_,
                                   n_coefficients(self.word_length, self.norm_mean))

    def symbols(self, X) -> np.ndarray:
        """Symbols of every window, shape (n_series, n_windows, word_length).

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        symbols : ndarray of int64
            Symbol ``i`` of a window is the bin (0 … alphabet_size − 1) of its
            ``i``-th Fourier value.
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        values = fourier_values(X, self.window_size_, self.word_length, self.norm_mean)
        return symbolize(values, self.breakpoints_)

    def transform(self, X) -> np.ndarray:
        """Word of every sliding window, as an integer code.

        Parameters
        ----------
        X : array-like of shape (n_series, n_timepoints) or (n_series, 1, n_t)

        Returns
        -------
        words : ndarray of shape ``(n_series, n_timepoints - window_size_ + 1)``
            int64 codes: the symbols read as a base-``alphabet_size`` number, first
            symbol most significant (e.g. with 4 letters "bad" = 1·16 + 0·4 + 3).
            :func:`word_strings` turns them into letters.
        """
        check_is_fitted(self)
        X = check_series(self, X, reset=False)
        codes = coefficient_codes(self._coefficients(X), self.breakpoints_,
                                  self.alphabet_size, [self.word_length],
                                  self.norm_mean)  # fmt: skip
        return codes[self.word_length]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.transformer_tags.preserves_dtype = []  # outputs integer words
        return tags

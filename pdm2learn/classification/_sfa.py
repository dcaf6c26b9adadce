"""Symbolic Fourier Approximation (SFA) of sliding windows (Schäfer 2015)."""

import numbers
from typing import ClassVar, Self

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._validation import check_magnitude, squeeze_channel
from pdm2learn.utils import Interval, RealNotInt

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
    n_series, n = x.shape
    n_windows = n - window + 1
    ks = np.arange(n_coefs)
    # Phases from the exact integer (j·k mod w), so large j lose no precision.
    turns = (np.arange(n)[:, None] * ks[None, :]) % window
    phase = np.exp(-2j * np.pi * turns / window)  # (n, K)
    cum = np.zeros((n_series, n + 1, ks.size), dtype=np.complex128)
    np.cumsum(x[:, :, None] * phase[None], axis=1, out=cum[:, 1:])
    coefs = cum[:, window:] - cum[:, :n_windows]
    del cum
    coefs *= np.conj(phase[:n_windows])[None]
    # Rolling standard deviation from cumulative sums of x and x².
    c1 = np.zeros((n_series, n + 1))
    c2 = np.zeros((n_series, n + 1))
    np.cumsum(x, axis=1, out=c1[:, 1:])
    np.cumsum(x * x, axis=1, out=c2[:, 1:])
    mean = (c1[:, window:] - c1[:, :n_windows]) / window
    var = (c2[:, window:] - c2[:, :n_windows]) / window - mean**2
    std = np.sqrt(np.maximum(var, 0.0))
    scale = np.abs(x).max(axis=1, keepdims=True)
    std[std <= _FLAT * scale] = 1.0
    return coefs, std, offset, window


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


def learn_breakpoints(values, window, alphabet_size):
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
    values : ndarray of shape (n_series, n_windows, n_values)
        Fourier values of every window (stride 1), from :func:`fourier_values`.
    window : int
        Window length in samples (the stride of the disjoint windows).
    alphabet_size : int

    Returns
    -------
    breakpoints : ndarray of shape (n_values, alphabet_size - 1)
        In the units of ``values`` (the rounding is undone).
    """
    root = np.sqrt(window)
    flat = values[:, ::window].reshape(-1, values.shape[-1])
    ordered = np.sort(np.round(flat / root * 100.0) / 100.0, axis=0)
    n, n_positions = ordered.shape
    breakpoints = np.full((n_positions, alphabet_size - 1), np.inf)
    # All positions at once: a position whose rank runs past the end stops.
    previous = np.full(n_positions, -np.inf)
    active = np.ones(n_positions, dtype=bool)
    positions = np.arange(n_positions)
    for a in range(1, alphabet_size):
        after = np.count_nonzero(ordered <= previous, axis=0)  # searchsorted, right
        rank = np.maximum(int(np.ceil(a * n / alphabet_size)), after)
        active &= rank < n
        if not active.any():
            break
        previous = np.where(active, ordered[np.minimum(rank, n - 1), positions],
                            previous)  # fmt: skip
        breakpoints[active, a - 1] = previous[active]
    return breakpoints * root


def symbolize(values, breakpoints, dtype=np.int64):
    """Symbols 0 … c−1 of Fourier values, shape ``values.shape``.

    Symbol = ``#{breakpoints ≤ value}`` of the value's position, counted for
    all positions at once against each breakpoint column.
    """
    symbols = np.zeros(values.shape, dtype=dtype)
    for edges in breakpoints.T:  # breakpoint a of every position
        symbols += values >= edges
    return symbols


def value_codes(values, breakpoints, alphabet_size, lengths):
    """``word_codes(symbolize(values, breakpoints), alphabet_size, lengths)``.

    Only the positions of the longest word are symbolised, into the narrowest
    integer that holds a symbol (less memory traffic).
    """
    longest = max(lengths)
    symbols = symbolize(values[..., :longest], breakpoints[:longest],
                        dtype=np.min_scalar_type(alphabet_size))  # fmt: skip
    return word_codes(symbols, alphabet_size, lengths)


def word_codes(symbols, alphabet_size, lengths):
    """Integer codes of the words made of the first ``l`` symbols, each l.

    A word is its symbols read as a base-``alphabet_size`` number, first symbol
    most significant, so a shorter word is a prefix: ``code_l = code_L // c^(L−l)``.

    Returns
    -------
    codes : dict
        ``{l: ndarray of int64}`` for each ``l`` in ``lengths``.
    """
    longest = max(lengths)
    powers = alphabet_size ** np.arange(longest - 1, -1, -1, dtype=np.int64)
    code = symbols[..., :longest] @ powers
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
    coefficient binning, MCB, as in Schäfer's implementation, see
    :func:`learn_breakpoints`); each value is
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
        values = fourier_values(X, self.window_size_, self.word_length, self.norm_mean)
        self.breakpoints_ = learn_breakpoints(
            values, self.window_size_, self.alphabet_size
        )
        return self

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
        symbols = self.symbols(X)
        return word_codes(symbols, self.alphabet_size, [self.word_length])[
            self.word_length
        ]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.transformer_tags.preserves_dtype = []  # outputs integer words
        return tags

"""Zero-phase band-pass filtering of waveforms."""

from numbers import Integral, Real
from typing import ClassVar, Self

import numpy as np
from scipy import signal
from sklearn.base import BaseEstimator, OneToOneFeatureMixin, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._compat import sosfilt_rows
from pdm2learn._validation import SAMPLE_RATE, validate_for_transform
from pdm2learn.utils import Interval, Quantity, squeeze_channel

__all__ = ["BandPassFilter"]


class BandPassFilter(OneToOneFeatureMixin, TransformerMixin, BaseEstimator):
    """Zero-phase Butterworth band-pass filter applied to every waveform.

    The filter is designed as second-order sections (numerically stable at the
    high orders and narrow bands used here) and run forward and backward
    (``scipy.signal.sosfiltfilt``), so it delays nothing: times of flight measured
    after it are those of the raw waveform. The effective order is twice
    ``order``.

    Parameters
    ----------
    fs : float, default=10e6
        Sampling rate of the waveforms in Hz.
    low : float, default=300e3
        Lower −3 dB corner in Hz (removes the reverberation tail and the slowly
        resolved 80 kHz band, which carries little timing information).
    high : float, default=1.2e6
        Upper −3 dB corner in Hz; must be below ``fs / 2``.
    order : int, default=4
        Butterworth order of the one-way design.

    Attributes
    ----------
    sos_ : ndarray of shape (n_sections, 6)
        The designed second-order sections.
    zi_ : ndarray of shape (n_sections, 2)
        Steady-state initial conditions of the sections for a unit step.
    n_features_in_ : int
        Samples per waveform seen in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.preprocessing import BandPassFilter
    >>> X = np.random.default_rng(0).normal(size=(3, 1000))
    >>> BandPassFilter(fs=10e6).fit_transform(X).shape
    (3, 1000)
    """

    # Corners in MHz or kHz by mistake lie below the range.
    _parameter_constraints: ClassVar[dict] = {
        "fs": [SAMPLE_RATE],
        "low": [Quantity(Real, 1, None, closed="left", unit="Hz", typical=300e3)],
        "high": [Quantity(Real, 1, None, closed="left", unit="Hz", typical=1.2e6)],
        "order": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(self, fs=10e6, low=300e3, high=1.2e6, order=4):
        self.fs = fs
        self.low = low
        self.high = high
        self.order = order

    def fit(self, X, y=None) -> Self:
        """Design the filter for the sample rate ``fs``.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Waveforms (only their shape is used).
        y : None
            Ignored.

        Returns
        -------
        self : BandPassFilter
        """
        self._validate_params()
        validate_data(self, squeeze_channel(X), dtype=[np.float64, np.float32])
        fs = float(self.fs)
        if not 0 < self.low < self.high < fs / 2:
            raise ValueError(
                f"Need 0 < low < high < fs/2, got low={self.low!r} Hz, "
                f"high={self.high!r} Hz, fs/2={fs / 2:g} Hz."
            )
        self.sos_ = signal.butter(
            int(self.order),
            [self.low, self.high],
            btype="bandpass",
            fs=fs,
            output="sos",
        )
        # Steady-state initial conditions, solved once here rather than per call.
        self.zi_ = signal.sosfilt_zi(self.sos_)
        return self

    def transform(self, X) -> np.ndarray:
        """Filter each waveform.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)

        Returns
        -------
        X_filtered : ndarray of the same shape and floating dtype as ``X``
        """
        check_is_fitted(self, ("sos_", "zi_"))  # named: no attribute scan
        X = X if hasattr(X, "ndim") else np.asarray(X)
        three_d = X.ndim == 3
        X = validate_for_transform(
            self, squeeze_channel(X), dtype=[np.float64, np.float32]
        )
        out = _filtfilt(self.sos_, self.zi_, X).astype(X.dtype, copy=False)
        return out[:, None, :] if three_d else out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.transformer_tags.preserves_dtype = ["float64", "float32"]
        return tags


def _filtfilt(sos, zi, x):
    """Forward-backward filtering with odd-reflected edges (as ``sosfiltfilt``).

    Equivalent to ``scipy.signal.sosfiltfilt`` with its default padding, but
    reuses the initial conditions solved in ``fit``, which is most of
    ``sosfiltfilt``'s cost on a single waveform.
    """
    # scipy's sosfilt needs writeable sections: a fitted filter loaded read-only
    # (joblib.load(..., mmap_mode="r")) would fail with "buffer source array is
    # read-only". The copy is a few dozen numbers.
    sos = np.array(sos, dtype=np.float64)
    n, length = x.shape
    # The default edge padding is longer than tiny inputs allow.
    pad = min(3 * (2 * len(sos) + 1), length - 1)
    # The padded signal is built in place, in the float64 that sosfilt would
    # cast it to; the edges are computed in x's own dtype, as sosfiltfilt does.
    y = np.empty((n, length + 2 * pad), dtype=np.float64)
    y[:, pad : pad + length] = x
    if pad > 0:
        np.subtract(2 * x[:, :1], x[:, pad:0:-1], out=y[:, :pad])
        np.subtract(2 * x[:, -1:], x[:, -2 : -pad - 2 : -1], out=y[:, pad + length :])
    sosfilt_rows(sos, y, zi[None, :, :] * y[:, :1, None])
    y = np.ascontiguousarray(y[:, ::-1])  # the backward pass runs on a copy
    sosfilt_rows(sos, y, zi[None, :, :] * y[:, :1, None])
    return y[:, ::-1][:, pad : pad + length]

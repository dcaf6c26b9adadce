"""Cutting each waveform to a time window (the segment a classifier reads)."""

from numbers import Real
from typing import ClassVar, Self

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._validation import SAMPLE_RATE, validate_for_transform
from pdm2learn.utils import Quantity, squeeze_channel

__all__ = ["TimeWindow"]


class TimeWindow(TransformerMixin, BaseEstimator):
    """Keep the samples of each waveform between ``start`` and ``stop``.

    The paper's material classifier reads the part of each record that holds
    the first OA and US arrivals (about 50–180 µs after the trigger at 10 mm);
    the rest is noise that only slows it down and dilutes its words.

    Parameters
    ----------
    fs : float, default=10e6
        Sampling rate of the waveforms in Hz.
    start, stop : float, default=50e-6, 180e-6
        Window in s from the trigger (the first sample); ``stop`` is excluded.

    Attributes
    ----------
    slice_ : slice
        The samples kept.
    n_features_in_ : int
        Samples per waveform seen in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.preprocessing import TimeWindow
    >>> TimeWindow(fs=1e6, start=2e-6, stop=5e-6).fit_transform(np.ones((2, 10))).shape
    (2, 3)
    """

    # Times in µs by mistake lie beyond the range.
    _parameter_constraints: ClassVar[dict] = {
        "fs": [SAMPLE_RATE],
        "start": [Quantity(Real, 0, 1e-2, closed="both", unit="s", typical=50e-6)],
        "stop": [Quantity(Real, 0, 1e-2, closed="both", unit="s", typical=180e-6)],
    }

    def __init__(self, fs=10e6, start=50e-6, stop=180e-6):
        self.fs = fs
        self.start = start
        self.stop = stop

    def fit(self, X, y=None) -> Self:
        """Check the window against the waveforms' length.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints)
        y : None
            Ignored.

        Returns
        -------
        self : TimeWindow
        """
        self._validate_params()
        fs = float(self.fs)
        X = squeeze_channel(X)
        X = validate_data(self, X, dtype=[np.float64, np.float32])
        start, stop = (round(float(t) * fs) for t in (self.start, self.stop))
        duration = X.shape[1] / fs
        if not 0 <= start < stop <= X.shape[1]:
            raise ValueError(
                f"The window start={self.start!r} s, stop={self.stop!r} s must lie "
                f"inside the {duration:g} s records (0 <= start < stop); choose "
                "it from the record's arrival times."
            )
        self.slice_ = slice(start, stop)
        return self

    def transform(self, X) -> np.ndarray:
        """The samples of the window.

        Returns
        -------
        X_window : ndarray of shape (n_waveforms, n_window)
        """
        check_is_fitted(self, "slice_")
        X = validate_for_transform(self, squeeze_channel(X))
        return X[:, self.slice_]

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """Output names: ``t<k>`` for the k-th sample of the window."""
        check_is_fitted(self, "slice_")
        n = self.slice_.stop - self.slice_.start
        return np.asarray([f"t{k}" for k in range(n)], dtype=object)

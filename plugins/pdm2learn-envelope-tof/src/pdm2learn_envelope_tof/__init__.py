"""Times of flight from the peak of the pulse envelope: a pdm2learn ToF plugin."""

from numbers import Real
from typing import ClassVar

import numpy as np
from scipy.signal import hilbert

from pdm2learn.tof import BaseToFEstimator, find_search_windows, us_search_window
from pdm2learn.utils import Interval, Quantity, Span

__all__ = ["EnvelopeToF"]
__version__ = "0.1.0"

_WINDOW = Span(0, 1e-2, unit="s", typical=(50e-6, 90e-6))


class EnvelopeToF(BaseToFEstimator):
    """One-way times of flight at the peak of each pulse's envelope.

    In each modality's search window the envelope (magnitude of the analytic
    signal) is computed and its highest sample, refined by a parabola through
    it and its neighbours, is the pulse's arrival. The US echo travels the OA
    path twice, so once the OA pulse is found the US search is narrowed to
    ``window_margin`` around twice its time (this keeps the second OA echo out
    of it at short range). A window whose peak is under ``min_peak_ratio`` ×
    the window's median envelope holds no pulse: ``NaN``. Inputs, outputs and
    parameter checks are those of :class:`pdm2learn.tof.BaseToFEstimator`.

    Parameters
    ----------
    fs : float, default=10e6
        Sampling rate of the waveforms in Hz.
    oa_window, us_window : tuple (start, stop) of float or None, default=None
        Search windows in s from the trigger. ``None`` finds them in ``fit``
        from the training distances ``y``
        (:func:`pdm2learn.tof.find_search_windows`).
    window_margin : float, default=5e-6
        Extra time in s on both sides of found windows, and the half-width of
        the US search around twice the OA time.
    min_peak_ratio : float, default=4.0
        Envelope peak over the window's median envelope below which a modality
        is reported absent.

    Attributes
    ----------
    windows_ : dict
        ``{"oa": (start, stop), "us": (start, stop)}`` in s (``None`` for a
        modality the training data lack).
    n_features_in_ : int
        Samples per waveform.

    Notes
    -----
    ``estimate`` reports ``quality_oa`` and ``quality_us`` as ``(peak -
    median) / (peak + median)`` of the envelope in the search, in [-1, 1]: 0
    for a flat envelope, near 1 for a pulse far above the noise.

    Examples
    --------
    >>> from pdm2learn.datasets import make_ranging
    >>> from pdm2learn.preprocessing import BandPassFilter
    >>> data = make_ranging(random_state=0)
    >>> X = BandPassFilter(fs=data.fs).fit_transform(data.waveforms)
    >>> tof = EnvelopeToF(fs=data.fs).fit(X, data.distance).transform(X[:1])
    >>> tof.shape
    (1, 2)
    """

    _parameter_constraints: ClassVar[dict] = {
        **BaseToFEstimator._parameter_constraints,
        "oa_window": [_WINDOW, None],
        "us_window": [_WINDOW, None],
        "window_margin": [
            Quantity(Real, 0, 1e-4, closed="both", unit="s", typical=5e-6)
        ],
        "min_peak_ratio": [Interval(Real, 1, None, closed="left")],
    }

    def __init__(self, fs=10e6, oa_window=None, us_window=None, window_margin=5e-6,
                 min_peak_ratio=4.0):  # fmt: skip
        self.fs = fs
        self.oa_window = oa_window
        self.us_window = us_window
        self.window_margin = window_margin
        self.min_peak_ratio = min_peak_ratio

    def _fit(self, X, y):
        windows = {"oa": self.oa_window, "us": self.us_window}
        if any(w is None for w in windows.values()):
            windows = find_search_windows(
                X, y, float(self.fs), window_margin=self.window_margin,
                windows=windows,
            ).windows  # fmt: skip
        self.windows_ = {m: None if w is None else (float(w[0]), float(w[1]))
                         for m, w in windows.items()}  # fmt: skip
        return self

    def _estimate(self, X):
        oa, quality_oa = self._arrival(X, "oa", None)
        search = us_search_window(oa, self.window_margin)
        us, quality_us = self._arrival(X, "us", search)
        return {"tof_oa": oa, "tof_us": us / 2,
                "quality_oa": quality_oa, "quality_us": quality_us}  # fmt: skip

    def _arrival(self, X, modality, search):
        """Envelope-peak time in s of each waveform's pulse in a window, and quality."""
        window = self.windows_[modality]
        missing = np.full(X.shape[0], np.nan)
        if window is None:
            return missing, missing
        fs = float(self.fs)
        start = max(0, int(np.floor(window[0] * fs)))
        stop = min(X.shape[1], int(np.ceil(window[1] * fs)) + 1)
        if stop - start < 3:
            return missing, missing
        envelope = np.abs(hilbert(X[:, start:stop], axis=1))
        floor = np.median(envelope, axis=1)
        if search is not None:
            times = (start + np.arange(stop - start)) / fs
            low, high = search
            inside = (times[None] >= low[:, None]) & (times[None] <= high[:, None])
            envelope = np.where(inside, envelope, 0.0)
        rows = np.arange(X.shape[0])
        k = np.clip(envelope.argmax(axis=1), 1, envelope.shape[1] - 2)
        left, peak, right = (envelope[rows, k + d] for d in (-1, 0, 1))
        curvature = left - 2 * peak + right
        shift = np.divide(left - right, 2 * curvature, out=np.zeros_like(peak),
                          where=curvature < 0)  # fmt: skip
        arrival = (start + k + np.clip(shift, -0.5, 0.5)) / fs
        arrival[~(peak >= self.min_peak_ratio * floor)] = np.nan
        with np.errstate(divide="ignore", invalid="ignore"):
            quality = np.nan_to_num((peak - floor) / (peak + floor))  # 0 / 0: 0
        return arrival, quality

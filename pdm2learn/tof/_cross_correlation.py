"""Time of flight of the OA and US pulses by cross-correlation (paper §III-A)."""

from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy import fft
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.parallel import Parallel, delayed
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._validation import check_fs, squeeze_channel, validate_for_transform
from pdm2learn.tof._discovery import ROUND_TRIPS, find_arrival_line, learn_template
from pdm2learn.tof._peak import SUBSAMPLE_METHODS, refine_peak

__all__ = ["CrossCorrelationToF"]

_CHUNK = 256  # waveforms per FFT batch: its complex buffers (~2 MB) stay in cache


class CrossCorrelationToF(TransformerMixin, BaseEstimator):
    """One-way times of flight of the OA and US pulses by cross-correlation.

    Each modality's pulse is located by correlating the waveform, inside that
    modality's search window, with a reference pulse (paper eq. 1). The cycle
    of the oscillatory correlation is chosen by the peak of its envelope, which
    guards against hopping to a neighbouring carrier cycle when the pulse is
    distorted away from focus; the carrier peak of that cycle is then refined to
    a fraction of a sample (the paper's integer argmax, eq. 2, is biased by up to
    half a sample). When the OA pulse is found, the US search is narrowed to
    ``window_margin`` around twice the OA time, because the US echo travels the
    same path twice; this keeps the second OA echo (at three times the OA time)
    out of the US search at short range.

    ``fit`` finds what the paper chose by hand: the search windows, from the
    arrival-time geometry of labelled training waveforms (see
    ``pdm2learn.tof._discovery``), and the reference pulses, as the aligned
    average of the strongest training pulses. Either can be given instead.

    Parameters
    ----------
    fs : float, default=10e6
        Sampling rate of the waveforms in Hz.
    oa_window, us_window : tuple (start, stop) of float or None, default=None
        Search window of each modality in s from the trigger (the time the pulse
        may occupy, not the one-way ToF). ``None`` finds it in ``fit``, which
        then needs the target distances ``y``.
    oa_template, us_template : array-like of shape (n_template,) or None, default=None
        Reference pulse of each modality sampled at ``fs``. Its envelope peak is
        taken as the pulse's arrival. ``None`` learns it in ``fit``.
    template_duration : float, default=8e-6
        Length in s of learned reference pulses.
    window_margin : float, default=5e-6
        Extra time in s added on both sides of discovered windows, and the
        half-width of the US search around twice the OA time.
    subsample : {"cosine", "parabolic", "none"}, default="cosine"
        Sub-sample refinement of the correlation peak; ``"none"`` is the paper's
        integer argmax.
    min_snr : float, default=15.0
        Matched-filter signal-to-noise ratio in dB below which a modality is
        reported as absent (``NaN``).
    n_jobs : int or None, default=None
        Threads used in ``transform``; ``None`` means 1 unless in a
        ``joblib.parallel_config`` context, ``-1`` means all processors.

    Attributes
    ----------
    windows_ : dict
        ``{"oa": (start, stop), "us": (start, stop)}`` in s, or ``None`` for a
        modality absent from the training data.
    templates_ : dict
        Unit-norm reference pulse of each modality (``None`` if absent).
    reference_points_ : dict
        Envelope-peak position of each reference pulse in samples: the point of
        the pulse that its time of flight refers to.
    sound_speed_ : float or None
        Sound speed in m/s implied by the arrival-time line of the training data
        (``None`` when the windows were given).
    internal_path_ : float or None
        Acoustic path inside the sensor in mm implied by the same line.
    noise_gains_ : dict
        Per modality, the ratio of the correlation's noise level to the
        waveform's, measured on the training records: 1 for white noise, more for
        band-limited noise, which resembles an in-band reference pulse. It turns
        the noise left in a search window into the noise floor of the
        correlation, so the SNR is right however narrow the window.
    n_features_in_ : int
        Samples per waveform.

    Examples
    --------
    >>> from pdm2learn.datasets import make_ranging
    >>> from pdm2learn.preprocessing import BandPassFilter
    >>> from pdm2learn.tof import CrossCorrelationToF
    >>> data = make_ranging(random_state=0)
    >>> X = BandPassFilter(fs=data.fs).fit_transform(data.waveforms)
    >>> tof = CrossCorrelationToF(fs=data.fs).fit(X, data.distance)
    >>> (tof.transform(X[:2]) * 1e6).round(1)  # µs, at 6.5 mm
    array([[67.9, 67.6],
           [67.9, 67.6]])
    """

    def __init__(
        self,
        fs=10e6,
        oa_window=None,
        us_window=None,
        oa_template=None,
        us_template=None,
        template_duration=8e-6,
        window_margin=5e-6,
        subsample="cosine",
        min_snr=15.0,
        n_jobs=None,
    ):
        self.fs = fs
        self.oa_window = oa_window
        self.us_window = us_window
        self.oa_template = oa_template
        self.us_template = us_template
        self.template_duration = template_duration
        self.window_margin = window_margin
        self.subsample = subsample
        self.min_snr = min_snr
        self.n_jobs = n_jobs

    def fit(self, X, y=None):
        """Find the search windows and reference pulses.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed training waveforms.
        y : array-like of shape (n_waveforms,), default=None
            Target distance in mm of each waveform. Needed (with at least two
            distinct distances) only when a window is to be found.

        Returns
        -------
        self : CrossCorrelationToF
        """
        X = squeeze_channel(X)
        if y is None:
            X = validate_data(self, X, dtype=[np.float64, np.float32])
        else:
            X, y = validate_data(
                self, X, y, dtype=[np.float64, np.float32], y_numeric=True
            )
        waveforms = X.astype(np.float64, copy=False)
        fs = check_fs(self.fs)
        if self.subsample not in SUBSAMPLE_METHODS:
            raise ValueError(
                f"subsample must be one of {SUBSAMPLE_METHODS}, got {self.subsample!r}."
            )
        length = max(1, round(self.template_duration * fs))
        windows = {"oa": self.oa_window, "us": self.us_window}
        self.sound_speed_ = self.internal_path_ = None
        if any(w is None for w in windows.values()):
            windows = self._discover_windows(waveforms, y, fs, length, windows)
        self.windows_, self.templates_ = {}, {}
        for modality, window in windows.items():
            given = getattr(self, f"{modality}_template")
            template = None
            if window is not None:
                start, stop = self._window_samples(modality, window, fs)
                if given is not None:
                    template = self._check_template(modality, given, stop - start)
                else:
                    template = learn_template(
                        waveforms, start, stop, min(length, stop - start)
                    )
            self.windows_[modality] = window if template is not None else None
            self.templates_[modality] = template
        self.reference_points_ = {
            m: None if t is None else _reference_point(t)
            for m, t in self.templates_.items()
        }
        self.noise_gains_ = {
            m: None if t is None else _noise_gain(waveforms, t)
            for m, t in self.templates_.items()
        }
        # What transform needs of each template, computed once.
        self._kernels = {}
        for modality, template in self.templates_.items():
            window = self.windows_[modality]
            if template is not None:
                window = self._window_samples(modality, window, fs)
            self._kernels[modality] = (
                None
                if template is None
                else _Kernel.build(template, *window, self.noise_gains_[modality])
            )
        return self

    def _discover_windows(self, waveforms, y, fs, length, windows):
        if y is None or np.unique(y).size < 2:
            raise ValueError(
                "CrossCorrelationToF finds its search windows from the arrival-time "
                "geometry of training waveforms at known distances: call "
                "fit(X, y) with y = target distance in mm at two or more distinct "
                "distances, or pass oa_window and us_window."
            )
        half = 0.5 * length / fs
        # Envelope peaks locate pulses to well under a microsecond; the beam's
        # delay bias moves OA and US apart by less than that.
        tolerance = max(2.0 / fs, 1e-6)
        u, s, support = find_arrival_line(
            waveforms, np.asarray(y, float), fs, tolerance
        )
        self.sound_speed_ = 1e-3 / s
        self.internal_path_ = u / s
        duration = waveforms.shape[1] / fs
        found = dict(windows)
        for modality, k in ROUND_TRIPS.items():
            if found[modality] is not None:
                continue
            if support[modality] < max(2, 0.2 * min(len(y), 400)):
                continue  # no such pulse in (most of) the training data
            first = k * (u + s * np.min(y)) - half - self.window_margin
            last = k * (u + s * np.max(y)) + half + self.window_margin
            found[modality] = (max(first, 0.0), min(last, duration))
        return found

    def _window_samples(self, modality, window, fs):
        try:
            start, stop = (float(t) for t in window)
        except (TypeError, ValueError):
            raise ValueError(
                f"{modality}_window must be a (start, stop) pair of times in s, "
                f"got {window!r}."
            ) from None
        duration = self.n_features_in_ / fs
        if not 0 <= start < stop <= duration + 0.5 / fs:
            raise ValueError(
                f"{modality}_window=({start:g}, {stop:g}) s lies outside the record "
                f"of {self.n_features_in_} samples (0 to {duration:g} s at fs={fs:g} "
                "Hz); choose 0 <= start < stop <= record length."
            )
        return round(start * fs), min(round(stop * fs), self.n_features_in_)

    def _check_template(self, modality, template, window_length):
        template = np.asarray(template, dtype=float)
        if template.ndim != 1 or template.size < 1 or not np.all(np.isfinite(template)):
            raise ValueError(
                f"{modality}_template must be a 1-D array of finite samples, got shape "
                f"{template.shape}."
            )
        if template.size > window_length:
            raise ValueError(
                f"{modality}_template has {template.size} samples but the search "
                f"window only {window_length}; widen {modality}_window."
            )
        norm = np.linalg.norm(template)
        if norm == 0:
            raise ValueError(f"{modality}_template is all zeros.")
        return template / norm

    def estimate(self, X):
        """Times of flight with their quality and signal-to-noise ratio.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed waveforms.

        Returns
        -------
        result : pandas.DataFrame
            Columns ``tof_oa`` and ``tof_us`` (one-way, s; ``NaN`` = no echo),
            ``quality_oa`` and ``quality_us`` (normalised correlation of the pulse
            with the reference, in [-1, 1]) and ``snr_oa`` and ``snr_us``
            (matched-filter signal-to-noise ratio in dB).
        """
        return pd.DataFrame(self._estimate(X))

    def _estimate(self, X):
        # Named attributes spare check_is_fitted its scan of every attribute.
        check_is_fitted(self, "_kernels")
        waveforms = validate_for_transform(
            self, squeeze_channel(X), dtype=[np.float64, np.float32]
        )
        if waveforms.shape[0] <= _CHUNK:  # one batch: skip the thread pool
            return self._estimate_chunk(waveforms)
        chunks = range(0, waveforms.shape[0], _CHUNK)
        parts = Parallel(n_jobs=self.n_jobs, prefer="threads")(
            delayed(self._estimate_chunk)(waveforms[i : i + _CHUNK]) for i in chunks
        )
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}

    def transform(self, X):
        """One-way times of flight.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed waveforms.

        Returns
        -------
        tof : ndarray of shape (n_waveforms, 2)
            Columns ``tof_oa`` and ``tof_us`` in s; the US round trip is halved.
            ``NaN`` where the modality has no echo.
        """
        result = self._estimate(X)
        return np.column_stack([result["tof_oa"], result["tof_us"]])

    def get_feature_names_out(self, input_features=None):
        """Output column names: ``tof_oa``, ``tof_us``."""
        check_is_fitted(self)
        return np.asarray(["tof_oa", "tof_us"], dtype=object)

    def _estimate_chunk(self, waveforms):
        fs = float(self.fs)
        out = {}
        oa_arrival = None
        for modality, k in ROUND_TRIPS.items():
            kernel = self._kernels[modality]
            if kernel is None:
                for name in ("tof", "quality", "snr"):
                    out[f"{name}_{modality}"] = np.full(waveforms.shape[0], np.nan)
                continue
            start = kernel.start
            allowed = None
            if modality == "us" and oa_arrival is not None:
                centre = 2 * oa_arrival * fs - start  # in samples of the window
                allowed = (
                    centre - self.window_margin * fs,
                    centre + self.window_margin * fs,
                )
            lag, quality, snr = kernel.correlate(waveforms, self.subsample, allowed)
            arrival = (start + lag + self.reference_points_[modality]) / fs
            arrival[~(snr >= self.min_snr)] = np.nan  # not detected
            if modality == "oa":
                oa_arrival = arrival
            out[f"tof_{modality}"] = arrival / k
            out[f"quality_{modality}"] = quality
            out[f"snr_{modality}"] = snr
        return out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        return tags


def _reference_point(template):
    """Envelope-peak position of a reference pulse, in samples."""
    spectrum = fft.fft(template)
    n = template.size
    gain = np.zeros(n)
    gain[0] = 1.0
    gain[1 : (n + 1) // 2] = 2.0
    if n % 2 == 0:
        gain[n // 2] = 1.0
    envelope = np.abs(fft.ifft(spectrum * gain))
    k = int(np.argmax(envelope))
    if 0 < k < n - 1:
        return k + float(
            refine_peak(envelope[k - 1], envelope[k], envelope[k + 1], "parabolic")
        )
    return float(k)


def _carrier_half_period(template):
    """Half a carrier period of the reference pulse, in samples (at least 1)."""
    power = np.abs(fft.rfft(template)) ** 2
    freq = np.arange(power.size) / template.size  # cycles per sample
    centroid = np.sum(freq * power) / max(np.sum(power), np.finfo(float).tiny)
    return max(1, round(0.5 / centroid)) if centroid > 0 else 1


def _noise_gain(waveforms, template, max_shots=64):
    """Noise level of the correlation relative to that of the waveform.

    Measured on the training records with what all shots share (reverberation,
    and the pulses when every shot is at one distance) removed, by robust
    (median-absolute) levels, so that pulses barely matter.
    """
    shots = waveforms[: max(max_shots, 1)]
    if len(shots) > 1:
        shots = shots - shots.mean(axis=0)
    n_fft = fft.next_fast_len(shots.shape[1] + template.size, real=True)
    spectrum = fft.rfft(shots, n_fft, axis=1) * np.conj(fft.rfft(template, n_fft))
    correlation = fft.irfft(spectrum, n_fft, axis=1)[
        :, : shots.shape[1] - template.size + 1
    ]
    level = np.median(np.abs(shots), axis=1)
    ratio = np.median(np.abs(correlation), axis=1)[level > 0] / level[level > 0]
    return float(np.median(ratio)) if ratio.size else 1.0


class _Kernel(NamedTuple):
    """A reference pulse prepared for correlation inside its search window."""

    start: int  # window, in samples
    stop: int
    template: np.ndarray
    n_fft: int
    spectrum: np.ndarray  # analytic-signal filter: conj(template spectrum) × gain
    half_period: int  # half a carrier cycle, in samples
    noise_gain: float  # correlation noise / waveform noise
    # Index offsets used on every call, made once here: a single shot's
    # correlation costs little more than the fixed cost of its numpy calls.
    lags: np.ndarray  # 0 .. n_lags - 1
    cycle: np.ndarray  # -half_period .. half_period
    taps: np.ndarray  # 0 .. template size - 1

    @classmethod
    def build(cls, template, start, stop, noise_gain):
        # Lags up to length - m never wrap once n_fft >= the window length.
        n_fft = fft.next_fast_len(stop - start, real=True)
        # Single precision for the correlation: its rounding (< 1 ps in ToF) is
        # far below the Cramér–Rao bound, and it halves the FFT's memory traffic.
        spectrum = np.conj(fft.rfft(template, n_fft)).astype(np.complex64)
        # The analytic signal doubles positive frequencies; the Nyquist bin is its
        # own negative frequency. Folded in here, not applied per call.
        spectrum[1:] *= 2.0
        if n_fft % 2 == 0:
            spectrum[-1] *= 0.5
        h = _carrier_half_period(template)
        m = template.size
        return cls(
            start,
            stop,
            template,
            n_fft,
            spectrum,
            h,
            noise_gain,
            lags=np.arange(stop - start - m + 1),
            cycle=np.arange(-h, h + 1),
            taps=np.arange(m),
        )

    def correlate(self, waveforms, subsample, allowed=None):
        """Locate the reference pulse in each waveform's window.

        Returns the lag of the best match (fractional samples from the window
        start to the template's first sample), the normalised correlation and
        the matched-filter SNR in dB.
        """
        window = waveforms[:, self.start : self.stop]
        n, length = window.shape
        n_lags = length - self.template.size + 1
        last = n_lags - 1
        # Correlation as a product of spectra; its analytic signal (positive
        # frequencies doubled) gives the carrier (real part) and envelope (modulus).
        # Both transforms get inputs already zero-padded to n_fft, written here
        # once, rather than padded by a copy inside scipy.fft.
        padded = np.zeros((n, self.n_fft), dtype=np.float32)
        padded[:, :length] = window
        segment = padded[:, :length]
        spectrum = np.zeros((n, self.n_fft), dtype=np.complex64)
        half = spectrum[:, : self.spectrum.size]
        np.multiply(fft.rfft(padded, axis=1), self.spectrum, out=half)
        analytic = fft.ifft(spectrum, axis=1, overwrite_x=True)[:, :n_lags]
        carrier = analytic.real
        envelope = np.abs(analytic)
        if allowed is not None:
            lo, hi = allowed
            envelope[(self.lags < lo[:, None]) | (self.lags > hi[:, None])] = -1.0
        rows = np.arange(n)
        column = rows[:, None]
        # The carrier maximum of the cycle under the envelope peak. Indices are
        # clamped to the lags with maximum/minimum (np.clip's wrapper costs more).
        around = envelope.argmax(axis=1)[:, None] + self.cycle
        np.minimum(np.maximum(around, 0, out=around), last, out=around)
        peak = around[rows, carrier[column, around].argmax(axis=1)]
        h = self.half_period
        neighbours = peak[:, None] + self.cycle[h - 1 : h + 2]  # -1, 0, 1
        np.minimum(np.maximum(neighbours, 0, out=neighbours), last, out=neighbours)
        left, centre, right = carrier[column, neighbours].T.astype(np.float64)
        offset = refine_peak(left, centre, right, subsample)
        offset[(peak == 0) | (peak == last)] = 0.0  # no neighbour on one side
        # Pulse energy at the chosen lag, for the normalised correlation.
        gather = segment[column, peak[:, None] + self.taps]
        local = np.sqrt(np.einsum("ij,ij->i", gather, gather, dtype=np.float64))
        # Noise left in the window once the matched pulse is projected out,
        # scaled to the correlation's noise floor by the gain measured in fit.
        # In double precision: it nearly cancels against the pulse energy.
        energy = np.einsum("ij,ij->i", segment, segment, dtype=np.float64)
        noise = np.sqrt(np.maximum(energy - centre**2, 0.0) / max(length - 1, 1))
        with np.errstate(divide="ignore", invalid="ignore"):
            quality = centre / local
            ratio = np.maximum(centre, 0.0) / (self.noise_gain * noise)
            snr = 20 * np.log10(ratio)
        quality[~(local > 0)] = 0.0
        # A zero ratio (no positive peak) is the most negative float and an
        # undefined one (0 / 0) is -inf, as np.nan_to_num(nan=-inf) made them.
        if not (ratio > 0).all():
            snr[ratio == 0] = np.finfo(float).min
            snr[np.isnan(ratio)] = -np.inf
        return peak + offset, quality, snr

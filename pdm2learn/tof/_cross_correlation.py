"""Time of flight of the OA and US pulses by cross-correlation (paper §III-A)."""

import warnings
from numbers import Integral, Real
from typing import ClassVar

import numpy as np
from scipy import fft
from sklearn.utils.parallel import Parallel, delayed

from pdm2learn.exceptions import OutOfRangeWarning, TrainingSlipWarning
from pdm2learn.tof._base import BaseToFEstimator, us_search_window
from pdm2learn.tof._detection import detection_threshold
from pdm2learn.tof._discovery import (
    ROUND_TRIPS,
    find_search_windows,
    learn_template,
)
from pdm2learn.tof._kernel import Kernel, reference_point
from pdm2learn.tof._peak import SUBSAMPLE_METHODS
from pdm2learn.tof._references import learn_references
from pdm2learn.tof._tracking import (
    find_slips,
    learn_carrier_offsets,
    learn_path_difference,
    reconcile,
)
from pdm2learn.utils import Interval, Quantity, Span, StrOptions

__all__ = ["CrossCorrelationToF"]

_CHUNK = 256  # waveforms per FFT batch: its complex buffers (~2 MB) stay in cache
# Per-modality columns of ``estimate``.
_COLUMNS = ("tof", "quality", "snr", "margin", "cycles")


class CrossCorrelationToF(BaseToFEstimator):
    """One-way times of flight of the OA and US pulses by cross-correlation.

    Each modality's pulse is located by correlating the waveform, inside that
    modality's search window, with a reference pulse (paper eq. 1). The
    envelope of the correlation locates the pulse to within a carrier cycle;
    the carrier peak of the right cycle is then refined to a fraction of a
    sample (the paper's integer argmax, eq. 2, is biased by up to half a
    sample). Which cycle is right is learned in ``fit``: away from focus the
    pulse changes shape and its carrier moves against its envelope, by an
    amount that depends smoothly on distance and that the labelled training
    shots reveal (``carrier_offsets_``), so the reading does not jump by a
    carrier period where the pulse is distorted. When the OA pulse is found,
    the US search is narrowed to ``window_margin`` around twice the OA time,
    because the US echo travels the same path twice; this keeps the second OA
    echo (at three times the OA time) out of the US search at short range.

    A modality is reported absent (``NaN``) when its correlation does not rise
    above the noise by the threshold that noise alone exceeds with probability
    ``false_alarm`` (a constant-false-alarm-rate rule: the noise is measured on
    each shot's window, its colour in ``fit``).

    ``fit`` finds what the paper chose by hand: the search windows, from the
    arrival-time geometry of labelled training waveforms (see
    :func:`find_search_windows`) over the ``working_range``, and the reference
    pulses, as the aligned average of the strongest training pulses
    (:func:`learn_template`). Either can be given instead. ``fit_transform``,
    which a ``Pipeline`` calls in its own ``fit``, also reports training shots
    whose reading is about a carrier cycle off their neighbours'
    (``training_slips_``) and returns them as ``NaN``, so that the stages
    after it are not fitted on them.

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
    working_range : tuple (near, far) of float or None, default=None
        Target distances in mm that discovered windows cover. ``None`` takes
        the training distances widened to ``(d_min / 2, d_max + (d_max -
        d_min))``, shortened at the far end where the OA window would reach
        the US echo of the nearest target. Shots read outside it are ``NaN``,
        with a warning.
    subsample : {"cosine", "parabolic", "none"}, default="cosine"
        Sub-sample refinement of the correlation peak; ``"none"`` is the paper's
        integer argmax.
    false_alarm : float, default=1e-4
        Probability, per shot and modality, that noise alone is reported as a
        pulse; it sets the detection threshold (``1.0`` reports every shot).
    n_references : int, default=6
        Reference pulses learned along the training range for the second,
        matched pass (each from an equal share of the training distances);
        1 keeps the single reference of the first pass. Only for learned
        templates and discovered windows.
    n_jobs : int or None, default=None
        Threads used in ``transform``; ``None`` means 1 unless in a
        ``joblib.parallel_config`` context, ``-1`` means all processors.

    Attributes
    ----------
    windows_ : dict
        ``{"oa": (start, stop), "us": (start, stop)}`` in s, or ``None`` for a
        modality absent from the training data.
    working_range_ : tuple (near, far) or None
        Distances in mm covered by the discovered windows (``None`` when both
        windows were given).
    templates_ : dict
        Unit-norm reference pulse of each modality (``None`` if absent).
    reference_points_ : dict
        Envelope-peak position of each reference pulse in samples: the point of
        the pulse that its time of flight refers to.
    carrier_offsets_ : dict
        Per modality, ``(lags, offsets)``: the carrier-peak offset from the
        envelope peak of the correlation, in samples, against the envelope
        peak's lag in the window, learned from the training distances; ``None``
        (no offset) when the windows were given or the modality is absent.
    training_slips_ : dict
        Per modality, the indices of training shots whose reading was about a
        carrier cycle off a smooth curve through the others (set by
        ``fit_transform``, empty after ``fit``).
    references_ : dict
        Per modality, the reference pulses of the second pass along the
        arrival times (``arrivals`` in samples, unit-norm ``pulses`` whose
        sample ``centre`` is the arrival), or ``None`` (single pass).
    path_difference_ : tuple or None
        The US reading minus the OA reading (one-way, s) as a smooth curve of
        their mean (polynomial coefficients, centre and scale of the mean in
        s), fitted robustly to the training readings: the two travel the same
        acoustic path, so a
        shot that departs from it by whole carrier cycles has slipped in one
        modality, and ``transform`` moves the reading of the pulse that matched
        its reference less well back by those cycles.
        ``None`` without distances or without both modalities.
    detection_threshold_ : dict
        Per modality, the envelope-to-noise ratio in dB that a pulse must
        exceed when the whole window is searched (``false_alarm``).
    sound_speed_ : float or None
        Sound speed in m/s implied by the arrival-time line of the training data
        (``None`` when the windows were given).
    internal_path_ : float or None
        Acoustic path inside the sensor in mm implied by the same line.
    noise_gains_ : dict
        Per modality, the ratio of the correlation's noise level to the
        waveform's, measured on the training records: 1 for white noise, more for
        band-limited noise, which resembles an in-band reference pulse. It turns
        the noise in a search window into the noise floor of the correlation.
    n_features_in_ : int
        Samples per waveform.

    Notes
    -----
    ``estimate`` reports, besides ``tof_oa`` and ``tof_us`` (one-way, s;
    ``NaN`` = no echo): ``quality_oa`` and ``quality_us`` (normalised
    correlation of the pulse with the reference, in [-1, 1]), ``snr_oa`` and
    ``snr_us`` (matched-filter envelope peak over the correlation's noise, in
    dB; a pulse is reported where it reaches ``detection_threshold_``),
    ``margin_oa`` and ``margin_us`` (how clearly the chosen carrier cycle wins
    over its neighbours: ``1 - c₁/c₀``, with ``c₀`` the correlation at the
    chosen peak and ``c₁`` the larger one a carrier period before or after
    it, in the matched second pass when there is one; 0 when a neighbouring
    cycle matches as well) and ``cycles_oa``, ``cycles_us`` (carrier cycles
    removed from the reading because the two modalities disagreed by them,
    see ``path_difference_``; 0 almost always).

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

    _parameter_constraints: ClassVar[dict] = {
        **BaseToFEstimator._parameter_constraints,
        "oa_window": [Span(0, 1e-2, unit="s", typical=(50e-6, 90e-6)), None],
        "us_window": [Span(0, 1e-2, unit="s", typical=(110e-6, 170e-6)), None],
        "oa_template": ["array-like", None],
        "us_template": ["array-like", None],
        "template_duration": [
            Quantity(Real, 0, 1e-4, closed="right", unit="s", typical=8e-6)
        ],
        "window_margin": [
            Quantity(Real, 0, 1e-4, closed="both", unit="s", typical=5e-6)
        ],
        "working_range": [
            Span(0, 1e3, unit="mm", typical=(3, 30), what="near, far"),
            None,
        ],
        "subsample": [StrOptions(set(SUBSAMPLE_METHODS))],
        "false_alarm": [Interval(Real, 0, 1, closed="right")],
        "n_references": [Interval(Integral, 1, None, closed="left")],
        "n_jobs": [Integral, None],
    }

    def __init__(
        self,
        fs=10e6,
        oa_window=None,
        us_window=None,
        oa_template=None,
        us_template=None,
        template_duration=8e-6,
        window_margin=5e-6,
        working_range=None,
        subsample="cosine",
        false_alarm=1e-4,
        n_references=6,
        n_jobs=None,
    ):
        self.fs = fs
        self.oa_window = oa_window
        self.us_window = us_window
        self.oa_template = oa_template
        self.us_template = us_template
        self.template_duration = template_duration
        self.window_margin = window_margin
        self.working_range = working_range
        self.subsample = subsample
        self.false_alarm = false_alarm
        self.n_references = n_references
        self.n_jobs = n_jobs

    def _fit(self, X, y):
        """Find the search windows, reference pulses and carrier offsets."""
        waveforms = X
        fs = float(self.fs)
        length = max(1, round(self.template_duration * fs))
        windows = {"oa": self.oa_window, "us": self.us_window}
        self.sound_speed_ = self.internal_path_ = self.working_range_ = None
        self._line = None
        if any(w is None for w in windows.values()):
            found = find_search_windows(
                waveforms,
                y,
                fs,
                template_duration=self.template_duration,
                window_margin=self.window_margin,
                working_range=self.working_range,
                windows=windows,
            )
            windows = found.windows
            self._line = (found.intercept, found.slope)
            self.sound_speed_ = found.sound_speed
            self.internal_path_ = found.internal_path
            self.working_range_ = found.working_range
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
            m: None if t is None else reference_point(t)
            for m, t in self.templates_.items()
        }
        self.noise_gains_ = {
            m: None if t is None else _noise_gain(waveforms, t)
            for m, t in self.templates_.items()
        }
        # What transform needs of each template, computed once.
        self._kernels, self._thresholds = {}, {}
        self.detection_threshold_ = {}
        for modality, template in self.templates_.items():
            kernel = None
            if template is not None:
                window = self._window_samples(modality, self.windows_[modality], fs)
                kernel = Kernel.build(template, *window, self.noise_gains_[modality])
            self._kernels[modality] = kernel
            self.detection_threshold_[modality] = (
                None
                if kernel is None
                else float(self._threshold(modality, kernel.n_lags))
            )
        self.carrier_offsets_ = self._learn_carrier_offsets(waveforms, y, fs)
        self.training_slips_ = {m: np.array([], dtype=int) for m in ROUND_TRIPS}
        self.path_difference_ = None
        self.references_ = dict.fromkeys(ROUND_TRIPS)
        if self._line is not None:  # learned on this fit's own readings
            distance = y
            tof = self._estimate(waveforms)
            self.path_difference_ = learn_path_difference(
                distance, tof["tof_oa"], tof["tof_us"], self._cycles()["us"]
            )
            if self.n_references > 1:
                tof = self._estimate(waveforms)  # with the path difference
                self._learn_references(waveforms, distance, tof, length, fs)
        return self

    def fit_transform(self, X, y=None) -> np.ndarray:
        """Fit, then the training shots' times of flight, slipped ones as ``NaN``.

        A training shot whose reading lies about a carrier cycle away from a
        smooth curve through the readings at the other distances has slipped a
        cycle (the labels say where its pulse is); it is reported in
        ``training_slips_`` and returned as ``NaN``, so that a rectifier fitted
        on this output leaves it out. Without distances this is
        ``fit(X).transform(X)``.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed training waveforms.
        y : array-like of shape (n_waveforms,), default=None
            Target distance in mm of each waveform.

        Returns
        -------
        tof : ndarray of shape (n_waveforms, 2)
            Columns ``tof_oa`` and ``tof_us`` in s.
        """
        result = self.fit(X, y)._checked_estimate(X)
        tof = np.column_stack([result["tof_oa"], result["tof_us"]])
        if y is None or self._line is None:
            return tof
        distance = np.asarray(y, dtype=float)
        for j, modality in enumerate(ROUND_TRIPS):
            if self._kernels[modality] is None:
                continue
            slipped = find_slips(distance, tof[:, j], self._cycles()[modality])
            self.training_slips_[modality] = np.flatnonzero(slipped)
            tof[slipped, j] = np.nan
        total = sum(s.size for s in self.training_slips_.values())
        if total:
            found = ", ".join(
                f"{m.upper()} at {np.unique(distance[s]).round(2).tolist()} mm"
                for m, s in self.training_slips_.items()
                if s.size
            )
            warnings.warn(
                f"{total} training reading(s) lie about a carrier cycle off their "
                f"neighbours' ({found}) and are left out (NaN); they are listed in "
                "training_slips_. Record more shots at those distances if many slip.",
                TrainingSlipWarning,
                stacklevel=2,
            )
        return tof

    def _threshold(self, modality, n_lags):
        """Detection threshold in dB for searches of ``n_lags`` lags (array)."""
        # Searches come in few sizes (the window, the narrowed US search):
        # each size's threshold is solved once and remembered.
        n_lags = np.asarray(n_lags, dtype=float)
        memo = self._thresholds.setdefault(modality, {})
        first = float(n_lags.flat[0])
        if first in memo and (n_lags == first).all():  # one size: the usual case
            return np.full(n_lags.shape, memo[first])
        sizes, index = np.unique(n_lags, return_inverse=True)
        missing = [n for n in sizes if n not in memo]
        if missing:
            solved = detection_threshold(
                float(self.false_alarm), missing, self._kernels[modality].bandwidth
            )
            memo.update(zip(missing, np.atleast_1d(solved).tolist(), strict=True))
        return np.array([memo[n] for n in sizes])[index].reshape(np.shape(n_lags))

    def _learn_references(self, waveforms, distance, tof, length, fs):
        """Second-pass references from the training shots that did not slip."""
        for modality, k in ROUND_TRIPS.items():
            # A given template is the user's choice of reference: kept alone.
            if self._kernels[modality] is None or (
                getattr(self, f"{modality}_template") is not None
            ):
                continue
            reading = tof[f"tof_{modality}"].copy()
            reading[find_slips(distance, reading, self._cycles()[modality])] = np.nan
            self.references_[modality] = learn_references(
                waveforms,
                reading * k * fs,
                distance,
                int(self.n_references),
                length,
                self._kernels[modality].period,
            )

    def _learn_carrier_offsets(self, waveforms, y, fs):
        offsets = dict.fromkeys(ROUND_TRIPS)
        if self._line is None:
            return offsets
        u, s = self._line
        distance = np.asarray(y, dtype=float)
        for modality, k in ROUND_TRIPS.items():
            kernel = self._kernels[modality]
            if kernel is None:
                continue
            # Lag of the template's first sample when the pulse is on the line.
            arrival = k * (u + s * distance) * fs
            expected = arrival - kernel.start - self.reference_points_[modality]
            offsets[modality] = learn_carrier_offsets(
                kernel,
                waveforms,
                distance,
                expected,
                reach=self.window_margin * fs,
                detected=lambda snr, n, m=modality: snr >= self._threshold(m, n),
            )
        return offsets

    def _window_samples(self, modality, window, fs):
        # A (start, stop) pair in s: _parameter_constraints checked its form.
        start, stop = (float(t) for t in window)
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

    def _estimate(self, X):
        waveforms = X
        if waveforms.shape[0] <= _CHUNK:  # one batch: skip the thread pool
            result = self._estimate_chunk(waveforms)
        else:
            chunks = range(0, waveforms.shape[0], _CHUNK)
            parts = Parallel(n_jobs=self.n_jobs, prefer="threads")(
                delayed(self._estimate_chunk)(waveforms[i : i + _CHUNK])
                for i in chunks
            )
            result = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        outside = result.pop("outside")
        if outside.any():
            self._warn_outside(int(outside.sum()))
        return result

    def _estimate_chunk(self, waveforms):
        fs = float(self.fs)
        out = {}
        oa_arrival = None
        outside = np.zeros(waveforms.shape[0], dtype=bool)  # pulse at an edge
        for modality, k in ROUND_TRIPS.items():
            kernel = self._kernels[modality]
            if kernel is None:
                for name in _COLUMNS[:-1]:
                    out[f"{name}_{modality}"] = np.full(waveforms.shape[0], np.nan)
                out[f"cycles_{modality}"] = np.zeros(waveforms.shape[0], dtype=int)
                continue
            reference = kernel.start + self.reference_points_[modality]
            allowed = None
            if modality == "us" and oa_arrival is not None:
                # As lags of the template's first sample.
                start, stop = us_search_window(oa_arrival, self.window_margin)
                allowed = (start * fs - reference, stop * fs - reference)
            references = self.references_[modality]
            found = kernel.correlate(
                waveforms,
                # The second pass refines the reading: the first only locates it.
                None if references is not None else self.subsample,
                allowed,
                self.carrier_offsets_[modality],
            )
            arrival = (found["lag"] + reference) / fs
            snr = found["snr"]
            if references is not None:
                # The matched pass, on every shot: a distorted pulse too weak for
                # the focus reference may clear the threshold with its own shape.
                refined, quality, margin, peak = references.refine(
                    waveforms, arrival * fs, self.subsample
                )
                better = np.isfinite(refined)
                arrival[better] = refined[better] / fs
                found["quality"], found["margin"] = quality, margin
                with np.errstate(divide="ignore", invalid="ignore"):
                    snr = np.fmax(snr, 20 * np.log10(peak / found["noise"]))
            detected = snr >= self._threshold(modality, found["n_searched"])
            arrival[~detected | found["edge"]] = np.nan
            outside |= detected & found["edge"]
            if modality == "oa":
                oa_arrival = arrival
            out[f"tof_{modality}"] = arrival / k
            out[f"quality_{modality}"] = found["quality"]
            out[f"snr_{modality}"] = snr
            out[f"margin_{modality}"] = found["margin"]
            out[f"cycles_{modality}"] = np.zeros(waveforms.shape[0], dtype=int)
        if self.path_difference_ is not None:
            self._reconcile(out)
        out["outside"] = outside
        return out

    def _cycles(self):
        """One carrier cycle of each modality's reading, in one-way s."""
        kernels = self._kernels
        return {
            m: None if kernels[m] is None else kernels[m].period / float(self.fs) / k
            for m, k in ROUND_TRIPS.items()
        }

    def _reconcile(self, out):
        """Remove the carrier-cycle slips that the two modalities reveal."""
        cycles = self._cycles()
        slips = reconcile(
            out["tof_oa"], out["tof_us"], self.path_difference_,
            cycles["oa"], cycles["us"], out["quality_oa"], out["quality_us"],
        )  # fmt: skip
        for modality, removed in zip(ROUND_TRIPS, slips, strict=True):
            out[f"tof_{modality}"] -= removed * cycles[modality]
            out[f"cycles_{modality}"] = removed

    def _warn_outside(self, outside):
        """Pulses at a window's edge were NaN'd: say the target is out of range."""
        if not outside:
            return
        where = (
            f"the working range {self.working_range_[0]:g}–"
            f"{self.working_range_[1]:g} mm"
            if self.working_range_ is not None
            else "the search windows"
        )
        warnings.warn(
            f"{outside} pulse(s) lie at the edge of {where} and are reported as "
            "NaN: the target is out of range. Fit with working_range (or windows) "
            "covering the distances you need.",
            OutOfRangeWarning,
            stacklevel=5,
        )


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

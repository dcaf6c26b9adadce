"""Finding the OA and US search windows and reference pulses from training data.

The paper picks the reference pattern and the search windows by hand. Here they
are found from labelled training waveforms using the sensor's geometry: every
pulse arrives at ``k·t₁(d)`` with ``t₁(d) = (d + L)/c`` — ``k = 1`` for the
first OA wave, 2 for the US echo, 3 and 4 for their reflections off the sensor
face (docs/physics.md). A pulse's arrival time is therefore a straight
line in the target distance, and dividing by ``k`` puts every genuine pulse on
one shared line ``t/k = u + s·d`` (``s = 1/c``, ``u = L/c``). A Hough vote over
plausible sound speeds finds that line; the fixed internal reverberation,
which is the same in every shot, is removed first by subtracting the mean
training waveform, and could not collect votes anyway. The slope range keeps
the multiples apart: a US echo read as OA would need a sound speed of ~170 m/s.
"""

from typing import NamedTuple

import numpy as np
from scipy import signal

__all__ = [
    "ROUND_TRIPS",
    "SearchWindows",
    "find_arrival_line",
    "find_search_windows",
    "learn_template",
    "noise_level",
]

ROUND_TRIPS = {"oa": 1, "us": 2}  # multiples k of t₁ of each modality's pulse
_SOUND_SPEEDS = np.linspace(300.0, 400.0, 501)  # m/s, −50 °C … +125 °C in air
_MAX_PEAKS = 8  # envelope peaks kept per training waveform
_DETECTION = 8.0  # envelope peak over noise to count as a pulse
_MAX_SHOTS = 400  # training shots used for the vote (plenty for a line fit)
_TEMPLATE_SHOTS = 16  # strongest shots averaged into a reference pulse
# Sound speeds in air from −90 °C to +130 °C (Cramer's formula's 331 m/s at
# 0 °C ± 0.6 m/s/K): a training line outside them is not sound in air.
_MIN_SOUND_SPEED, _MAX_SOUND_SPEED = 250.0, 450.0  # m/s


def noise_level(waveforms):
    """Robust per-waveform noise standard deviation (median absolute value)."""
    return np.median(np.abs(waveforms), axis=1) / 0.6745


def _envelope(waveforms):
    return np.abs(signal.hilbert(waveforms, axis=1))


def find_arrival_line(waveforms, distance, fs, tolerance) -> tuple[float, float]:
    """Fit the shared unit-arrival line ``t₁(d) = u + s·d`` to training pulses.

    Parameters
    ----------
    waveforms : ndarray of shape (n, n_timepoints)
        Band-passed training waveforms.
    distance : ndarray of shape (n,)
        Target distance of each waveform in mm (at least two distinct values).
    fs : float
        Sampling rate in Hz.
    tolerance : float
        Half-width in s of the vote bin on the unit line.

    Returns
    -------
    intercept : float
        ``u`` in s.
    slope : float
        ``s`` in s/mm.
    support : dict
        For each modality, the number of training waveforms with a pulse on the
        line at ``k·t₁``.
    """
    if waveforms.shape[0] > _MAX_SHOTS:
        keep = np.linspace(0, waveforms.shape[0] - 1, _MAX_SHOTS).astype(int)
        waveforms, distance = waveforms[keep], distance[keep]
    # What is common to all shots (the internal reverberation) is not a pulse.
    moving = waveforms - waveforms.mean(axis=0)
    envelope = _envelope(moving)
    floor = noise_level(moving)
    spacing = max(1, round(2 * tolerance * fs))
    shot, times = [], []
    for i, env in enumerate(envelope):
        peaks, props = signal.find_peaks(
            env, height=_DETECTION * floor[i], distance=spacing
        )
        strongest = peaks[np.argsort(props["peak_heights"])[::-1][:_MAX_PEAKS]]
        shot.append(np.full(strongest.size, i))
        times.append(strongest / fs)
    shot, times = np.concatenate(shot), np.concatenate(times)
    if times.size == 0:
        raise ValueError(
            "No pulse stands above the noise in the training waveforms, so the "
            "search windows cannot be found; check the signal, or pass oa_window "
            "and us_window."
        )
    k = np.arange(1, 5)
    unit = (times[:, None] / k).ravel()  # every peak read as each multiple k
    d = np.repeat(distance[shot], k.size)
    best = (-1, 0.0, 0.0)
    for c in _SOUND_SPEEDS:
        slope = 1e-3 / c
        u = np.sort(unit - slope * d)
        # Votes within ±tolerance of each candidate intercept (a sliding window).
        votes = np.searchsorted(u, u + 2 * tolerance) - np.arange(u.size)
        top = int(np.argmax(votes))
        if votes[top] > best[0]:
            inliers = u[top : top + votes[top]]
            best = (int(votes[top]), slope, float(np.median(inliers)))
    _, slope, intercept = best
    # Least-squares refinement on the inliers of the winning line.
    residual = unit - (intercept + slope * d)
    inlier = np.abs(residual) <= tolerance
    A = np.column_stack([np.ones(inlier.sum()), d[inlier]])
    intercept, slope = np.linalg.lstsq(A, unit[inlier], rcond=None)[0]
    support = {}
    for modality, multiple in ROUND_TRIPS.items():
        expected = multiple * (intercept + slope * distance[shot])
        hit = np.abs(times - expected) <= multiple * tolerance
        support[modality] = np.unique(shot[hit]).size
    return float(intercept), float(slope), support


def learn_template(waveforms, start, stop, length) -> np.ndarray | None:
    """Average the strongest pulses found inside a window into a reference pulse.

    Parameters
    ----------
    waveforms : ndarray of shape (n, n_timepoints)
        Band-passed training waveforms.
    start, stop : int
        Search window in samples.
    length : int
        Template length in samples.

    Returns
    -------
    template : ndarray of shape (length,) or None
        Unit-norm reference pulse, or ``None`` if no waveform shows a pulse
        above the noise in the window.
    """
    segment = waveforms[:, start:stop]
    envelope = _envelope(segment)
    peak = np.argmax(envelope, axis=1)
    height = envelope[np.arange(len(segment)), peak]
    present = height > _DETECTION * noise_level(waveforms)
    if not np.any(present):
        return None
    # The strongest shots are the ones nearest focus: least distorted pulses.
    order = np.argsort(np.where(present, height, -np.inf))[::-1]
    chosen = order[: min(_TEMPLATE_SHOTS, int(present.sum()))]
    half = length // 2
    reference = _cut(waveforms[chosen[0]], start + peak[chosen[0]] - half, length)
    total = np.zeros(length)
    for i in chosen:
        piece = _cut(waveforms[i], start + peak[i] - half - length, 3 * length)
        # Align each pulse to the reference before averaging, to the sample.
        lag = np.argmax(np.correlate(piece, reference, mode="valid"))
        total += piece[lag : lag + length]
    norm = np.linalg.norm(total)
    return total / norm if norm > 0 else None


def _cut(waveform, first, length):
    """``waveform[first:first+length]``, zero-padded where it leaves the record."""
    out = np.zeros(length)
    lo, hi = max(first, 0), min(first + length, waveform.size)
    if hi > lo:
        out[lo - first : hi - first] = waveform[lo:hi]
    return out


class SearchWindows(NamedTuple):
    """Search windows found from labelled training waveforms."""

    windows: dict  # {"oa": (start, stop), "us": ...} in s, None: no such pulse
    working_range: tuple  # (near, far) distances in mm the windows cover
    intercept: float  # u of the unit-arrival line t₁ = u + s·d, in s
    slope: float  # s of that line, in s/mm
    sound_speed: float  # m/s, 1/slope
    internal_path: float  # mm, the acoustic path inside the sensor, u/s


def find_search_windows(
    waveforms,
    distance,
    fs,
    *,
    template_duration=8e-6,
    window_margin=5e-6,
    working_range=None,
    windows=None,
) -> "SearchWindows":
    """Each modality's search window, from training shots at known distances.

    The arrival-time line of the training pulses (:func:`find_arrival_line`)
    puts each modality's pulse at ``k (u + s d)``; its window covers that over
    the working range, widened by half a template and ``window_margin`` on
    both sides.

    Parameters
    ----------
    waveforms : ndarray of shape (n_waveforms, n_timepoints)
        Band-passed training waveforms.
    distance : ndarray of shape (n_waveforms,)
        Target distance of each waveform in mm, two or more distinct values.
    fs : float
        Sampling rate in Hz.
    template_duration : float, default=8e-6
        Length in s of the reference pulse that will search the windows.
    window_margin : float, default=5e-6
        Extra time in s on both sides of each window.
    working_range : tuple (near, far) or None, default=None
        Distances in mm to cover. ``None`` widens the training distances to
        ``(d_min / 2, d_max + (d_max - d_min))``, shortened at the far end
        where the OA window would reach the US echo of the nearest target.
    windows : dict or None, default=None
        Windows already known (``{"oa": (start, stop) or None, ...}``): kept.

    Returns
    -------
    found : SearchWindows
        The windows (``None`` for a modality that most training shots lack),
        the working range and the arrival-time line.

    Raises
    ------
    ValueError
        If the distances are not distances in mm of these waveforms, or no
        pulse lies where they put it.
    """
    windows = dict.fromkeys(ROUND_TRIPS) if windows is None else dict(windows)
    if distance is None or np.unique(distance).size < 2:
        raise ValueError(
            "The search windows are found from the arrival-time geometry of "
            "training waveforms at known distances: call fit(X, y) with y = "
            "target distance in mm at two or more distinct distances, or pass "
            "oa_window and us_window."
        )
    y = np.asarray(distance, dtype=float)
    duration = waveforms.shape[1] / fs
    # A pulse can only be in the record if its distance is within what
    # sound in air travels in it: ~0.11 mm/µs one way.
    reach_mm = _MAX_SOUND_SPEED * 1e3 * duration
    if np.any(y <= 0) or np.any(y > reach_mm):
        raise ValueError(
            f"y must be target distances in mm, each > 0 and at most "
            f"{reach_mm:.0f} mm (sound in air crosses no more in the "
            f"{duration * 1e6:.0f} µs record); got {np.min(y):g} to "
            f"{np.max(y):g}. Give the distances in mm."
        )
    length = max(1, round(template_duration * fs))
    half = 0.5 * length / fs
    # Envelope peaks locate pulses to well under a microsecond; the beam's
    # delay bias moves OA and US apart by less than that.
    tolerance = max(2.0 / fs, 1e-6)
    u, s, support = find_arrival_line(waveforms, y, fs, tolerance)
    speed = 1e-3 / s if s != 0 else np.inf
    if not _MIN_SOUND_SPEED <= speed <= _MAX_SOUND_SPEED:
        raise ValueError(
            "The training pulses' arrival times do not follow the distances y "
            f"as sound in air would: they imply a sound speed of {speed:.0f} m/s "
            f"(air: {_MIN_SOUND_SPEED:.0f}–{_MAX_SOUND_SPEED:.0f} m/s). Check "
            "that y is in mm (6–18 mm given in metres implies a speed 1000 "
            "times too small) and that each distance belongs to its waveform."
        )
    internal_path = u / s
    if working_range is not None:
        near, far = (float(v) for v in working_range)
    else:
        d_min, d_max = float(np.min(y)), float(np.max(y))
        near = 0.5 * d_min
        # The OA window must end before the nearest target's US echo begins:
        # u + s·far + reach < 2(u + s·near) - reach.
        reach = (half + window_margin) * speed * 1e3  # mm
        limit = internal_path + 2 * near - 2 * reach
        far = max(min(d_max + (d_max - d_min), limit), d_max)
    for modality, k in ROUND_TRIPS.items():
        if windows.get(modality) is not None:
            continue
        windows[modality] = None
        if support[modality] < max(2, 0.2 * min(len(y), 400)):
            continue  # no such pulse in (most of) the training data
        first = k * (u + s * near) - half - window_margin
        last = k * (u + s * far) + half + window_margin
        windows[modality] = (max(first, 0.0), min(last, duration))
    if all(w is None for w in windows.values()):
        raise ValueError(
            "No pulse in the training waveforms lies where the distances y put "
            "it (for either modality, at most "
            f"{max(support.values())} of {len(y)} shots): check that y is in mm, "
            "positive, and in the order of the waveforms, or pass oa_window "
            "and us_window."
        )
    return SearchWindows(windows, (near, far), u, s, speed, internal_path)

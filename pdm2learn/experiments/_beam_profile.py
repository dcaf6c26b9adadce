"""Lateral resolution and depth of focus from wire scans (paper §V-B).

A thin wire is moved across the beam at a set of distances; at each position
the echo amplitude of one modality is read off the band-passed waveform. The
lateral profile at one distance gives the beam's width there (its full width
at half maximum, FWHM), and the profile peaks along the distances give the
depth of focus. The paper scans a 0.7 mm copper wire for the ultrasound (US)
and a 0.4 mm tungsten wire for the optoacoustic (OA) modality, from 6 to 18 mm.
"""

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from scipy import signal
from sklearn.utils import Bunch, check_random_state

from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.simulation import (
    FocusedAperture,
    TransducerModes,
    VirtualSensor,
    get_material,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PAPER_BEAM_PROFILE", "beam_profile_experiment", "plot_beam_profile"]

MODALITIES = ("us", "oa")
_ROUND_TRIPS = {"oa": 1, "us": 2}

#: The paper's wire scans (§V-B): wire, its diameter (mm), the distance of the
#: smallest focal diameter (mm), that diameter (mm) and the depth of focus (mm).
PAPER_BEAM_PROFILE = pd.DataFrame(
    {
        "wire": ["copper", "tungsten"],
        "wire_diameter": [0.7, 0.4],
        "focus": [10.0, 9.5],
        "fwhm": [0.75, 0.392],
        "dof_near": [8.0, 8.0],
        "dof_far": [12.5, 12.0],
    },
    index=pd.Index(["us", "oa"], name="modality"),
).assign(dof=lambda t: t.dof_far - t.dof_near)

# Depth of focus: where the beam keeps half its peak intensity. A pulse-echo
# amplitude passes the beam twice, so half intensity is half its amplitude
# (−6 dB); the one-way OA amplitude passes it once (−3 dB).
_DOF_LEVELS = {"us": 0.5, "oa": 10 ** (-3 / 20)}
# A half-maximum point is read where it is at least twice the noise floor.
_CLEAR_OF_NOISE = 2.0


def _default_sensor(sensor_params):
    """The aperture-model sensor (the formula beams have no lateral profile)."""
    params = {"aperture": FocusedAperture(), "modes": TransducerModes()}
    return VirtualSensor(**{**params, **sensor_params})


def _window_peak(envelope, time, centre, half_width):
    """Largest envelope value within ``centre ± half_width`` (s), per row."""
    inside = np.abs(time[None, :] - centre[:, None]) <= half_width
    return np.where(inside, envelope, 0.0).max(axis=1)


def _echo_amplitudes(waveforms, sensor, distance, modality, band, window):
    """Echo amplitude and noise floor of each shot, as read on an oscilloscope.

    The amplitude is the peak of the band-passed waveform's Hilbert envelope
    within ``window`` of where the nominal geometry puts the pulse (n one-way
    paths ``d + L_int`` at the sound speed). The noise floor is the same
    statistic over an equal window at 1.5 one-way times, between the first OA
    pulse and the US echo, where no pulse arrives: a profile is only measurable
    down to where it meets that floor.
    """
    low, high = band
    filtered = BandPassFilter(fs=sensor.fs, low=low, high=high).fit_transform(waveforms)
    envelope = np.abs(signal.hilbert(filtered, axis=1))
    one_way = (distance + sensor.internal_path) * 1e-3 / sensor.sound_speed
    n = _ROUND_TRIPS[modality]
    amplitude = _window_peak(envelope, sensor.time, n * one_way, window)
    noise = _window_peak(envelope, sensor.time, 1.5 * one_way, window)
    return amplitude, noise


def _level_crossings(x, y, peak_index, level):
    """Where ``y`` first falls below ``level`` on each side of its peak.

    Walks outward from the peak (so a side lobe or a noise spike beyond the
    first crossing does not widen the result) and interpolates linearly
    between the last sample above and the first below. ``NaN`` on a side
    where ``y`` never falls below ``level`` within the samples.
    """
    below = y < level
    ends = []
    for step in (-1, 1):
        i = peak_index
        while 0 <= i + step < y.size and not below[i + step]:
            i += step
        j = i + step
        if not 0 <= j < y.size:
            ends.append(np.nan)
            continue
        ends.append(float(np.interp(level, [y[j], y[i]], [x[j], x[i]])))
    return ends


def _lateral_profile(offsets, amplitude, floor):
    """Peak, centre and FWHM of one lateral profile.

    The FWHM is measurable only when half the peak stands clear of the noise,
    at twice the floor (the floor is itself a typical noise peak); otherwise
    it is ``NaN``.
    """
    k = int(np.argmax(amplitude))
    peak = float(amplitude[k])
    lo, hi = _level_crossings(offsets, amplitude, k, 0.5 * peak)
    if not 0.5 * peak >= _CLEAR_OF_NOISE * floor:
        lo = hi = np.nan
    return {
        "peak": peak,
        "noise": float(floor),
        "snr": 20 * np.log10(peak / floor) if floor > 0 else np.inf,
        "peak_offset": float(offsets[k]),
        "centre": 0.5 * (lo + hi),
        "fwhm": hi - lo,
    }


def _check_grid(values, name, minimum):
    grid = np.asarray(values, dtype=float)
    if grid.ndim != 1 or grid.size < minimum or not np.all(np.isfinite(grid)):
        raise ValueError(
            f"{name} must be a 1-D sequence of at least {minimum} finite values "
            f"in mm, got {values!r}."
        )
    if np.any(np.diff(grid) <= 0):
        raise ValueError(f"{name} must be strictly increasing (mm), got {values!r}.")
    return grid


def _check_wires(modalities, wires):
    chosen = {m: tuple(PAPER_BEAM_PROFILE.loc[m, ["wire", "wire_diameter"]])
              for m in modalities}  # fmt: skip
    for m, wire in (wires or {}).items():
        if m not in modalities:
            raise ValueError(
                f"wires has an entry for {m!r}, which is not among the modalities "
                f"{list(modalities)}."
            )
        material, diameter = wire
        get_material(material)  # raises for an unknown material
        if not (np.isfinite(diameter) and diameter > 0):
            raise ValueError(f"The {m} wire diameter must be > 0 mm, got {diameter!r}.")
        chosen[m] = (material, float(diameter))
    return chosen


def _depth_of_focus(distances, peaks, level):
    """Near and far ends (mm) of the span where ``peaks`` stay above ``level``."""
    k = int(np.argmax(peaks))
    return _level_crossings(distances, peaks, k, level * peaks[k])


def beam_profile_experiment(
    distances=None,
    offsets=None,
    modalities=MODALITIES,
    *,
    wires=None,
    n_repeats=1,
    band=(300e3, 1.2e6),
    window=5e-6,
    random_state=None,
    **sensor_params,
) -> Bunch:
    """Wire scans across the beam at several distances, as in the paper (§V-B).

    For each modality a wire (by default the paper's: a 0.7 mm copper wire for
    US, a 0.4 mm tungsten wire for OA) lies along x with its near surface at
    ``distance`` from the mirror and is stepped along y through ``offsets``.
    Each shot's echo amplitude is the peak of the Hilbert envelope of the
    band-passed waveform within ``window`` of the modality's nominal arrival
    (what one reads off an oscilloscope trace); repeats are averaged per
    position.

    * **Lateral resolution**: the FWHM of the amplitude profile, the width
      between the first points on either side of the peak where the amplitude
      falls to half of it. For the pulse-echo US this is the −6 dB two-way
      beam width. The wire's own width is *not* deconvolved, as in the paper
      (whose 0.75 mm US width from a 0.7 mm wire leaves no room for a
      subtraction). Reported at the focus (the distance where the profile
      peak is highest: the paper gives the width "at the focal length") and
      as the smallest width over the distances.
    * **Depth of focus**: the span of distances, around the focus, where the
      profile peak keeps half its highest intensity (−6 dB of the pulse-echo
      US amplitude, −3 dB of the one-way OA amplitude; the paper does not
      state its level), interpolated between distances.

    Parameters
    ----------
    distances : array-like of float or None, default=None
        Wire distances in mm, increasing. ``None``: the paper's 6–18 mm in
        0.5 mm steps.
    offsets : array-like of float or None, default=None
        Lateral wire positions in mm, increasing. ``None``: −1.2 to 1.2 mm in
        0.04 mm steps.
    modalities : sequence of {"us", "oa"}, default=("us", "oa")
    wires : dict or None, default=None
        ``{modality: (material, diameter_mm)}`` replacing the paper's wire of
        that modality.
    n_repeats : int, default=1
        Shots per wire position.
    band : tuple (low, high) of float, default=(300e3, 1.2e6)
        Band-pass corners in Hz (the ranging pipeline's band).
    window : float, default=5e-6
        Half-width in s of the window around the nominal arrival in which the
        envelope peak is read.
    random_state : int, RandomState instance or None, default=None
        Seeds the noise and jitter of all scans.
    **sensor_params
        :class:`~pdm2learn.simulation.VirtualSensor` parameters; by default
        ``aperture=FocusedAperture()`` and ``modes=TransducerModes()`` (the
        formula beams have no lateral profile).

    Returns
    -------
    result : Bunch
        ``scans``: one row per shot — ``modality``, ``distance`` and
        ``offset`` (mm), ``repeat``, ``amplitude`` and ``noise`` (envelope peak
        in the arrival window and in the quiet window, waveform units).
        ``profiles``: one row per modality and distance — ``peak`` (highest
        mean amplitude of the profile), ``noise`` (median floor), ``snr`` (dB),
        ``peak_offset``, ``centre`` and ``fwhm`` (mm; ``NaN`` where half the
        peak is below twice the noise floor or the profile does not fall to
        half within the offsets) and ``relative_peak`` (peak over the
        modality's highest).
        ``summary``: one row per modality — ``wire``, ``wire_diameter``,
        ``focus`` (mm), ``fwhm`` (at the focus), ``fwhm_min`` and
        ``fwhm_min_distance``, ``dof_near``, ``dof_far`` and ``dof`` (mm,
        ``NaN`` where the peak stays above the level to the end of the
        distances), ``dof_level`` (amplitude ratio) and the paper's values as
        ``paper_focus``, ``paper_fwhm``, ``paper_dof_near``, ``paper_dof_far``,
        ``paper_dof``. ``sensor``: the simulator used.

    Examples
    --------
    >>> from pdm2learn.experiments import beam_profile_experiment
    >>> result = beam_profile_experiment(
    ...     [9.0, 10.0, 11.0], offsets=np.arange(-0.6, 0.61, 0.06),
    ...     modalities=["oa"], random_state=0,
    ... )
    >>> result.summary.loc["oa", "wire"]
    'tungsten'
    >>> fwhm = result.summary.loc["oa", "fwhm"]  # mm: about the wire's width
    >>> bool(0.3 < fwhm < 0.5)
    True
    """
    distances = _check_grid(
        np.arange(6.0, 18.0 + 1e-9, 0.5) if distances is None else distances,
        "distances", 1,
    )  # fmt: skip
    offsets = _check_grid(
        np.arange(-1.2, 1.2 + 1e-9, 0.04) if offsets is None else offsets,
        "offsets", 3,
    )  # fmt: skip
    modalities = tuple(modalities)
    if not modalities or not set(modalities) <= set(MODALITIES):
        raise ValueError(
            f"modalities must be a non-empty subset of {list(MODALITIES)}, got "
            f"{list(modalities)!r}."
        )
    chosen = _check_wires(modalities, wires)
    if int(n_repeats) != n_repeats or n_repeats < 1:
        raise ValueError(f"n_repeats must be a positive integer, got {n_repeats!r}.")
    if not (np.isfinite(window) and window > 0):
        raise ValueError(f"window must be a time > 0 s, got {window!r}.")
    sensor = _default_sensor(sensor_params)
    rng = check_random_state(random_state)
    offset = np.repeat(offsets, int(n_repeats))
    repeat = np.tile(np.arange(int(n_repeats)), offsets.size)
    scans, profiles = [], []
    for m in modalities:
        material, diameter = chosen[m]
        for d in distances:
            distance = np.full(offset.size, d)
            waveforms = sensor.acquire(
                distance, material, rng, wire_radius=diameter / 2, offset_y=offset
            )
            amplitude, noise = _echo_amplitudes(
                waveforms, sensor, distance, m, band, window
            )
            scans.append(pd.DataFrame({
                "modality": m, "distance": d, "offset": offset, "repeat": repeat,
                "amplitude": amplitude, "noise": noise,
            }))  # fmt: skip
            mean = amplitude.reshape(offsets.size, -1).mean(axis=1)
            profile = _lateral_profile(offsets, mean, np.median(noise))
            profiles.append({"modality": m, "distance": d, **profile})
    scans = pd.concat(scans, ignore_index=True)
    profiles = pd.DataFrame(profiles)
    profiles["relative_peak"] = profiles.peak / profiles.groupby(
        "modality"
    ).peak.transform("max")
    summary = pd.DataFrame(
        [_summarise(profiles[profiles.modality == m], m, chosen[m])
         for m in modalities],
        index=pd.Index(modalities, name="modality"),
    )  # fmt: skip
    return Bunch(scans=scans, profiles=profiles, summary=summary, sensor=sensor)


def _summarise(profiles, modality, wire):
    """One modality's lateral resolution and depth of focus, beside the paper's."""
    d = profiles.distance.to_numpy()
    focus = int(np.argmax(profiles.peak.to_numpy()))
    fwhm = profiles.fwhm.to_numpy()
    narrowest = int(np.nanargmin(fwhm)) if np.isfinite(fwhm).any() else None
    level = _DOF_LEVELS[modality]
    near, far = _depth_of_focus(d, profiles.peak.to_numpy(), level)
    paper = PAPER_BEAM_PROFILE.loc[modality]
    return {
        "wire": wire[0],
        "wire_diameter": wire[1],
        "focus": float(d[focus]),
        "fwhm": float(fwhm[focus]),
        "fwhm_min": np.nan if narrowest is None else float(fwhm[narrowest]),
        "fwhm_min_distance": np.nan if narrowest is None else float(d[narrowest]),
        "dof_near": near,
        "dof_far": far,
        "dof": far - near,
        "dof_level": level,
        **{f"paper_{k}": paper[k] for k in ("focus", "fwhm", "dof_near",
                                            "dof_far", "dof")},
    }  # fmt: skip


def plot_beam_profile(result) -> "Figure":
    """Beam maps, lateral profiles at the focus and depth of focus (paper Figs. 8c, 9c).

    One row per modality: the mean amplitude over distance × lateral offset
    (dB below the modality's peak) with the half-maximum edges; the lateral
    profile at the focus with its FWHM and the paper's; and the profile peak
    against distance with the measured and the paper's depth of focus.

    Parameters
    ----------
    result : Bunch
        Output of :func:`beam_profile_experiment`.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    summary, profiles = result.summary, result.profiles
    fig, axes = plt.subplots(
        len(summary), 3, figsize=(12, 3.4 * len(summary)), layout="constrained",
        squeeze=False,
    )  # fmt: skip
    for (m, row), (beam, lateral, depth) in zip(summary.iterrows(), axes, strict=True):
        scan = result.scans[result.scans.modality == m]
        grid = scan.pivot_table(index="distance", columns="offset",
                                values="amplitude", aggfunc="mean")  # fmt: skip
        level = 20 * np.log10(np.maximum(grid.to_numpy() / grid.to_numpy().max(),
                                         1e-3))  # fmt: skip
        image = beam.pcolormesh(grid.columns, grid.index, level, vmin=-30, vmax=0,
                                cmap="viridis", shading="nearest")  # fmt: skip
        fig.colorbar(image, ax=beam, label="amplitude (dB)")
        p = profiles[profiles.modality == m]
        for edge in (p.centre - p.fwhm / 2, p.centre + p.fwhm / 2):
            beam.plot(edge, p.distance, "w.-", ms=3, lw=0.8)
        title = f"{m.upper()}: {row.wire_diameter:g} mm {row.wire} wire"
        beam.set(xlabel="lateral offset (mm)", ylabel="distance (mm)", title=title)
        beam.invert_yaxis()
        at_focus = scan[scan.distance == row.focus].groupby("offset").amplitude.mean()
        peak = at_focus.max()
        lateral.plot(at_focus.index, at_focus / peak, "k.-", ms=3)
        centre = p.loc[p.distance == row.focus, "centre"].iloc[0]
        # the measured width at half maximum, and the paper's just below it
        for height, width, colour, name in [
            (0.5, row.fwhm, "tab:blue", "FWHM"),
            (0.45, row.paper_fwhm, "tab:red", "paper"),
        ]:
            lateral.hlines(height, centre - width / 2, centre + width / 2,
                           color=colour, label=f"{name} {width:.3f} mm")  # fmt: skip
        lateral.set(xlabel="lateral offset (mm)", ylabel="relative amplitude",
                    title=f"at the focus, d = {row.focus:g} mm")  # fmt: skip
        lateral.legend(loc="upper right", fontsize="small")
        depth.plot(p.distance, p.relative_peak, "k.-", ms=4)
        depth.axhline(row.dof_level, color="0.6", lw=0.8)
        # An end beyond the scanned distances is drawn at the last distance.
        near = row.dof_near if np.isfinite(row.dof_near) else p.distance.min()
        far = row.dof_far if np.isfinite(row.dof_far) else p.distance.max()
        depth.axvspan(near, far, color="tab:blue", alpha=0.15,
                      label=f"DOF {row.dof:.1f} mm")  # fmt: skip
        for edge in (row.paper_dof_near, row.paper_dof_far):
            depth.axvline(edge, color="tab:red", ls="--", lw=1)
        depth.plot([], [], color="tab:red", ls="--",
                   label=f"paper {row.paper_dof:.1f} mm")  # fmt: skip
        depth.set(xlabel="distance (mm)", ylabel="relative peak amplitude",
                  title="depth of focus")  # fmt: skip
        depth.legend(loc="upper right", fontsize="small")
    return fig

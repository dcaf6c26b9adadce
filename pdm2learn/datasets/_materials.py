"""The paper's material/structure experiments (§V-C) on the virtual sensor."""

import numpy as np
import pandas as pd
from sklearn.utils import Bunch, check_random_state

from pdm2learn.simulation import MATERIAL_SETS, VirtualSensor, get_material

__all__ = ["MATERIAL_SETS", "make_materials"]


def make_materials(
    kind="daily",
    n_per_class=40,
    distance=10.0,
    distance_jitter=0.25,
    segment=(50e-6, 180e-6),
    fs=3.6e6,
    gain="auto",
    adc_full_scale=1.0,
    adc_bits=12,
    random_state=None,
    **sensor_params,
) -> Bunch:
    """Simulate a material/structure classification experiment.

    Each target is placed at the focus (the paper adjusts the height so the
    top surface is at the focus of the mirror), within ``distance_jitter`` of
    it, and recorded ``n_per_class`` times. The waveforms are what the
    digitiser returns, cut to the segment holding the first OA and US
    arrivals. Class differences come only from the virtual sensor's physics:
    optical absorption and thermal diffusion (OA strength and spectrum), the
    acoustic impedance, plate and flexural response and porosity of the
    target (US reflection). Where that physics makes two targets alike, they
    are alike here.

    Parameters
    ----------
    kind : {"daily", "thickness", "challenging"}, default="daily"
        Which of the paper's target groups (see ``MATERIAL_SETS``).
    n_per_class : int, default=40
        Recordings per target.
    distance : float, default=10.0
        Nominal target distance in mm (the focus).
    distance_jitter : float, default=0.25
        Half-width in mm of the uniform spread of the placement.
    segment : tuple (start, stop) of float, default=(50e-6, 180e-6)
        Time window in s kept from each record (OA₁ ≈ 77 µs, US ≈ 154 µs).
    fs : float, default=3.6e6
        Sampling rate in Hz (the STM32 digitiser's).
    gain : float or "auto", default="auto"
        Amplifier gain. ``"auto"`` sets it as a lab would for the experiment:
        one test shot of every target, and the gain that brings the median
        target's peak to a quarter of full scale, so the weakest stay above
        the quantisation step and the loudest (e.g. foam's OA, ≈ 70 dB above
        glass) clip.
    adc_full_scale : float or None, default=1.0
        Digitiser full scale after the gain; ``None`` for an ideal digitiser.
    adc_bits : int, default=12
        Digitiser resolution.
    random_state : int, RandomState instance or None, default=None
        Seeds placement, noise and jitter.
    **sensor_params
        Any other :class:`~pdm2learn.simulation.VirtualSensor` parameter.

    Returns
    -------
    data : Bunch
        ``waveforms`` (n, n_timepoints), ``shots`` (the shot table,
        docs/shots.md: ``kind``, ``distance``, ``label`` = the material),
        ``target`` (n,) material names,
        ``target_names``, ``distance`` (n,) in mm, ``fs`` in Hz, ``time``
        (n_timepoints,) in s from the trigger, ``gain``, ``clipped`` (n,) bool
        (the record reached full scale), ``sensor`` and ``DESCR``.

    Examples
    --------
    >>> from pdm2learn.datasets import make_materials
    >>> data = make_materials("daily", n_per_class=2, random_state=0)
    >>> data.waveforms.shape, data.target_names[:2].tolist()
    ((10, 468), ['black_acrylic', 'aluminium_block'])
    """
    if kind not in MATERIAL_SETS:
        raise ValueError(
            f"Unknown kind {kind!r}; use one of {', '.join(MATERIAL_SETS)}."
        )
    if int(n_per_class) != n_per_class or n_per_class < 1:
        raise ValueError(
            f"n_per_class must be a positive integer, got {n_per_class!r}."
        )
    names = MATERIAL_SETS[kind]
    rng = check_random_state(random_state)
    probe = VirtualSensor(fs=fs, **sensor_params)
    start, stop = (round(t * fs) for t in segment)
    if not 0 <= start < stop <= probe.n_samples:
        raise ValueError(
            f"segment={segment!r} s must lie inside the {probe.duration:g} s record."
        )
    if gain == "auto":
        peaks = [
            np.abs(
                probe.acquire([distance], name, random_state=rng)[0, start:stop]
            ).max()
            for name in names
        ]
        gain = 0.25 * (adc_full_scale or 1.0) / float(np.median(peaks))
    sensor = VirtualSensor(fs=fs, gain=gain, adc_full_scale=adc_full_scale,
                           adc_bits=adc_bits, **sensor_params)  # fmt: skip
    waveforms, targets, distances = [], [], []
    for name in names:
        get_material(name)
        d = distance + rng.uniform(-distance_jitter, distance_jitter, int(n_per_class))
        waveforms.append(sensor.acquire(d, name, random_state=rng)[:, start:stop])
        targets += [name] * int(n_per_class)
        distances.append(d)
    waveforms = np.vstack(waveforms)
    clipped = (
        np.zeros(waveforms.shape[0], dtype=bool)
        if adc_full_scale is None
        else np.abs(waveforms).max(axis=1) >= adc_full_scale * (1 - 2.0**-adc_bits * 4)
    )
    distances = np.concatenate(distances)
    return Bunch(
        waveforms=waveforms,
        shots=pd.DataFrame(
            {"kind": "material", "distance": distances, "label": targets}
        ),
        target=np.array(targets),
        target_names=np.array(names),
        distance=distances,
        fs=float(fs),
        time=sensor.time[start:stop],
        gain=float(gain),
        clipped=clipped,
        sensor=sensor,
        DESCR=(
            f"Simulated PDM² material experiment {kind!r}: {len(names)} targets "
            f"× {int(n_per_class)} records at {distance:g} ± {distance_jitter:g} mm, "
            f"fs={fs:g} Hz, gain {gain:.3g}, {adc_bits}-bit ADC."
        ),
    )

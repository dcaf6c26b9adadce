"""Shots whose OA and US strengths vary from shot to shot, through the gains."""

import numpy as np

__all__ = ["scaled_shots"]


def scaled_shots(sensor, distance, material, oa_scale, us_scale, rng):
    """One waveform per shot, the sensor's gains scaled shot by shot.

    What a scene cannot express as a target property (the share of the beam a
    thin filament intercepts, the incidence fall-off of a curved surface, no
    target at all) it expresses as a scale of the OA and US gains for that
    shot. The sensor's own gains are restored afterwards, also when a shot
    fails, so the same sensor can render the next scan.

    Parameters
    ----------
    sensor : VirtualSensor
    distance : array-like of shape (n,)
        Target distance of every shot in mm.
    material : str, Material or sequence of them
        One target for all shots, or one per shot.
    oa_scale, us_scale : array-like of shape (n,)
        Factors of the sensor's ``oa_gain`` and ``us_gain`` for every shot
        (dimensionless; 0 silences a modality).
    rng : RandomState
        Draws the shots' noise and jitter, in shot order.

    Returns
    -------
    waveforms : ndarray of shape (n, n_samples)
    """
    distance = np.asarray(distance, dtype=float)
    if isinstance(material, str) or not np.iterable(material):
        material = [material] * len(distance)
    gains = sensor.oa_gain, sensor.us_gain
    waveforms = np.empty((len(distance), sensor.n_samples))
    try:
        for i in range(len(distance)):
            sensor.oa_gain = gains[0] * oa_scale[i]
            sensor.us_gain = gains[1] * us_scale[i]
            waveforms[i] = sensor.acquire(
                distance[i : i + 1], material[i], random_state=rng
            )[0]
    finally:
        sensor.oa_gain, sensor.us_gain = gains
    return waveforms

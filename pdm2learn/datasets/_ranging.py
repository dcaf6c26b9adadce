"""The paper's ranging experiments (§V-A/B) on the virtual sensor."""

import numpy as np
import pandas as pd
from sklearn.utils import Bunch, check_random_state

from pdm2learn.simulation import VirtualSensor, get_material

__all__ = ["make_ranging"]

# §V-A: aluminium block, 6.5–16.5 mm in 0.5 mm steps, 3 shots a step.
# §V-B: 1 mm glass slide, moved from 18 mm down to 6 mm in 0.5 mm steps.
_EXPERIMENT_DISTANCES = {
    "aluminium_block": np.arange(6.5, 16.5 + 1e-9, 0.5),
    "glass_slide": np.arange(18.0, 6.0 - 1e-9, -0.5),
}


def make_ranging(
    target="aluminium_block",
    distances=None,
    n_repeats=3,
    fs=10e6,
    temperature=20.0,
    humidity=50.0,
    random_state=None,
    *,
    tilt_x=0.0,
    tilt_y=0.0,
    **sensor_params,
) -> Bunch:
    """Simulate a ranging experiment: waveforms of a target at known distances.

    Reproduces the paper's experiments by default: an aluminium block (OA and US)
    from 6.5 to 16.5 mm in 0.5 mm steps with three shots a step (§V-A), or, with
    ``target="glass_slide"``, a 1 mm glass slide (US only) moved from 18 mm to
    6 mm (§V-B).

    Parameters
    ----------
    target : str or Material, default="aluminium_block"
        Target material (see ``pdm2learn.simulation.MATERIALS``).
    distances : array-like of float or None, default=None
        Commanded target distances in mm, in acquisition order. ``None`` uses the
        paper's grid for the target (the aluminium grid for other targets).
    n_repeats : int, default=3
        Shots recorded at each distance.
    fs : float, default=10e6
        Sampling rate in Hz (3.6e6 for an STM32 digitiser).
    temperature : float, default=20.0
        Air temperature in °C.
    humidity : float, default=50.0
        Relative humidity in percent.
    random_state : int, RandomState instance or None, default=None
        Seeds noise and jitter.
    tilt_x, tilt_y : float, default=0.0
        Tilt of the target surface about the x and the y axis in rad (the
        paper's angled blocks, §V-B); the distance is where the beam axis meets
        the surface. A tilted target needs the aperture model
        (``aperture=FocusedAperture()``).
    **sensor_params
        Any other :class:`~pdm2learn.simulation.VirtualSensor` parameter.

    Returns
    -------
    data : Bunch
        ``waveforms`` (n, n_timepoints), ``shots`` (the shot table,
        docs/shots.md: ``kind``, ``point``, ``repeat``, ``distance``,
        ``label``), ``distance`` (n,) in mm, ``repeat`` (n,)
        shot index at its distance, ``fs`` in Hz, ``time`` (n_timepoints,) in s,
        ``target``, ``tilt_x`` and ``tilt_y`` (rad), ``temperature`` (°C),
        ``humidity`` (%), ``sound_speed`` (m/s,
        from temperature and humidity, as a lab would compute it),
        ``tof_oa_label`` and ``tof_us_label`` (n,) — the one-way times at which
        the pulses are present in the waveform, the analogue of the paper's
        manual labels (``NaN`` where there is no echo to label) — ``sensor`` (the
        simulator used) and ``DESCR``.

    Examples
    --------
    >>> from pdm2learn.datasets import make_ranging
    >>> data = make_ranging(random_state=0)
    >>> data.waveforms.shape, data.distance[:4]
    ((63, 3200), array([6.5, 6.5, 6.5, 7. ]))
    """
    material = get_material(target)
    if distances is None:
        distances = _EXPERIMENT_DISTANCES.get(
            material.name, _EXPERIMENT_DISTANCES["aluminium_block"]
        )
    distances = np.asarray(distances, dtype=float)
    if distances.ndim != 1 or distances.size == 0:
        raise ValueError(
            "distances must be a non-empty 1-D sequence of distances in mm."
        )
    if int(n_repeats) != n_repeats or n_repeats < 1:
        raise ValueError(f"n_repeats must be a positive integer, got {n_repeats!r}.")
    sensor = VirtualSensor(
        fs=fs, temperature=temperature, humidity=humidity, **sensor_params
    )
    distance = np.repeat(distances, int(n_repeats))
    rng = check_random_state(random_state)
    tilt = {"tilt_x": tilt_x, "tilt_y": tilt_y}
    waveforms = sensor.acquire(distance, material, random_state=rng, **tilt)
    tof_oa, tof_us = sensor.arrival_times(distance, material, **tilt)
    repeat = np.tile(np.arange(int(n_repeats)), distances.size)
    return Bunch(
        waveforms=waveforms,
        shots=pd.DataFrame(
            {
                "kind": "ranging",
                "point": np.repeat(np.arange(distances.size), int(n_repeats)),
                "repeat": repeat,
                "distance": distance,
                "label": material.name,
            }
        ),
        distance=distance,
        repeat=repeat,
        fs=float(fs),
        time=sensor.time,
        target=material.name,
        tilt_x=tilt_x,
        tilt_y=tilt_y,
        temperature=temperature,
        humidity=humidity,
        sound_speed=sensor.sound_speed,
        tof_oa_label=tof_oa,
        tof_us_label=tof_us,
        sensor=sensor,
        DESCR=(
            f"Simulated PDM² ranging experiment: {material.name} at "
            f"{distances.size} distances from {distances.min():g} to "
            f"{distances.max():g} mm, {int(n_repeats)} shot(s) each, fs={fs:g} Hz, "
            f"{temperature:g} °C, {humidity:g} % RH."
        ),
    )

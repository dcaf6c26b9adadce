"""Shots with per-shot gain scales: what they render, and that every scene
helper built on them gives the sensor back its gains, even after a failure."""

import numpy as np
import pytest

from pdm2learn.simulation import VirtualSensor
from pdm2learn.simulation._rig import filament_waveforms
from pdm2learn.simulation._scaled_shots import scaled_shots
from pdm2learn.simulation._scene import MAX_RANGE, render_hits
from pdm2learn.simulation._scene_base import background

GAINS = (0.7, 1.3)


def _sensor():
    return VirtualSensor(duration=60e-6, oa_gain=GAINS[0], us_gain=GAINS[1])


def test_a_scaled_shot_is_a_shot_of_a_sensor_with_those_gains():
    distance, oa, us = [8.0, 11.0], [0.5, 0.0], [0.25, 2.0]
    got = scaled_shots(_sensor(), distance, "glass_slide", oa, us,
                       np.random.RandomState(3))  # fmt: skip
    rng = np.random.RandomState(3)
    for i in range(2):
        alone = VirtualSensor(duration=60e-6, oa_gain=GAINS[0] * oa[i],
                              us_gain=GAINS[1] * us[i])  # fmt: skip
        np.testing.assert_array_equal(
            got[i], alone.acquire([distance[i]], "glass_slide", random_state=rng)[0]
        )


def test_one_material_per_shot():
    rng = np.random.RandomState(0)
    mixed = scaled_shots(_sensor(), [9.0, 9.0], ["aluminium_block", "glass_slide"],
                         [1.0, 1.0], [1.0, 1.0], rng)  # fmt: skip
    assert not np.array_equal(mixed[0], mixed[1])


def _failing_on_second_shot(sensor):
    acquire, calls = sensor.acquire, []

    def flaky(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("shot failed")
        return acquire(*args, **kwargs)

    sensor.acquire = flaky
    return sensor


RENDERERS = {
    "scaled_shots": lambda s, rng: scaled_shots(
        s, [8.0, 9.0], "aluminium_block", [1.0, 0.5], [1.0, 0.5], rng
    ),
    "filament_waveforms": lambda s, rng: filament_waveforms(
        s, np.array([8.0, 9.0]), np.array([1.0, 0.4]), 0.25, rng
    ),
    "render_hits": lambda s, rng: render_hits(
        s, [], np.array([9.0, np.inf]), np.array([0.1, np.nan]),
        np.array([-1, -1]), 0.2, rng,
    ),
}


@pytest.mark.parametrize("render", RENDERERS.values(), ids=RENDERERS.keys())
def test_the_gains_are_restored_after_a_failed_shot(render):
    sensor = _failing_on_second_shot(_sensor())
    with pytest.raises(RuntimeError, match="shot failed"):
        render(sensor, np.random.RandomState(0))
    assert (sensor.oa_gain, sensor.us_gain) == GAINS


@pytest.mark.parametrize("render", RENDERERS.values(), ids=RENDERERS.keys())
def test_the_gains_are_restored_after_a_scan(render):
    sensor = _sensor()
    render(sensor, np.random.RandomState(0))
    assert (sensor.oa_gain, sensor.us_gain) == GAINS


def test_the_background_is_the_silent_sensor():
    sensor = _sensor()
    shot = background(sensor, np.random.RandomState(1))
    assert (sensor.oa_gain, sensor.us_gain) == GAINS
    silent = VirtualSensor(duration=60e-6, oa_gain=0.0, us_gain=0.0)
    np.testing.assert_array_equal(
        shot, silent.acquire([MAX_RANGE], random_state=np.random.RandomState(1))[0]
    )

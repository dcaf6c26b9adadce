"""The emulated rig: timed planner moves, true-pose rendering, scenes end to end."""

import time

import numpy as np
import pytest

from pdm2learn import _layout
from pdm2learn.acoustics import sound_speed
from pdm2learn.datasets import load_scan, make_ranging
from pdm2learn.hardware import (
    GcodeMotion,
    RigEmulator,
    Scanner,
    ScanPlan,
    SensorError,
    SensorLink,
    Turntable,
)
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.simulation import make_scene

FAST = {"boot_timeout": 2.0, "probe_after": 0.3, "resend_ok_wait": 0.1, "timeout": 3.0}
CENTER = np.array(_layout.CENTER)


def _plane_distance(truth, stage):
    """Distance along v from ``stage`` to the plane through the axis facing −Y."""
    v, n = np.asarray(truth["v"]), np.asarray(truth["n"])
    m = np.array([0.0, -1.0, 0.0]) - n[1] * n
    return float((np.asarray(truth["center"]) - stage) @ m / (v @ m))


def _echo_delay(wave, fs=10e6):
    """Time in µs of the strongest first arrival (after the reverberation)."""
    envelope = np.abs(wave - wave.mean())
    t = np.arange(wave.size) / fs * 1e6
    return t[np.argmax(np.where((t > 40) & (t < 260), envelope, 0))]


def test_trigger_during_a_move_renders_the_moving_head():
    """A scan that forgets M400 sees the head where it is, not where it goes."""
    scene = make_scene("ranging_target")
    y_face = CENTER[1]
    with (
        RigEmulator("stock", scene=scene, time_scale=1.0, home_time=0.0) as rig,
        GcodeMotion(rig.motion_port, **FAST) as motion,
    ):
        sensor = SensorLink(rig.sensor_port)
        sensor.open()
        motion.send(f"G1 X{CENTER[0]:.2f} Y{y_face - 20:.2f} Z30 F60000")
        motion.send("M400")  # at 20 mm from the plate
        motion.send(f"G1 Y{y_face - 10:.2f} F6")  # 10 mm at 0.1 mm/s: 100 s
        waveform = sensor.acquire()
        reported = " ".join(motion.send("M114"))  # no M400: answers at once
        sensor.close()
    assert f"Y:{y_face - 10:.2f}" in reported  # where the queued moves end
    pose = rig.events("sensor_pose")[-1]
    true = _plane_distance(scene.truth, np.asarray(pose["stage"]))
    assert 15.0 < true < 20.5  # still near the start of a 100 s move
    c = sound_speed(20.0) * 1e-3  # mm/µs
    delay = _echo_delay(waveform.samples.astype(float))
    arrivals = np.array([1, 2]) * (true + 16.6) / c  # OA, US of the true pose
    commanded = np.array([1, 2]) * (10.0 + 16.6) / c
    assert np.min(np.abs(delay - arrivals)) < 1.5
    assert np.min(np.abs(delay - commanded)) > 10.0


def test_planner_buffer_and_m400_take_the_moves_time():
    """ok comes at once until 16 blocks are queued; M400 waits for them all."""
    scale, n_moves, seconds = 0.05, 20, 1.0  # each move 10 mm at 10 mm/s
    with (
        RigEmulator("marlin2", time_scale=scale, home_time=0.0) as rig,
        GcodeMotion(rig.motion_port, **FAST) as motion,
    ):
        motion.send("G1 X0 Y0 Z0 F600")
        motion.send("M400")
        start = time.monotonic()
        acked = []
        for i in range(n_moves):
            motion.send(f"G1 X{10 * (i + 1)}")
            acked.append(time.monotonic() - start)
        reported = " ".join(motion.send("M114"))
        motion.send("M400")
        done = time.monotonic() - start
        final = rig.true_pose()
    assert "X:200.00" in reported
    # the 17th move waits for the first block to finish
    assert acked[16] >= seconds * scale
    assert done >= n_moves * seconds * scale
    assert abs(final[0] - 200.0) < 0.1  # landed, within the positioning error


def test_moves_land_with_errors_m114_reports_the_commanded_position(tmp_path):
    """Steel bottle on the table: a rotary scan's echoes at the true distance."""
    scene = make_scene("steel_bottle")
    truth = scene.truth
    v, n, c0 = (np.asarray(truth[k]) for k in ("v", "n", "center"))
    height, radius = truth["height"], 35.0
    stage = np.array([c0[0], c0[1] - radius - 10.0, height])
    # the beam meets the cylinder |(p - c0) ⟂ n| = radius: a quadratic in t
    p = stage - c0
    p_perp, v_perp = p - (p @ n) * n, v - (v @ n) * n
    a, b, c = v_perp @ v_perp, 2 * p_perp @ v_perp, p_perp @ p_perp - radius**2
    expected = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    plan = ScanPlan.rotary(np.linspace(0, 2 * np.pi, 8, endpoint=False), [height],
                           x=stage[0], y=stage[1])  # fmt: skip
    with RigEmulator("stock", scene="steel_bottle") as rig:
        motion = GcodeMotion(rig.motion_port, **FAST)
        sensor = SensorLink(rig.sensor_port)
        table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
        Scanner(motion, sensor, table, n_samples=3200).acquire(plan, tmp_path / "s.h5")
        poses = rig.events("sensor_pose")
    data = load_scan(tmp_path / "s.h5")
    np.testing.assert_allclose(data.shots[["sx", "sy", "sz"]], plan.targets)  # M114
    true = np.array([e["stage"] for e in poses])
    error = np.abs(true - plan.targets)
    assert 0 < error.max() < 6 * 0.01  # landed off target by stage_std
    train = make_ranging(random_state=0)
    ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    measured = ranging.predict(data.waveforms[:])
    data.file.close()
    assert 10.0 < expected < 10.5
    np.testing.assert_allclose(measured, expected, atol=0.1)


def test_scene_is_a_rig_scene_or_its_name():
    with pytest.raises(ValueError, match="Unknown scene 'teapot'"):
        RigEmulator(scene="teapot")
    with pytest.raises(ValueError, match="scene must be a RigScene or the name"):
        RigEmulator(scene=object())


class _Unrenderable(type(make_scene("apple"))):
    def render(self, stage, theta, sensor, random_state=None):
        raise ValueError("the head is inside the apple")


def test_a_scene_that_cannot_render_answers_an_error():
    with RigEmulator(scene=_Unrenderable("apple")) as rig:
        sensor = SensorLink(rig.sensor_port)
        sensor.open()
        with pytest.raises(SensorError, match=r"refused 'TRIG'.*error render the head"):
            sensor.acquire()
        sensor.close()

"""Rig scenes: echoes where independent geometry puts them; JSON round trips."""

import json

import numpy as np
import pytest
from scipy.signal import hilbert

from pdm2learn import _layout
from pdm2learn.acoustics import sound_speed
from pdm2learn.simulation import (
    SCENES,
    FocusedAperture,
    VirtualSensor,
    make_scene,
    scene_from_dict,
)

SENSOR = VirtualSensor(fs=10e6, duration=320e-6)
APERTURE = VirtualSensor(fs=10e6, duration=320e-6, aperture=FocusedAperture())
C = sound_speed(20.0) * 1e-3  # mm/µs


def _rotate(axis, angle, p):
    """Rodrigues' rotation of points p (…, 3) about a unit axis."""
    axis = np.asarray(axis)
    p = np.asarray(p, dtype=float)
    along = np.outer(p @ axis, axis).reshape(p.shape)
    return p * np.cos(angle) + np.cross(axis, p) * np.sin(angle) + along * (
        1 - np.cos(angle)
    )


def _inside(truth, theta):
    """Inside test of the truth's shapes at table angle θ, in the stage frame."""
    n, center = np.asarray(truth["n"]), np.asarray(truth["center"])
    x = np.array([1.0, 0.0, 0.0]) - n[0] * n
    x /= np.linalg.norm(x)
    basis = np.array([x, np.cross(n, x), n])  # object-frame axes, as rows

    def inside(p):
        q = basis @ _rotate(n, -theta, p - center)
        for s in truth["objects"]:
            c = np.asarray(s["center"])
            if s["shape"] == "sphere" and np.linalg.norm(q - c) < s["radius"]:
                return True
            if s["shape"] == "cylinder":
                r = np.hypot(*(q[:2] - c[:2]))
                if r < s["radius"] and 0 <= q[2] - c[2] <= s["height"]:
                    return True
            if s["shape"] == "box":
                local = _rotate([0, 0, 1.0], -s["yaw"], q - c)
                if np.all(np.abs(local) < np.asarray(s["size"]) / 2):
                    return True
        return False

    return inside


def _march(inside, stage, v, t_max=40.0, step=0.02):
    """Distance along the ray to the first point inside, by stepping + bisection."""
    t = 0.0
    while t < t_max:
        if inside(stage + (t + step) * v):
            lo, hi = t, t + step
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if inside(stage + mid * v) else (mid, hi)
            return hi
        t += step
    return np.inf


def _aim(truth, height, standoff, theta=0.0):
    """A head position in front of the scene's surface facing the beam, and its
    distance to that surface by ray marching."""
    v, n, center = (np.asarray(truth[k]) for k in ("v", "n", "center"))
    on_axis = center + height * n
    inside = _inside(truth, theta)
    back = _march(inside, on_axis - 60 * v, v, t_max=60.0)  # from far in front
    stage = on_axis - 60 * v + (back - standoff) * v
    return stage, _march(inside, stage, v)


def _echo_time(wave, fs=10e6):
    """Envelope peak time in µs of the first arrivals (after the reverberation)."""
    env = np.abs(hilbert(wave))
    t = np.arange(wave.size) / fs * 1e6
    window = (t > 40) & (t < 220)  # OA₁ and US₁ from 6 to 20 mm; before OA₂
    k = np.argmax(np.where(window, env, 0))
    return t[k], env[k]


def _check_echo(wave, distance):
    """The echo is at the OA (one way) or US (round trip) time of ``distance``."""
    one_way = (distance + SENSOR.internal_path) / C
    t, peak = _echo_time(wave)
    assert peak > 10 * SENSOR.noise_std
    assert min(abs(t - one_way), abs(t - 2 * one_way)) < 1.0, (t, one_way)


CAST = [s for s in SCENES if s not in
        ("calibration_rig", "copper_wire", "tungsten_wire", "angled_block",
         "materials")]  # fmt: skip


@pytest.mark.parametrize("name", CAST)
@pytest.mark.parametrize("standoff", [8.0, 12.0])
def test_cast_scene_echo_at_marched_distance(name, standoff):
    scene = make_scene(name)
    truth = scene.truth
    height = truth.get("height", _layout.FACE_HEIGHT)
    stage, distance = _aim(truth, height, standoff)
    assert distance == pytest.approx(standoff, abs=0.05)
    _check_echo(scene.render(stage, 0.0, SENSOR, random_state=0), distance)
    far = stage - 40 * np.asarray(truth["v"])  # 48-52 mm away: nothing in range
    assert _echo_time(scene.render(far, 0.0, SENSOR, random_state=0))[1] < 1.0


def test_carousel_presents_each_sample_at_its_angle():
    scene = make_scene("materials", materials=["steel", "aluminium_block", "steel"])
    truth = scene.truth
    assert truth["materials"] == ["steel", "aluminium_block", "steel"]
    for k, theta in enumerate(truth["angles"]):
        stage, distance = _aim(truth, _layout.FACE_HEIGHT, 10.0, theta)
        # the face in front is sample k's, the carousel radius from the axis
        v, n, center = (np.asarray(truth[c]) for c in ("v", "n", "center"))
        hit = stage + distance * v - center
        assert np.linalg.norm(hit - (hit @ n) * n) == pytest.approx(
            _layout.CAROUSEL_RADIUS, abs=0.1
        )
        _, which = scene.cast(stage, theta)[1:]
        assert which[0] == k
        _check_echo(scene.render(stage, theta, SENSOR, random_state=k), distance)


def test_calibration_rig_tip_and_edge_rasters_see_their_own_filament():
    scene = make_scene("calibration_rig")
    truth = scene.truth
    v, n, center = (np.asarray(truth[c]) for c in ("v", "n", "center"))
    tip = np.asarray(truth["tip"])
    for depth in (8.0, 12.0):
        wave = scene.render(tip - depth * v, 0.0, SENSOR, 0)
        _check_echo(wave, depth)
    # the vertical filament, beam aimed at its axis at the edge rows' height
    axis = center + np.array([*truth["edge_offset"], 0.0]) + _layout.EDGE_HEIGHT * n
    near = 10.0 - truth["filament_radius"]
    _check_echo(scene.render(axis - 10.0 * v, 0.0, SENSOR, 0), near)
    # half a turn later the filament stands on the other side of the axis
    opposite = 2 * (center + (axis - center) @ n * n) - axis
    _check_echo(scene.render(opposite - 10.0 * v, np.pi, SENSOR, 0), near)
    assert _echo_time(scene.render(axis - 10.0 * v, np.pi, SENSOR, 0))[1] < 1.0
    # a tip raster 1 mm beside the tip sees neither filament
    assert _echo_time(scene.render(tip - 10 * v + [1.0, 0, 0], 0.0, SENSOR, 0))[1] < 1.0


@pytest.mark.parametrize("name", ["copper_wire", "tungsten_wire"])
def test_wire_on_the_axis(name):
    scene = make_scene(name)
    truth = scene.truth
    v, n = np.asarray(truth["v"]), np.asarray(truth["n"])
    on_wire = np.asarray(truth["position"]) + 40.0 * n
    for d in (9.0, 11.0):  # near surface of the wire the beam axis crosses
        wave = scene.render(on_wire - (d + truth["radius"]) * v, 0.0, APERTURE, 0)
        _check_echo(wave, d)
    with pytest.raises(ValueError, match="needs the aperture beam model"):
        scene.render(on_wire - 10 * v, 0.0, SENSOR, 0)


def test_angled_block_face_through_the_axis():
    scene = make_scene("angled_block")
    truth = scene.truth
    v, n, center = (np.asarray(truth[c]) for c in ("v", "n", "center"))
    stage = center + 20.0 * n - 10.0 * v  # the face contains the axis point
    for theta in (0.0, np.deg2rad(20.0)):
        _check_echo(scene.render(stage, theta, APERTURE, 0), 10.0)
    back = scene.render(stage, np.pi, APERTURE, 0)  # the face turned away
    assert _echo_time(back)[1] < 1.0


def test_round_trip_through_json():
    for name in SCENES:
        scene = make_scene(name)
        text = json.dumps(scene.to_dict())
        again = scene_from_dict(json.loads(text))
        assert again.name == name and again.to_dict() == scene.to_dict()
    custom = make_scene("materials", materials=["glass", "pet"], radius=20.0,
                        v=(0.0, 1.0, 0.0))  # fmt: skip
    again = scene_from_dict(json.loads(json.dumps(custom.to_dict())))
    assert again.truth["materials"] == ["glass", "pet"]
    np.testing.assert_allclose(again.truth["v"], [0.0, 1.0, 0.0])
    assert again.truth["radius"] == 20.0


def test_truth_gives_the_contour_and_the_gauge_center():
    scene = make_scene("apple", center=(235.0, 288.0, 5.0))
    truth = scene.truth
    assert truth["center"][2] == pytest.approx(0.0)
    radii = np.hypot(*np.asarray(truth["contour"]).T)
    np.testing.assert_allclose(radii, 40.0)  # the apple's equator, 40 mm up


def test_scene_errors():
    with pytest.raises(ValueError, match="Unknown scene 'teapot'; choose from"):
        make_scene("teapot")
    with pytest.raises(ValueError, match="object is set by the scene name"):
        make_scene("apple", object="apple")
    with pytest.raises(ValueError, match="must be a mapping with a 'name'"):
        scene_from_dict(["apple"])
    with pytest.raises(ValueError, match="at least 2 samples"):
        make_scene("materials", materials=["steel"])
    with pytest.raises(ValueError, match="Unknown material"):
        make_scene("materials", materials=["steel", "unobtainium"])

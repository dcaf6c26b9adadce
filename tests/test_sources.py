"""Sources: the serial rig on the emulator, the replay of its file, the virtual
rig, the registry."""

import inspect
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pdm2learn.datasets import load_scan
from pdm2learn.hardware import RigEmulator, ScanPlan, SensorError
from pdm2learn.plugins import available, load
from pdm2learn.sources import ReplayRig, SerialRig, Source, VirtualRig

PLAN = ScanPlan.rotary(np.radians([0.0, 90.0, 180.0]), [40.0], x=200.0, y=140.0)
FAST = {"boot_timeout": 2.0, "probe_after": 0.3, "timeout": 3.0}


@pytest.fixture
def recorded(tmp_path):
    with RigEmulator() as rig, SerialRig(
        rig.motion_port, rig.sensor_port, motion_options=FAST, n_samples=400,
        shots_per_point=2,
    ) as source:  # fmt: skip
        summary = source.acquire(PLAN, tmp_path / "a.h5")
    assert summary.complete and summary.n_recorded == 6
    return tmp_path / "a.h5"


def test_builtin_sources_are_registered_like_plugins():
    assert {"serial", "emulated", "virtual", "replay"} <= set(available("sources"))
    assert load("sources", "virtual") is VirtualRig
    assert load("sources", "serial") is SerialRig
    assert issubclass(load("sources", "replay"), Source)
    assert "hardware" in SerialRig.capabilities and "replay" in ReplayRig.capabilities


def test_serial_rig_records_the_shot_table(recorded):
    data = load_scan(recorded)
    shots = data.shots
    assert data.attrs["source"] == "serial"
    np.testing.assert_allclose(shots.theta, np.repeat(PLAN.angles, 2))
    np.testing.assert_allclose(shots[["sx", "sy", "sz"]], [[200.0, 140.0, 40.0]] * 6)
    assert list(shots.repeat) == [0, 1] * 3 and set(shots.kind) == {"object"}
    data.file.close()


def test_replay_writes_the_recording_again(recorded, tmp_path):
    with ReplayRig(recorded) as replay:
        assert replay.plan == PLAN
        summary = replay.acquire(replay.plan, tmp_path / "b.h5")
    assert summary.complete
    a, b = load_scan(recorded), load_scan(tmp_path / "b.h5")
    np.testing.assert_array_equal(np.asarray(a.waveforms), np.asarray(b.waveforms))
    columns = ["shot", "sx", "sy", "sz", "theta", "seq", "t_trigger", "kind"]
    assert a.shots[columns].equals(b.shots[columns])
    assert b.attrs["source"] == "replay" and b.attrs["replayed"] == str(recorded)
    assert b.fs == a.fs and b.waveform_scale == a.waveform_scale
    a.file.close()
    b.file.close()


def test_replay_of_a_shorter_recording_stops_where_it_ends(recorded, tmp_path):
    longer = ScanPlan.rotary(np.radians([0.0, 90.0, 180.0, 270.0]), [40.0],
                             x=200.0, y=140.0)  # fmt: skip
    with ReplayRig(recorded) as replay, pytest.raises(
        SensorError, match="holds no shot 6"
    ):
        list(replay.scan(longer))


def test_a_registered_source_must_be_a_source(monkeypatch):
    from pdm2learn.plugins import PluginLoadError, _registry

    class EntryPoint:
        name, value, group = "odd", "x:Y", "pdm2learn.sources"
        dist = None

        def load(self):
            return dict

    monkeypatch.setattr(_registry, "_discover", lambda group: {"odd": EntryPoint()})
    with pytest.raises(PluginLoadError, match=r"not a subclass of pdm2learn\.sources"):
        load("sources", "odd")


# -- the virtual rig -------------------------------------------------------------

BOTTLE = ScanPlan.object(np.radians(np.arange(0.0, 360.0, 15.0)))  # 24 angles


def test_the_virtual_rig_is_declared_as_a_builtin_source():
    pyproject = Path(__file__).parents[1] / "pyproject.toml"
    declared = tomllib.loads(pyproject.read_text())["project"]["entry-points"]
    assert declared["pdm2learn.sources"]["virtual"] == "pdm2learn.sources:VirtualRig"
    assert VirtualRig.capabilities == {"scene", "resume"}
    emulator = inspect.signature(RigEmulator).parameters
    rig = VirtualRig()
    assert (rig.stage_std, rig.theta_std, rig.temperature) == tuple(
        emulator[k].default for k in ("stage_std", "theta_std", "temperature"))


def test_virtual_rig_records_the_shot_table_and_the_scene(tmp_path):
    with VirtualRig("steel_bottle", shots_per_point=2, n_samples=800) as rig:
        summary = rig.acquire(BOTTLE, tmp_path / "v.h5")
    assert summary.complete and summary.n_recorded == 48
    data = load_scan(tmp_path / "v.h5")
    shots = data.shots
    assert data.attrs["source"] == "virtual"
    assert data.attrs["scene"]["name"] == "steel_bottle"
    assert data.attrs["scene"]["truth"]["material"] == "steel"
    assert data.waveform_scale == 1 / 2048 and data.waveforms.shape == (48, 800)
    assert list(shots.shot) == list(range(48)) and list(shots.repeat) == [0, 1] * 24
    # The read-back is the commanded pose: the positioning errors stay hidden.
    np.testing.assert_array_equal(shots.theta, np.repeat(BOTTLE.angles, 2))
    np.testing.assert_array_equal(shots[["sx", "sy", "sz"]],
                                  np.repeat(BOTTLE.targets, 2, axis=0))  # fmt: skip
    assert (shots.seq.diff().dropna() == 1).all()
    saturated = np.abs(np.asarray(data.waveforms.raw, dtype=int)).max(axis=1) >= 32767
    np.testing.assert_array_equal(shots.clipped, saturated)
    data.file.close()


def test_virtual_waveforms_range_to_the_true_distance(tmp_path):
    from pdm2learn.workflow import fit_ranging

    with VirtualRig("ranging_target", shots_per_point=2) as rig:
        rig.acquire(ScanPlan.ranging(), tmp_path / "ranging.h5")
    ranging = fit_ranging(tmp_path / "ranging.h5")
    with VirtualRig("steel_bottle") as rig:
        rig.acquire(BOTTLE, tmp_path / "bottle.h5")
    data = load_scan(tmp_path / "bottle.h5")
    d_oa = ranging.transform(np.asarray(data.waveforms))[:, 0]
    # The plan stands 10 mm in front of the bottle's nominal surface all round.
    np.testing.assert_allclose(d_oa, BOTTLE.distances, atol=0.1)
    data.file.close()


def _waveforms(path):
    data = load_scan(path)
    waveforms = np.asarray(data.waveforms)
    data.file.close()
    return waveforms


def test_virtual_rig_is_reproducible_by_seed(tmp_path):
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        with VirtualRig("steel_bottle", seed=seed, n_samples=800) as rig:
            rig.acquire(BOTTLE, tmp_path / f"{name}.h5")
    a, b, c = (_waveforms(tmp_path / f"{n}.h5") for n in "abc")
    np.testing.assert_array_equal(a, b)
    assert np.mean(a != c) > 0.5  # another seed: other noise and other errors


def test_virtual_rig_digitises_like_the_emulator(tmp_path):
    # Without positioning errors both rigs render the same poses with the same
    # noise stream: the serial path must deliver the virtual rig's codes.
    plan = ScanPlan.object(np.radians([0.0, 90.0, 180.0]))
    with RigEmulator(scene="steel_bottle", stage_std=0.0, theta_std=0.0) as emu, \
            SerialRig(emu.motion_port, emu.sensor_port, motion_options=FAST,
                      n_samples=800) as serial:  # fmt: skip
        serial.acquire(plan, tmp_path / "emulated.h5")
    with VirtualRig("steel_bottle", stage_std=0.0, theta_std=0.0,
                    n_samples=800) as rig:  # fmt: skip
        rig.acquire(plan, tmp_path / "virtual.h5")
    emulated = _waveforms(tmp_path / "emulated.h5")
    virtual = _waveforms(tmp_path / "virtual.h5")
    assert np.ptp(virtual[:, :700], axis=1).min() > 0.1  # V: echoes, not silence
    np.testing.assert_array_equal(virtual, emulated)


def test_virtual_rig_resumes_an_interrupted_scan(tmp_path):
    path = tmp_path / "v.h5"

    def interrupt(done, total):
        if done == 10:
            raise KeyboardInterrupt

    with VirtualRig("steel_bottle", n_samples=800) as rig:
        with pytest.raises(KeyboardInterrupt):
            rig.acquire(BOTTLE, path, progress=interrupt)
        assert len(load_scan(path).shots) == 10
        summary = rig.acquire(BOTTLE, path, resume=True)
    assert summary.complete and summary.n_recorded == len(BOTTLE)
    data = load_scan(path)
    assert sorted(data.shots.shot) == list(range(len(BOTTLE)))
    np.testing.assert_array_equal(data.shots.theta, BOTTLE.angles)
    data.file.close()
    with VirtualRig("steel_bottle", n_samples=400) as rig, pytest.raises(
        ValueError, match=r"other settings \(n_samples: file 800, now 400"
    ):  # fmt: skip
        rig.acquire(BOTTLE, path, resume=True)


def test_virtual_rig_errors_say_what_to_do(tmp_path):
    with pytest.raises(ValueError, match="must be a RigScene or the name of one"):
        VirtualRig(scene=42).scanner()
    with VirtualRig(fs=1e6) as rig, pytest.raises(
        SensorError, match=r"samples at 2.5e\+06 to 2e\+07 Hz, not fs=1000000.0"
    ):  # fmt: skip
        rig.acquire(BOTTLE, tmp_path / "slow.h5")
    outside = ScanPlan.rotary([0.0], [20.0], x=500.0, y=100.0)
    with VirtualRig() as rig, pytest.raises(ValueError, match="outside the stage's"):
        rig.acquire(outside, tmp_path / "far.h5")

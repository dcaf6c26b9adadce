"""Sources: the serial rig on the emulator, the replay of its file, the registry."""

import numpy as np
import pytest

from pdm2learn.datasets import load_scan
from pdm2learn.hardware import RigEmulator, ScanPlan, SensorError
from pdm2learn.plugins import available, load
from pdm2learn.sources import ReplayRig, SerialRig, Source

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
    assert {"serial", "replay"} <= set(available("sources"))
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

"""Resume only with the same acquisition, and never onto a damaged file."""

import h5py
import numpy as np
import pytest

from pdm2learn.cli import main
from pdm2learn.datasets import ScanFileDamaged, load_scan
from pdm2learn.hardware import Scanner, ScanPlan

ARGV = ["scan", "--emulate", "--angles", "0:360:180", "--z", "40", "--n-samples",
        "1000"]  # fmt: skip


def _run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr().err


@pytest.fixture
def recorded(tmp_path, capsys):
    """A complete two-shot scan recorded at 10 MHz, 1000 samples."""
    path = tmp_path / "scan.h5"
    code, err = _run([*ARGV, "-o", str(path)], capsys)
    assert code == 0 and "2/2 shots" in err
    return path


def test_resume_with_other_settings_names_each_difference(recorded):
    stored = load_scan(recorded)
    plan = ScanPlan.from_json(stored.plan)
    stored.file.close()
    before = recorded.read_bytes()
    scanner = Scanner(None, None, fs=5e6, n_samples=500, n_average=4)
    with pytest.raises(ValueError, match=(
        r"recorded with other settings \(fs_requested: file 10000000 Hz, now "
        r"5000000 Hz; n_samples: file 1000, now 500; n_average: file 1, now 4\); "
        r"resume it with the settings it was started with")):  # fmt: skip
        scanner.acquire(plan, recorded, resume=True)  # refused before the rig
    assert recorded.read_bytes() == before
    same = Scanner(None, None, n_samples=1000).acquire(plan, recorded, resume=True)
    assert same.complete and same.n_recorded == 2  # nothing left to do


def test_cli_prints_the_differences_without_a_traceback(recorded, capsys):
    before = recorded.read_bytes()
    code, err = _run([*ARGV, "-o", str(recorded), "--resume", "--fs", "5e6",
                      "--n-samples", "800"], capsys)  # fmt: skip
    assert code == 1 and "Traceback" not in err
    assert "scan not started:" in err
    assert "fs_requested: file 10000000 Hz, now 5000000 Hz" in err
    assert "n_samples: file 1000, now 800" in err
    assert "holds every shot completed" not in err
    assert recorded.read_bytes() == before


def test_resume_onto_a_damaged_file_stops_and_says_so(recorded, capsys):
    with h5py.File(recorded, "r+") as f:
        f["waveforms"][1] = 0
    code, err = _run([*ARGV, "-o", str(recorded), "--resume"], capsys)
    assert code == 1 and "Traceback" not in err
    assert "1 of 2 shots fail their checksum (rows 1)" in err
    assert "it cannot be continued" in err
    plan = ScanPlan.rotary(np.radians([0.0, 180.0]), [40], x=200.0, y=140.0)
    with pytest.raises(ScanFileDamaged, match="cannot be continued"):
        Scanner(None, None, n_samples=1000).acquire(plan, recorded, resume=True)


def test_a_sensor_with_another_gain_is_refused_before_a_shot_is_written(tmp_path):
    from pdm2learn.hardware import (
        Faults,
        GcodeMotion,
        RigEmulator,
        RigError,
        SensorLink,
        Turntable,
    )

    def scanner(rig):
        motion = GcodeMotion(rig.motion_port, boot_timeout=2.0, probe_after=0.3,
                             resend_ok_wait=0.1, timeout=3.0)  # fmt: skip
        table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
        return Scanner(motion, SensorLink(rig.sensor_port), table, n_samples=500)

    plan = ScanPlan.rotary(np.radians([0.0, 90.0, 180.0, 270.0]), [40], x=200,
                           y=140)  # fmt: skip
    path = tmp_path / "gain.h5"
    with RigEmulator("stock", faults=Faults(disconnect_after=4)) as rig:
        first = scanner(rig)
        with pytest.raises(RigError):
            first.acquire(plan, path)
        first.motion.close()
        first.sensor.close()
    partial = load_scan(path)
    n = len(partial.shot)
    partial.file.close()
    assert 0 < n < 4
    with h5py.File(path, "r+") as f:  # as if recorded with another input range
        f.attrs["waveform_scale"] = 2 * f.attrs["waveform_scale"]
    with RigEmulator("stock") as rig:
        second = scanner(rig)
        with pytest.raises(ValueError, match=r"\(waveform_scale: file [\d.e-]+ "
                           r"V/code, now [\d.e-]+ V/code\)"):  # fmt: skip
            second.acquire(plan, path, resume=True)
        second.motion.close()
        second.sensor.close()
    data = load_scan(path)
    assert len(data.shot) == n and data.integrity.n_intact == n
    data.file.close()

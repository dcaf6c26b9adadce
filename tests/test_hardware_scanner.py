"""Scanner end to end on the emulated rig: plans, faults, resume, SIGKILL."""

import os
import signal
import subprocess
import sys
import textwrap
import time
import zlib

import h5py
import numpy as np
import pytest

from pdm2learn.datasets import load_scan
from pdm2learn.hardware import (
    Faults,
    GcodeMotion,
    RigDisconnected,
    RigEmulator,
    RigError,
    Scanner,
    ScanPlan,
    SensorLink,
    Turntable,
)

FAST = {"boot_timeout": 2.0, "probe_after": 0.3, "resend_ok_wait": 0.1, "timeout": 3.0}
OBJECT = ScanPlan.rotary(np.linspace(0, 2 * np.pi, 8, endpoint=False), [30, 60],
                         x=200, y=140)  # fmt: skip


def _scanner(rig, **kw):
    motion = GcodeMotion(rig.motion_port, **FAST)
    sensor = SensorLink(rig.sensor_port, timeout=0.5, trigger_timeout=0.5)
    table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
    return Scanner(motion, sensor, table, n_samples=2000, **kw)


def _check_intact(rig, data):
    sent = {
        e["seq"]: e["crc"] for e in rig.events("sensor_frame") if e["crc"] is not None
    }
    raw = data.waveforms.raw
    for i, seq in enumerate(data.seq):
        assert zlib.crc32(raw[i].astype("<i2").tobytes()) == sent[int(seq)]


def test_calibration_plan_end_to_end(tmp_path):
    plan = ScanPlan.calibration(
        tip_depths=(7.0, 13.0), tip_span=0.1, tip_step=0.1, edge_rows=2,
        row_span=0.1, row_step=0.1, angles=[0.0, np.pi / 2],
    )  # fmt: skip
    with RigEmulator("marlin2") as rig:
        summary = _scanner(rig, shots_per_point=2).acquire(plan, tmp_path / "cal.h5")
        data = load_scan(tmp_path / "cal.h5")
        shots = data.shots
        assert summary.complete and summary.n_recorded == 32 == len(data.waveforms)
        np.testing.assert_array_equal(shots.frame, np.repeat([0, 1, 2, 3], 8))
        np.testing.assert_array_equal(shots.row, np.tile(np.repeat([0, 1], 4), 4))
        assert list(shots.kind) == ["tip"] * 16 + ["edge"] * 16
        np.testing.assert_allclose(
            shots[["sx", "sy", "sz"]], shots[["target_sx", "target_sy", "target_sz"]]
        )
        np.testing.assert_allclose(shots.theta[-8:], np.pi / 2)
        assert np.isnan(shots.distance).all() and (shots.label == "").all()
        assert data.fs == 10e6 and data.temperature == 20.0
        assert data.sensor["model"] == "PDM2-DAQ-EMU"
        assert data.motion_firmware["FIRMWARE_NAME"].startswith("Marlin 2.1")
        assert ScanPlan.from_json(data.plan) == plan and data.software_version
        assert data.waveforms[0].shape == (2000,) and data.time[-1] == 1999e-7
        _check_intact(rig, data)
        data.file.close()


def test_object_scan_with_faults(tmp_path):
    faults = Faults(corrupt_rx=0.01, corrupt_tx=0.01, resend_storm=0.02,
                    frame_corrupt=0.08, frame_drop=0.03, frame_garbage=0.1,
                    frame_truncate=0.05)  # fmt: skip
    with RigEmulator("stock", faults=faults, seed=11) as rig:
        scanner = _scanner(rig)
        summary = scanner.acquire(OBJECT, tmp_path / "obj.h5")
        data = load_scan(tmp_path / "obj.h5")
        assert summary.complete and len(data.waveforms) == 16
        _check_intact(rig, data)
        faulted = [e["seq"] for e in rig.events("sensor_frame")
                   if e["fault"] and e["crc"] is not None]  # fmt: skip
        assert faulted and set(faulted) <= set(data.lost_frames.tolist())
        moves = [
            e["text"] for e in rig.events("motion_exec") if e["text"][:4] == "G1 X"
        ]
        assert len(moves) == len(OBJECT)  # every move exactly once
        np.testing.assert_allclose(data.shots.theta, OBJECT.angles)
        data.file.close()


@pytest.mark.parametrize("fault", ["disconnect_after", "reset_after"])
def test_interrupted_scan_resumes(tmp_path, fault):
    path = tmp_path / "scan.h5"
    with RigEmulator("stock", faults=Faults(**{fault: 6})) as rig:
        scanner = _scanner(rig)
        with pytest.raises(RigError):
            scanner.acquire(OBJECT, path)
        scanner.sensor.close()
        scanner.motion.close()
    data = load_scan(path)
    n = len(data.waveforms)  # the 6th G1 (stage or table) fails: 3 points done
    assert n == 3 and list(data.shot) == list(range(n))
    data.file.close()
    with h5py.File(path, "a", libver="latest") as f:  # as if killed mid-append
        f["shot"].resize(n + 1, axis=0)
        f["shot"][n] = n
    with pytest.raises(FileExistsError, match="pass resume=True"):
        _scanner(rig).acquire(OBJECT, path)
    with RigEmulator("stock") as rig2:
        summary = _scanner(rig2).acquire(OBJECT, path, resume=True)
        assert summary.complete and summary.n_recorded == 16
        other = r"recorded with other settings \(plan: file ScanPlan"
        with pytest.raises(ValueError, match=other):
            _scanner(rig2).acquire(OBJECT.raster([1], [1], 1), path, resume=True)
    data = load_scan(path)
    assert list(data.shot) == list(range(16))
    data.file.close()


_CHILD = """
import sys
import numpy as np
from pdm2learn.hardware import GcodeMotion, ScanPlan, Scanner, SensorLink, Turntable
motion = GcodeMotion(sys.argv[1], boot_timeout=2.0)
sensor = SensorLink(sys.argv[2])
table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
plan = ScanPlan.rotary(np.linspace(0, 6, 120), [50], x=200, y=140)
Scanner(motion, sensor, table, n_samples=2000).acquire(plan, sys.argv[3])
"""


def test_sigkill_leaves_every_completed_shot(tmp_path):
    path = tmp_path / "killed.h5"
    with RigEmulator("stock", time_scale=0.05) as rig:
        child = subprocess.Popen(
            [sys.executable, "-c", textwrap.dedent(_CHILD), rig.motion_port,
             rig.sensor_port, str(path)],
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 60
            while len(rig.events("sensor_exec")) < 40 and time.monotonic() < deadline:
                assert child.poll() is None, "the scan process ended early"
                time.sleep(0.05)
        finally:
            os.kill(child.pid, signal.SIGKILL)
            child.wait(timeout=10)
        waveforms_sent = [e for e in rig.events("sensor_frame") if e["crc"] is not None]
        data = load_scan(path)
        n = len(data.waveforms)
        assert 10 <= n <= len(waveforms_sent) < 120
        assert n >= len(waveforms_sent) - 1  # at most the shot in flight is missing
        _check_intact(rig, data)
        data.file.close()
    with RigEmulator("stock") as rig2:  # the killed file resumes
        motion = GcodeMotion(rig2.motion_port, **FAST)
        sensor = SensorLink(rig2.sensor_port)
        table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
        plan = ScanPlan.rotary(np.linspace(0, 6, 120), [50], x=200, y=140)
        summary = Scanner(motion, sensor, table, n_samples=2000).acquire(
            plan, path, resume=True
        )
        assert summary.complete


def test_disconnect_error_names_the_port(tmp_path):
    with RigEmulator("stock", faults=Faults(disconnect_after=2)) as rig:
        scanner = _scanner(rig)
        with pytest.raises(RigDisconnected, match="pts"):
            scanner.acquire(OBJECT, tmp_path / "d.h5")


def test_cli_scan_emulated_and_resume(tmp_path, capsys):
    from pdm2learn.cli import build_parser, main

    out = tmp_path / "cli.h5"
    argv = ["scan", "--emulate", "--angles", "0:360:90", "--z", "40,50",
            "--n-samples", "1000", "-o", str(out)]  # fmt: skip
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "8/8 shots" in err and "shots/s" in err
    assert main(argv) == 1  # exists: refuses without --resume
    assert "scan not started:" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0
    data = load_scan(out)
    assert len(data.waveforms) == 8
    data.file.close()
    args = build_parser().parse_args(["emulate", "--faults", '{"corrupt_rx": 0.5}'])
    assert args.faults == {"corrupt_rx": 0.5}


def test_pdm2_emulate_serves_until_interrupted():
    child = subprocess.Popen(
        [sys.executable, "-c", "from pdm2learn.cli import main; main()", "emulate",
         "--time-scale", "0"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        motion = child.stdout.readline().split()
        sensor = child.stdout.readline().split()
        assert motion[0] == "motion:" and sensor[0] == "sensor:"
        with GcodeMotion(motion[1], **FAST) as m, SensorLink(sensor[1]) as s:
            m.move_to(x=5)
            assert s.acquire().samples.shape == (3200,)
    finally:
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=10)
    assert child.returncode == 0
    assert "motion_exec G1 X5.000" in out and "sensor_exec TRIG" in out


def test_an_impossible_feedrate_is_refused_before_the_rig_moves(tmp_path):
    # Refused before homing (no port is even needed): nothing is sent, no file.
    scanner = Scanner(None, None, None, feedrate=float("inf"))
    plan = ScanPlan.rotary([0.0], z=[40.0], x=200.0, y=140.0)
    with pytest.raises(ValueError, match="feedrate must be a finite speed > 0"):
        scanner.acquire(plan, tmp_path / "scan.h5")
    assert not (tmp_path / "scan.h5").exists()


def test_an_output_folder_that_does_not_exist_is_refused_before_the_rig_moves(tmp_path):
    scanner = Scanner(None, None, None)
    plan = ScanPlan.rotary([0.0], z=[40.0], x=200.0, y=140.0)
    with pytest.raises(ValueError, match=r"the folder .* does not exist; create it"):
        scanner.acquire(plan, tmp_path / "missing" / "scan.h5")

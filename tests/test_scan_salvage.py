"""Resume with salvage: keep a damaged file's intact shots, re-record the rest.

Ground truth is a clean scan of the same plan on the emulated rig: after
salvage and resume the file holds exactly the clean scan's shot set, the
kept shots unchanged, the re-recorded ones at their planned poses.
"""

import os
import shutil
import stat
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from pdm2learn.datasets import ScanFileDamaged, load_scan
from pdm2learn.datasets._scan import ScanWriter
from pdm2learn.exceptions import SalvageWarning
from pdm2learn.hardware import (
    GcodeMotion,
    RigEmulator,
    Scanner,
    ScanPlan,
    SensorLink,
    Turntable,
    Waveform,
)

FAST = {"boot_timeout": 2.0, "probe_after": 0.3, "resend_ok_wait": 0.1, "timeout": 3.0}
# 24 shots of 10000 samples: 13 waveforms a chunk, so the file holds two
# waveform chunks and a cut into the second keeps the first.
PLAN = ScanPlan.rotary(np.radians(np.arange(0, 360, 30)), [40, 60], x=200, y=140)
N_SAMPLES = 10000


def _acquire(path, **kw):
    with RigEmulator("stock") as rig:
        motion = GcodeMotion(rig.motion_port, **FAST)
        sensor = SensorLink(rig.sensor_port)
        table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
        scanner = Scanner(motion, sensor, table, n_samples=N_SAMPLES)
        try:
            return scanner.acquire(PLAN, path, **kw)
        finally:
            motion.close()
            sensor.close()


def _columns(path):
    data = load_scan(path)
    shots = data.shots
    out = {"shot": shots["shot"].to_numpy(), "plan": data.plan,
           "target": shots[["target_sx", "target_sy", "target_sz"]].to_numpy(),
           "position": shots[["sx", "sy", "sz"]].to_numpy(),
           "angle": shots["theta"].to_numpy()}  # fmt: skip
    out["waveforms"] = np.asarray(data.waveforms)
    out["n_intact"] = data.integrity.n_intact
    data.file.close()
    return out


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    path = tmp_path_factory.mktemp("clean") / "clean.h5"
    assert _acquire(path).complete
    return path


@pytest.fixture
def copy(clean, tmp_path):
    path = tmp_path / "scan.h5"
    shutil.copy(clean, path)
    os.chmod(path, 0o640)
    return path


def _assert_salvaged_and_completed(path, clean, kept):
    """The file holds the clean scan's shot set and plan; ``kept`` shots unchanged."""
    before, after = _columns(clean), _columns(path)
    assert after["n_intact"] == len(PLAN)
    assert sorted(after["shot"]) == list(before["shot"]) == list(range(len(PLAN)))
    assert after["plan"] == before["plan"]
    order = np.argsort(after["shot"])
    np.testing.assert_array_equal(after["target"][order], before["target"])
    np.testing.assert_allclose(after["position"][order], before["position"])
    np.testing.assert_allclose(after["angle"][order], before["angle"], atol=1e-9)
    # Kept shots come first, in their order, as they were recorded.
    np.testing.assert_array_equal(after["shot"][: len(kept)], kept)
    np.testing.assert_array_equal(after["waveforms"][: len(kept)],
                                  before["waveforms"][kept])  # fmt: skip
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert sorted(p.name for p in path.parent.iterdir()) == ["scan.h5", "scan.h5.lock"]


def test_torn_shots_in_the_middle_are_dropped_and_recorded_again(copy, clean):
    with h5py.File(copy, "r+") as f:
        f["waveforms"][5, 100:200] = 0  # torn under the writer's feet
        f["sx"][9] = 0.0
    before = copy.read_bytes()
    with pytest.raises(ScanFileDamaged, match=(
            r"2 of 24 shots fail their checksum \(rows 5, 9\)\); it cannot be "
            r"continued\. 22 shot\(s\) are intact: resume with salvage=True "
            r"\(pdm2 scan --resume --salvage\)")):  # fmt: skip
        _acquire(copy, resume=True)
    assert copy.read_bytes() == before  # refused: nothing changed
    with pytest.warns(SalvageWarning, match=r"rewritten with its 22 intact shot\(s\), "
                      r"2 dropped"):  # fmt: skip
        summary = _acquire(copy, resume=True, salvage=True)
    assert summary.complete and summary.n_recorded == 24
    kept = [i for i in range(24) if i not in (5, 9)]
    _assert_salvaged_and_completed(copy, clean, kept)
    after = load_scan(copy)
    np.testing.assert_array_equal(after.shot[22:], [5, 9])  # recorded in plan order
    after.file.close()


def test_a_truncated_tail_is_cut_off_and_recorded_again(copy, clean):
    with h5py.File(copy, "r") as f:
        second = f["waveforms"].id.get_chunk_info(1).byte_offset
        rows = f["waveforms"].chunks[0]
    row_bytes = 2 * N_SAMPLES
    os.truncate(copy, second + 5 * row_bytes + 100)  # in shot rows + 5
    with pytest.raises(ScanFileDamaged, match=r"truncated: \d+ bytes on disk.*"
                       r"--salvage"):  # fmt: skip
        _acquire(copy, resume=True)
    with pytest.warns(UserWarning, match=rf"its {rows + 5} intact shot\(s\)"):
        assert _acquire(copy, resume=True, salvage=True).complete
    _assert_salvaged_and_completed(copy, clean, list(range(rows + 5)))


def test_a_file_without_readable_structures_is_refused_even_with_salvage(
    copy, monkeypatch
):
    from pdm2learn.datasets import _scan

    monkeypatch.setattr(_scan, "_CHECK_SECONDS", 3.0)
    os.truncate(copy, 20000)  # the object headers are gone
    before = copy.read_bytes()
    with pytest.raises(ScanFileDamaged, match=r"unreadable.*cannot be salvaged "
                       r"either; restore it from a copy"):  # fmt: skip
        ScanWriter.open(copy, salvage=True)
    assert copy.read_bytes() == before


# Salvage in a child process that dies at a chosen step (SIGKILL-like _exit).
_DIES = """
import os, sys
from pdm2learn.datasets import _scan
from pdm2learn.datasets._scan import ScanWriter
step = sys.argv[2]
if step == "before-rename":
    _scan.os.replace = lambda *a: os._exit(9)
else:  # after the rename, before the folder is synced
    real = _scan._fsync
    _scan._fsync = lambda p: os._exit(9) if os.path.isdir(p) else real(p)
ScanWriter.open(sys.argv[1], salvage=True)
"""


@pytest.mark.parametrize("step", ["before-rename", "after-rename"])
def test_dying_mid_salvage_leaves_one_complete_file(copy, clean, step):
    with h5py.File(copy, "r+") as f:
        f["waveforms"][3] = 7
    before = copy.read_bytes()
    child = subprocess.run([sys.executable, "-c", textwrap.dedent(_DIES), str(copy),
                            step], timeout=60)  # fmt: skip
    assert child.returncode == 9
    if step == "before-rename":
        assert copy.read_bytes() == before  # the old file, untouched
        (tmp,) = copy.parent.glob(".scan.h5.*.tmp")  # the finished copy, not used
        tmp.unlink()
    else:  # the new file, complete: only the intact shots
        assert not list(copy.parent.glob(".scan.h5.*.tmp"))
        data = load_scan(copy)
        assert data.integrity.n_intact == 23 and 3 not in data.shot
        data.file.close()
    if step == "before-rename":
        with pytest.warns(UserWarning, match="23 intact shot"):
            assert _acquire(copy, resume=True, salvage=True).complete
    else:  # already salvaged: only the missing shot is recorded
        assert _acquire(copy, resume=True).complete
    _assert_salvaged_and_completed(copy, clean, [i for i in range(24) if i != 3])


def test_scan_records_only_the_given_indices():
    with RigEmulator("stock") as rig:
        motion = GcodeMotion(rig.motion_port, **FAST)
        sensor = SensorLink(rig.sensor_port)
        scanner = Scanner(motion, sensor, n_samples=500, shots_per_point=2)
        plan = ScanPlan.raster([200, 210, 220], [40], 140)
        shots = list(scanner.scan(plan, indices=[1, 2, 5]))
        motion.close()
        sensor.close()
    assert [(s.shot, s.point, s.repeat) for s in shots] == [(1, 0, 1), (2, 1, 0),
                                                            (5, 2, 1)]  # fmt: skip
    np.testing.assert_allclose([s.position[0] for s in shots], [200, 210, 220])
    # Each shot carries the sensor's waveform as delivered, with its metadata.
    assert all(isinstance(s.waveform, Waveform) for s in shots)
    assert [s.waveform.samples.shape for s in shots] == [(500,)] * 3
    assert len({s.waveform.seq for s in shots}) == 3


@pytest.mark.parametrize("size", [1, 8, 20, 47])
def test_a_cut_inside_the_superblock_is_named(clean, tmp_path, size):
    path = tmp_path / "cut.h5"
    path.write_bytes(clean.read_bytes()[:size])
    cut = rf"truncated: {size} bytes on disk, inside its HDF5 superblock\); no shot"
    with pytest.raises(ScanFileDamaged, match=cut):
        load_scan(path)

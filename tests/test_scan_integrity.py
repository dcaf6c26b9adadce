"""Damaged scan files: truncation and zeroed bytes are found, never returned as data.

Ground truth is what was written: every test keeps the waveforms it wrote and
checks that each shot ``load_scan`` returns is one of them, unchanged.
"""

import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from pdm2learn.datasets import ScanFileDamaged, load_scan
from pdm2learn.datasets import _scan as scan_module
from pdm2learn.datasets._scan import ScanWriter
from pdm2learn.exceptions import SalvageWarning

N_SHOTS, N_SAMPLES = 300, 1000



def _record(path):
    """Write the 300 shots of ``_expected`` to ``path``; returns the open writer."""
    fields = {"shot": ("i8", ()), "angle": ("f8", ()),
              "waveforms": ("i2", (N_SAMPLES,))}  # fmt: skip
    writer = ScanWriter(path, fields, {"fs": 10e6, "waveform_scale": 1.0})
    for i, wave in enumerate(_expected()):
        writer.append({"shot": i, "angle": i / 100, "waveforms": wave})
    return writer


# As SIGKILL after the last shot: HDF5 never closes, the file stays marked open.
_KILLED = """
import os, sys
sys.path.insert(0, sys.argv[2])
from test_scan_integrity import _record
_record(sys.argv[1])
os._exit(0)
"""


def _expected():
    rng = np.random.default_rng(0)
    return rng.integers(-3000, 3000, (N_SHOTS, N_SAMPLES))


@pytest.fixture(scope="module", params=["closed", "killed"])
def written(request, tmp_path_factory):
    """A 300-shot file whose writer closed it, or was killed after the last shot."""
    path = tmp_path_factory.mktemp("scan") / f"{request.param}.h5"
    if request.param == "closed":
        _record(path).close()
    else:
        subprocess.run([sys.executable, "-c", _KILLED, str(path),
                        os.path.dirname(__file__)], check=True, timeout=60)  # fmt: skip
    return path


@pytest.fixture
def fast_deadline(monkeypatch):
    """A 3 s check deadline: a hang in HDF5 costs a test 3 s, not 10."""
    monkeypatch.setattr(scan_module, "_CHECK_SECONDS", 3.0)


def _assert_only_written_shots(data, expected):
    """Every returned shot equals the written shot its ``shot`` number names."""
    waves = np.asarray(data.waveforms)
    assert len(waves) == len(data.shot) == data.integrity.n_intact
    np.testing.assert_array_equal(waves, expected[data.shot])
    np.testing.assert_array_equal(data.angle, data.shot / 100)


def test_an_intact_file_reports_every_shot(written):
    data = load_scan(written)
    assert data.integrity.n_intact == N_SHOTS and data.integrity.n_dropped == 0
    assert data.integrity.checksummed and not data.integrity.truncated
    _assert_only_written_shots(data, _expected())
    data.file.close()


@pytest.mark.parametrize("percent", [1, 10, 50, 75, 99])
def test_truncated_file_is_refused_and_salvage_returns_only_intact_shots(
    written, tmp_path, percent, fast_deadline
):
    path = tmp_path / "cut.h5"
    shutil.copy(written, path)
    size = path.stat().st_size
    os.truncate(path, size * percent // 100)
    with pytest.raises(ScanFileDamaged, match=rf"truncated: {size * percent // 100} "
                       rf"bytes on disk, {size} recorded"):  # fmt: skip
        load_scan(path)
    try:
        with pytest.warns(UserWarning, match=r"intact shot\(s\), \d+ dropped"):
            data = load_scan(path, salvage=True)
    except ScanFileDamaged as exc:  # the structures were in the lost part
        assert "unreadable" in str(exc) and "restore it from a copy" in str(exc)
        return
    # Whatever survives is exact (the cut may have taken only HDF5's own
    # structures at the end, and no shot).
    assert data.integrity.truncated
    _assert_only_written_shots(data, _expected())
    if percent == 99:
        assert data.integrity.n_intact >= 0.9 * N_SHOTS
    data.file.close()


@pytest.mark.parametrize("where", [0.0005, 0.01, 0.5, 0.995])
def test_zeroed_bytes_are_found_or_harmless(written, tmp_path, where, fast_deadline):
    # 0.05 %: HDF5's own structures (reading them loops forever in HDF5);
    # 1 % and 50 %: shots; 99.5 %: the end (structures or unused space).
    path = tmp_path / "zeroed.h5"
    shutil.copy(written, path)
    with open(path, "r+b") as f:
        f.seek(int(path.stat().st_size * where))
        f.write(bytes(4096))
    try:
        data = load_scan(path)
    except ScanFileDamaged as exc:
        if "unreadable" in str(exc):
            assert "restore it from a copy" in str(exc)
            return
        assert "fail their checksum" in str(exc)
        with pytest.warns(UserWarning, match="dropped"):
            data = load_scan(path, salvage=True)
    # Returned without complaint, or salvaged: never a changed shot.
    _assert_only_written_shots(data, _expected())
    data.file.close()


def _write(path, n=6, samples=4):
    fields = {"shot": ("i8", ()), "waveforms": ("i2", (samples,))}
    waves = np.arange(n * samples, dtype="i2").reshape(n, samples)
    with ScanWriter(path, fields, {"fs": 1e6}) as w:
        for i in range(n):
            w.append({"shot": i, "waveforms": waves[i]})
    return waves


def test_a_torn_shot_is_named_and_salvage_skips_it(tmp_path):
    path = tmp_path / "torn.h5"
    waves = _write(path)
    with h5py.File(path, "r+") as f:
        f["waveforms"][2] = 0  # bytes lost under the writer's feet
        f["shot"][4] = 40
    with pytest.raises(ScanFileDamaged, match=r"2 of 6 shots fail their checksum "
                       r"\(rows 2, 4\)\); 4 shot\(s\) are intact; load_scan\(path, "
                       r"salvage=True\) returns them"):  # fmt: skip
        load_scan(path)
    with pytest.warns(SalvageWarning, match=r"its 4 intact shot\(s\), 2 dropped"):
        data = load_scan(path, salvage=True)
    np.testing.assert_array_equal(data.shot, [0, 1, 3, 5])
    np.testing.assert_array_equal(data.integrity.damaged, [2, 4])
    wf = data.waveforms
    assert wf.shape == (4, 4) and len(wf) == 4
    np.testing.assert_array_equal(np.asarray(wf), waves[[0, 1, 3, 5]])
    np.testing.assert_array_equal(wf[2], waves[3])
    np.testing.assert_array_equal(wf[-1, 1:3], waves[5, 1:3])
    np.testing.assert_array_equal(wf[[3, 0]], waves[[5, 0]])
    np.testing.assert_array_equal(wf[1:3, ::2], waves[[1, 3], ::2])
    np.testing.assert_array_equal(wf[..., 0], waves[[0, 1, 3, 5], 0])
    assert wf[[]].shape == (0, 4)
    data.file.close()


def test_appending_to_a_damaged_file_is_refused(tmp_path):
    path = tmp_path / "torn.h5"
    _write(path)
    with h5py.File(path, "r+") as f:
        f["waveforms"][1] = 0
    before = path.read_bytes()
    with pytest.raises(ScanFileDamaged, match=r"it cannot be continued\. 5 shot\(s\) "
                       r"are intact"):  # fmt: skip
        ScanWriter.open(path)
    assert path.read_bytes() == before


def test_appending_to_a_truncated_file_is_refused(written, tmp_path):
    path = tmp_path / "cut.h5"
    shutil.copy(written, path)
    os.truncate(path, path.stat().st_size - 1000)  # perhaps no shot lost
    before = path.read_bytes()
    with pytest.raises(ScanFileDamaged, match=r"\(truncated: \d+ bytes on disk"):
        ScanWriter.open(path)  # holding the lock itself, it knows no writer is live
    assert path.read_bytes() == before


def test_files_without_checksums_load_but_cannot_be_salvaged_when_cut(
    tmp_path, fast_deadline
):
    path = tmp_path / "v1.h5"
    with h5py.File(path, "w", libver="latest") as f:  # the version-1 layout
        f.attrs["format"], f.attrs["format_version"] = "pdm2learn-scan", 1
        waves = np.ones((50, 2000), "i2")
        f.create_dataset("waveforms", data=waves, maxshape=(None, 2000))
        f.create_dataset("lost_frames", shape=(0,), maxshape=(None,), dtype="u4")
    data = load_scan(path)
    assert len(data.waveforms) == 50 and not data.integrity.checksummed
    data.file.close()
    os.truncate(path, path.stat().st_size // 2)
    with pytest.raises(ScanFileDamaged, match="restore it from a copy"):
        load_scan(path, salvage=True)


def test_odd_files_get_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such scan file"):
        load_scan(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not hdf5 at all, just text" * 4)
    with pytest.raises(ValueError, match="not HDF5: no superblock"):
        load_scan(tmp_path / "text.h5")
    (tmp_path / "empty.h5").write_bytes(b"")
    with pytest.raises(ValueError, match="not HDF5: no superblock"):
        load_scan(tmp_path / "empty.h5")

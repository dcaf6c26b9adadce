"""Fault and abuse cases, fast ones; the long runs are benchmarks/bench_faults.py.

Correct outcomes: a damaged file is refused with ScanFileDamaged naming the
damage, salvage returns exactly the shots the damage did not touch, random
bytes are a ValueError naming the file, a second writer is refused, and no
call hangs. The slow test runs the benchmark's reduced sweep of every class.
"""

import importlib.util
import os
from pathlib import Path

import h5py
import numpy as np
import pytest

from pdm2learn.datasets import ScanFileDamaged, ScanFileInUse, load_scan, load_ts
from pdm2learn.datasets._scan import ScanWriter

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_faults.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_faults", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench = _bench()


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return bench.record(tmp_path_factory.mktemp("faults") / "clean.h5")


def test_zeroed_and_flipped_shot_bytes_are_traced_to_their_shots(clean, tmp_path):
    original = clean.read_bytes()
    spans = bench.shot_bytes(clean)
    waves = [s for s in spans if s[1] - s[0] == 2 * bench.N_SAMPLES]
    (start, _, first), (_, stop, last) = waves[40], waves[42]
    block = bytearray(original)
    block[start + 10 : stop - 10] = bytes(stop - start - 20)  # rows 40–42, zeroed
    block[waves[100][0] + 5] ^= 0xFF  # one bit pattern in row 100
    path = tmp_path / "damaged.h5"
    path.write_bytes(bytes(block))
    with pytest.raises(ScanFileDamaged, match=r"4 of 300 shots fail their checksum "
                       r"\(rows 40, 41, 42, 100\)"):  # fmt: skip
        load_scan(path)
    row = bench.Row("zeroed")
    changed = np.flatnonzero(np.frombuffer(path.read_bytes(), np.uint8)
                             != np.frombuffer(original, np.uint8))  # fmt: skip
    bench.judge(path, changed, spans, row)
    assert (row.cases, row.failures, row.lost) == (1, 0, 0)
    with pytest.warns(UserWarning, match="296 intact"):
        data = load_scan(path, salvage=True)
    assert set(range(300)) - set(data.shot.tolist()) == {first, 41, last, 100}
    data.file.close()


def test_a_truncated_checksum_chunk_drops_every_shot_but_names_it(clean, tmp_path):
    with h5py.File(clean, "r") as f:
        at = f["crc32"].id.get_chunk_info(0).byte_offset
    path = tmp_path / "cut.h5"
    path.write_bytes(clean.read_bytes()[: at + 8 * 100])  # checksums of 100 shots
    row = bench.Row("truncation")
    lost_bytes = np.arange(at + 800, clean.stat().st_size)
    bench.judge(path, lost_bytes, bench.shot_bytes(clean), row)
    assert (row.failures, row.lost) == (0, 0)


@pytest.mark.parametrize("head", [b"", b"\x89HDF\r\n\x1a\n", b"@data\n"])
def test_random_bytes_are_a_value_error_naming_the_file(tmp_path, head):
    rng = np.random.default_rng(len(head))
    path = tmp_path / "random.bin"
    path.write_bytes(head + rng.integers(0, 256, 3000, dtype=np.uint8).tobytes())
    for load in (load_scan, load_ts):
        with pytest.raises(ValueError, match=str(path)):
            load(path)
    with pytest.raises(ValueError, match=r"not UTF-8 text \(byte 0x"):
        load_ts(path)


def test_a_raw_h5py_writer_is_refused_while_a_scan_writes(tmp_path):
    path = tmp_path / "live.h5"
    with ScanWriter(path, bench.FIELDS, {}) as writer:
        writer.append({"shot": 0, "angle": 0.0, "waveforms": np.ones(1000)})
        for locking in (True, False):
            with pytest.raises(OSError, match="Unable to synchronously open file"):
                h5py.File(path, "r+", locking=locking)
        with pytest.raises(ScanFileInUse):
            ScanWriter.open(path)
        writer.append({"shot": 1, "angle": 0.0, "waveforms": np.ones(1000)})
    data = load_scan(path)
    assert list(data.shot) == [0, 1] and data.integrity.n_intact == 2
    data.file.close()


def test_bytes_written_under_a_live_writer_are_caught(tmp_path):
    path = tmp_path / "live.h5"
    with ScanWriter(path, bench.FIELDS, {}) as writer:
        for i in range(3):
            writer.append({"shot": i, "angle": 0.0, "waveforms": np.full(1000, i)})
        with h5py.File(path, "r", swmr=True) as f:
            at = f["waveforms"].id.get_chunk_info(0).byte_offset + 2 * 1000
        fd = os.open(path, os.O_WRONLY)
        os.pwrite(fd, b"\xff" * 8, at)  # into shot 1, behind the writer's back
        os.close(fd)
        writer.append({"shot": 3, "angle": 0.0, "waveforms": np.full(1000, 3)})
    try:
        data = load_scan(path)  # the writer's chunk cache wrote shot 1 again
    except ScanFileDamaged as exc:
        assert "(rows 1)" in str(exc)
        with pytest.warns(UserWarning, match="3 intact"):
            data = load_scan(path, salvage=True)
    for shot, wave in zip(data.shot, np.asarray(data.waveforms), strict=True):
        np.testing.assert_array_equal(wave, shot)
    data.file.close()


@pytest.mark.slow
def test_the_reduced_fault_sweep_loses_nothing():
    rows = bench.run(quick=True)
    table = {r.fault: (r.cases, r.failures, r.lost) for r in rows}
    assert all(cases > 0 and failures == 0 and lost == 0
               for cases, failures, lost in table.values()), table  # fmt: skip
    assert sum(r.acknowledged for r in rows) > 0

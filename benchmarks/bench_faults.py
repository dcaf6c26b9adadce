"""Fault and abuse suite for scan files and the serial links: long runs.

Each fault class is tried on many cases; a case fails if its outcome is not
the correct one (below), if a call outlives its deadline, or if a shot that
was acknowledged is lost. Printed per class: cases tried, failures, shots
acknowledged, shots lost (must be 0).

Ground truth is what was written: a 300-shot scan file whose waveforms are
known, and the byte range of every shot's chunk data in it (HDF5's chunk
index), so each damaged byte is traced to the shot it belongs to.

* truncation (every k bytes, and every 4 bytes inside the superblock) and
  zeroed / flipped byte ranges: ``load_scan`` refuses the file with
  ``ScanFileDamaged`` (a ``ValueError``) or returns every shot unchanged;
  ``load_scan(salvage=True)`` returns only unchanged shots and, when the
  damage touched only shot data, every shot it did not touch. Damage to
  HDF5's own structures may make the file unsalvageable: then it is refused.
  "Acknowledged" here is every written shot, "lost" a returned shot that
  differs or an untouched shot not returned from a readable file.
* concurrent writers: two writer processes at once (one is refused with
  ``ScanFileInUse``, the other's shots are all there), a resume while a writer
  runs (refused, nothing changed), a raw h5py writer while a writer runs
  (HDF5's own lock refuses it; with locking off it scribbles on a shot, which
  the checksums then catch).
* SIGKILL of a process scanning the emulated rig at a random shot: every shot
  its progress callback acknowledged is in the file, unchanged, and a resume
  completes the plan with exactly its shot set.
* chatty / streaming / garbage ports: ``GcodeMotion.connect``, ``move_to``,
  ``SensorLink.open`` and ``acquire`` against a pty peer sending a random mix
  of noise, lines, endless lines and frames: each call returns or raises its
  ``RigError`` within its documented bound (plus 1 s).
* random bytes given to ``load_scan`` and ``load_ts``: a ``ValueError`` that
  names the file, within the check deadline.

Run::

    .venv/bin/python benchmarks/bench_faults.py           # every case (minutes)
    .venv/bin/python benchmarks/bench_faults.py --quick   # reduced, < 1 min
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from pdm2learn.datasets import ScanFileDamaged, ScanFileInUse, _scan, load_scan, load_ts
from pdm2learn.datasets._scan import ScanWriter

N_SHOTS, N_SAMPLES = 300, 1000
FIELDS = {"shot": ("i8", ()), "angle": ("f8", ()), "waveforms": ("i2", (N_SAMPLES,))}
SLACK = 1.0  # s beyond a call's bound
# HDF5 on a damaged structure can spin until the check's deadline; a shorter
# deadline than the default 10 s keeps the sweep short without changing what
# is checked (no intact file takes a tenth of it).
CHECK_SECONDS = 2.0
TESTS = Path(__file__).resolve().parent.parent / "tests"


@dataclass
class Row:
    fault: str
    cases: int = 0
    failures: int = 0
    acknowledged: int = 0
    lost: int = 0

    def case(self, ok, acknowledged=0, lost=0):
        self.cases += 1
        self.failures += int(not ok or lost > 0)
        self.acknowledged += acknowledged
        self.lost += lost


def expected():
    return np.random.default_rng(0).integers(-3000, 3000, (N_SHOTS, N_SAMPLES))


def record(path):
    with ScanWriter(path, FIELDS, {"fs": 10e6, "waveform_scale": 1.0}) as writer:
        for i, wave in enumerate(expected()):
            writer.append({"shot": i, "angle": i / 100, "waveforms": wave})
    return path


def shot_bytes(path):
    """``(start, stop, row)`` of every written row's bytes in every per-shot dataset."""
    spans = []
    with h5py.File(path, "r") as f:
        for name, ds in f.items():
            if name == "lost_frames":
                continue
            row = ds.dtype.itemsize * int(np.prod(ds.shape[1:], dtype=int))
            for i in range(ds.id.get_num_chunks()):
                info = ds.id.get_chunk_info(i)
                first = info.chunk_offset[0]
                for r in range(first, min(first + ds.chunks[0], len(ds))):
                    start = info.byte_offset + (r - first) * row
                    spans.append((start, start + row, r))
    return spans


def judge(path, changed, spans, row):
    """Score one damaged copy; ``changed`` are the byte offsets that differ."""
    hit, covered = set(), np.zeros(len(changed), bool)
    for start, stop, r in spans:
        inside = (changed >= start) & (changed < stop)
        if inside.any():
            hit.add(r)
            covered |= inside
    data_only = bool(covered.all())
    truth, ok, lost = expected(), True, 0
    t0 = time.monotonic()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = load_scan(path, salvage=True)
    except ScanFileDamaged as exc:
        ok = "restore it from a copy" in str(exc) and str(path) in str(exc)
        lost = 0 if not data_only else N_SHOTS - len(hit)
    except ValueError as exc:  # not HDF5 any more: named as such
        ok = str(path) in str(exc)
        lost = 0 if not data_only else N_SHOTS - len(hit)
    else:
        shots = data.shot
        waves = np.asarray(data.waveforms)
        data.file.close()
        wrong = int((waves != truth[shots]).any(axis=1).sum())
        missing = len(set(range(N_SHOTS)) - hit - set(shots.tolist()))
        lost = wrong + (missing if data_only else 0)
    ok &= time.monotonic() - t0 < CHECK_SECONDS + 10 + SLACK
    row.case(ok, N_SHOTS, lost)


def damage_cases(clean, work, cuts, ranges, rng):
    """Truncation at ``cuts``, then ``ranges`` zeroed and flipped ranges."""
    size = clean.stat().st_size
    original = np.frombuffer(clean.read_bytes(), np.uint8)
    spans = shot_bytes(clean)
    rows = {k: Row(k) for k in ("truncation", "zeroed bytes", "flipped bytes")}
    path = work / "damaged.h5"
    for cut in cuts:
        shutil.copy(clean, path)
        os.truncate(path, cut)
        judge(path, np.arange(cut, size), spans, rows["truncation"])
    for _ in range(ranges):
        for kind in ("zeroed bytes", "flipped bytes"):
            start = int(rng.integers(0, size))
            length = int(rng.choice([1, 16, 512, 4096]))
            block = original.copy()
            part = block[start : start + length]
            part[:] = 0 if kind == "zeroed bytes" else part ^ 0xFF
            path.write_bytes(block.tobytes())
            judge(path, np.flatnonzero(block != original), spans, rows[kind])
    return list(rows.values())


_WRITER = """
import sys, time
from pdm2learn.datasets import ScanFileInUse
from pdm2learn.datasets._scan import ScanWriter
fields = {"shot": ("i8", ()), "angle": ("f8", ()), "waveforms": ("i2", (1000,))}
try:
    w = ScanWriter(sys.argv[1], fields, {})
except ScanFileInUse:
    sys.exit(3)
for i in range(int(sys.argv[2])):
    w.append({"shot": i, "angle": 0.0, "waveforms": [i % 1000] * 1000})
    print("ack", i, flush=True)
    time.sleep(float(sys.argv[3]))
w.close()
"""


def _writer(path, n, pause):
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(_WRITER), str(path), str(n),
         str(pause)], stdout=subprocess.PIPE, text=True,
    )  # fmt: skip


def _acks(child):
    out, _ = child.communicate(timeout=120)
    return [int(line.split()[1]) for line in out.splitlines()]


def _intact(path, acked, damaged=()):
    """Acknowledged shots returned unchanged (salvage), and how many are missing."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = load_scan(path, salvage=True)
    shots, waves = data.shot, np.asarray(data.waveforms)
    data.file.close()
    wrong = sum(int((waves[k] != shots[k] % 1000).any()) for k in range(len(shots)))
    missing = len(set(acked) - set(shots.tolist()) - set(damaged))
    return wrong + missing


def concurrent_cases(work, n_cases, rng):
    row = Row("concurrent writers")
    for case in range(n_cases):
        path = work / f"busy{case}.h5"
        kind = (0, 2, 1)[case % 3]  # a reduced run tries the first two
        if kind == 0:  # two writer processes at once
            a, b = _writer(path, 20, 0.05), _writer(path, 20, 0.05)
            codes_acks = [(c, _acks(c)) for c in (a, b)]
            codes = sorted(c.returncode for c, _ in codes_acks)
            acked = max((acks for _, acks in codes_acks), key=len)
            ok = codes == [0, 3] or codes == [0, 0]  # [0, 0]: one after the other
            lost = _intact(path, acked)
            row.case(ok, len(acked), lost)
        else:
            child = _writer(path, 30, 0.02)
            child.stdout.readline()  # the first shot is in
            time.sleep(float(rng.uniform(0, 0.2)))
            ok, scribbled = True, ()
            if kind == 1:  # resume while it writes: refused
                try:
                    ScanWriter.open(path)
                    ok = False
                except ScanFileInUse:
                    pass
            else:  # a raw writer: h5py is refused, bytes written under it are not
                for locking in (True, False):
                    try:
                        with h5py.File(path, "r+", locking=locking):
                            ok = False
                    except OSError:
                        pass
                with h5py.File(path, "r", swmr=True) as f:
                    ds = f["waveforms"]
                    k = int(rng.integers(0, len(ds)))
                    at = ds.id.get_chunk_info(0).byte_offset + k * 2 * N_SAMPLES
                fd = os.open(path, os.O_WRONLY)
                os.pwrite(fd, b"\xff" * 20, at)
                os.close(fd)
                scribbled = (k,)
            acks = [0, *_acks(child)]
            ok &= child.returncode == 0
            try:
                lost = _intact(path, acks, scribbled)
            except ScanFileDamaged as exc:  # structures destroyed by the scribbler
                lost, ok = 0, ok and bool(scribbled) and "restore" in str(exc)
            row.case(ok, len(acks), lost)
    return row


_SCANNER = """
import sys
import numpy as np
from pdm2learn.hardware import GcodeMotion, ScanPlan, Scanner, SensorLink, Turntable
motion = GcodeMotion(sys.argv[1], boot_timeout=2.0)
sensor = SensorLink(sys.argv[2])
table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
plan = ScanPlan.rotary(np.linspace(0, 6, 60), [50], x=200, y=140)
Scanner(motion, sensor, table, n_samples=2000).acquire(
    plan, sys.argv[3], resume=sys.argv[4] == "resume",
    progress=lambda done, total: print("ack", done, flush=True))
"""


def _rig_scanner(rig):
    from pdm2learn.hardware import GcodeMotion, Scanner, SensorLink, Turntable

    motion = GcodeMotion(rig.motion_port, boot_timeout=2.0, probe_after=0.3,
                         resend_ok_wait=0.1, timeout=3.0)  # fmt: skip
    sensor = SensorLink(rig.sensor_port)
    table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
    return Scanner(motion, sensor, table, n_samples=2000)


def _kill_after(rig, path, n_acks, mode):
    child = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(_SCANNER), rig.motion_port,
         rig.sensor_port, str(path), mode], stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    done = 0
    try:
        for line in child.stdout:
            done = int(line.split()[1])
            if done >= n_acks:
                break
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    return done


def sigkill_cases(work, n_cases, rng):
    from pdm2learn.hardware import RigEmulator, ScanPlan

    plan = ScanPlan.rotary(np.linspace(0, 6, 60), [50], x=200, y=140)
    row = Row("SIGKILL while scanning")
    for case in range(n_cases):
        path = work / f"killed{case}.h5"
        first, second = sorted(rng.choice(np.arange(2, 58), 2, replace=False))
        ok = True
        with RigEmulator("stock", time_scale=0.02, seed=case) as rig:
            done = _kill_after(rig, path, int(first), "new")
            kept = load_scan(path)
            acked = np.asarray(kept.waveforms)[:done]
            ok &= list(kept.shot[:done]) == list(range(done))
            kept.file.close()
            done2 = _kill_after(rig, path, int(second), "resume")
        data = load_scan(path)
        lost = int((np.asarray(data.waveforms)[:done] != acked).any(axis=1).sum())
        lost += max(0, done2 - data.integrity.n_intact)
        data.file.close()
        with RigEmulator("stock") as rig:
            scanner = _rig_scanner(rig)
            ok &= scanner.acquire(plan, path, resume=True).complete
            scanner.motion.close()
            scanner.sensor.close()
        data = load_scan(path)
        ok &= sorted(data.shot.tolist()) == list(range(60))
        lost += int((np.asarray(data.waveforms)[:done] != acked).any(axis=1).sum())
        data.file.close()
        row.case(ok, max(done, done2), lost)
    return row


def serial_cases(n_cases, rng):
    sys.path.insert(0, str(TESTS))
    from test_serial_deadlines import Peer, every, frames, noise, ok_to_everything

    from pdm2learn.hardware import GcodeMotion, RigError, SensorLink
    from pdm2learn.hardware._frames import KIND_LOG, KIND_REPLY

    def mixed(seed):
        parts = [noise(seed=seed), every(0.005, b"T:21.30 /0.00 B:21.30\n"),
                 lambda: b"X" * 2048, every(0.01, b"start\n"),
                 frames(KIND_LOG, "adc ready"), frames(KIND_REPLY, "ok", tag=60000),
                 lambda: b""]  # fmt: skip
        pick = np.random.default_rng(seed)
        return lambda: parts[pick.integers(len(parts))]() or b""

    row = Row("chatty / garbage serial ports")
    for case in range(n_cases):
        call = case % 4
        seed = int(rng.integers(2**31))
        if call == 0:
            motion = GcodeMotion("", boot_timeout=0.4, handshake_timeout=0.3)
            bound, run = 0.4 + 3 * 0.3, motion.connect
        elif call == 2:
            link = SensorLink("", timeout=0.3, retries=1)
            bound, run = 2 * 0.3, link.open
        with Peer(talk=mixed(seed) if call in (0, 2) else None,
                  answer=ok_to_everything if call == 1 else None) as peer:
            if call == 0:
                motion.port = peer.port
            elif call == 2:
                link.port = peer.port
            elif call == 1:  # a command after a good connect
                motion = GcodeMotion(peer.port, boot_timeout=0.2, timeout=0.8,
                                     probe_after=0.2).connect()  # fmt: skip
                peer.answer, peer.talk = (lambda line: b""), mixed(seed)
                bound, run = 0.8, lambda motion=motion: motion.move_to(x=1)
            else:  # acquisition after a good open: TRIG starts the mix
                def answer(line, peer=peer, seed=seed):
                    tag, verb = line.decode(errors="replace").split()[:2]
                    if verb == "TRIG":
                        peer.talk = mixed(seed)
                        return b""
                    return encode(KIND_REPLY, 0, "ok model=peer", tag=int(tag))

                from pdm2learn.hardware import encode_frame as encode

                peer.answer = answer
                link = SensorLink(peer.port, timeout=0.5, trigger_timeout=0.4,
                                  retries=1)  # fmt: skip
                link.open()
                bound, run = 2 * 0.4, link.acquire
            t0 = time.monotonic()
            try:
                run()
                ok = True  # the mix happened to answer: fine, if in time
            except RigError:
                ok = True
            except Exception:  # any other error is a failure
                ok = False
            ok &= time.monotonic() - t0 < bound + SLACK
            (motion if call in (0, 1) else link).close()
        row.case(ok)
    return row


def random_file_cases(work, n_cases, rng):
    row = Row("random bytes to load_scan / load_ts")
    signature = b"\x89HDF\r\n\x1a\n"
    for case in range(n_cases):
        body = rng.integers(0, 256, int(rng.integers(0, 20000)), dtype=np.uint8)
        head = [b"", signature, signature + b"\x00\x08\x08\x00",
                b"@problemName x\n@data\n"][case % 4]
        path = work / f"random{case}"
        path.write_bytes(head + body.tobytes())
        for load in (load_scan, load_ts):
            t0 = time.monotonic()
            try:
                load(path)
                ok = False  # random bytes are never a valid file
            except ValueError as exc:
                ok = str(path) in str(exc)
            except Exception:  # any other error is a failure
                ok = False
            row.case(ok and time.monotonic() - t0 < CHECK_SECONDS + 10 + SLACK)
    return row


def run(quick=False, seed=0, verbose=False):
    """Every fault class; returns the table's rows."""
    rng = np.random.default_rng(seed)
    _scan._CHECK_SECONDS = CHECK_SECONDS
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        clean = record(work / "clean.h5")
        size = clean.stat().st_size
        step = size // (6 if quick else 40)
        cuts = [*range(0, 64, 16 if quick else 4), *range(64, size, step)]
        steps = [
            lambda: damage_cases(clean, work, cuts, 3 if quick else 25, rng),
            lambda: [concurrent_cases(work, 2 if quick else 6, rng)],
            lambda: [sigkill_cases(work, 1 if quick else 4, rng)],
            lambda: [serial_cases(4 if quick else 40, rng)],
            lambda: [random_file_cases(work, 8 if quick else 100, rng)],
        ]
        rows = []
        for step in steps:
            t = time.monotonic()
            rows += step()
            if verbose:
                print(f"  {rows[-1].fault}: {time.monotonic() - t:.0f} s", flush=True)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    t0 = time.monotonic()
    rows = run(args.quick, args.seed, verbose=True)
    print(f"{'fault class':38s} {'cases':>6s} {'failures':>8s} {'acknowledged':>12s} "
          f"{'lost':>5s}")  # fmt: skip
    for r in rows:
        print(f"{r.fault:38s} {r.cases:6d} {r.failures:8d} {r.acknowledged:12d} "
              f"{r.lost:5d}")  # fmt: skip
    print(f"run time {time.monotonic() - t0:.0f} s")
    return int(any(r.failures or r.lost for r in rows))


if __name__ == "__main__":
    sys.exit(main())

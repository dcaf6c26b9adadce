"""Host-side parsing speed of the sensor-link frames (target >= 50 MB/s).

The USB full-speed link carries about 1 MB/s, so the parser must be far
faster. Run: ``python benchmarks/bench_hardware.py``.
"""

import time

import numpy as np

from pdm2learn.hardware import FrameParser, encode_frame
from pdm2learn.hardware._frames import KIND_WAVEFORM


def bench(n_frames=400, n_samples=10_000, chunk=16_384, corrupt_every=0, repeats=5):
    rng = np.random.default_rng(0)
    wave = rng.integers(-2000, 2000, n_samples).astype("<i2")
    stream = bytearray()
    for i in range(n_frames):
        frame = bytearray(encode_frame(KIND_WAVEFORM, i, wave, fs_hz=10_000_000))
        if corrupt_every and i % corrupt_every == 0:
            frame[100] ^= 1
        stream += frame
    stream = bytes(stream)
    best = np.inf
    for _ in range(repeats):
        parser = FrameParser()
        t0 = time.perf_counter()
        for k in range(0, len(stream), chunk):
            parser.feed(stream[k : k + chunk])
        best = min(best, time.perf_counter() - t0)
    return len(stream) / best / 1e6, parser


if __name__ == "__main__":
    for label, kw in [
        ("clean, 16 kB reads", {}),
        ("clean, 1 kB reads", {"chunk": 1024}),
        ("clean, 64 kB reads", {"chunk": 65536}),
        ("1 frame in 10 corrupted", {"corrupt_every": 10}),
    ]:
        rate, parser = bench(**kw)
        print(f"{label:26s} {rate:8.1f} MB/s  frames={parser.frames} "
              f"crc_errors={parser.crc_errors} lost={parser.lost}")  # fmt: skip

"""Shots per second of the simulated sources side by side: virtual vs emulated.

Both run the same 200-shot ``ScanPlan.object()`` round the steel bottle
(n_samples 3200 at fs 10 MHz, one shot per point) through the same Scanner:
``VirtualRig`` on in-process devices, ``EmulatedRig`` through the serial code
and the pty emulator (time_scale 0). Two figures per source: ``acquire`` (into
a scan file, one flushed and checksummed write per shot) and ``scan`` (the
shots only: the devices' cost). The sources run alternately, ``--repeats``
times, and the ratios of their best rates are printed.
"""

import argparse
import os
import tempfile
import time

import numpy as np


def rates(source_class, n_points):
    """Shots/s of ``acquire`` into a file and of ``scan`` alone."""
    from pdm2learn.hardware import ScanPlan

    plan = ScanPlan.object(np.linspace(0.0, 2 * np.pi, n_points, endpoint=False))
    with tempfile.TemporaryDirectory() as tmp, source_class("steel_bottle") as rig:
        rig.scanner().prepare()  # start the emulator outside the timings
        start = time.perf_counter()
        summary = rig.acquire(plan, os.path.join(tmp, "scan.h5"))
        acquired = time.perf_counter() - start
        start = time.perf_counter()
        n_shots = sum(1 for _ in rig.scan(plan))
        scanned = time.perf_counter() - start
    assert summary.complete and n_shots == n_points
    return n_points / acquired, n_points / scanned


def main():
    from pdm2learn.sources import EmulatedRig, VirtualRig

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n-points", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    sources = {"virtual": VirtualRig, "emulated": EmulatedRig}
    runs = {name: [] for name in sources}
    for _ in range(args.repeats):
        for name, source_class in sources.items():
            runs[name].append(rates(source_class, args.n_points))
    best = {}
    for name, r in runs.items():
        best[name] = np.max(r, axis=0)
        for j, what in enumerate(("acquire", "scan")):
            figures = " ".join(f"{x[j]:6.1f}" for x in r)
            print(f"{name:9s} {what:8s} {figures} shots/s (best {best[name][j]:.1f})")
    ratio = best["virtual"] / best["emulated"]
    print(f"virtual / emulated: acquire {ratio[0]:.2f}x, scan {ratio[1]:.2f}x")


if __name__ == "__main__":
    main()

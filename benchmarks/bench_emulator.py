"""Shots per second of an emulated scan (Scanner + RigEmulator, time_scale 0).

Runs ``ScanPlan.rotary`` (n_samples 3200 at fs 10 MHz, one shot per point)
round the steel bottle on the emulated rig and prints shots/s. To compare two
source trees side by side in one run, pass them with ``--trees``: each is put
first on ``PYTHONPATH`` of a child process, alternately, ``--repeats`` times.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time


def run(n_points):
    import numpy as np

    from pdm2learn.hardware import (
        GcodeMotion,
        RigEmulator,
        Scanner,
        ScanPlan,
        SensorLink,
        Turntable,
    )

    # 10 mm in front of the steel bottle (radius 35 mm) on the default axis
    plan = ScanPlan.rotary(
        np.linspace(0, 2 * np.pi, n_points, endpoint=False), [100.0],
        x=235.21, y=243.17,
    )  # fmt: skip
    import pdm2learn.hardware as hardware

    if hasattr(hardware, "Scene"):  # a tree from before the simulation scenes
        bottle = hardware.Scene(center=(235.21, 288.17), a=35.0, b=35.0,
                                z_top=250.0, material="steel")  # fmt: skip
        rig = RigEmulator("stock", scene=bottle)
    else:
        rig = RigEmulator("stock", scene="steel_bottle")
    with rig, tempfile.TemporaryDirectory() as tmp:
        motion = GcodeMotion(rig.motion_port, boot_timeout=2.0)
        sensor = SensorLink(rig.sensor_port)
        table = Turntable.from_config({"wiring": "extruder"}, motion=motion)
        scanner = Scanner(motion, sensor, table, fs=10e6, n_samples=3200)
        start = time.perf_counter()
        scanner.acquire(plan, os.path.join(tmp, "scan.h5"))
        elapsed = time.perf_counter() - start
        motion.close()
        sensor.close()
    return n_points / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n-points", type=int, default=200)
    parser.add_argument("--trees", nargs="*", default=[])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    if not args.trees:
        print(f"{run(args.n_points):.1f} shots/s")
        return
    rates = {tree: [] for tree in args.trees}
    for _ in range(args.repeats):
        for tree in args.trees:
            env = dict(os.environ, PYTHONPATH=tree)
            out = subprocess.run(
                [sys.executable, __file__, "--n-points", str(args.n_points)],
                env=env, capture_output=True, text=True,
            )  # fmt: skip
            if out.returncode:
                print(f"{tree}: run failed:\n{out.stderr[-2000:]}", file=sys.stderr)
                continue
            rates[tree].append(float(out.stdout.split()[0]))
    for tree, r in rates.items():
        best = f" (best {max(r):.1f})" if r else ""
        print(f"{tree}: {' '.join(f'{x:.1f}' for x in r)} shots/s{best}")


if __name__ == "__main__":
    main()

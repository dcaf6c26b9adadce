"""Calibration benchmark: accuracy vs noise / frames / angles, Table I, timing.

Run: ``.venv/bin/python benchmarks/bench_calibration.py``. Monte-Carlo over
seeds on centre-point tables drawn by the virtual rig (the paper's design by
default), then the joint fit timed on 10,000 centre points.
"""

import time

import numpy as np

from pdm2learn.calibration import TurntableCalibrator
from pdm2learn.simulation import CalibrationRig


def _errors(cal, truth):
    def angle(a, b):
        return np.degrees(np.arccos(np.clip(abs(a @ b), 0, 1)))

    e = cal.center_ - truth["center"]
    perp = np.linalg.norm(e - (e @ truth["n"]) * truth["n"])
    return angle(cal.v_, truth["v"]), angle(cal.n_, truth["n"]), perp


def monte_carlo(rig, seeds=100, **layout):
    out = []
    for seed in range(seeds):
        points = rig.centers(random_state=seed, **layout)
        out.append(_errors(TurntableCalibrator().fit(points), rig.truth))
    return np.median(out, axis=0)


def main():
    rig = CalibrationRig()
    cal = TurntableCalibrator().fit(rig.centers(random_state=0))
    sd = np.sqrt(np.diag(cal.covariance_))
    print("Table I analogue (one run, ± 1σ from the joint fit's covariance)")
    for name, value, err in (
        ("v", cal.v_, sd[0:3]), ("n", cal.n_, sd[3:6]),
        ("X_R (mm)", cal.center_, sd[6:9]),
    ):  # fmt: skip
        cells = "; ".join(f"{x:9.4f}±{s:.4f}" for x, s in zip(value, err, strict=True))
        print(f"  {name:9s} [{cells}]")
    print("  truth v", np.round(rig.truth["v"], 4), " n", np.round(rig.truth["n"], 4))
    print("\nmedian errors: v (deg), n (deg), X_R ⊥ n (mm)")
    for scale in (0.5, 1.0, 2.0, 4.0):
        med = monte_carlo(
            rig, stage_std=0.01 * scale, depth_std=0.015 * scale,
            theta_std=np.deg2rad(0.05) * scale,
        )  # fmt: skip
        print(f"  noise × {scale:3.1f}: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    for rows in (3, 7, 14, 28):
        med = monte_carlo(rig, edge_rows=rows)
        print(f"  {rows:2d} rows/edge frame: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    for depths in ((7.0, 13.0), (7.0, 7.5, 12.5, 13.0), tuple(np.linspace(7, 13, 8))):
        med = monte_carlo(rig, tip_depths=depths)
        print(f"  {len(depths)} tip frames: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    for angles in ((0, np.pi / 6), (0, np.pi / 2), (0, np.pi), (0, np.pi / 2, np.pi)):
        med = monte_carlo(rig, angles=angles)
        label = ", ".join(f"{np.degrees(a):.0f}°" for a in angles)
        print(f"  angles {label:14s}: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    big = rig.centers(
        angles=np.linspace(0, 2 * np.pi, 10, endpoint=False), edge_rows=1000,
        row_spacing=0.01, random_state=0,
    )  # fmt: skip
    start = time.perf_counter()
    TurntableCalibrator().fit(big)
    elapsed = time.perf_counter() - start
    print(f"\njoint fit of {len(big)} centre points: {elapsed:.3f} s")


if __name__ == "__main__":
    main()

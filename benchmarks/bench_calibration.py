"""Calibration benchmark: accuracy vs noise / frames / angles, Table I, timing.

Run: ``.venv/bin/python benchmarks/bench_calibration.py``. The Table I analogue
from a simulated rig run (waveforms up), then Monte-Carlo medians over seeds of
:func:`pdm2learn.experiments.calibration_experiment` (the paper's design by
default), then the joint fit timed on 10,000 centre points.
"""

import time

import numpy as np

from pdm2learn import workflow
from pdm2learn.calibration import TurntableCalibrator, center_points
from pdm2learn.datasets import make_calibration
from pdm2learn.experiments import (
    calibration_experiment,
    calibration_table,
    format_calibration_table,
)
from pdm2learn.experiments._calibration import calibration_errors, fit_ranging
from pdm2learn.simulation import CalibrationRig

ERRORS = ["v_error", "n_error", "center_error"]


def medians(**design):
    results = calibration_experiment(seeds=100, **design)
    return results.loc[results["fit"] == "joint", ERRORS].median().to_numpy()


def coverage(seeds=40):
    """RMS error / RMS reported σ over the waveform chain, per centre weighting."""
    ranging = fit_ranging(random_state=1000)
    raws = []
    for seed in range(seeds):
        data = make_calibration(mode="waveforms", random_state=seed)
        raws.append((workflow.calibrate(data, ranging).raw, data.truth))
    print(f"\ncoverage over {seeds} seeds (waveforms): RMS error / RMS reported σ")
    print("  weighting    v      n      X_R ⊥ n   (v deg, n deg, X_R mm)")
    for weighting in ("amplitude", "excess"):
        errors, stds = [], []
        for raw, truth in raws:
            cal = TurntableCalibrator().fit(center_points(raw, weighting=weighting))
            errors.append(calibration_errors(cal.v_, cal.n_, cal.center_, truth))
            cov = cal.covariance_
            stds.append([np.sqrt(np.trace(cov[b:b + 3, b:b + 3])) for b in (0, 3, 6)])
        stds = np.array(stds) * [np.degrees(1), np.degrees(1), 1.0]
        ratio = np.sqrt((np.square(errors)).mean(0) / (stds**2).mean(0))
        rms = np.sqrt(np.square(errors).mean(0))
        print(f"  {weighting:10s} " + " ".join(f"{r:6.2f}" for r in ratio)
              + "   RMS error " + " ".join(f"{e:.4f}" for e in rms))  # fmt: skip


def main():
    coverage()
    rig = CalibrationRig()
    print(format_calibration_table(calibration_table(random_state=0), rig.truth))
    results = calibration_experiment(seeds=100)
    summary = results.groupby("fit")[ERRORS].median()
    print("\npaper design, 100 seeds: median errors v (deg), n (deg), X_R ⊥ n (mm)")
    print(summary[ERRORS].to_string(float_format=lambda x: f"{x:.4f}"))
    joint = results[results["fit"] == "joint"]
    rms = np.sqrt((joint[ERRORS] ** 2).mean()).to_numpy()
    reported = np.sqrt((joint[["v_std", "n_std", "center_std"]] ** 2).mean())
    print("  joint RMS error    ", np.round(rms, 4))
    print("  joint reported std ", np.round(reported.to_numpy(), 4))
    print("\nmedian errors: v (deg), n (deg), X_R ⊥ n (mm)")
    for scale in (0.5, 1.0, 2.0, 4.0):
        med = medians(
            stage_std=0.01 * scale, depth_std=0.015 * scale,
            theta_std=np.deg2rad(0.05) * scale,
        )  # fmt: skip
        print(f"  noise × {scale:3.1f}: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    for rows in (3, 7, 14, 28):
        med = medians(edge_rows=rows)
        print(f"  {rows:2d} rows/edge frame: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    for depths in ((7.0, 13.0), (7.0, 7.5, 12.5, 13.0), tuple(np.linspace(7, 13, 8))):
        med = medians(tip_depths=depths)
        print(f"  {len(depths)} tip frames: {med[0]:.3f} {med[1]:.3f} {med[2]:.4f}")
    for angles in ((0, np.pi / 6), (0, np.pi / 2), (0, np.pi), (0, np.pi / 2, np.pi)):
        med = medians(angles=angles)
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

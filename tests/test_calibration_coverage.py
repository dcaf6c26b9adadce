"""Coverage of the calibration's reported uncertainty over the full waveform chain.

Each seed simulates the paper's rig run (waveforms), ranges it with one
ranging fit, extracts centre points and fits the turntable; the RMS error of
v, n (deg) and X_R ⊥ n (mm) against the rig's hidden truth must match the RMS
of the σ the joint fit reports.
"""

import numpy as np
import pytest

from pdm2learn import workflow
from pdm2learn.datasets import make_calibration
from pdm2learn.experiments._calibration import calibration_errors, fit_ranging


def reported_std(covariance):
    blocks = (slice(0, 3), slice(3, 6), slice(6, 9))
    std = [np.sqrt(np.trace(covariance[b, b])) for b in blocks]
    return np.degrees(std[0]), np.degrees(std[1]), std[2]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("seeds", "sensor_params"), [(40, {}), (20, {"energy_jitter": 0.06})]
)
def test_reported_sigma_covers_the_waveform_chain_error(seeds, sensor_params):
    # The amplitude noise is estimated from each scan, so a noisier laser
    # must widen the reported σ by itself.
    ranging = fit_ranging(random_state=1000)
    errors, stds = [], []
    for seed in range(seeds):
        data = make_calibration(mode="waveforms", random_state=seed, **sensor_params)
        cal = workflow.calibrate(data, ranging).calibrator
        errors.append(calibration_errors(cal.v_, cal.n_, cal.center_, data.truth))
        stds.append(reported_std(cal.covariance_))
    rms_error = np.sqrt(np.mean(np.square(errors), axis=0))
    ratio = rms_error / np.sqrt(np.mean(np.square(stds), axis=0))
    assert np.all((ratio >= 0.8) & (ratio <= 1.25)), ratio

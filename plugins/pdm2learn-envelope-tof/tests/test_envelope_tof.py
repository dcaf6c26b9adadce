"""Tests of the envelope ToF plugin: pdm2learn's contract checks and its own
behaviour, using only pdm2learn's public API."""

import numpy as np
import pytest
from pdm2learn_envelope_tof import EnvelopeToF

from pdm2learn.datasets import make_ranging
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.tof import CrossCorrelationToF
from pdm2learn.utils.estimator_checks import parametrize_with_checks

# scikit-learn's checks feed a few samples a row: windows of a few samples.
TINY = {"fs": 1e6, "oa_window": (0.0, 4e-6), "us_window": (0.0, 4e-6)}


@parametrize_with_checks([EnvelopeToF()], sklearn_params=lambda est: TINY)
def test_keeps_the_tof_stage_contract(estimator, check):
    check(estimator)


@pytest.fixture(scope="module")
def shots():
    data = make_ranging(random_state=0)
    X = BandPassFilter(fs=data.fs).fit_transform(data.waveforms)
    return X, data.distance, data.fs


def test_reads_the_pulses_where_cross_correlation_does(shots):
    X, distance, fs = shots
    envelope = EnvelopeToF(fs=fs).fit(X, distance)
    builtin = CrossCorrelationToF(fs=fs).fit(X, distance)
    # The same windows, found by the public helper.
    for modality in ("oa", "us"):
        np.testing.assert_allclose(
            envelope.windows_[modality], builtin.windows_[modality]
        )
    # Both refer a pulse to its envelope peak: they agree to a few tenths of
    # a µs on every shot (0.1 mm one way), and on average to a few ns.
    lag = envelope.transform(X) - builtin.transform(X)
    assert np.all(np.abs(np.median(lag, axis=0)) < 5e-9), np.median(lag, axis=0)
    assert np.all(lag.std(axis=0) < 0.1e-6) and np.abs(lag).max() < 0.3e-6


def test_quality_falls_with_the_signal(shots):
    X, distance, fs = shots
    fitted = EnvelopeToF(fs=fs).fit(X, distance)
    clear = fitted.estimate(X[:6])
    noisy = fitted.estimate(X[:6] + np.random.default_rng(0).normal(
        scale=3 * X.std(), size=X[:6].shape))  # fmt: skip
    for modality in ("oa", "us"):
        assert clear[f"quality_{modality}"].min() > 0.8
        assert (noisy[f"quality_{modality}"] < clear[f"quality_{modality}"]).all()


@pytest.mark.parametrize(
    ("params", "match"),
    [
        (
            {"window_margin": 5.0},
            r"The 'window_margin' parameter of EnvelopeToF must be a float in the "
            r"range \[0, 0.0001\] in seconds \(s\), typically 5e-06 s. Got 5.0",
        ),
        (
            {"min_peak_ratio": 0.5},
            r"The 'min_peak_ratio' parameter of EnvelopeToF must be a float in the "
            r"range \[1.0, inf\). Got 0.5 instead.",
        ),
        (
            {"oa_window": (50.0, 90.0)},
            r"The 'oa_window' parameter of EnvelopeToF must be a \(start, stop\) "
            r"pair in seconds \(s\)",
        ),
    ],
)
def test_parameters_are_validated(shots, params, match):
    X, distance, fs = shots
    with pytest.raises(ValueError, match=match):
        EnvelopeToF(fs=fs, **params).fit(X, distance)

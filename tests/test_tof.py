"""Tests of the cross-correlation time-of-flight estimator.

Ground truth is what a lab would have: the dataset's labels (the times at which
the pulses are present in the waveforms, the analogue of the paper's manual
labels) and the commanded distances, or signals built in the test itself.
Nothing here reads the simulator's internals.
"""

import copy
import re
import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from pdm2learn.datasets import make_ranging
from pdm2learn.exceptions import OutOfRangeWarning
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.tof import CrossCorrelationToF, _cross_correlation

US = 1e-6  # s


def _bandpassed(data):
    return BandPassFilter(fs=data.fs).fit_transform(data.waveforms)


def _labels(data):
    """One-way labels as the two ToF columns (tof_oa, tof_us)."""
    return np.column_stack([data.tof_oa_label, data.tof_us_label])


@pytest.fixture(scope="module")
def aluminium():
    """Training and independent test draws of the paper's §V-A experiment."""
    train, test = make_ranging(random_state=0), make_ranging(random_state=1)
    return train, _bandpassed(train), test, _bandpassed(test)


@pytest.fixture(scope="module")
def fitted(aluminium):
    train, X_train, _, _ = aluminium
    return CrossCorrelationToF(fs=train.fs).fit(X_train, train.distance)


@pytest.fixture(scope="module")
def stm32():
    kw = {"fs": 3.6e6}
    train, test = make_ranging(random_state=0, **kw), make_ranging(random_state=1, **kw)
    return train, _bandpassed(train), test, _bandpassed(test)


@pytest.fixture(scope="module")
def glass():
    train = make_ranging("glass_slide", random_state=0)
    test = make_ranging("glass_slide", random_state=1)
    return train, _bandpassed(train), test, _bandpassed(test)


# ------------------------------------------------------------ (a) acceptance


def test_tof_error_on_independent_draw(aluminium, fitted):
    _, _, test, X_test = aluminium
    tof = fitted.transform(X_test)
    assert tof.shape == (test.distance.size, 2)
    assert np.all(np.isfinite(tof)), "every aluminium shot has both echoes"
    error = np.abs(tof - _labels(test))
    assert test.distance.min() == 6.5 and test.distance.max() == 16.5
    # The paper's bound over the whole range, both modalities.
    assert np.all(error.max(axis=0) < 0.3 * US), error.max(axis=0)
    # Tighter inside the depth of focus.
    inside = (test.distance >= 8) & (test.distance <= 13)
    assert np.all(error[inside].max(axis=0) < 0.1 * US), error[inside].max(axis=0)


def test_estimate_reports_quality_snr_and_margin(aluminium, fitted):
    _, _, _, X_test = aluminium
    result = fitted.estimate(X_test)
    assert isinstance(result, pd.DataFrame)
    names = ("tof", "quality", "snr", "margin", "cycles")
    assert set(result.columns) == {f"{n}_{m}" for n in names for m in ("oa", "us")}
    np.testing.assert_array_equal(
        result[["tof_oa", "tof_us"]].to_numpy(), fitted.transform(X_test)
    )
    quality = result[["quality_oa", "quality_us"]].to_numpy()
    assert np.all((quality > 0.5) & (quality <= 1.0 + 1e-12))
    # Reported shots are above the detection threshold of the whole window
    # (the narrowed US search has fewer noise cells, so a lower one).
    assert np.all(result["snr_oa"] >= fitted.detection_threshold_["oa"])
    # On this well-behaved sensor every chosen cycle clearly beats its
    # neighbours (whose correlation the pulse's bandwidth sets, about half).
    margin = result[["margin_oa", "margin_us"]].to_numpy()
    assert np.all((margin > 0.3) & (margin <= 1))
    # and the two modalities agree: no cycle was removed.
    assert (result[["cycles_oa", "cycles_us"]].to_numpy() == 0).all()


def test_chunked_parallel_transform_matches_single_batch(
    aluminium, fitted, monkeypatch
):
    _, _, _, X_test = aluminium
    expected = fitted.transform(X_test)
    monkeypatch.setattr(_cross_correlation, "_CHUNK", 10)
    threaded = copy.deepcopy(fitted).set_params(n_jobs=2)
    np.testing.assert_array_equal(threaded.transform(X_test), expected)


# ------------------------------------------- (b) precision of an isolated pulse

F0, FRACTIONAL_BW = 532e3, 0.6  # the sensor's main band
ENERGY_SNR = 100.0  # 2E/N0 = sum(s^2) / sigma^2 = 20 dB
PULSE_AT = 20e-6  # s, nominal position of the pulse in the record
RECORD = 60e-6  # s
SEARCH = 4e-6  # s, ± search around the pulse, as in the paper


def _pulse(t):
    return signal.gausspulse(t, fc=F0, bw=FRACTIONAL_BW)


def _pulse_trials(fs, n_trials, noise, seed=0):
    """Isolated pulses at random sub-sample delays in white Gaussian noise.

    Returns the waveforms, the true delays (s), the clean pulse as template,
    the search window, and the Cramér–Rao bound on the delay's standard
    deviation (s) from the discrete form var >= sigma^2 / sum((ds/dtau)^2).
    """
    rng = np.random.default_rng(seed)
    half = int(
        np.ceil(signal.gausspulse("cutoff", fc=F0, bw=FRACTIONAL_BW, tpr=-80) * fs)
    )
    template = _pulse(np.arange(-half, half + 1) / fs)  # centred on a sample
    t = np.arange(round(RECORD * fs)) / fs
    delay = PULSE_AT + rng.uniform(0.0, 1.0 / fs, n_trials)
    clean = _pulse(t[None, :] - delay[:, None])
    sigma = np.sqrt(np.sum(clean**2, axis=1) / ENERGY_SNR)
    waveforms = clean + noise * sigma[:, None] * rng.standard_normal(clean.shape)
    h = 1e-10  # s, central difference of the pulse in its delay
    ds = (_pulse(t - delay[:, None] - h) - _pulse(t - delay[:, None] + h)) / (2 * h)
    fisher = np.sum(ds**2, axis=1) / sigma**2
    crlb = np.sqrt(np.mean(1.0 / fisher))
    reach = SEARCH + (half + 1) / fs
    window = (PULSE_AT - reach, PULSE_AT + reach)
    return waveforms, delay, template, window, crlb


def _pulse_tof(fs, subsample, noise=1.0, n_trials=1000):
    waveforms, delay, template, window, crlb = _pulse_trials(fs, n_trials, noise)
    estimator = CrossCorrelationToF(
        fs=fs,
        oa_window=window,
        us_window=(40e-6, RECORD),  # noise only; not looked at
        oa_template=template,
        us_template=template,
        subsample=subsample,
        false_alarm=1.0,  # report every trial
    )
    with warnings.catch_warnings():  # the noise-only US window warns at its edge
        warnings.simplefilter("ignore", OutOfRangeWarning)
        tof = estimator.fit(waveforms).transform(waveforms)[:, 0]
    assert np.all(np.isfinite(tof))
    return tof - delay, crlb


def test_pulse_crlb_matches_textbook_value():
    # The test's own construction: 532 kHz, fractional BW 0.6 at 20 dB gives
    # sigma_tau = 1 / (2 pi beta sqrt(2E/N0)) = 29.4 ns (beta = 541 kHz).
    _, _, _, _, crlb = _pulse_trials(10e6, 200, noise=1.0)
    assert crlb == pytest.approx(
        1 / (2 * np.pi * 541e3 * np.sqrt(ENERGY_SNR)), rel=0.01
    )


def test_cosine_refinement_reaches_crlb_at_10mhz():
    error, crlb = _pulse_tof(10e6, "cosine")
    assert 0.8 * crlb < error.std() < 2.0 * crlb, (error.std(), crlb)
    assert abs(error.mean()) < 0.2 * crlb  # unbiased
    # Without noise the estimate is exact to a fraction of a nanosecond.
    clean, _ = _pulse_tof(10e6, "cosine", noise=0.0, n_trials=100)
    assert np.abs(clean).max() < 0.5e-9


@pytest.mark.parametrize("fs", [10e6, 3.6e6])
def test_integer_argmax_is_biased_by_up_to_half_a_sample(fs):
    # Noise-free: the paper's integer argmax is off by up to half a sample,
    # the cosine fit by well under a nanosecond.
    argmax, _ = _pulse_tof(fs, "none", noise=0.0, n_trials=200)
    cosine, _ = _pulse_tof(fs, "cosine", noise=0.0, n_trials=200)
    assert 0.35 / fs < np.abs(argmax).max() <= 0.5 / fs + 1e-12
    assert np.abs(cosine).max() < 2e-9


def test_integer_argmax_is_worse_than_cosine_at_stm32_rate():
    fs = 3.6e6
    cosine, crlb = _pulse_tof(fs, "cosine")
    argmax, _ = _pulse_tof(fs, "none")
    # The cosine fit still reaches the bound; the argmax adds Ts/sqrt(12) =
    # 80 ns of quantisation to the noise.
    assert cosine.std() < 2.0 * crlb
    rmse_cosine = np.sqrt(np.mean(cosine**2))
    rmse_argmax = np.sqrt(np.mean(argmax**2))
    assert rmse_argmax > 2.0 * rmse_cosine, (rmse_argmax, rmse_cosine)
    assert rmse_argmax > 2.0 * crlb


def _detection(window, false_alarm=1e-4, n_trials=300):
    fs = 10e6
    waveforms, _, template, _, _ = _pulse_trials(fs, n_trials, noise=1.0)
    noise_only = waveforms - _pulse_trials(fs, n_trials, noise=0.0)[0]
    estimator = CrossCorrelationToF(
        fs=fs,
        oa_window=window,
        us_window=(40e-6, RECORD),
        oa_template=template,
        us_template=template,
        false_alarm=false_alarm,
    ).fit(waveforms)
    with warnings.catch_warnings():  # noise peaking at an edge is out of range
        warnings.simplefilter("ignore", OutOfRangeWarning)
        return estimator, estimator.estimate(waveforms), estimator.estimate(noise_only)


def test_detection_threshold_separates_pulses_from_noise():
    # A window with room for the correlation's noise floor beside the pulse.
    estimator, present, absent = _detection((0.0, 40e-6))
    threshold = estimator.detection_threshold_["oa"]
    assert 12.0 < threshold < 18.0  # 1e-4 over a 40 µs search
    # A 20 dB pulse is reported at about 20 dB, noise alone is NaN.
    assert np.mean(np.isfinite(present["tof_oa"])) > 0.99
    assert np.median(present["snr_oa"]) == pytest.approx(20.0, abs=1.5)
    assert np.mean(np.isnan(absent["tof_oa"])) > 0.99
    assert np.all(np.isnan(absent["tof_oa"]) == (absent["snr_oa"] < threshold))


@pytest.mark.parametrize("false_alarm", [0.1, 0.01])
def test_false_alarm_rate_on_noise_alone(false_alarm):
    # The threshold is derived for Gaussian noise; on noise alone the share of
    # shots reported as a pulse is the requested probability, within the
    # binomial spread and the approximation of the noise-cell count.
    _, _, absent = _detection((0.0, 40e-6), false_alarm, n_trials=4000)
    rate = np.mean(np.isfinite(absent["tof_oa"]))
    assert 0.4 * false_alarm < rate < 2.0 * false_alarm, rate


def test_detection_in_a_narrow_window():
    reach = SEARCH + signal.gausspulse("cutoff", fc=F0, bw=FRACTIONAL_BW, tpr=-80)
    _, present, absent = _detection((PULSE_AT - reach, PULSE_AT + reach))
    assert np.all(np.isfinite(present["snr_oa"]))
    assert np.mean(np.isnan(absent["tof_oa"])) > 0.95


# -------------------------------------------------------- (c) glass slide


def test_glass_slide_has_no_oa_echo(glass):
    train, X_train, test, X_test = glass
    estimator = CrossCorrelationToF(fs=train.fs).fit(X_train, train.distance)
    assert estimator.windows_["oa"] is None and estimator.templates_["oa"] is None
    tof = estimator.transform(X_test)
    assert np.mean(np.isnan(tof[:, 0])) >= 0.95
    assert np.all(np.isfinite(tof[:, 1]))
    error = np.abs(tof[:, 1] - test.tof_us_label)
    assert error.max() < 0.3 * US, error.max()


# --------------------------------------------------- (d) window discovery


def test_discovered_windows_contain_the_labelled_arrivals(aluminium, fitted):
    train = aluminium[0]
    oa, us = fitted.windows_["oa"], fitted.windows_["us"]
    arrival_oa, arrival_us = train.tof_oa_label, 2 * train.tof_us_label  # in the record
    assert oa[0] < arrival_oa.min() and arrival_oa.max() < oa[1]
    assert us[0] < arrival_us.min() and arrival_us.max() < us[1]
    # Tight enough to keep the other pulses out: the OA window ends before the
    # first US echo. (The US window may reach the second OA wave, at 3 t1, of
    # the nearest targets: the US search is narrowed around twice the OA time.)
    assert oa[1] < arrival_us.min()
    assert fitted.sound_speed_ == pytest.approx(train.sound_speed, rel=0.10)
    for template in fitted.templates_.values():
        assert template.shape == (round(fitted.template_duration * train.fs),)
        assert np.linalg.norm(template) == pytest.approx(1.0)


def test_user_windows_are_used(aluminium, fitted):
    train, X_train, test, X_test = aluminium
    given = CrossCorrelationToF(
        fs=train.fs, oa_window=fitted.windows_["oa"], us_window=fitted.windows_["us"]
    ).fit(X_train)  # no y needed
    assert given.windows_ == fitted.windows_
    assert given.sound_speed_ is None and given.internal_path_ is None
    # The same pulses, to a few ns: only the fitted one (whose distances are
    # known) also learned second-pass references along the range.
    np.testing.assert_allclose(
        given.transform(X_test), fitted.transform(X_test), atol=0.02 * US
    )
    # An "OA" window put over the US echoes finds the US echoes: the search
    # happens where the user says.
    misplaced = CrossCorrelationToF(
        fs=train.fs, oa_window=fitted.windows_["us"], us_window=fitted.windows_["us"]
    ).fit(X_train)
    tof_oa = misplaced.transform(X_test)[:, 0]
    assert np.abs(tof_oa - 2 * test.tof_us_label).max() < 0.3 * US


def test_one_window_given_the_other_discovered(aluminium, fitted):
    train, X_train, _, X_test = aluminium
    window = (60e-6, 100e-6)
    estimator = CrossCorrelationToF(fs=train.fs, oa_window=window).fit(
        X_train, train.distance
    )
    assert estimator.windows_["oa"] == window
    assert estimator.windows_["us"] == pytest.approx(fitted.windows_["us"])
    np.testing.assert_allclose(
        estimator.transform(X_test), fitted.transform(X_test), atol=0.05 * US
    )


def test_wide_range_reading_is_right_or_nan():
    # Trained over 4-25 mm, the US window reaches over the second OA wave
    # (3 t1) of the nearest targets; the US search is kept near twice the OA
    # time, and a US echo too weak to find is NaN rather than another pulse.
    distances = np.arange(4.0, 25.01, 1.0)
    train = make_ranging(distances=distances, random_state=0)
    test = make_ranging(distances=distances, random_state=1)
    estimator = CrossCorrelationToF(fs=train.fs).fit(_bandpassed(train), train.distance)
    assert estimator.windows_["us"][1] > 3 * test.tof_oa_label.min()
    tof = estimator.transform(_bandpassed(test))
    assert np.all(np.isfinite(tof[:, 0]))
    error = np.abs(tof - _labels(test))
    assert np.nanmax(error[:, 0]) < 0.3 * US
    reported = np.isfinite(tof[:, 1])
    assert np.all(reported[test.distance <= 20])
    assert np.max(error[reported, 1]) < 0.3 * US


# ----------------------------------------------------- (e) STM32 sample rate


def test_stm32_sample_rate(stm32):
    train, X_train, test, X_test = stm32
    tof = (
        CrossCorrelationToF(fs=train.fs).fit(X_train, train.distance).transform(X_test)
    )
    assert np.all(np.isfinite(tof))
    error = np.abs(tof - _labels(test))
    assert np.all(error.max(axis=0) < 0.3 * US), error.max(axis=0)


# ---------------------------------------------------- (f) dtypes and shapes


def test_float32_input_gives_the_float64_result(aluminium, fitted):
    train, X_train, _, X_test = aluminium
    expected = fitted.transform(X_test)
    np.testing.assert_allclose(
        fitted.transform(X_test.astype(np.float32)), expected, rtol=0, atol=1e-12
    )
    refit = CrossCorrelationToF(fs=train.fs).fit(
        X_train.astype(np.float32), train.distance
    )
    np.testing.assert_allclose(
        refit.transform(X_test.astype(np.float32)), expected, rtol=0, atol=1e-12
    )


def test_3d_single_channel_input_gives_the_2d_result(aluminium, fitted):
    train, X_train, _, X_test = aluminium
    estimator = CrossCorrelationToF(fs=train.fs).fit(
        X_train[:, None, :], train.distance
    )
    assert estimator.n_features_in_ == X_train.shape[1]  # samples, either shape
    np.testing.assert_array_equal(
        estimator.transform(X_test[:, None, :]), fitted.transform(X_test)
    )
    # Fitted on one shape, used on the other.
    np.testing.assert_array_equal(
        estimator.transform(X_test), fitted.transform(X_test[:, None, :])
    )


# ------------------------------------------------------------ (g) bad input


@pytest.fixture(scope="module")
def small(aluminium):
    """A few training waveforms, enough to hit every validation path."""
    train, X_train, _, _ = aluminium
    return X_train[::4], train.distance[::4], train.fs


@pytest.mark.parametrize(
    ("make_X", "match"),
    [
        (lambda X: X[0], "Expected 2D array, got 1D array instead"),
        (
            lambda X: X[:, None, None, :],
            r"Expected waveforms of shape \(n_waveforms, n_timepoints\), got 4-D input",
        ),
        (
            lambda X: np.stack([X, X], axis=1),
            "Expected one channel in 3-D waveforms .* got 2 channels",
        ),
        (lambda X: X[:0], r"Found array with 0 sample\(s\)"),
        (lambda X: X[:, :0], r"Found array with 0 feature\(s\)"),
        (
            lambda X: np.where(np.arange(X.shape[1]) == 100, np.nan, X),
            "Input X contains NaN",
        ),
        (
            lambda X: np.where(np.arange(X.shape[1]) == 100, np.inf, X),
            "Input X contains infinity",
        ),
    ],
    ids=["1d", "4d", "3d-2-channels", "no-waveforms", "no-samples", "nan", "inf"],
)
def test_bad_waveforms_raise(small, make_X, match):
    X, y, fs = small
    X_bad = make_X(X)
    y = y[: len(X_bad)] if X_bad.ndim > 1 else y[:1]
    with pytest.raises(ValueError, match=match):
        CrossCorrelationToF(fs=fs).fit(X_bad, y)


_WINDOW = (
    r"The 'oa_window' parameter of CrossCorrelationToF must be a \(start, stop\) "
    r"pair in seconds \(s\) with 0 <= start < stop <= 0.01, typically "
    r"\(5e-05, 9e-05\) s or None. "
)


@pytest.mark.parametrize(
    ("window", "match"),
    [
        ((0.0, 400e-6), r"oa_window=\(0, 0.0004\) s lies outside the record of 3200"),
        ((-1e-6, 100e-6), _WINDOW + r"Got \(-1e-06, 0.0001\) instead"),
        ((100e-6, 50e-6), _WINDOW + r"Got \(0.0001, 5e-05\) instead"),
        (5.0, _WINDOW + "Got 5.0 instead"),
        # In µs, not s: beyond any record.
        ((50.0, 90.0), _WINDOW + r"Got \(50.0, 90.0\) instead"),
    ],
    ids=["past-end", "before-start", "reversed", "not-a-pair", "microseconds"],
)
def test_windows_outside_the_record_raise(small, window, match):
    X, _, fs = small
    with pytest.raises(ValueError, match=match):
        CrossCorrelationToF(fs=fs, oa_window=window, us_window=(120e-6, 200e-6)).fit(X)


@pytest.mark.parametrize("fs", [0.0, -10e6, np.inf, 10.0, "10 MHz"])
def test_implausible_fs_raises(small, fs):
    X, y, _ = small
    with pytest.raises(
        ValueError,
        match=r"The 'fs' parameter of CrossCorrelationToF must be a float in the "
        r"range \[1000, 1e\+11\] in hertz \(Hz\), typically 1e\+07 Hz. Got "
        + re.escape(repr(fs)),
    ):
        CrossCorrelationToF(fs=fs).fit(X, y)


@pytest.mark.parametrize(
    ("params", "match"),
    [
        # Microseconds meant, seconds given: a 3 mm error if it were accepted.
        (
            {"window_margin": 0.5},
            r"The 'window_margin' parameter of CrossCorrelationToF must be a float "
            r"in the range \[0, 0.0001\] in seconds \(s\), typically 5e-06 s. "
            r"Got 0.5 instead.",
        ),
        (
            {"window_margin": "5us"},
            r"'window_margin' parameter .* in seconds \(s\).* Got '5us' instead",
        ),
        (
            {"template_duration": 8.0},
            r"The 'template_duration' parameter of CrossCorrelationToF must be a "
            r"float in the range \(0, 0.0001\] in seconds \(s\), typically 8e-06 "
            r"s. Got 8.0 instead.",
        ),
        (
            {"working_range": (6000.0, 18000.0)},
            r"The 'working_range' parameter of CrossCorrelationToF must be a "
            r"\(near, far\) pair in millimetres \(mm\) with 0 <= near < far <= "
            r"1000, typically \(3, 30\) mm or None. Got \(6000.0, 18000.0\)",
        ),
        (
            {"oa_template": "pulse"},
            r"The 'oa_template' parameter of CrossCorrelationToF must be an "
            r"array-like or None. Got 'pulse' instead.",
        ),
        (
            {"n_jobs": 1.5},
            r"The 'n_jobs' parameter of CrossCorrelationToF must be an instance "
            r"of 'int' or None. Got 1.5 instead.",
        ),
    ],
)
def test_parameters_in_the_wrong_unit_or_type_raise(small, params, match):
    X, y, fs = small
    with pytest.raises((ValueError, TypeError), match=match):
        CrossCorrelationToF(fs=fs, **params).fit(X, y)


@pytest.mark.parametrize("y", [None, "one-distance"])
def test_fit_without_distances_or_windows_raises(small, y):
    X, _, fs = small
    y = np.full(len(X), 10.0) if y == "one-distance" else None
    with pytest.raises(
        ValueError,
        match=r"call fit\(X, y\) with y = target distance in mm at two or more "
        "distinct distances, or pass oa_window and us_window",
    ):
        CrossCorrelationToF(fs=fs).fit(X, y)


def test_wrong_number_of_samples_at_transform_raises(aluminium, fitted):
    *_, X_test = aluminium
    with pytest.raises(
        ValueError,
        match="X has 3199 features, but CrossCorrelationToF is expecting 3200",
    ):
        fitted.transform(X_test[:, :-1])
    with pytest.raises(
        ValueError,
        match="X has 3199 features, but CrossCorrelationToF is expecting 3200",
    ):
        fitted.transform(X_test[:, None, :-1])


def test_bad_subsample_name_raises(small):
    X, y, fs = small
    with pytest.raises(
        ValueError,
        match=r"The 'subsample' parameter of CrossCorrelationToF must be a str "
        r"among \{.*'cosine'.*\}. Got 'spline' instead.",
    ):
        CrossCorrelationToF(fs=fs, subsample="spline").fit(X, y)


@pytest.mark.parametrize(
    ("template", "match"),
    [
        (
            np.hanning(50),
            "oa_template has 50 samples but the search window only 10; widen oa_window",
        ),
        (
            np.ones((2, 5)),
            r"oa_template must be a 1-D array of finite samples, got shape",
        ),
        (np.zeros(5), "oa_template is all zeros"),
    ],
    ids=["longer-than-window", "2d", "zeros"],
)
def test_bad_template_raises(small, template, match):
    X, _, fs = small
    estimator = CrossCorrelationToF(
        fs=fs,
        oa_window=(60e-6, 61e-6),  # 10 samples at 10 MHz
        us_window=(120e-6, 200e-6),
        oa_template=template,
    )
    with pytest.raises(ValueError, match=match):
        estimator.fit(X)

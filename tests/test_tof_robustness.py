"""The ToF stage on sensors it was not designed on.

Each test builds its own departure from the simulator's pulses (a carrier that
turns against its envelope away from focus, labels off by a carrier cycle,
other search settings) and asserts what a lab needs: no carrier-cycle slips,
no lost echoes, finite readings over the working range. Ground truth is the
commanded distance.
"""

import warnings

import numpy as np
import pytest
from scipy import fft, signal
from sklearn.model_selection import cross_val_score

from pdm2learn.datasets import make_ranging
from pdm2learn.exceptions import OutOfRangeWarning, TrainingSlipWarning
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.tof import CrossCorrelationToF, _tracking

US = 1e-6  # s
DISTANCES = np.arange(6.0, 18.01, 0.5)


def _turn_carrier(data, turns, focus=10.0, rayleigh=2.0):
    """Rotate each shot's carrier against its envelope, growing away from focus.

    A focused beam's Gouy phase does this (up to a quarter cycle per pass); a
    transducer whose modes ring at different rates does it too. ``turns`` is
    the phase at the far ends, in radians over arctan's range.
    """
    phase = turns * np.arctan((data.distance - focus) / rayleigh)
    analytic = signal.hilbert(data.waveforms, axis=1)
    data.waveforms = np.real(analytic * np.exp(1j * phase)[:, None])
    return data


@pytest.fixture(scope="module")
def turned():
    train = _turn_carrier(make_ranging(distances=DISTANCES, random_state=0), 3.0)
    test = _turn_carrier(
        make_ranging(distances=np.linspace(6, 18, 120), n_repeats=1, random_state=1),
        3.0,
    )
    return train, test


def test_no_cycle_slips_when_the_carrier_turns_against_the_envelope(turned):
    # 3 rad at the ends moves the carrier by up to half a cycle against the
    # envelope: picking the carrier peak under the envelope peak slips a
    # cycle (0.65 mm OA, 0.32 mm US) at the near and far ends.
    train, test = turned
    ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    d = ranging.transform(test.waveforms)[:, :2]
    assert np.all(np.isfinite(d))
    deviation = np.abs(d - test.distance[:, None]).max(axis=0)
    assert deviation[0] < 0.16 and deviation[1] < 0.2, deviation
    assert ranging.named_steps["tof"].training_slips_["oa"].size == 0


def test_cycle_margin_stays_clear_of_the_boundary(turned):
    train, test = turned
    front = make_ranging_pipeline(train.fs)[:2].fit(train.waveforms, train.distance)
    tof = front.named_steps["tof"]
    result = tof.estimate(front[:1].transform(test.waveforms))
    # The learned offsets follow the carrier, and the local references match
    # the pulse: every chosen cycle clearly beats its neighbours.
    assert result[["margin_oa", "margin_us"]].min().min() > 0.25
    # Without them (windows given, so nothing is learned) the far ends sit on
    # a cycle whose neighbour matches better, or as well (margin 0).
    given = CrossCorrelationToF(
        fs=train.fs, oa_window=tof.windows_["oa"], us_window=tof.windows_["us"]
    ).fit(front[:1].transform(train.waveforms))
    blind = given.estimate(front[:1].transform(test.waveforms))
    assert (blind["margin_oa"] < 0.05).sum() > 10
    assert (blind["margin_us"] < 0.05).sum() > 10


def _delay(waveforms, seconds, fs):
    """Waveforms delayed by a fractional number of samples (Fourier shift)."""
    n = waveforms.shape[1]
    f = fft.rfftfreq(n, 1 / fs)
    return fft.irfft(fft.rfft(waveforms, axis=1) * np.exp(-2j * np.pi * f * seconds), n)


def test_training_shots_a_cycle_off_are_reported_and_left_out():
    train = make_ranging(distances=DISTANCES, random_state=0)
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    period = 1 / 532e3  # the strongest band's carrier
    # Two of the three shots at 6 mm and one at 12 mm read one carrier period
    # late (as if the pulse had slipped a cycle), in both modalities.
    wrong = np.array([0, 1, np.flatnonzero(train.distance == 12.0)[0]])
    X[wrong] = _delay(X[wrong], period, train.fs)
    tof = CrossCorrelationToF(fs=train.fs)
    slip = "6 training reading.*carrier cycle"
    with pytest.warns(TrainingSlipWarning, match=slip) as w:
        T = tof.fit_transform(X, train.distance)
    assert len(w) == 1
    for modality in ("oa", "us"):
        assert tof.training_slips_[modality].tolist() == wrong.tolist()
    assert np.all(np.isnan(T[wrong]))
    assert np.isfinite(np.delete(T, wrong, axis=0)).all()
    # fit alone reports nothing and changes nothing.
    assert tof.fit(X, train.distance).training_slips_["oa"].size == 0
    np.testing.assert_array_equal(np.isnan(tof.transform(X)), False)


def test_ranging_pipeline_is_not_fitted_on_slipped_shots():
    train = make_ranging(distances=DISTANCES, random_state=0)
    test = make_ranging(distances=DISTANCES, random_state=1)
    period = 1 / 532e3
    waveforms = train.waveforms.copy()
    waveforms[:2] = _delay(waveforms[:2], period, train.fs)
    ranging = make_ranging_pipeline(train.fs)
    with pytest.warns(TrainingSlipWarning, match="carrier cycle"):
        ranging.fit(waveforms, train.distance)
    d = ranging.transform(test.waveforms)[:, :2]
    deviation = np.abs(d - test.distance[:, None])
    assert deviation.max() < 0.1, deviation.max(axis=0)


@pytest.mark.parametrize("template_duration", [6e-6, 8e-6, 12e-6])
@pytest.mark.parametrize("window_margin", [3e-6, 5e-6])
def test_us_search_is_centred_on_the_echo(template_duration, window_margin):
    # The narrowed US search is centred on twice the OA time, counted from the
    # reference point of the pulse, whatever the template's length.
    train, test = make_ranging(random_state=0), make_ranging(random_state=1)
    bandpass = BandPassFilter(fs=train.fs)
    tof = CrossCorrelationToF(
        fs=train.fs,
        template_duration=template_duration,
        window_margin=window_margin,
    ).fit(bandpass.fit_transform(train.waveforms), train.distance)
    result = tof.transform(bandpass.transform(test.waveforms))
    assert np.all(np.isfinite(result))
    error = np.abs(result[:, 1] - test.tof_us_label)
    assert error.max() < 0.1 * US, error.max()


def test_default_working_range_covers_unshuffled_cross_validation():
    data = make_ranging(random_state=0)  # 6.5–16.5 mm in distance order
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no scoring tracebacks, no NaN warnings
        scores = cross_val_score(
            make_ranging_pipeline(data.fs), data.waveforms, data.distance, cv=3
        )
    assert np.all(np.isfinite(scores)) and np.all(scores > 0.99), scores


def test_shots_beyond_the_training_distances_are_ranged():
    train = make_ranging(distances=np.arange(6.5, 12.0, 0.5), random_state=0)
    test = make_ranging(distances=np.arange(12.0, 16.6, 0.5), random_state=1)
    ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    near, far = ranging.named_steps["tof"].working_range_
    assert near <= 3.5 and far >= 16.5
    d = ranging.transform(test.waveforms)[:, :2]
    assert np.all(np.isfinite(d))
    # Extrapolated rectification: off by more than inside, still sub-millimetre.
    assert np.abs(d - test.distance[:, None]).max() < 0.5


def test_targets_beyond_the_working_range_warn_and_are_nan():
    train = make_ranging(distances=np.arange(8.0, 12.01, 0.5), random_state=0)
    test = make_ranging(distances=[15.0, 16.0], random_state=1)
    ranging = make_ranging_pipeline(train.fs, tof__working_range=(7.0, 13.0))
    ranging.fit(train.waveforms, train.distance)
    with pytest.warns(OutOfRangeWarning, match="edge of the working range 7–13 mm"):
        d = ranging.transform(test.waveforms)
    assert np.all(np.isnan(d))


@pytest.mark.parametrize(
    "working_range, match",
    [
        ((10.0, 5.0), "0 <= near < far"),
        ("far", "0 <= near < far"),
        ((np.nan, 5.0), "0 <= near < far"),
    ],
)
def test_bad_working_range_raises(working_range, match):
    train = make_ranging(distances=[8.0, 10.0], random_state=0)
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    with pytest.raises(ValueError, match=match):
        CrossCorrelationToF(fs=train.fs, working_range=working_range).fit(
            X, train.distance
        )


@pytest.mark.parametrize("false_alarm", [0.0, -1e-3, 1.5, "often", None])
def test_bad_false_alarm_raises(false_alarm):
    train = make_ranging(distances=[8.0, 10.0], random_state=0)
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    estimator = CrossCorrelationToF(fs=train.fs, false_alarm=false_alarm)
    with pytest.raises(
        ValueError,
        match=r"The 'false_alarm' parameter of CrossCorrelationToF must be a float "
        r"in the range \(0.0, 1.0\]. Got ",
    ):
        estimator.fit(X, train.distance)


def test_second_pass_matches_the_local_pulse_shape():
    # The pulses at the ends of the range have turned by ±1.3 rad: the
    # reference learned at focus matches them at 0.7-0.8, the references
    # learned along the range at over 0.93, and the readings scatter less.
    train = _turn_carrier(make_ranging(distances=DISTANCES, random_state=0), 3.0)
    test = _turn_carrier(
        make_ranging(distances=[6.0, 18.0], n_repeats=40, random_state=1), 3.0
    )
    bandpass = BandPassFilter(fs=train.fs)
    X_train, X_test = bandpass.fit_transform(train.waveforms), bandpass.transform(
        test.waveforms
    )
    results = {
        n: CrossCorrelationToF(fs=train.fs, n_references=n)
        .fit(X_train, train.distance)
        .estimate(X_test)
        for n in (1, 6)
    }
    for distance in (6.0, 18.0):
        at = test.distance == distance
        one, many = (results[n][at] for n in (1, 6))
        for m in ("oa", "us"):
            assert one[f"quality_{m}"].median() < 0.85
            assert many[f"quality_{m}"].median() > 0.93
        assert many["tof_oa"].std() < one["tof_oa"].std()
        assert many["tof_us"].std() < one["tof_us"].std()


def test_modalities_that_disagree_by_whole_cycles_are_reconciled():
    # Readings on a smooth path difference, then slips of whole cycles in the
    # modality whose pulse matched less well; those slips are removed.
    rng = np.random.default_rng(0)
    d = np.repeat(np.arange(6.0, 18.01, 0.5), 3)
    tof_oa = (d + 16.6) / 343e3
    tof_us = tof_oa + 2e-8 * (d - 10) ** 2 / 16 + rng.normal(0, 5e-9, d.size)
    cycle_oa, cycle_us = 1 / 532e3, 1 / 532e3 / 2
    curve = _tracking.learn_path_difference(d, tof_oa, tof_us, cycle_us)
    slips_oa = np.zeros(d.size, dtype=int)
    slips_us = np.zeros(d.size, dtype=int)
    slips_oa[[0, 10]] = [1, -1]
    slips_us[[20, 30, 40]] = [1, -1, 2]
    quality_oa = np.where(slips_oa != 0, 0.6, 0.95)
    quality_us = np.where(slips_us != 0, 0.6, 0.9)
    removed = _tracking.reconcile(
        tof_oa + slips_oa * cycle_oa,
        tof_us + slips_us * cycle_us,
        curve,
        cycle_oa,
        cycle_us,
        quality_oa,
        quality_us,
    )
    np.testing.assert_array_equal(removed[0], slips_oa)
    np.testing.assert_array_equal(removed[1], slips_us)
    # A reading missing in one modality is left alone, and so is a
    # disagreement of 0.6 US cycles: no whole number of cycles explains it.
    nan = np.full(3, np.nan)
    alone = _tracking.reconcile(
        tof_oa[:3], nan, curve, cycle_oa, cycle_us, quality_oa[:3], quality_us[:3]
    )
    assert (alone[0] == 0).all() and (alone[1] == 0).all()
    third = _tracking.reconcile(
        tof_oa, tof_us + 0.6 * cycle_us, curve, cycle_oa, cycle_us,
        np.ones(d.size), np.zeros(d.size),
    )  # fmt: skip
    assert (third[0] == 0).all() and (third[1] == 0).all()


def test_the_better_matched_modality_anchors_the_other():
    # A disagreement of one OA cycle is one OA slip or two US slips: the
    # reading of the pulse that matched its reference less well is moved.
    d = np.repeat(np.arange(6.0, 18.01, 0.5), 3)
    tof = (d + 16.6) / 343e3
    cycle_oa, cycle_us = 1 / 532e3, 1 / 532e3 / 2
    curve = _tracking.learn_path_difference(d, tof, tof, cycle_us)
    late = tof + cycle_oa
    good, poor = np.full(d.size, 0.95), np.full(d.size, 0.6)
    oa, us = _tracking.reconcile(late, tof, curve, cycle_oa, cycle_us, poor, good)
    assert (oa == 1).all() and (us == 0).all()
    oa, us = _tracking.reconcile(late, tof, curve, cycle_oa, cycle_us, good, poor)
    assert (oa == 0).all() and (us == -2).all()


@pytest.mark.parametrize("n_references", [0, 2.5, "6"])
def test_bad_n_references_raises(n_references):
    train = make_ranging(distances=[8.0, 10.0], random_state=0)
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    estimator = CrossCorrelationToF(fs=train.fs, n_references=n_references)
    with pytest.raises(
        ValueError,
        match=r"The 'n_references' parameter of CrossCorrelationToF must be an int "
        r"in the range \[1, inf\). Got ",
    ):
        estimator.fit(X, train.distance)


@pytest.mark.parametrize("false_alarm", [0.1, 0.02])
def test_false_alarm_rate_of_a_fitted_stage_on_noise(false_alarm):
    # Windows, references and both passes as fitted on the aluminium block,
    # fed band-passed noise alone: the share of shots reported as a pulse is
    # the requested probability or a little less (the matched second pass
    # adds a second chance, which noise alone hardly ever takes).
    train = make_ranging(random_state=0)
    bandpass = BandPassFilter(fs=train.fs)
    tof = CrossCorrelationToF(fs=train.fs, false_alarm=false_alarm).fit(
        bandpass.fit_transform(train.waveforms), train.distance
    )
    rng = np.random.default_rng(1)
    shape = (3000, train.waveforms.shape[1])
    noise = bandpass.transform(0.05 * rng.standard_normal(shape))
    with warnings.catch_warnings():  # noise peaking at an edge is out of range
        warnings.simplefilter("ignore", OutOfRangeWarning)
        result = tof.estimate(noise)
    for m in ("oa", "us"):
        rate = np.isfinite(result[f"tof_{m}"]).mean()
        assert 0.4 * false_alarm < rate < 1.3 * false_alarm, (m, rate)


@pytest.mark.parametrize(
    "convert, match",
    [
        (lambda d: d / 1000, "imply a sound speed of .* m/s .*Check that y is in mm"),
        (lambda d: -d, r"y must be target distances in mm, each > 0"),
        (lambda d: d * 1e300, r"y must be target distances in mm, each > 0"),
        (
            lambda d: np.random.default_rng(0).permutation(d),
            "No pulse in the training waveforms lies where the distances y put it",
        ),
    ],
    ids=["metres", "negated", "huge", "shuffled"],
)
def test_distances_that_cannot_be_the_waveforms_raise(convert, match):
    # Distances in metres, negated, absurd or shuffled: no sound in air fits
    # them, and fitting must say so rather than return all-NaN readings.
    train = make_ranging(random_state=0)
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    with pytest.raises(ValueError, match=match):
        CrossCorrelationToF(fs=train.fs).fit(X, convert(train.distance))


def test_waveforms_beyond_any_physical_scale_raise():
    # Not a storm of overflow warnings and all-NaN readings: a clear error.
    train = make_ranging(random_state=0)
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    tof = CrossCorrelationToF(fs=train.fs).fit(X, train.distance)
    with pytest.raises(ValueError, match=r"The waveforms hold values up to .*e\+160"):
        tof.transform(X * 1e160)
    with pytest.raises(ValueError, match="rescale them"):
        CrossCorrelationToF(fs=train.fs).fit(X * 1e160, train.distance)

"""Tests of the spline rectifier against commanded distances, using only
pdm2learn's public API."""

import pickle
import warnings

import numpy as np
import pandas as pd
import pytest
from pdm2learn_spline_rectifier import SplineRectifier
from sklearn.base import clone

from pdm2learn.datasets import make_ranging
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.utils.estimator_checks import parametrize_with_checks


# scikit-learn's checks that fit data give two distinct targets, and a spline
# needs five distances (it says so): the checks of the rectifier stage fit a
# real calibration instead.
@parametrize_with_checks([SplineRectifier()], data_checks=False)
def test_keeps_the_rectifier_contract(estimator, check):
    check(estimator)


@pytest.fixture(scope="module")
def calibration():
    """ToFs (s) and commanded distances (mm) of a calibration draw and of an
    independent draw, and the calibration's sound speed in mm/s."""
    train, test = make_ranging(random_state=0), make_ranging(random_state=10)
    front = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)[:2]
    return (
        (front.transform(train.waveforms), train.distance),
        (front.transform(test.waveforms), test.distance),
        train.sound_speed * 1e3,
    )


def _worst(rectifier, draw):
    tof, distance = draw
    return np.abs(rectifier.transform(tof) - distance[:, None]).max(axis=0)


def test_follows_the_beam_bias_closer_than_the_paper_quadratic():
    train, test = make_ranging(random_state=0), make_ranging(random_state=10)
    quadratic = make_ranging_pipeline(train.fs)
    spline = make_ranging_pipeline(train.fs).set_params(rectify=SplineRectifier())
    for pipeline in (quadratic, spline):
        pipeline.fit(train.waveforms, train.distance)
    error = np.abs(spline.transform(test.waveforms) - test.distance[:, None])
    error_quadratic = np.abs(
        quadratic.transform(test.waveforms) - test.distance[:, None]
    )
    assert np.all(np.isfinite(error))
    assert error.max(axis=0)[:2].max() < 0.02  # mm, d_oa and d_us
    # The OA delay bias is not a quadratic in ToF: the spline halves its error.
    assert error[:, 0].max() < 0.6 * error_quadratic[:, 0].max()


def test_cycle_slips_are_reported_and_do_not_pull(calibration):
    (tof, distance), test, speed = calibration
    slipped = tof.copy()
    oa_rows, us_rows = [4, 20, 41, 55], [9, 30, 48]
    slipped[oa_rows, 0] += np.array([0.65, 0.65, -0.65, 0.65]) / speed
    slipped[us_rows, 1] += np.array([0.32, -0.32, 0.32]) / speed
    clean = SplineRectifier().fit(tof, distance)
    robust = SplineRectifier().fit(slipped, distance)
    squared = SplineRectifier(loss="squared").fit(slipped, distance)
    assert robust.downweighted_[oa_rows, 0].all()
    assert robust.downweighted_[us_rows, 1].all()
    assert robust.downweighted_.mean(axis=0).max() < 0.3
    assert np.all(_worst(robust, test) < 1.25 * _worst(clean, test))
    assert np.all(_worst(squared, test) > 3 * _worst(clean, test))


def test_straight_beyond_the_calibrated_range(calibration):
    (tof, distance), _, _ = calibration
    inside = (distance >= 8) & (distance <= 14)
    rectifier = SplineRectifier().fit(tof[inside], distance[inside])
    low, high = tof[inside].min(axis=0), tof[inside].max(axis=0)
    step = 1e-6  # s
    for edge, direction in ((low, -1), (high, 1)):
        beyond = edge + direction * step * np.arange(1, 4)[:, None]
        d = rectifier.transform(beyond)
        np.testing.assert_allclose(np.diff(d, n=2, axis=0), 0.0, atol=1e-9)
        # About the speed of sound: 1 µs one way is 0.34 mm.
        slope = np.diff(d, axis=0) / (direction * step)
        assert np.all((slope > 300e3) & (slope < 400e3)), slope


def test_missing_readings_names_and_round_trips(calibration):
    (tof, distance), _, _ = calibration
    X = tof.copy()
    X[:5, 0] = np.nan
    rectifier = SplineRectifier().fit(X, distance)
    out = rectifier.transform(X)
    assert np.isnan(out[:5, 0]).all() and np.isfinite(out[5:]).all()
    assert not rectifier.downweighted_[:5, 0].any()
    assert rectifier.smoothing_.shape == (2,) and np.all(rectifier.smoothing_ >= 0)
    assert list(rectifier.get_feature_names_out()) == ["d_oa", "d_us"]
    framed = rectifier.set_output(transform="pandas").transform(
        pd.DataFrame(X, columns=["tof_oa", "tof_us"])
    )
    assert list(framed.columns) == ["d_oa", "d_us"]
    restored = pickle.loads(pickle.dumps(rectifier.set_output(transform="default")))
    np.testing.assert_array_equal(restored.transform(X), out)
    assert clone(rectifier).get_params() == rectifier.get_params()
    with pytest.warns(UserWarning, match="Column 1 has no readings"):
        SplineRectifier().fit(
            np.column_stack([tof[:, 0], np.full(len(tof), np.nan)]), distance
        )


def test_given_smoothing_and_temperature(calibration):
    (tof, distance), test, _ = calibration
    stiff = SplineRectifier(smoothing=1e4).fit(tof, distance)
    np.testing.assert_array_equal(stiff.smoothing_, 1e4)
    # All but a straight line: the quadratic part of the bias is left over.
    assert (
        _worst(stiff, test)[0]
        > 2 * _worst(SplineRectifier().fit(tof, distance), test)[0]
    )
    warm = SplineRectifier(temperature=20.0).fit(tof, distance)
    assert warm.fit_temperature_ == 20.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(
            warm.transform(tof), SplineRectifier().fit(tof, distance).transform(tof)
        )


@pytest.mark.parametrize(
    ("params", "message"),
    [
        (
            {"smoothing": -1.0},
            r"The 'smoothing' parameter of SplineRectifier must be a float in the "
            r"range \[0.0, inf\) or None. Got -1.0 instead.",
        ),
        ({"smoothing": "gcv"}, r"'smoothing' parameter .* Got 'gcv' instead."),
        ({"loss": "l1"}, r"The 'loss' parameter of SplineRectifier must be a str"),
    ],
)
def test_parameter_validation(calibration, params, message):
    (tof, distance), _, _ = calibration
    with pytest.raises(ValueError, match=message):
        SplineRectifier(**params).fit(tof, distance)


def test_too_few_distances_raises(calibration):
    (tof, distance), _, _ = calibration
    few = distance <= 7.5  # 6.5, 7.0 and 7.5 mm
    with pytest.raises(
        ValueError,
        match=r"needs readings at 5 or more distinct distances, but column 0 has 3 "
        r"distinct distance\(s\) \(9 sample\(s\)\)",
    ):
        SplineRectifier().fit(tof[few], distance[few])

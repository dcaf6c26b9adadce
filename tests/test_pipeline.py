"""The ranging pipeline in scikit-learn's machinery, and shot averaging."""

import pickle
import warnings

import joblib
import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, KFold, cross_val_score

from pdm2learn.datasets import make_ranging
from pdm2learn.fusion import ModalityFusion
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.preprocessing import BandPassFilter, average_shots
from pdm2learn.rectification import PolynomialRectifier
from pdm2learn.tof import CrossCorrelationToF


@pytest.fixture(scope="module")
def data():
    return make_ranging(random_state=0), make_ranging(random_state=1)


@pytest.fixture(scope="module")
def ranging(data):
    train, _ = data
    return make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)


def test_predict_and_transform(data, ranging):
    _, test = data
    d = ranging.predict(test.waveforms)
    assert d.shape == (test.distance.size,)
    assert np.abs(d - test.distance).max() < 0.05  # mm
    Z = ranging.transform(test.waveforms)
    assert Z.shape == (test.distance.size, 3)
    np.testing.assert_array_equal(Z[:, 2], d)
    # Both modalities read the commanded distance, and the fusion lies
    # between them.
    assert np.abs(Z[:, :2] - test.distance[:, None]).max() < 0.1
    assert np.all(Z[:, 2] >= Z[:, :2].min(axis=1) - 1e-12)
    assert np.all(Z[:, 2] <= Z[:, :2].max(axis=1) + 1e-12)
    assert list(ranging.get_feature_names_out()) == ["d_oa", "d_us", "d"]


def test_params_are_passed_to_the_steps():
    ranging = make_ranging_pipeline(3.6e6, tof__window_margin=3e-6, rectify__degree=1)
    assert [name for name, _ in ranging.steps] == [
        "bandpass",
        "tof",
        "rectify",
        "fusion",
    ]
    assert ranging.get_params()["bandpass__fs"] == 3.6e6
    assert ranging.get_params()["tof__fs"] == 3.6e6
    assert ranging.get_params()["tof__window_margin"] == 3e-6
    assert ranging.get_params()["rectify__degree"] == 1


def test_pandas_output_names(data, ranging):
    train, test = data
    framed = make_ranging_pipeline(train.fs).set_output(transform="pandas")
    framed.fit(train.waveforms, train.distance)
    Z = framed.transform(test.waveforms)
    assert isinstance(Z, pd.DataFrame)
    assert list(Z.columns) == ["d_oa", "d_us", "d"]
    np.testing.assert_allclose(Z.to_numpy(), ranging.transform(test.waveforms))
    # The ToF stage alone.
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    tof = CrossCorrelationToF(fs=train.fs).set_output(transform="pandas")
    T = tof.fit(X, train.distance).transform(X)
    assert isinstance(T, pd.DataFrame)
    assert list(T.columns) == ["tof_oa", "tof_us"]


@pytest.mark.parametrize("when", ["before fit", "after fit", "never"])
def test_ranging_names_whenever_set_output_is_called(data, when):
    train, test = data
    ranging = make_ranging_pipeline(train.fs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no feature-name warning from any stage
        if when == "before fit":
            ranging.set_output(transform="pandas")
        ranging.fit(train.waveforms, train.distance)
        if when == "after fit":
            ranging.set_output(transform="pandas")
        Z = ranging.transform(test.waveforms)
        d = ranging.predict(test.waveforms)
        # And back to arrays, after a fit that saw (or did not see) frames.
        ranging.set_output(transform="default")
        plain = ranging.transform(test.waveforms)
    assert list(ranging.get_feature_names_out()) == ["d_oa", "d_us", "d"]
    if when == "never":
        assert isinstance(Z, np.ndarray)
    else:
        assert isinstance(Z, pd.DataFrame)
        assert list(Z.columns) == ["d_oa", "d_us", "d"]
    np.testing.assert_allclose(np.asarray(Z), plain)
    np.testing.assert_allclose(d, plain[:, 2])


def test_stages_take_positional_columns_by_their_ranging_names(data):
    train, _ = data
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    tof = CrossCorrelationToF(fs=train.fs).fit(X, train.distance).transform(X)
    rectify = PolynomialRectifier().fit(tof, train.distance)
    fusion = ModalityFusion().fit(rectify.transform(tof), train.distance)
    named = pd.DataFrame(tof, columns=["tof_oa", "tof_us"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(rectify.transform(named), rectify.transform(tof))
        distances = pd.DataFrame(rectify.transform(tof), columns=["d_oa", "d_us"])
        fusion.predict(distances)
    # Names that are not the ranging convention still get scikit-learn's warning.
    with pytest.warns(UserWarning, match="X has feature names, but Polynomial"):
        rectify.transform(pd.DataFrame(tof, columns=["a", "b"]))
    with pytest.warns(UserWarning, match="X has feature names, but ModalityFusion"):
        fusion.predict(pd.DataFrame(tof, columns=["d_us", "d_oa"]))
    # Fitted on other names, a bare array is not known to mean the same.
    other = PolynomialRectifier().fit(
        pd.DataFrame(tof, columns=["a", "b"]), train.distance
    )
    with pytest.warns(UserWarning, match="X does not have valid feature names"):
        other.transform(tof)


def test_waveform_stages_ignore_names_of_sample_columns(data):
    train, _ = data
    columns = [f"sample_{i}" for i in range(train.waveforms.shape[1])]
    framed = pd.DataFrame(train.waveforms, columns=columns)
    plain_fit = BandPassFilter(fs=train.fs).fit(train.waveforms)
    framed_fit = BandPassFilter(fs=train.fs).fit(framed)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        expected = plain_fit.transform(train.waveforms)
        np.testing.assert_array_equal(plain_fit.transform(framed), expected)
        np.testing.assert_array_equal(framed_fit.transform(train.waveforms), expected)
    # Names seen on both sides must still agree.
    with pytest.raises(ValueError, match="feature names should match"):
        framed_fit.transform(framed.set_axis(columns[::-1], axis=1))


def test_clone(data, ranging):
    train, test = data
    copy = clone(ranging)
    assert copy.get_params().keys() == ranging.get_params().keys()
    assert not hasattr(copy.named_steps["tof"], "windows_")
    copy.fit(train.waveforms, train.distance)
    np.testing.assert_array_equal(
        copy.predict(test.waveforms), ranging.predict(test.waveforms)
    )


def test_pickle_and_joblib_round_trip(data, ranging, tmp_path):
    _, test = data
    expected = ranging.predict(test.waveforms)
    restored = pickle.loads(pickle.dumps(ranging))
    np.testing.assert_array_equal(restored.predict(test.waveforms), expected)
    path = tmp_path / "ranging.joblib"
    joblib.dump(ranging, path)
    np.testing.assert_array_equal(joblib.load(path).predict(test.waveforms), expected)
    # Memory-mapped, read-only fitted arrays (the filter's sections included).
    mapped = joblib.load(path, mmap_mode="r")
    assert not mapped.named_steps["bandpass"].sos_.flags.writeable
    np.testing.assert_array_equal(mapped.predict(test.waveforms), expected)


def test_grid_search_over_filter_and_window(data):
    train, test = data
    grid = {"bandpass__low": [2e5, 3e5], "tof__window_margin": [3e-6, 5e-6]}
    search = GridSearchCV(
        make_ranging_pipeline(train.fs),
        grid,
        scoring="neg_mean_absolute_error",
        cv=KFold(3, shuffle=True, random_state=0),
    ).fit(train.waveforms, train.distance)
    scores = search.cv_results_["mean_test_score"]
    assert scores.shape == (4,)
    assert np.all(np.isfinite(scores))
    assert -scores.max() < 0.05  # mm mean absolute error
    assert search.best_params_["bandpass__low"] in grid["bandpass__low"]
    assert search.best_params_["tof__window_margin"] in grid["tof__window_margin"]
    assert search.best_score_ == scores.max()
    best = search.best_estimator_
    assert best.get_params()["bandpass__low"] == search.best_params_["bandpass__low"]
    assert np.abs(search.predict(test.waveforms) - test.distance).max() < 0.05


def test_cross_val_score(data):
    train, _ = data
    scores = cross_val_score(
        make_ranging_pipeline(train.fs),
        train.waveforms,
        train.distance,
        scoring="neg_mean_absolute_error",
        cv=KFold(3, shuffle=True, random_state=1),
    )
    assert scores.shape == (3,)
    assert np.all((-scores > 0) & (-scores < 0.05)), scores


def test_glass_slide_falls_back_to_us():
    train = make_ranging("glass_slide", random_state=0)
    test = make_ranging("glass_slide", random_state=1)
    glass = make_ranging_pipeline(train.fs)
    with pytest.warns(UserWarning, match="Column 0 has no readings"):
        glass.fit(train.waveforms, train.distance)
    Z = glass.transform(test.waveforms)
    assert np.all(np.isnan(Z[:, 0]))  # d_oa: glass gives no OA echo
    assert np.all(np.isfinite(Z[:, 1:]))
    np.testing.assert_allclose(Z[:, 2], Z[:, 1])  # d is d_us
    d = glass.predict(test.waveforms)
    assert np.all(np.isfinite(d))
    assert np.abs(d - test.distance).max() < 0.2  # mm


# -------------------------------------------------------------- average_shots


def test_average_shots_groups():
    X = np.array([[0.0, 2.0], [5.0, 5.0], [2.0, 4.0], [1.0, 0.0], [3.0, 1.0]])
    averaged, labels, counts = average_shots(X, [7.5, 6.0, 7.5, 6.0, 7.5])
    np.testing.assert_array_equal(labels, [6.0, 7.5])
    np.testing.assert_array_equal(counts, [2, 3])
    np.testing.assert_allclose(averaged, [[3.0, 2.5], [5.0 / 3, 7.0 / 3]])


def test_average_shots_lowers_noise_by_sqrt_n():
    rng = np.random.default_rng(0)
    n_groups, n_shots, n_t = 20, 16, 500
    noise = rng.standard_normal((n_groups * n_shots, n_t))
    averaged, labels, counts = average_shots(
        noise, np.repeat(np.arange(n_groups), n_shots)
    )
    np.testing.assert_array_equal(labels, np.arange(n_groups))
    assert averaged.shape == (n_groups, n_t)
    assert np.all(counts == n_shots)
    assert averaged.std() == pytest.approx(1 / np.sqrt(n_shots), rel=0.05)


@pytest.mark.parametrize("groups", [[1, 1], [[1, 1, 2]], [1, 1, 2, 2]])
def test_average_shots_group_mismatch_raises(groups):
    X = np.zeros((3, 4))
    with pytest.raises(
        ValueError,
        match=r"groups must have one label per waveform: got .* labels for 3",
    ):
        average_shots(X, groups)


@pytest.mark.parametrize("kernel", ["compiled", "public"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_bandpass_equals_sosfiltfilt_with_either_sosfilt(monkeypatch, kernel, dtype):
    # The filter calls scipy's private sosfilt kernel when it exists and the
    # public sosfilt otherwise; both must give sosfiltfilt's result, for one
    # waveform and many, and for records shorter than the default padding.
    from scipy import signal

    from pdm2learn import _compat

    if kernel == "public":
        monkeypatch.setattr(_compat, "_sosfilt_kernel", lambda: None)
    else:
        assert _compat._sosfilt_kernel() is not None, "this scipy has the kernel"
    X = np.random.default_rng(0).normal(size=(3, 500)).astype(dtype)
    for rows in (X, X[:1], X[:, :5]):
        bandpass = BandPassFilter(fs=10e6).fit(rows)
        padlen = min(3 * (2 * len(bandpass.sos_) + 1), rows.shape[1] - 1)
        expected = signal.sosfiltfilt(bandpass.sos_, rows, axis=-1, padlen=padlen)
        out = bandpass.transform(rows)
        assert out.dtype == dtype
        np.testing.assert_array_equal(out, expected.astype(dtype))


def test_steps_given_as_instances_or_names(data):
    train, test = data
    by_name = make_ranging_pipeline(train.fs, tof="cross-correlation",
                                    rectifier="polynomial")  # fmt: skip
    tof, rectifier = CrossCorrelationToF(fs=train.fs), PolynomialRectifier(degree=1)
    given = make_ranging_pipeline(train.fs, tof=tof, rectifier=rectifier)
    assert given.named_steps["tof"] is tof and given.named_steps["rectify"] is rectifier
    assert type(by_name.named_steps["tof"]) is CrossCorrelationToF
    by_name.set_params(rectify__degree=1)
    for pipeline in (by_name, given):
        pipeline.fit(train.waveforms, train.distance)
    np.testing.assert_array_equal(
        given.predict(test.waveforms), by_name.predict(test.waveforms)
    )


@pytest.mark.parametrize(
    ("params", "error", "match"),
    [
        (
            {"tof": CrossCorrelationToF},
            TypeError,
            r"tof must be the name of a pdm2learn.tof plugin \(one of "
            r"cross-correlation.*\) or an estimator instance with fit and transform "
            r"\(e.g. CrossCorrelationToF\(\)\), got <class",
        ),
        (
            {"rectifier": 2},
            TypeError,
            r"rectifier must be the name of a pdm2learn.rectifiers plugin \(one of "
            r"polynomial.*\) or an estimator instance .* got 2.",
        ),
        (
            {"tof": CrossCorrelationToF(fs=10e6)},
            ValueError,
            r"The tof estimator samples at fs=10000000.0 Hz but the pipeline at "
            r"fs=3600000.0 Hz",
        ),
        ({"tof": "envelopes"}, ValueError, r"Unknown pdm2learn.tof plugin 'envelopes'"),
    ],
)
def test_bad_step_specifications_raise(params, error, match):
    with pytest.raises(error, match=match):
        make_ranging_pipeline(3.6e6, **params)

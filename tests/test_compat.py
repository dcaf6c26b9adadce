"""The private-helper shims: the private path on the installed versions, and
the public fallbacks give the same answers and errors when a helper is gone."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy import signal
from sklearn.linear_model import LinearRegression
from sklearn.utils.validation import validate_data

from pdm2learn import _compat

SKLEARN_HELPERS = [
    "_check_feature_names",
    "_check_n_features",
    "_check_feature_names_in",
    "_check_sample_weight",
    "_get_feature_names",
]


@pytest.fixture(params=["private", "fallback"])
def path(request, monkeypatch):
    """Run a test on the installed helpers, then as if scikit-learn lacked them."""
    if request.param == "fallback":
        real = _compat._private

        def missing(module, name):
            return None if module.startswith("sklearn") else real(module, name)

        monkeypatch.setattr(_compat, "_private", missing)
    return request.param


@pytest.mark.parametrize("name", SKLEARN_HELPERS)
def test_the_installed_scikit_learn_has_every_helper(name):
    # If this fails, the shims run on their fallbacks: still correct, but the
    # private helper has moved and _compat should follow it.
    assert callable(_compat._private("sklearn.utils.validation", name))


def test_a_missing_helper_is_none():
    assert _compat._private("sklearn.utils.validation", "_no_such_helper") is None
    assert _compat._private("sklearn._no_such_module", "anything") is None


def test_nothing_private_is_looked_up_at_import():
    # Importing the package must not run the sosfilt self-check (it filters
    # a signal) or look up any helper: that happens on first use.
    code = (
        "import pdm2learn.preprocessing, pdm2learn.rectification; "
        "from pdm2learn import _compat; "
        "print(_compat._private.cache_info().currsize, "
        "_compat._sosfilt_kernel.cache_info().currsize)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["0", "0"]


def test_get_feature_names(path):
    frame = pd.DataFrame({"a": [1.0], "b": [2.0]})
    np.testing.assert_array_equal(_compat.get_feature_names(frame), ["a", "b"])
    assert _compat.get_feature_names(np.ones((1, 2))) is None


def test_check_feature_names_stores_then_checks(path):
    est = LinearRegression()
    frame = pd.DataFrame({"a": [1.0, 2.0], "b": [2.0, 3.0]})
    _compat.check_feature_names(est, frame, reset=True)
    np.testing.assert_array_equal(est.feature_names_in_, ["a", "b"])
    _compat.check_feature_names(est, frame, reset=False)
    with pytest.raises(ValueError, match="Feature names unseen at fit time"):
        _compat.check_feature_names(est, frame.rename(columns={"b": "c"}), reset=False)


def test_check_n_features(path):
    est = LinearRegression()
    _compat.check_n_features(est, np.ones((2, 3)), reset=True)
    assert est.n_features_in_ == 3
    _compat.check_n_features(est, np.ones((5, 3)), reset=False)
    with pytest.raises(
        ValueError,
        match="X has 2 features, but LinearRegression is expecting 3 features",
    ):
        _compat.check_n_features(est, np.ones((2, 2)), reset=False)


def test_feature_names_in(path):
    est = LinearRegression()
    validate_data(est, np.ones((2, 2)))
    np.testing.assert_array_equal(_compat.feature_names_in(est), ["x0", "x1"])
    np.testing.assert_array_equal(
        _compat.feature_names_in(est, ["p", "q"]), ["p", "q"]
    )
    with pytest.raises(ValueError, match="input_features should have length"):
        _compat.feature_names_in(est, ["p"])
    named = LinearRegression()
    validate_data(named, pd.DataFrame({"a": [1.0], "b": [2.0]}))
    np.testing.assert_array_equal(_compat.feature_names_in(named), ["a", "b"])
    with pytest.raises(ValueError, match="input_features is not equal to"):
        _compat.feature_names_in(named, ["a", "c"])


def test_check_sample_weight(path):
    X = np.ones((3, 2))
    np.testing.assert_array_equal(_compat.check_sample_weight(None, X), [1, 1, 1])
    np.testing.assert_array_equal(_compat.check_sample_weight(2, X), [2, 2, 2])
    got = _compat.check_sample_weight([1, 2, 3], X)
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, [1, 2, 3])
    with pytest.raises(ValueError, match=r"sample_weight.shape == \(2,\), expected"):
        _compat.check_sample_weight([1, 2], X)


def _rows_and_state():
    sos = signal.butter(3, [0.05, 0.2], btype="bandpass", output="sos")
    y = np.random.default_rng(1).standard_normal((3, 200))
    state = np.random.default_rng(2).standard_normal((3, len(sos), 2))
    expected, _ = signal.sosfilt(sos, y, axis=1, zi=state.transpose(1, 0, 2))
    return sos, y, state, expected


@pytest.mark.parametrize("kernel", ["installed", "public"])
def test_sosfilt_rows_equals_sosfilt(monkeypatch, kernel):
    if kernel == "installed":
        assert _compat._sosfilt_kernel() is not None, "this scipy has the kernel"
    else:
        monkeypatch.setattr(_compat, "_sosfilt_kernel", lambda: None)
    sos, y, state, expected = _rows_and_state()
    _compat.sosfilt_rows(sos, y, state)
    np.testing.assert_array_equal(y, expected)


def test_a_kernel_that_disagrees_or_fails_is_not_used():
    def wrong(sos, y, state):
        y *= 2.0

    def broken(sos, y, state):
        raise TypeError("signature changed")

    real = _compat._private("scipy.signal._sosfilt", "_sosfilt")
    assert _compat._agrees_with_sosfilt(real)
    assert not _compat._agrees_with_sosfilt(wrong)
    assert not _compat._agrees_with_sosfilt(broken)


def test_a_bad_kernel_falls_back_to_the_public_sosfilt(monkeypatch):
    monkeypatch.setattr(
        _compat, "_private", lambda module, name: lambda sos, y, state: None
    )
    _compat._sosfilt_kernel.cache_clear()
    try:
        assert _compat._sosfilt_kernel() is None
        sos, y, state, expected = _rows_and_state()
        _compat.sosfilt_rows(sos, y, state)
        np.testing.assert_array_equal(y, expected)
    finally:
        _compat._sosfilt_kernel.cache_clear()

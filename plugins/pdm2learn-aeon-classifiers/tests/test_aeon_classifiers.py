"""The aeon classifiers on simulated material records, using only pdm2learn's
public API (the simulator and its material sets)."""

import pickle

import numpy as np
import pytest
from aeon.classification.convolution_based import MiniRocketClassifier as AeonMiniRocket
from pdm2learn_aeon_classifiers import (
    CBOSSClassifier,
    MiniRocketClassifier,
    WEASEL2Classifier,
)
from sklearn.base import clone
from sklearn.model_selection import train_test_split

from pdm2learn.datasets import make_materials

# Sizes that keep each fit to seconds; the defaults are benchmarked in
# pdm2learn's benchmarks/bench_classifiers.py.
SMALL = {
    "minirocket": MiniRocketClassifier(n_kernels=840, random_state=0),
    "weasel2": WEASEL2Classifier(random_state=0),
    "cboss": CBOSSClassifier(n_parameter_samples=25, max_ensemble_size=10,
                             random_state=0),
}  # fmt: skip


@pytest.fixture(scope="module")
def daily():
    """The paper's five everyday targets, 16 records each, split 3:1."""
    data = make_materials("daily", n_per_class=16, random_state=3)
    return train_test_split(data.waveforms, data.target, test_size=0.25,
                            stratify=data.target, random_state=0)  # fmt: skip


@pytest.fixture(scope="module")
def fitted(daily):
    X_train, _, y_train, _ = daily
    return {name: clone(clf).fit(X_train, y_train) for name, clf in SMALL.items()}


@pytest.mark.parametrize("name", sorted(SMALL))
def test_tells_the_everyday_materials_apart(fitted, daily, name):
    _, X_test, _, y_test = daily
    clf = fitted[name]
    assert list(clf.classes_) == sorted(set(y_test))  # material names
    predicted = clf.predict(X_test)
    assert predicted.dtype == clf.classes_.dtype
    # 20 held-out records of five targets whose OA strength differs ×1 … ×100;
    # BOSS scores 1.00 on them. A chance-level classifier scores 0.2.
    assert np.mean(predicted == y_test) >= 0.9


@pytest.mark.parametrize("name", sorted(SMALL))
def test_probabilities_follow_classes_and_shapes_agree(fitted, daily, name):
    _, X_test, _, _ = daily
    clf = fitted[name]
    proba = clf.predict_proba(X_test)
    assert proba.shape == (len(X_test), clf.classes_.size)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    np.testing.assert_array_equal(clf.classes_[proba.argmax(axis=1)],
                                  clf.predict(X_test))  # fmt: skip
    # The time-series shape (n, 1, n_timepoints) is the same records.
    np.testing.assert_array_equal(clf.predict(X_test[:, None, :]), clf.predict(X_test))
    restored = pickle.loads(pickle.dumps(clf))
    np.testing.assert_array_equal(restored.predict(X_test), clf.predict(X_test))


def test_minirocket_is_aeons_with_the_same_seed(daily):
    X_train, X_test, y_train, _ = daily
    ours = MiniRocketClassifier(n_kernels=840, random_state=7).fit(X_train, y_train)
    theirs = AeonMiniRocket(n_kernels=840, random_state=7)
    theirs.fit(X_train[:, None, :], y_train)
    np.testing.assert_array_equal(ours.predict(X_test),
                                  theirs.predict(X_test[:, None, :]))  # fmt: skip


def test_a_random_state_instance_is_accepted_and_advanced(daily):
    X_train, _, y_train, _ = daily
    rng = np.random.RandomState(0)
    state = rng.get_state()[1].copy()
    MiniRocketClassifier(n_kernels=84, random_state=rng).fit(X_train, y_train)
    assert not np.array_equal(rng.get_state()[1], state)


def test_minirocket_pads_series_shorter_than_a_kernel():
    rng = np.random.default_rng(0)
    y = np.repeat(["low", "high"], 20)
    X = rng.normal(size=(40, 5)) + np.where(y == "high", 3.0, 0.0)[:, None]
    clf = MiniRocketClassifier(n_kernels=84, random_state=0).fit(X, y)
    assert clf.n_features_in_ == 5
    assert clf.score(X, y) == 1.0
    with pytest.raises(ValueError, match="X has 6 features, but"):
        clf.predict(np.zeros((2, 6)))


@pytest.mark.parametrize(
    ("clf", "message"),
    [
        (MiniRocketClassifier(n_kernels=0), "n_kernels must be an integer of at"),
        (MiniRocketClassifier(max_dilations_per_kernel=2.5),
         "max_dilations_per_kernel must be an integer of at least 1"),
        (WEASEL2Classifier(min_window=2), "min_window must be an integer of at least"
         " 3"),
        (WEASEL2Classifier(word_lengths=()), r"word_lengths must be a non-empty tuple"),
        (WEASEL2Classifier(word_lengths=(7, 0)), "tuple of positive integers"),
        (WEASEL2Classifier(norm_options=(1,)), "norm_options must be a non-empty tuple "
         "of booleans"),
        (WEASEL2Classifier(feature_selection="chi2"),
         "feature_selection must be one of chi2_top_k, random, none; got 'chi2'"),
        (WEASEL2Classifier(max_feature_count=-5), "max_feature_count must be an"),
        (CBOSSClassifier(max_win_len_prop=1.5),
         r"max_win_len_prop must be a fraction in \(0, 1\]"),
        (CBOSSClassifier(time_limit_in_minutes=-1), "time_limit_in_minutes must be a "
         "non-negative number"),
        (CBOSSClassifier(n_parameter_samples=0), "n_parameter_samples must be"),
    ],
)  # fmt: skip
def test_bad_parameters_are_named_in_fit(daily, clf, message):
    X_train, _, y_train, _ = daily
    with pytest.raises(ValueError, match=message):
        clf.fit(X_train, y_train)


def test_bad_records_say_how_to_fix_them(daily):
    X_train, _, y_train, _ = daily
    with pytest.raises(ValueError, match=r"needs series of 10 or more samples, got 8 "
                       r"\(n_features = 8\); use longer records"):  # fmt: skip
        CBOSSClassifier().fit(X_train[:, :8], y_train)
    with pytest.raises(ValueError, match="Expected one channel in 3-D waveforms"):
        WEASEL2Classifier().fit(np.stack([X_train, X_train], axis=1), y_train)
    with pytest.raises(ValueError, match=r"needs records of 2 or more classes; got 1 "
                       r"class \('steel'\)"):  # fmt: skip
        MiniRocketClassifier().fit(X_train[:4], ["steel"] * 4)

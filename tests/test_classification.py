"""Tests of SFA, BOSS, the BOSS 1-NN classifier and the BOSS ensemble.

The small examples are computed by hand in the comments; the UCR accuracy
tests use the datasets shipped inside the sktime package (official splits,
read locally, nothing downloaded).
"""

import pathlib
import pickle

import numpy as np
import pytest
import sktime
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, cross_val_score

from pdm2learn.classification import (
    BOSS,
    SFA,
    BOSSClassifier,
    BOSSEnsemble,
    boss_distance,
)
from pdm2learn.classification._boss import (
    bag_of_words,
    count_word_sets,
    count_words,
    nearest,
    numerosity_reduction,
)
from pdm2learn.classification._leave_one_out import (
    leave_one_out,
    leave_one_out_accuracy,
    set_distances,
)
from pdm2learn.classification._sfa import (
    _codes,
    _prefixes,
    equi_depth,
    fourier_values,
    symbolize,
    word_strings,
)
from pdm2learn.datasets import load_ts, make_materials


# Plain references for the compiled word kernels.
def learn_breakpoints(values, window, alphabet_size):
    """Equi-depth breakpoints over the disjoint windows of all-window values."""
    return equi_depth(values[:, ::window], window, alphabet_size)


def word_codes(symbols, alphabet_size, lengths):
    """Words as base-``alphabet_size`` numbers of their symbols, per length."""
    longest = max(lengths)
    powers = alphabet_size ** np.arange(longest - 1, -1, -1, dtype=np.int64)
    code = symbols[..., :longest] @ powers
    return {n: code // alphabet_size ** (longest - n) for n in lengths}


def value_codes(values, breakpoints, alphabet_size, lengths):
    """The compiled kernel on given Fourier values (no scaling, no conjugation)."""
    longest = max(lengths)
    values = np.ascontiguousarray(values, dtype=np.float64)
    edges = np.ascontiguousarray(breakpoints[:longest])
    code = _codes(values, 0, longest, np.ones(values.shape[:2]),
                  np.zeros(values.shape[0]), False, 0.0, edges,
                  alphabet_size)  # fmt: skip
    return _prefixes(code, alphabet_size, longest, lengths)


UCR = pathlib.Path(sktime.__file__).parent / "datasets" / "data"
R2 = 2 * np.sqrt(2)


def _ucr(name):
    X_train, y_train = load_ts(UCR / name / f"{name}_TRAIN.ts")
    X_test, y_test = load_ts(UCR / name / f"{name}_TEST.ts")
    return X_train, y_train, X_test, y_test


def _two_tones(n_per_class=8, n=64, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / n
    f = np.repeat([3.0, 9.0], n_per_class)
    phase = rng.uniform(0, 2 * np.pi, f.size)
    X = np.sin(2 * np.pi * f[:, None] * t + phase[:, None])
    X += 0.2 * rng.normal(size=X.shape)
    return X, np.repeat(["low", "high"], n_per_class)


# ------------------------------------------------------------------ SFA


def test_fourier_values_by_hand():
    # x = 0, 1, 0, −1, … ; window 4: X₁ = (a0 − a2) + i(a3 − a1), std = 1/√2;
    # the imaginary part is negated (Schäfer's sign convention).
    x = np.array([[0, 1, 0, -1, 0, 1, 0, -1]], dtype=float)
    values = fourier_values(x, window=4, n_values=2, norm_mean=True)
    expected = [[0, R2], [R2, 0], [0, -R2], [-R2, 0], [0, R2]]
    np.testing.assert_allclose(values[0], expected, atol=1e-12)


@pytest.mark.parametrize("norm_mean", [True, False])
@pytest.mark.parametrize("window", [5, 8, 13])
def test_fourier_values_match_fft_of_each_window(window, norm_mean):
    rng = np.random.default_rng(window)
    X = rng.normal(size=(3, 40)) + 5.0
    n_values = window - 2 * norm_mean
    values = fourier_values(X, window, n_values, norm_mean)
    windows = np.lib.stride_tricks.sliding_window_view(X, window, axis=1)
    spectra = np.fft.rfft(windows, axis=-1) / windows.std(axis=-1, keepdims=True)
    parts = []  # Re X_0, Im X_0 (= 0), Re X_1, −Im X_1, …; no Nyquist term
    for k in range(int(norm_mean), (window + 1) // 2):
        parts.append(spectra[..., k].real)
        parts.append(-spectra[..., k].imag)
    np.testing.assert_allclose(values, np.stack(parts, -1)[..., :n_values],
                               atol=1e-9)  # fmt: skip


def test_breakpoints_and_symbols_by_hand():
    # Six values, one window each (window 1: all disjoint), 3 letters: ranks
    # ⌈6/3⌉ = 2 and ⌈12/3⌉ = 4 of 0…5 are 2 and 4.
    values = np.array([5, 1, 4, 2, 3, 0], dtype=float).reshape(1, 6, 1)
    breakpoints = learn_breakpoints(values, window=1, alphabet_size=3)
    np.testing.assert_array_equal(breakpoints, [[2.0, 4.0]])
    probe = np.array([1.9, 2.0, 3.9, 4.0, 10.0]).reshape(1, 5, 1)
    np.testing.assert_array_equal(symbolize(probe, breakpoints).ravel(),
                                  [0, 1, 1, 2, 2])  # fmt: skip


def test_sfa_words_by_hand():
    # Training: cos(πj/2 + π/4) and its negative, window 4. Their disjoint
    # windows (j = 0 and 4) have (Re X₁, −Im X₁)/std = (2, −2) and (−2, 2), so
    # with 2 letters both breakpoints are 2 (rank ⌈2/2⌉ = 1). The query cos(πj/2)
    # has windows (2√2, 0), (0, −2√2), (−2√2, 0), (0, 2√2), (2√2, 0): words
    # ba aa aa ab ba.
    j = np.arange(8)
    train = np.cos(np.pi * j / 2 + np.pi / 4)
    sfa = SFA(window_size=4, word_length=2, alphabet_size=2)
    sfa.fit(np.vstack([train, -train]))
    np.testing.assert_allclose(sfa.breakpoints_, [[2.0], [2.0]])
    words = sfa.transform(np.cos(np.pi * j / 2)[None])
    np.testing.assert_array_equal(words, [[2, 0, 0, 1, 2]])
    assert list(word_strings(words[0], 2, 2)) == ["ba", "aa", "aa", "ab", "ba"]


def test_sfa_is_invariant_to_offset_and_scale_with_norm_mean():
    # New series (training windows sit exactly on the breakpoints, where
    # rounding may flip a symbol).
    sfa = SFA(window_size=16, word_length=6).fit(_two_tones()[0])
    X, _ = _two_tones(seed=1)
    np.testing.assert_array_equal(sfa.transform(3.0 * X + 7.0), sfa.transform(X))


def test_sfa_parameter_errors():
    X = np.zeros((2, 10))
    with pytest.raises(ValueError, match=r"word_length=8 needs 8 Fourier values, "
                       r"but a 5-sample window has 4 \(norm_mean=True\)"):  # fmt: skip
        SFA(window_size=5).fit(X)
    with pytest.raises(ValueError, match="longer than the 10-sample series"):
        SFA(window_size=11, word_length=2).fit(X)
    with pytest.raises(
        ValueError,
        match=r"The 'window_size' parameter of SFA must be an int in the range "
        r"\[2, inf\) or a float in the range \(0.0, 1.0\]. Got 1.5 instead.",
    ):
        SFA(window_size=1.5).fit(X)
    with pytest.raises(
        ValueError,
        match=r"The 'alphabet_size' parameter of SFA must be an int in the range "
        r"\[2, inf\). Got 1 instead.",
    ):
        SFA(window_size=5, word_length=2, alphabet_size=1).fit(X)


# ------------------------------------------------------------------ BOSS


def test_numerosity_reduction_counts_a_run_once():
    # Runs: 3 3 3 | 1 | 3 3 → kept 3, 1, 3; a run of k counts once (not ⌈k/2⌉).
    words = np.array([[3, 3, 3, 1, 3, 3]])
    keep = [[True, False, False, True, True, False]]
    np.testing.assert_array_equal(numerosity_reduction(words), keep)
    vocabulary, bags = bag_of_words(words, reduce=True)
    np.testing.assert_array_equal(vocabulary, [1, 3])
    np.testing.assert_array_equal(bags.toarray(), [[1, 2]])
    _, raw = bag_of_words(words, reduce=False)
    np.testing.assert_array_equal(raw.toarray(), [[1, 5]])


def test_word_zero_is_counted():
    vocabulary, bags = bag_of_words(np.array([[0, 0, 1, 0]]), reduce=True)
    np.testing.assert_array_equal(vocabulary, [0, 1])
    np.testing.assert_array_equal(bags.toarray(), [[2, 1]])


def test_boss_distance_by_hand_and_asymmetric():
    A = np.array([[2, 0, 1]])
    B = np.array([[1, 5, 1], [2, 0, 1], [0, 0, 0]])
    # (2−1)² + (1−1)² = 1 (word 1 absent from the query); 0; 2² + 1² = 5.
    np.testing.assert_array_equal(boss_distance(A, B), [[1, 0, 5]])
    # The other way round the 5 counts: (1−2)² + 5² + 0 = 26.
    np.testing.assert_array_equal(boss_distance(B[:1], A), [[26]])
    with pytest.raises(ValueError, match="same vocabulary"):
        boss_distance(A, B[:, :2])


# All words multiplied dense, all sparse, split between the two, and the
# default (this small problem: all dense).
@pytest.mark.parametrize(
    ("dense_fraction", "sparse_min"), [(0.0, 0), (2.0, 0), (0.3, 0), (0.1, 1 << 17)]
)
def test_batched_training_distances_equal_boss_distance(
    monkeypatch, dense_fraction, sparse_min
):
    import pdm2learn.classification._leave_one_out as module

    monkeypatch.setattr(module, "_DENSE_FRACTION", dense_fraction)
    monkeypatch.setattr(module, "_SPARSE_MIN", sparse_min)
    rng = np.random.default_rng(1)
    # Three word sets of the same 7 series, with different vocabularies.
    word_sets = np.stack([rng.integers(0, top, size=(7, 40)) for top in (5, 30, 400)])
    distances, shared = set_distances(count_word_sets(word_sets))
    off = ~np.eye(7, dtype=bool)  # the diagonal is left for the caller to mask
    for k, words in enumerate(word_sets):
        _, bags = bag_of_words(words, True)
        np.testing.assert_allclose(distances[k][off], boss_distance(bags, bags)[off])
        dense = bags.toarray()
        np.testing.assert_array_equal(shared[k], (dense > 0) @ (dense > 0).T)


def test_batched_distances_exact_for_long_series():
    # 6000 windows of 4 words: counts in the thousands, past float32's exact
    # range, so the products run in float64; still exactly boss_distance.
    rng = np.random.default_rng(5)
    words = rng.integers(0, 4, size=(1, 3, 6000))
    distances, _ = set_distances(count_word_sets(words))
    _, bags = bag_of_words(words[0], True)
    off = ~np.eye(3, dtype=bool)
    np.testing.assert_array_equal(distances[0][off], boss_distance(bags, bags)[off])


def test_set_counts_match_count_words_and_survive_huge_codes():
    rng = np.random.default_rng(2)
    words = rng.integers(0, 50, size=(2, 6, 30))
    words[1] += 2**61  # codes this large overflow word × n_series keys
    counts = count_word_sets(words)
    for k in range(2):
        vocabulary, rows, columns, values = counts.triplets(k)
        expected = count_words(words[k], True)
        np.testing.assert_array_equal(vocabulary, expected[0])
        for got, want in zip((rows, columns, values), expected[1:], strict=True):
            np.testing.assert_array_equal(got, want)
    assert counts.triplets(1)[0].min() >= 2**61


def test_batched_leave_one_out_equals_one_set_at_a_time():
    rng = np.random.default_rng(3)
    word_sets = rng.integers(0, 12, size=(4, 9, 25))
    priority = rng.permutation(9)
    found, _ = leave_one_out(word_sets, priority)
    for k, words in enumerate(word_sets):
        _, bags = bag_of_words(words, True)
        distances = boss_distance(bags, bags)
        np.fill_diagonal(distances, np.inf)
        dense = bags.toarray() > 0
        shared = dense.astype(int) @ dense.T.astype(int) > 0
        np.fill_diagonal(shared, False)
        np.testing.assert_array_equal(found[k], nearest(distances, priority, shared))


def test_value_codes_equal_word_codes_of_symbols():
    rng = np.random.default_rng(4)
    values = rng.normal(size=(3, 20, 6))
    breakpoints = np.sort(rng.normal(size=(6, 3)), axis=1)
    breakpoints[2, 2] = np.inf  # a position with fewer distinct bins
    lengths = [2, 4, 6]
    expected = word_codes(symbolize(values, breakpoints), 4, lengths)
    got = value_codes(values, breakpoints, 4, lengths)
    for length in lengths:
        np.testing.assert_array_equal(got[length], expected[length])


def test_boss_histograms_by_hand():
    # The query of test_sfa_words_by_hand: words ba aa aa ab ba → aa 1, ab 1,
    # ba 2 after numerosity reduction (aa 2 without).
    j = np.arange(8)
    train = np.cos(np.pi * j / 2 + np.pi / 4)
    query = np.cos(np.pi * j / 2)[None]
    fit_on = np.vstack([train, -train, query])  # the query's words are known
    for reduce, expected in ((True, [1, 1, 2]), (False, [2, 1, 2])):
        boss = BOSS(window_size=4, word_length=2, alphabet_size=2,
                    numerosity_reduction=reduce, sparse=False)  # fmt: skip
        boss.fit(fit_on[:2])
        boss.vocabulary_ = np.array([0, 1, 2])  # aa, ab, ba
        np.testing.assert_array_equal(boss.transform(query), [expected])
        assert list(boss.get_feature_names_out()) == ["aa", "ab", "ba"]


def test_boss_sparse_and_dense_agree_and_unseen_words_are_dropped():
    X, _ = _two_tones()
    sparse_bags = BOSS(window_size=12, word_length=4).fit(X[:8]).transform(X)
    dense = BOSS(window_size=12, word_length=4, sparse=False).fit(X[:8])
    np.testing.assert_array_equal(sparse_bags.toarray(), dense.transform(X))
    assert sparse_bags.shape[1] == dense.vocabulary_.size


# ------------------------------------------------------------ classifier


def test_classifier_2d_3d_float32_and_layout_agree():
    X, y = _two_tones()
    clf = BOSSClassifier(window_size=16, word_length=6, random_state=0).fit(X, y)
    reference = clf.predict(X)
    assert (reference == y).all()
    np.testing.assert_array_equal(clf.predict(X[:, None, :]), reference)
    np.testing.assert_array_equal(clf.predict(X.astype(np.float32)), reference)
    np.testing.assert_array_equal(clf.predict(np.asfortranarray(X)), reference)
    proba = clf.predict_proba(X)
    np.testing.assert_array_equal(proba.sum(axis=1), 1.0)
    assert set(np.unique(proba)) == {0.0, 1.0}


def test_classifier_ties_are_broken_by_random_state_reproducibly():
    # Two identical training series with different labels: a pure tie.
    x = np.sin(np.linspace(0, 9, 40))
    X, y = np.vstack([x, x]), np.array([0, 1])
    picks = {
        seed: BOSSClassifier(window_size=8, word_length=3, random_state=seed)
        .fit(X, y)
        .predict(x[None])[0]
        for seed in range(12)
    }
    assert set(picks.values()) == {0, 1}
    again = BOSSClassifier(window_size=8, word_length=3, random_state=5).fit(X, y)
    assert again.predict(x[None])[0] == picks[5]


def test_leave_one_out_score():
    X, y = _two_tones()
    clf = BOSSClassifier(window_size=16, word_length=6, random_state=0).fit(X, y)
    assert clf.leave_one_out_score(X) == 1.0
    with pytest.raises(ValueError, match="pass the training series"):
        clf.leave_one_out_score(X[:3])


# -------------------------------------------------------------- ensemble


@pytest.fixture(scope="module")
def gunpoint():
    return _ucr("GunPoint")


@pytest.mark.parametrize(
    ("name", "minimum"),
    # Published BOSS (bake-off resample means) minus 1.5 points: GunPoint
    # 0.994, ItalyPowerDemand ≈ 0.91. ArrowHead: the bake-off mean over
    # resamples is 0.875 (this implementation: 0.871 over 11 resamples), but
    # on the official split every implementation scores lower (aeon 1.6:
    # 0.834, this one 0.817); the bound is the official-split score.
    [("GunPoint", 0.979), ("ItalyPowerDemand", 0.895), ("ArrowHead", 0.81)],
)
def test_ucr_accuracy(name, minimum):
    X_train, y_train, X_test, y_test = _ucr(name)
    clf = BOSSEnsemble(random_state=0).fit(X_train, y_train)
    accuracy = np.mean(clf.predict(X_test) == y_test)
    assert accuracy >= minimum, accuracy


def test_ensemble_members_follow_the_paper(gunpoint):
    X_train, y_train, _, _ = gunpoint
    clf = BOSSEnsemble(random_state=0).fit(X_train, y_train)
    accuracies = clf.member_accuracies_
    assert clf.n_estimators_ == len(clf.estimators_) == accuracies.size > 1
    assert accuracies.min() >= 0.92 * accuracies.max()
    for member, accuracy in zip(clf.estimators_, accuracies, strict=True):
        assert member.alphabet_size == 4
        assert member.word_length in (8, 10, 12, 14, 16)
        assert member.window_size in clf.windows_
        assert member.leave_one_out_score(X_train) == accuracy
    assert {m.norm_mean for m in clf.estimators_} <= {True, False}
    assert clf.windows_[0] == 10 and clf.windows_[-1] <= 150


def test_ensemble_proba_float32_3d_and_n_jobs_agree(gunpoint):
    X_train, y_train, X_test, _ = gunpoint
    X_test = X_test[:30]
    clf = BOSSEnsemble(random_state=0, max_window=40).fit(X_train, y_train)
    proba = clf.predict_proba(X_test)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    np.testing.assert_array_equal(clf.predict(X_test),
                                  clf.classes_[proba.argmax(axis=1)])  # fmt: skip
    other = BOSSEnsemble(random_state=0, max_window=40, n_jobs=2)
    other.fit(X_train[:, None, :].astype(np.float32), y_train)
    np.testing.assert_array_equal(other.member_accuracies_, clf.member_accuracies_)
    np.testing.assert_array_equal(other.predict_proba(X_test), proba)


def test_ensemble_clone_pickle_gridsearch_cross_val(gunpoint):
    X_train, y_train, X_test, _ = gunpoint
    clf = BOSSEnsemble(random_state=0, max_window=30)
    restored = pickle.loads(pickle.dumps(clone(clf).fit(X_train, y_train)))
    expected = clf.fit(X_train, y_train).predict(X_test)
    np.testing.assert_array_equal(restored.predict(X_test), expected)
    scores = cross_val_score(clf, X_train, y_train, cv=3)
    assert scores.shape == (3,) and scores.min() > 0.7
    search = GridSearchCV(
        BOSSClassifier(random_state=0), {"window_size": [20, 40]}, cv=3
    ).fit(X_train, y_train)
    assert search.best_params_["window_size"] in (20, 40)


def test_ensemble_parameter_errors():
    X, y = _two_tones(n=12)
    with pytest.raises(ValueError, match="min_window=20 must be between 2 and the "
                       "longest window, 12 samples"):  # fmt: skip
        BOSSEnsemble(min_window=20).fit(X, y)
    with pytest.raises(
        ValueError,
        match=r"The 'threshold' parameter of BOSSEnsemble must be a float in the "
        r"range \(0.0, 1.0\]. Got 1.5 instead.",
    ):
        BOSSEnsemble(threshold=1.5).fit(X, y)
    with pytest.raises(
        ValueError,
        match=r"The 'window_step' parameter of BOSSEnsemble must be an int in the "
        r"range \[1, inf\) or None. Got 0 instead.",
    ):
        BOSSEnsemble(window_step=0).fit(X, y)
    with pytest.raises(
        ValueError,
        match=r"The 'max_window' parameter of BOSSEnsemble must be an int in the "
        r"range \[2, inf\) or a float in the range \(0.0, 1.0\]. Got 'all'",
    ):
        BOSSEnsemble(max_window="all").fit(X, y)


def test_breakpoints_skip_duplicates_like_schaefer():
    # Eight values 0 0 0 0 0 0 1 2 (window 1), 4 letters: rank ⌈8/4⌉ = 2 gives
    # 0; rank 4 is 0 again, so the next larger value, 1; rank 6 is 1 again:
    # 2. Nothing is left for a fourth letter in 0 0 0 0 0 0 0 1: +inf.
    values = np.array([0, 0, 0, 0, 0, 0, 1, 2], dtype=float).reshape(1, 8, 1)
    np.testing.assert_array_equal(learn_breakpoints(values, 1, 4), [[0, 1, 2]])
    values = np.array([0, 0, 0, 0, 0, 0, 0, 1], dtype=float).reshape(1, 8, 1)
    np.testing.assert_array_equal(learn_breakpoints(values, 1, 4),
                                  [[0, 1, np.inf]])  # fmt: skip


def test_nearest_ignores_references_sharing_no_word():
    distances = np.array([[4.0, 5.0], [4.0, 5.0]])
    shared = np.array([[False, True], [False, False]])
    # Row 0: reference 0 is nearer but shares no word; row 1: no reference
    # shares one, so all count.
    np.testing.assert_array_equal(nearest(distances, np.array([0, 1]), shared),
                                  [1, 0])  # fmt: skip


def test_ensemble_prefers_the_shorter_word_on_ties():
    X, y = _two_tones()
    clf = BOSSEnsemble(random_state=0, word_lengths=(8, 4)).fit(X, y)
    # Where length 4 is already perfect the search stops there; 8 is kept only
    # where it is strictly better.
    for member, accuracy in zip(clf.estimators_, clf.member_accuracies_, strict=True):
        words = member._words(X)
        short = leave_one_out_accuracy(words // 4**4, member.y_index_,
                                       member.priority_)  # fmt: skip
        assert member.word_length == 4 or accuracy > short
    assert clf.train_accuracy_ == 1.0


@pytest.mark.parametrize("factor", [10.0, 1e-3])
def test_words_and_predictions_do_not_depend_on_the_input_scale(factor):
    # Values that are zero in theory (the imaginary parts of a real window's
    # DC and Nyquist terms) must not be decided by rounding noise against a
    # breakpoint at 0: scaling the waveforms changes no word and no prediction.
    data = make_materials(n_per_class=12, random_state=0)
    X = np.asarray(data.waveforms, dtype=float)
    for norm_mean in (True, False):
        sfa = SFA(window_size=32, word_length=8, norm_mean=norm_mean)
        words = sfa.fit(X).transform(X)
        scaled = clone(sfa).fit(X * factor).transform(X * factor)
        np.testing.assert_array_equal(words, scaled)
    train, test = slice(0, None, 2), slice(1, None, 2)
    boss = BOSSClassifier(random_state=0).fit(X[train], data.target[train])
    again = clone(boss).fit(X[train] * factor, data.target[train])
    np.testing.assert_array_equal(
        boss.predict(X[test]), again.predict(X[test] * factor)
    )


def test_series_beyond_any_physical_scale_raise():
    X = np.random.default_rng(0).standard_normal((6, 64)) * 1e160
    with pytest.raises(ValueError, match=r"The series hold values up to .*rescale"):
        SFA(window_size=16).fit(X)


@pytest.mark.parametrize("bad", [0.0, 1.5, True, "long"])
def test_max_window_parsed_as_window_size(bad):
    # One rule for both: an int in samples or a float fraction of the length.
    X, y = np.random.default_rng(0).normal(size=(6, 40)), np.repeat([0, 1], 3)
    message = (
        r"max_window. parameter of BOSSEnsemble must be an int in the range "
        r"\[2, inf\) or a float in the range \(0.0, 1.0\]"
    )
    with pytest.raises(ValueError, match=message):
        BOSSEnsemble(max_window=bad).fit(X, y)
    grid = BOSSEnsemble(min_window=4, max_window=0.5)._window_grid(40)
    assert grid[-1] == 20

"""scikit-learn's common estimator checks over the classification stage.

The checks feed tiny random arrays (a few timepoints per row), so the windows
are given as a fraction of the series length and the words are short. Every
check a stage cannot pass is listed with its reason; ``xfail_strict=True``
makes a listed check that starts passing fail the suite.
"""

from sklearn.utils.estimator_checks import parametrize_with_checks

from pdm2learn.classification import BOSS, SFA, BOSSClassifier, BOSSEnsemble

SHORT = "a 1-sample series is shorter than any window; fit says so, not n_features"

# A mean-normalised 2-sample window has only its Nyquist term, which SFA does
# not use, so the tiniest windows are checked without mean normalisation.
TINY = {"window_size": 0.5, "word_length": 1, "alphabet_size": 2, "norm_mean": False}

ESTIMATORS = [
    SFA(**TINY),
    BOSS(**TINY, sparse=False),
    BOSS(**TINY),
    BOSSClassifier(**TINY, random_state=0),
    BOSSEnsemble(
        min_window=2, word_lengths=(2, 1), norm_options=(False,), random_state=0
    ),
]

EXPECTED_FAILED_CHECKS = {
    SFA: {"check_fit2d_1feature": SHORT},
    BOSS: {"check_fit2d_1feature": SHORT},
    BOSSClassifier: {"check_fit2d_1feature": SHORT},
    BOSSEnsemble: {"check_fit2d_1feature": SHORT},
}


@parametrize_with_checks(
    ESTIMATORS,
    expected_failed_checks=lambda est: EXPECTED_FAILED_CHECKS.get(type(est), {}),
    xfail_strict=True,
)
def test_sklearn_compatible(estimator, check):
    check(estimator)

"""scikit-learn's common estimator checks over the three classifiers.

The checks feed tiny random arrays: "series" of 1 to 5 samples. MiniRocket
zero-pads series shorter than its 9-sample kernels, so it runs every check.
WEASEL 2.0 and cBOSS need windows of 3 or more samples (aeon's SFA finds no
usable Fourier value in 2-sample windows), so the checks that feed 2-sample
series fail with the wrapper's error saying so; they are listed below.
For MiniRocket ``xfail_strict=True`` makes any check that starts failing or
passing against the list fail the suite; cBOSS's list is not strict, because
``check_estimators_pickle`` runs twice under one name and only its read-only
memory-map variant fails.

WEASEL 2.0 always fits an ensemble of 50 or more SFA transforms, seconds of
CPU even on these arrays, so it gets the checks of its parameters, of its
input errors and of one fit instead of the ~100 fits of the full list; the
input handling those would exercise is the shared adapter's, checked in full
on the other two.
"""

import pytest
from pdm2learn_aeon_classifiers import (
    CBOSSClassifier,
    MiniRocketClassifier,
    WEASEL2Classifier,
)
from sklearn.utils.estimator_checks import (
    check_dont_overwrite_parameters,
    check_estimators_nan_inf,
    check_estimators_unfitted,
    check_fit2d_1feature,
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
    parametrize_with_checks,
)

TWO_SAMPLES = (
    "2-sample series are shorter than the 3-sample shortest window; fit says so"
)
TWO_SAMPLE_CHECKS = (
    "check_estimators_overwrite_params",
    "check_estimators_fit_returns_self",
    "check_readonly_memmap_input",
    "check_classifier_data_not_an_array",
    "check_classifiers_classes",
    "check_classifiers_train",
    "check_fit_idempotent",
    "check_fit_check_is_fitted",
    "check_n_features_in",
)
CBOSS_FAILED_CHECKS = {
    **dict.fromkeys(TWO_SAMPLE_CHECKS, TWO_SAMPLES),
    "check_estimators_pickle": (
        "with readonly_memmap=True: aeon's BOSS members prune zeros from their "
        "stored training histograms in place when predicting (scipy's "
        "eliminate_zeros), which a read-only memory-mapped model refuses"
    ),
}


@parametrize_with_checks(
    [MiniRocketClassifier(n_kernels=84, max_dilations_per_kernel=4)],
    xfail_strict=True,
)
def test_minirocket_sklearn_compatible(estimator, check):
    check(estimator)


@parametrize_with_checks(
    [CBOSSClassifier(n_parameter_samples=4, max_ensemble_size=2, min_window=3,
                     random_state=0)],
    expected_failed_checks=lambda est: CBOSS_FAILED_CHECKS,
)  # fmt: skip
def test_cboss_sklearn_compatible(estimator, check):
    check(estimator)


WEASEL_CHECKS = (
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_get_params_invariance,
    check_set_params,
    check_estimators_unfitted,
    check_estimators_nan_inf,
    check_fit2d_1feature,
    check_dont_overwrite_parameters,
)


@pytest.mark.slow
@pytest.mark.parametrize("check", WEASEL_CHECKS, ids=lambda c: c.__name__)
def test_weasel2_sklearn_checks(check):
    weasel = WEASEL2Classifier(min_window=3, word_lengths=(2,),
                               feature_selection="none", random_state=0)  # fmt: skip
    check("WEASEL2Classifier", weasel)

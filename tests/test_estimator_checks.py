"""scikit-learn's common estimator checks over every ranging stage.

The checks feed tiny random arrays (a few "samples" per row), so the
sample-rate dependent parameters are given for a 1 Hz sample rate: windows and
templates of one or two samples. Every check a stage cannot pass is listed
below with its reason; ``xfail_strict=True`` makes a listed check that starts
passing fail the suite, so the list cannot go stale.
"""

from sklearn.utils.estimator_checks import parametrize_with_checks

from pdm2learn.fusion import ModalityFusion
from pdm2learn.preprocessing import BandPassFilter, TimeWindow
from pdm2learn.rectification import PolynomialRectifier
from pdm2learn.tof import CrossCorrelationToF

ESTIMATORS = [
    BandPassFilter(fs=1.0, low=0.1, high=0.3),
    TimeWindow(fs=1.0, start=0.0, stop=1.0),
    CrossCorrelationToF(
        fs=1.0, oa_window=(0.0, 2.0), us_window=(0.0, 2.0), template_duration=1.0
    ),
    # The checks' targets take two distinct values; a quadratic needs three
    # distinct distances (and says so), a line needs two.
    PolynomialRectifier(degree=1),
    ModalityFusion(),
]

EXPECTED_FAILED_CHECKS = {
    CrossCorrelationToF: {
        "check_fit2d_1feature": (
            "a 1-sample record is shorter than the 2-sample search window; fit "
            "raises a ValueError about the window, not about n_features"
        ),
    },
    PolynomialRectifier: {
        "check_sample_weight_equivalence_on_dense_data": (
            "sample_weight=None does not mean unit weights: each reading is "
            "weighted by the inverse of its distance's measurement variance, "
            "estimated from the repeated shots (paper eq. 3), so repeating rows "
            "is not equivalent to integer weights"
        ),
    },
}


@parametrize_with_checks(
    ESTIMATORS,
    expected_failed_checks=lambda est: EXPECTED_FAILED_CHECKS.get(type(est), {}),
    xfail_strict=True,
)
def test_sklearn_compatible(estimator, check):
    check(estimator)

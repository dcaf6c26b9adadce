"""scikit-learn's common estimator checks over every ranging stage."""

from sklearn.utils.estimator_checks import parametrize_with_checks

from pdm2learn.fusion import ModalityFusion
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.rectification import PolynomialRectifier
from pdm2learn.tof import CrossCorrelationToF

# The checks draw tiny random arrays (2-6 "samples" per row, fs meaningless):
# the sample-rate dependent parameters are scaled to a 1 Hz sample rate.
ESTIMATORS = [
    BandPassFilter(fs=1.0, low=0.1, high=0.3),
    CrossCorrelationToF(
        fs=1.0, oa_window=(0.0, 2.0), us_window=(0.0, 2.0), template_duration=1.0
    ),
    PolynomialRectifier(degree=1),
    ModalityFusion(),
]

EXPECTED_FAILED_CHECKS = {}


@parametrize_with_checks(
    ESTIMATORS,
    expected_failed_checks=lambda est: EXPECTED_FAILED_CHECKS.get(type(est), {}),
    xfail_strict=True,
)
def test_sklearn_compatible(estimator, check):
    check(estimator)

"""Parameters are validated in ``fit`` with scikit-learn's messages, units included.

The ToF, rectifier and classifier parameters are pinned next to their other
tests; here the other stages', and the constraints themselves.
"""

from numbers import Real

import numpy as np
import pandas as pd
import pytest

from pdm2learn.calibration import BeamCalibrator, TurntableCalibrator
from pdm2learn.classification import BOSSClassifier, SktimeClassifier
from pdm2learn.datasets import make_calibration
from pdm2learn.fusion import ModalityFusion
from pdm2learn.preprocessing import BandPassFilter, TimeWindow
from pdm2learn.reconstruction import Reconstructor
from pdm2learn.utils import Quantity, Span

WAVEFORMS = np.random.default_rng(0).normal(size=(4, 2000))
POINTS = make_calibration(mode="centers", random_state=0).points
SERIES = np.random.default_rng(0).normal(size=(6, 1, 40))
LABELS = np.array([0, 1] * 3)


def _fit(estimator):
    """Fit on inputs of the estimator's stage (only the parameters matter)."""
    if isinstance(estimator, (BeamCalibrator, TurntableCalibrator)):
        return estimator.fit(POINTS)
    if isinstance(estimator, Reconstructor):
        shots = POINTS[["sx", "sy", "sz", "theta"]].assign(d_oa=POINTS["d"])
        return estimator.fit(shots)
    if isinstance(estimator, ModalityFusion):
        return estimator.fit([[10.0, 10.1]], [10.0])
    if isinstance(estimator, (BOSSClassifier, SktimeClassifier)):
        return estimator.fit(SERIES, LABELS)
    return estimator.fit(WAVEFORMS)


@pytest.mark.parametrize(
    ("estimator", "match"),
    [
        # A sample rate in MHz, corners in MHz.
        (
            BandPassFilter(fs=10.0),
            r"The 'fs' parameter of BandPassFilter must be a float in the range "
            r"\[1000, 1e\+11\] in hertz \(Hz\), typically 1e\+07 Hz. Got 10.0",
        ),
        (
            BandPassFilter(low=0.3, high=1.2),
            r"The 'low' parameter of BandPassFilter must be a float in the range "
            r"\[1, inf\) in hertz \(Hz\), typically 300000 Hz. Got 0.3 instead.",
        ),
        (
            BandPassFilter(order=2.5),
            r"The 'order' parameter of BandPassFilter must be an int in the range "
            r"\[1, inf\). Got 2.5 instead.",
        ),
        # A window in µs.
        (
            TimeWindow(start=50.0, stop=180.0),
            r"The 'start' parameter of TimeWindow must be a float in the range "
            r"\[0, 0.01\] in seconds \(s\), typically 5e-05 s. Got 50.0 instead.",
        ),
        (
            ModalityFusion(variances="equal"),
            r"The 'variances' parameter of ModalityFusion must be an array-like or "
            r"None. Got 'equal' instead.",
        ),
        # Standard deviations in µm, a lead radius in µm, an angle in degrees.
        (
            BeamCalibrator(stage_std=10.0),
            r"The 'stage_std' parameter of BeamCalibrator must be a float in the "
            r"range \(0, 1\] in millimetres \(mm\), typically 0.01 mm. Got 10.0",
        ),
        (
            TurntableCalibrator(filament_radius=250.0),
            r"The 'filament_radius' parameter of TurntableCalibrator must be a float "
            r"in the range \[0, 5\] in millimetres \(mm\), typically 0.25 mm. Got "
            r"250.0 instead.",
        ),
        (
            TurntableCalibrator(theta_std=0.05 * 180),
            r"The 'theta_std' parameter of TurntableCalibrator must be a float in "
            r"the range \(0, 0.1\] in radians \(rad\), typically 0.000872665 rad. "
            r"Got 9.0 instead.",
        ),
        (
            TurntableCalibrator(refine="yes"),
            r"The 'refine' parameter of TurntableCalibrator must be an instance of "
            r"'bool' or an instance of 'numpy.bool'. Got 'yes' instead.",
        ),
        (
            Reconstructor(calibrator="rig.json"),
            r"The 'calibrator' parameter of Reconstructor must be an object "
            r"implementing 'transform' or None. Got 'rig.json' instead.",
        ),
        (
            Reconstructor(modalities="oa"),
            r"The 'modalities' parameter of Reconstructor must be an array-like. "
            r"Got 'oa' instead.",
        ),
        (
            BOSSClassifier(window_size=1),
            r"The 'window_size' parameter of BOSSClassifier must be an int in the "
            r"range \[2, inf\) or a float in the range \(0.0, 1.0\]. Got 1 instead.",
        ),
        (
            BOSSClassifier(random_state="seed"),
            r"The 'random_state' parameter of BOSSClassifier must be an int in the "
            r"range \[0, 4294967295\], an instance of 'numpy.random.mtrand."
            r"RandomState' or None. Got 'seed' instead.",
        ),
        (
            SktimeClassifier("boss"),
            r"The 'estimator' parameter of SktimeClassifier must be an object "
            r"implementing 'fit' and 'predict'. Got 'boss' instead.",
        ),
    ],
    ids=lambda v: type(v).__name__ if not isinstance(v, str) else None,
)
def test_bad_parameters_are_refused_naming_the_unit(estimator, match):
    with pytest.raises((ValueError, TypeError), match=match):
        _fit(estimator)


def test_quantity_bounds_a_physical_range():
    margin = Quantity(Real, 0, 1e-4, closed="both", unit="s", typical=5e-6)
    assert [margin.is_satisfied_by(v) for v in (0.0, 5e-6, 1e-4)] == [True] * 3
    assert not any(margin.is_satisfied_by(v) for v in (0.5, -1e-9, np.nan, "5us"))
    assert str(margin) == (
        "a float in the range [0, 0.0001] in seconds (s), typically 5e-06 s"
    )


def test_span_is_an_ordered_pair_in_range():
    window = Span(0, 1e-2, unit="s", typical=(50e-6, 90e-6))
    assert window.is_satisfied_by((50e-6, 90e-6))
    assert window.is_satisfied_by(np.array([0.0, 1e-2]))
    for bad in ((90e-6, 50e-6), (50.0, 90.0), (0.0,), (0.0, np.nan), "ab", None):
        assert not window.is_satisfied_by(bad), bad
    assert str(window) == (
        "a (start, stop) pair in seconds (s) with 0 <= start < stop <= 0.01, "
        "typically (5e-05, 9e-05) s"
    )


def test_a_rectifier_checks_the_temperature_set_after_fit():
    # Between fit and transform, for the air of the shots: in °C, not K.
    from pdm2learn.rectification import PolynomialRectifier

    t = np.linspace(60e-6, 90e-6, 8)[:, None]
    rectifier = PolynomialRectifier(degree=1, temperature=20.0).fit(t, 343e3 * t[:, 0])
    rectifier.set_params(temperature=293.15)
    with pytest.raises(ValueError, match=r"'temperature' parameter .* Got 293.15"):
        rectifier.transform(t)


def test_a_calibrator_transform_needs_a_shot_table():
    calibrator = BeamCalibrator().fit(POINTS)
    with pytest.raises(
        ValueError,
        match=r"BeamCalibrator.transform needs a pandas DataFrame with columns d, "
        r"sx, sy, sz",
    ):
        calibrator.transform(pd.DataFrame({"d": [1.0]}))

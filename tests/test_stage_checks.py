"""The stage checks of ``pdm2learn.utils.estimator_checks`` catch broken plugins.

Each broken estimator below is a built-in one with one thing wrong, the kind
of slip a plugin author makes; the check of its stage must say what.
"""

from typing import ClassVar

import numpy as np
import pytest
from sklearn.dummy import DummyClassifier

from pdm2learn.calibration import BeamCalibrator
from pdm2learn.classification import BOSSClassifier
from pdm2learn.reconstruction import Reconstructor
from pdm2learn.rectification import PolynomialRectifier
from pdm2learn.sources import Source, VirtualRig
from pdm2learn.tof import CrossCorrelationToF
from pdm2learn.utils.estimator_checks import (
    check_calibrator,
    check_classifier,
    check_parameter_constraints,
    check_reconstructor,
    check_rectifier,
    check_source,
    check_tof_estimator,
)


class RoundTripToF(CrossCorrelationToF):
    """Forgets to halve the US round trip."""

    def _estimate(self, X):
        result = super()._estimate(X)
        result["tof_us"] = 2 * result["tof_us"]
        return result


class ZeroForAbsentToF(CrossCorrelationToF):
    """Reports an absent pulse as 0 s instead of NaN."""

    def _estimate(self, X):
        result = super()._estimate(X)
        for column in ("tof_oa", "tof_us"):
            result[column] = np.nan_to_num(result[column])
        return result


class NoQualityToF(CrossCorrelationToF):
    def _estimate(self, X):
        result = super()._estimate(X)
        del result["quality_us"]
        return result


class MetresRectifier(PolynomialRectifier):
    """Gives distances in m."""

    def _fit_column(self, t, d, weight, previous):
        column_map = super()._fit_column(t, d, weight, previous)
        return lambda t: column_map(t) / 1e3


class UncheckedRectifier(PolynomialRectifier):
    """Adds a parameter without declaring its constraint."""

    def __init__(self, degree=2, variance="pooled", loss="squared",
                 temperature=None, humidity=50.0, clip=False):  # fmt: skip
        super().__init__(degree, variance, loss, temperature, humidity)
        self.clip = clip


class TiltedBeam(BeamCalibrator):
    """Returns a beam direction that is not a unit vector."""

    def _fit(self, points):
        super()._fit(points)
        self.v_ = 2 * self.v_
        return self


class GuessingReconstructor(Reconstructor):
    """Fills a missing distance with the other modality's instead of dropping it."""

    def _transform(self, X):
        return super()._transform(X.assign(d_us=X["d_us"].fillna(X["d_oa"])))


class UnknownCapability(VirtualRig):
    capabilities: ClassVar[frozenset] = frozenset({"scene", "teleport"})


@pytest.mark.parametrize(
    ("check", "estimator", "match"),
    [
        (check_tof_estimator, RoundTripToF(), "tof_us grows with distance as sound"),
        (check_tof_estimator, ZeroForAbsentToF(), "reports pulses in noise"),
        (check_tof_estimator, NoQualityToF(), "_estimate returned no quality_us"),
        (check_tof_estimator, PolynomialRectifier(), "not a pdm2learn.tof.Base"),
        (check_rectifier, MetresRectifier(), "maps ToFs in s to distances in mm"),
        (check_parameter_constraints, UncheckedRectifier(),
         r"no constraint for the parameter\(s\) \['clip'\]"),
        (check_parameter_constraints, CrossCorrelationToF(window_margin=0.5),
         "window_margin=0.5 breaks its own constraint"),
        (check_calibrator, TiltedBeam(), "v_ must be the beam direction as a unit"),
        (check_reconstructor, GuessingReconstructor(),
         "one per shot and responding modality"),
        (check_classifier, DummyClassifier(), "tells the two echoes apart"),
        (check_source, UnknownCapability, "capabilities must be a frozenset of"),
        (check_source, Source, r"leaves \['close', 'scanner'\] unimplemented"),
    ],
    ids=lambda v: getattr(v, "__name__", type(v).__name__),
)
def test_a_check_names_what_is_broken(check, estimator, match):
    with pytest.raises((AssertionError, RuntimeError), match=match):
        check(estimator)


@pytest.mark.parametrize(
    ("check", "estimator"),
    [
        (check_tof_estimator, CrossCorrelationToF()),
        (check_rectifier, PolynomialRectifier()),
        (check_calibrator, BeamCalibrator()),
        (check_reconstructor, Reconstructor()),
        (check_classifier, BOSSClassifier(random_state=0)),
    ],
    ids=lambda v: getattr(v, "__name__", type(v).__name__),
)
def test_the_built_in_stages_pass_their_checks(check, estimator):
    check(estimator)

"""scikit-learn's checks and the stage checks on every registered plugin.

Every estimator registered in the plugin groups (``pdm2learn.plugins``: the
built-in ones and any installed third-party package's) gets scikit-learn's
common checks and the checks of its stage
(:mod:`pdm2learn.utils.estimator_checks`); sources get the source contract
check. So do the public estimators that are not plugins (the preprocessing,
fusion and time-series steps, and the sktime adapter).

scikit-learn's checks feed tiny random arrays (a few samples a row, two random
targets), so a few estimators get parameters for those checks only
(``SKLEARN_PARAMS``); the stage checks use each estimator as registered, with
its defaults. Every check an estimator cannot pass is listed, with its
reason, in ``EXPECTED_FAILED_CHECKS``; ``strict`` makes a listed check that
starts passing fail, so the list cannot go stale.

Third-party plugins get scikit-learn's checks that generate no data and their
stage's checks, on realistic simulated data with their defaults: which
parameters fit tiny random arrays, and which checks fail for a reason, only
their authors know, and their own tests run all of scikit-learn's checks
through :func:`pdm2learn.utils.estimator_checks.parametrize_with_checks`.
"""

import contextlib

import numpy as np
import pytest

from pdm2learn.classification import (
    BOSS,
    SFA,
    BOSSClassifier,
    BOSSEnsemble,
    SktimeClassifier,
)
from pdm2learn.fusion import ModalityFusion
from pdm2learn.hardware import RigEmulator, ScanPlan
from pdm2learn.plugins import STAGES, describe, load_all
from pdm2learn.preprocessing import BandPassFilter, TimeWindow
from pdm2learn.rectification import PolynomialRectifier
from pdm2learn.sources import EmulatedRig, ReplayRig, SerialRig, VirtualRig
from pdm2learn.tof import CrossCorrelationToF
from pdm2learn.utils.estimator_checks import check_source, parametrize_with_checks

ESTIMATOR_STAGES = [s for s in STAGES if s != "sources"]


def _plugins():
    """Every registered estimator class, and whether pdm2learn itself provides it."""
    found = {}
    for stage in ESTIMATOR_STAGES:
        distributions = {name: dist for name, _, dist in describe(stage)}
        for name, cls in load_all(stage).items():
            found[cls] = distributions[name].split()[0] == "pdm2learn"
    return found


PLUGINS = _plugins()
# Public estimators that are steps of a pipeline but not plugins of a stage.
NOT_PLUGINS = [BandPassFilter, TimeWindow, ModalityFusion, SFA, BOSS]

# A mean-normalised 2-sample window has only its Nyquist term, which SFA does
# not use, so the tiniest windows are checked without mean normalisation.
TINY_WORDS = {"window_size": 0.5, "word_length": 1, "alphabet_size": 2,
              "norm_mean": False}  # fmt: skip
SKLEARN_PARAMS = {
    # Windows and template of one or two samples (at 1 MHz).
    CrossCorrelationToF: {"fs": 1e6, "oa_window": (0.0, 2e-6),
                          "us_window": (0.0, 2e-6), "template_duration": 1e-6},
    # The checks' targets take two distinct values; a quadratic needs three
    # distinct distances (and says so), a line needs two.
    PolynomialRectifier: {"degree": 1},
    BandPassFilter: {"fs": 1e6, "low": 1e5, "high": 3e5},
    TimeWindow: {"fs": 1e6, "start": 0.0, "stop": 1e-6},
    SFA: TINY_WORDS,
    BOSS: {**TINY_WORDS, "sparse": False},
    BOSSClassifier: {**TINY_WORDS, "random_state": 0},
    BOSSEnsemble: {"min_window": 2, "word_lengths": (2, 1),
                   "norm_options": (False,), "random_state": 0},
}  # fmt: skip

SHORT = "a 1-sample series is shorter than any window; fit says so, not n_features"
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
    SFA: {"check_fit2d_1feature": SHORT},
    BOSS: {"check_fit2d_1feature": SHORT},
    BOSSClassifier: {"check_fit2d_1feature": SHORT},
    BOSSEnsemble: {"check_fit2d_1feature": SHORT},
}

ESTIMATORS = [
    *(cls() for cls in [*PLUGINS, *NOT_PLUGINS]),
    SktimeClassifier(BOSSClassifier(random_state=0)),
]


def test_every_stage_has_a_plugin_under_check():
    stages = {s: load_all(s) for s in ESTIMATOR_STAGES}
    assert all(stages.values()), {s: list(p) for s, p in stages.items()}
    names = {type(e).__name__ for e in ESTIMATORS}
    assert {"Reconstructor", "SktimeClassifier", "BeamCalibrator"} <= names


@parametrize_with_checks(
    ESTIMATORS,
    expected_failed_checks=lambda est: EXPECTED_FAILED_CHECKS.get(type(est), {}),
    sklearn_params=lambda est: SKLEARN_PARAMS.get(type(est), {}),
    data_checks=lambda est: PLUGINS.get(type(est), True),
)
def test_estimator_contract(estimator, check):
    check(estimator)


def test_sktime_adapter_passes_sktimes_checks():
    from sktime.utils.estimator_checks import check_estimator

    results = check_estimator(SktimeClassifier, raise_exceptions=False)
    failed = {name: result for name, result in results.items() if result != "PASSED"}
    assert len(results) > 100 and not failed, failed


# ------------------------------------------------------------------ sources

PLAN = ScanPlan.rotary(np.radians([0.0, 180.0]), [40.0], x=200.0, y=140.0)
FAST = {"boot_timeout": 2.0, "probe_after": 0.3, "timeout": 3.0}


@contextlib.contextmanager
def _serial(tmp_path):
    with RigEmulator() as rig:
        yield SerialRig(rig.motion_port, rig.sensor_port, motion_options=FAST,
                        n_samples=400)  # fmt: skip


@contextlib.contextmanager
def _replay(tmp_path):
    with VirtualRig(n_samples=400) as rig:
        rig.acquire(PLAN, tmp_path / "recorded.h5")
    yield ReplayRig(tmp_path / "recorded.h5")


# How to build each built-in source on this machine, devices emulated.
SOURCES = {
    VirtualRig: lambda tmp_path: contextlib.nullcontext(VirtualRig(n_samples=400)),
    EmulatedRig: lambda tmp_path: contextlib.nullcontext(EmulatedRig(n_samples=400)),
    SerialRig: _serial,
    ReplayRig: _replay,
}


@pytest.mark.parametrize(
    "source_class", load_all("sources").values(), ids=lambda cls: cls.__name__
)
def test_source_contract(source_class, tmp_path):
    check_source(source_class)
    if source_class not in SOURCES:
        pytest.skip(f"{source_class.__name__} needs devices this test cannot build")
    with SOURCES[source_class](tmp_path) as source:
        check_source(source, plan=PLAN, path=tmp_path / "scan.h5")

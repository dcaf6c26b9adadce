"""Checks that an estimator keeps the contract of its pdm2learn stage.

For plugin authors' own tests, as :mod:`sklearn.utils.estimator_checks` is
for scikit-learn estimators (and ``imblearn.utils.estimator_checks`` for
samplers). Each stage has a check that fits the estimator on simulated data of
that stage and asserts what the next stage relies on:

- :func:`check_tof_estimator`: ``(n, n_t)`` and ``(n, 1, n_t)`` waveforms give
  the same one-way ``tof_oa``, ``tof_us`` in s, that follow the distances at
  the speed of sound, ``NaN`` (not a guess) on noise, and ``estimate`` adds
  the ``quality_*`` columns;
- :func:`check_rectifier`: times of flight in s map to distances in mm,
  ``NaN`` passes through per modality, columns ``d_oa``, ``d_us``, and the
  temperature compensation undoes a change of the sound speed;
- :func:`check_calibrator`: a centre-point table gives a unit beam direction
  ``v_`` near the truth, and ``transform`` an ``x, y, z`` table in mm;
- :func:`check_reconstructor`: shots give one point per responding modality,
  with the points table's columns; ``NaN`` distances are dropped;
- :func:`check_classifier`: series in both shapes give the same labels, which
  separate two materials' echoes;
- :func:`check_source`: a :class:`~pdm2learn.sources.Source` declares known
  capabilities, and (given a plan) scans and records it.

:func:`check_parameter_constraints` (every stage) asserts that every
parameter has a constraint that its default meets. :func:`parametrize_with_checks`
yields all of them with scikit-learn's own checks, as a pytest decorator::

    from pdm2learn.utils.estimator_checks import parametrize_with_checks

    @parametrize_with_checks([MyToF(fs=10e6)])
    def test_my_plugin(estimator, check):
        check(estimator)
"""

import functools
import json
import warnings

import numpy as np
import pandas as pd
from sklearn.base import clone, is_classifier
from sklearn.utils import estimator_checks as sklearn_checks
from sklearn.utils import get_tags

from pdm2learn._compat import make_constraint

__all__ = [
    "check_calibrator",
    "check_classifier",
    "check_parameter_constraints",
    "check_reconstructor",
    "check_rectifier",
    "check_source",
    "check_tof_estimator",
    "parametrize_with_checks",
    "stage_checks",
]

# The checks of scikit-learn's that generate no data: the only ones that
# apply to estimators of tables (calibrators, reconstructors), whose input
# numeric arrays cannot express.
_API_CHECKS = (
    sklearn_checks.check_no_attributes_set_in_init,
    sklearn_checks.check_get_params_invariance,
    sklearn_checks.check_set_params,
    sklearn_checks.check_estimator_repr,
    sklearn_checks.check_parameters_default_constructible,
)


# --------------------------------------------------------------------- data


@functools.cache
def _ranging():
    """Band-passed waveforms of the aluminium block at 12 distances, twice."""
    from pdm2learn.datasets import make_ranging
    from pdm2learn.preprocessing import BandPassFilter

    draws = []
    for seed in (0, 1):
        data = make_ranging(
            distances=np.arange(7.0, 16.5, 0.8), n_repeats=2, random_state=seed
        )
        X = BandPassFilter(fs=data.fs).fit_transform(data.waveforms)
        draws.append((X, data.distance))
    return (*draws, data.fs)


@functools.cache
def _calibration():
    from pdm2learn.datasets import make_calibration

    return make_calibration(mode="centers", random_state=0)


def _tof_of(distance, rng):
    """Synthetic one-way ToFs in s of a sensor with a 12 mm internal path."""
    from pdm2learn.acoustics import sound_speed

    speed = sound_speed(20.0, 50.0) * 1e3  # mm/s
    # A small quadratic delay bias, as the beam's, and 2 ns of noise.
    base = (distance + 12.0 + 0.002 * (distance - 11.0) ** 2) / speed
    return np.column_stack(
        [base + 2e-9 * rng.standard_normal(distance.size) for _ in range(2)]
    )


def _with_fs(estimator, fs):
    estimator = clone(estimator)
    if "fs" in estimator.get_params():
        estimator.set_params(fs=fs)
    return estimator


def _name(estimator):
    return type(estimator).__name__


# ------------------------------------------------------------ stage checks


def check_parameter_constraints(estimator):
    """Every parameter is declared in ``_parameter_constraints``, and its value fits.

    The stage base classes validate parameters against these constraints in
    ``fit``, so an undeclared parameter is never checked; the values of the
    estimator given (its defaults, or those a test chose) must pass.
    """
    name = _name(estimator)
    constraints = getattr(estimator, "_parameter_constraints", None)
    assert isinstance(constraints, dict), (
        f"{name} declares no _parameter_constraints: list what each parameter "
        "may be (numbers with pdm2learn.utils.Quantity, choices with StrOptions)."
    )
    params = estimator.get_params(deep=False)
    missing = sorted(set(params) - set(constraints))
    assert not missing, f"{name} has no constraint for the parameter(s) {missing}."
    for param, value in params.items():
        allowed = [make_constraint(c) for c in constraints[param]]
        assert any(c.is_satisfied_by(value) for c in allowed), (
            f"{name}'s {param}={value!r} breaks its own constraint."
        )


def check_tof_estimator(estimator):
    """The ToF stage's contract, on simulated waveforms of an aluminium block."""
    from pdm2learn.tof import TOF_COLUMNS, BaseToFEstimator

    name = _name(estimator)
    assert isinstance(estimator, BaseToFEstimator), (
        f"{name} is not a pdm2learn.tof.BaseToFEstimator."
    )
    (X, d), (X_test, d_test), fs = _ranging()
    fitted = _with_fs(estimator, fs)
    assert fitted.fit(X, d) is fitted, f"{name}.fit must return self."
    tof = fitted.transform(X_test)
    assert tof.shape == (len(X_test), 2) and tof.dtype.kind == "f", tof.shape
    assert list(fitted.get_feature_names_out()) == list(TOF_COLUMNS)
    np.testing.assert_array_equal(
        fitted.transform(X_test[:, None, :]),
        tof,
        err_msg=f"{name}: (n, 1, n_t) waveforms read otherwise than (n, n_t).",
    )
    found = np.isfinite(tof)
    assert found.mean(axis=0).min() >= 0.9, (
        f"{name} finds the OA and US pulses of a clear target in only "
        f"{found.mean(axis=0)} of the shots."
    )
    duration = X.shape[1] / fs
    assert np.all((tof[found] > 0) & (tof[found] < duration)), (
        f"{name}'s times of flight are not within the {duration:g} s record: "
        "they are in s, from the trigger."
    )
    for j, column in enumerate(TOF_COLUMNS):
        keep = found[:, j]
        slope = np.polyfit(d_test[keep], tof[keep, j], 1)[0]  # s/mm
        speed = 1e-3 / slope
        assert 250 < speed < 450, (
            f"{name}'s {column} grows with distance as sound of {speed:.0f} m/s "
            "would: one-way times in s (the US round trip halved) follow sound "
            "in air, 343 m/s."
        )
    estimate = fitted.estimate(X_test)
    assert isinstance(estimate, pd.DataFrame), f"{name}.estimate: a DataFrame"
    np.testing.assert_array_equal(estimate[list(TOF_COLUMNS)].to_numpy(), tof)
    for j, modality in enumerate(("oa", "us")):
        quality = estimate[f"quality_{modality}"].to_numpy()[found[:, j]]
        assert np.all((quality >= -1) & (quality <= 1)), (
            f"{name}'s quality_{modality} leaves [-1, 1]."
        )
    noise = np.random.default_rng(0).normal(scale=1e-3, size=(4, X.shape[1]))
    assert np.isnan(fitted.transform(noise)).all(), (
        f"{name} reports pulses in noise: a modality without a pulse is NaN."
    )
    try:
        fitted.transform(X_test[:, :-1])
    except ValueError:
        pass
    else:
        raise AssertionError(f"{name} reads waveforms of another length.")


def check_rectifier(estimator):
    """The rectify stage's contract, on synthetic times of flight."""
    from pdm2learn.acoustics import sound_speed
    from pdm2learn.rectification import BaseRectifier

    name = _name(estimator)
    assert isinstance(estimator, BaseRectifier), (
        f"{name} is not a pdm2learn.rectification.BaseRectifier."
    )
    rng = np.random.default_rng(0)
    d = np.repeat(np.arange(6.5, 17.0, 0.5), 3)
    t = _tof_of(d, rng)
    fitted = clone(estimator).set_params(temperature=None)
    assert fitted.fit(t, d) is fitted, f"{name}.fit must return self."
    out = fitted.transform(t)
    assert out.shape == t.shape, out.shape
    error = np.abs(out - d[:, None]).max()
    assert error < 0.05, (
        f"{name} maps ToFs in s to distances in mm {error:.3g} mm off on a "
        "smooth calibration."
    )
    assert list(fitted.get_feature_names_out()) == ["d_oa", "d_us"]
    missing = t.copy()
    missing[:4, 0] = np.nan
    partial = fitted.transform(missing)
    assert np.isnan(partial[:4, 0]).all() and np.isfinite(partial[:, 1]).all(), (
        f"{name}: a NaN ToF gives a NaN distance in its modality only."
    )
    framed = (
        clone(fitted)
        .set_output(transform="pandas")
        .fit(pd.DataFrame(t, columns=["tof_oa", "tof_us"]), d)
        .transform(pd.DataFrame(t, columns=["tof_oa", "tof_us"]))
    )
    assert list(framed.columns) == ["d_oa", "d_us"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        one = clone(fitted).fit(np.column_stack([t[:, 0], np.full(d.size, np.nan)]), d)
    assert any(issubclass(w.category, UserWarning) for w in caught), (
        f"{name} is silent about a modality without any reading in training."
    )
    assert np.isnan(one.transform(t)[:, 1]).all()
    # Calibrated at 20 °C, used at 30 °C: the shorter ToFs read the same.
    warm = clone(fitted).set_params(temperature=20.0).fit(t, d)
    ratio = sound_speed(20.0, warm.humidity) / sound_speed(30.0, warm.humidity)
    warm.set_params(temperature=30.0)
    np.testing.assert_allclose(
        warm.transform(t * ratio), fitted.transform(t), atol=1e-6,
        err_msg=f"{name} does not compensate the sound speed's temperature.",
    )  # fmt: skip


def check_calibrator(estimator):
    """The calibration stage's contract, on simulated centre points."""
    from pdm2learn.calibration import BaseCalibrator

    name = _name(estimator)
    assert isinstance(estimator, BaseCalibrator), (
        f"{name} is not a pdm2learn.calibration.BaseCalibrator."
    )
    data = _calibration()
    fitted = clone(estimator)
    assert fitted.fit(data.points) is fitted, f"{name}.fit must return self."
    v = np.asarray(fitted.v_, dtype=float)
    assert v.shape == (3,) and np.isclose(np.linalg.norm(v), 1.0), (
        f"{name}.v_ must be the beam direction as a unit 3-vector, got {v}."
    )
    angle = np.degrees(np.arccos(np.clip(v @ data.truth["v"], -1, 1)))
    assert angle < 1.0, f"{name}'s beam direction is {angle:.2f}° off the truth."
    shots = data.points.set_index(data.points.index + 100)
    xyz = fitted.transform(shots)
    assert isinstance(xyz, pd.DataFrame) and list(xyz.columns) == ["x", "y", "z"]
    assert xyz.index.equals(shots.index), f"{name}.transform keeps the index."
    assert np.isfinite(xyz.to_numpy()).all()
    for bad in (data.points.to_numpy(), shots.drop(columns="d")):
        try:
            fitted.transform(bad)
        except ValueError:
            continue
        raise AssertionError(f"{name}.transform accepts a table without d, sx, …")


def check_reconstructor(estimator):
    """The reconstruction stage's contract, on calibrated simulated shots."""
    from pdm2learn.calibration import TurntableCalibrator
    from pdm2learn.reconstruction import BaseReconstructor

    name = _name(estimator)
    assert isinstance(estimator, BaseReconstructor), (
        f"{name} is not a pdm2learn.reconstruction.BaseReconstructor."
    )
    data = _calibration()
    fitted = clone(estimator)
    if fitted.get_params().get("calibrator", "none") is None:
        fitted.set_params(calibrator=TurntableCalibrator().fit(data.points))
    shots = data.points[["sx", "sy", "sz", "theta"]].assign(
        d_oa=data.points["d"], d_us=data.points["d"] + 0.01, slice=0
    )
    shots.loc[shots.index[:3], "d_us"] = np.nan
    assert fitted.fit(shots) is fitted, f"{name}.fit must return self."
    points = fitted.transform(shots)
    assert list(points.columns) == ["shot", "modality", "slice", "x", "y", "z"]
    counts = points.groupby("modality").size().to_dict()
    assert counts == {"oa": len(shots), "us": len(shots) - 3}, (
        f"{name} gives {counts} points: one per shot and responding modality."
    )
    assert not set(shots.index[:3]) & set(points.loc[points.modality == "us", "shot"])
    assert np.isfinite(points[["x", "y", "z"]].to_numpy()).all()
    assert set(fitted.contours(points)) == {("oa", 0), ("us", 0)}
    try:
        fitted.transform(shots.to_numpy())
    except ValueError:
        pass
    else:
        raise AssertionError(f"{name}.transform accepts an array, not a shot table.")


def _series(rng, n_per_class=8, length=64):
    """Two materials' echoes: decaying bursts of different carrier periods."""
    t = np.arange(length)
    X, y = [], []
    for label, period in (("soft", 12.0), ("hard", 5.0)):
        for _ in range(n_per_class):
            start = rng.integers(10, 40)
            burst = np.exp(-np.maximum(t - start, 0) / 12.0) * (t >= start)
            phase = rng.uniform(0, 2 * np.pi)
            X.append(burst * np.sin(2 * np.pi * t / period + phase))
            y.append(label)
    X = np.asarray(X) + 0.05 * rng.standard_normal((len(X), length))
    return X, np.asarray(y)


def check_classifier(estimator):
    """The classify stage's contract, on two materials' simulated echoes."""
    name = _name(estimator)
    rng = np.random.default_rng(0)
    X, y = _series(rng)
    X_test, y_test = _series(rng)
    fitted = clone(estimator)
    assert fitted.fit(X, y) is fitted, f"{name}.fit must return self."
    predicted = np.asarray(fitted.predict(X_test))
    assert set(predicted) <= set(y), f"{name} predicts labels it was not taught."
    accuracy = np.mean(predicted == y_test)
    assert accuracy >= 0.9, f"{name} tells the two echoes apart {accuracy:.0%}."
    np.testing.assert_array_equal(
        np.asarray(fitted.predict(X_test[:, None, :])), predicted,
        err_msg=f"{name}: (n, 1, n_t) series read otherwise than (n, n_t).",
    )  # fmt: skip
    if hasattr(fitted, "predict_proba"):
        proba = np.asarray(fitted.predict_proba(X_test))
        assert proba.shape == (len(X_test), 2)
        np.testing.assert_allclose(proba.sum(axis=1), 1.0)


def check_source(source, plan=None, path=None):
    """The source stage's contract: a :class:`~pdm2learn.sources.Source`.

    Parameters
    ----------
    source : Source or type
        A source, or a source class (then only what the class declares is
        checked: sources that need devices or files cannot be built here).
    plan : ScanPlan or None, default=None
        A small plan to scan with ``source`` and record into ``path``.
    path : path-like or None, default=None
        Scan file to record ``plan`` into (needed with ``plan``).
    """
    from pdm2learn.sources import CAPABILITIES, Source

    cls = source if isinstance(source, type) else type(source)
    assert issubclass(cls, Source), f"{cls.__name__} is not a pdm2learn Source."
    assert not getattr(cls, "__abstractmethods__", None), (
        f"{cls.__name__} leaves {sorted(cls.__abstractmethods__)} unimplemented."
    )
    capabilities = cls.capabilities
    assert isinstance(capabilities, frozenset) and capabilities <= set(CAPABILITIES), (
        f"{cls.__name__}.capabilities must be a frozenset of {CAPABILITIES}, "
        f"got {capabilities!r}."
    )
    if isinstance(source, type):
        return
    metadata = source.metadata()
    assert isinstance(metadata.get("source"), str), metadata
    json.dumps(metadata)  # what the scan file records must be JSON
    if plan is not None:
        shots = list(source.scan(plan))
        assert len(shots) >= len(plan), f"{len(shots)} shots of {len(plan)} points"
        assert [s.shot for s in shots] == list(range(len(shots)))
        summary = source.acquire(plan, path)
        assert summary.complete and summary.n_recorded == len(shots), summary
    with source as entered:
        assert entered is source
    source.close()  # idempotent: a second close must not raise


# --------------------------------------------------------- parametrisation


def stage_checks(estimator):
    """The pdm2learn checks of the estimator's stage (with the constraints')."""
    from pdm2learn.calibration import BaseCalibrator
    from pdm2learn.reconstruction import BaseReconstructor
    from pdm2learn.rectification import BaseRectifier
    from pdm2learn.sources import Source
    from pdm2learn.tof import BaseToFEstimator

    if isinstance(estimator, Source):
        return [check_source]
    stages = (
        (BaseToFEstimator, check_tof_estimator),
        (BaseRectifier, check_rectifier),
        (BaseCalibrator, check_calibrator),
        (BaseReconstructor, check_reconstructor),
    )
    checks = [check for base, check in stages if isinstance(estimator, base)]
    if not checks and _is_classifier(estimator):
        checks = [check_classifier]
    # The stage bases validate the constraints in fit; any estimator that
    # declares constraints must declare them all.
    if any(isinstance(estimator, base) for base, _ in stages) or hasattr(
        estimator, "_parameter_constraints"
    ):
        checks.insert(0, check_parameter_constraints)
    return checks


def _is_classifier(estimator):
    """A scikit-learn classifier, or an sktime one (which has no sklearn tags)."""
    if hasattr(estimator, "__sklearn_tags__"):
        return is_classifier(estimator)
    get_tag = getattr(estimator, "get_tag", None)
    return get_tag is not None and get_tag("object_type", None) == "classifier"


def _check_name(check):
    return getattr(check, "func", check).__name__


def _marked(pytest, estimator, check, expected_failed_checks, strict):
    reason = expected_failed_checks.get(_check_name(check))
    if reason is None:
        return pytest.param(estimator, check)
    return pytest.param(
        estimator, check, marks=pytest.mark.xfail(reason=reason, strict=strict)
    )


def _checks(estimator, sklearn_params, data_checks):
    """``(estimator, check)`` of scikit-learn's checks that apply, then the stage's."""
    from pdm2learn.sources import Source

    pairs = []
    if isinstance(estimator, Source) or not hasattr(estimator, "__sklearn_tags__"):
        pass  # a source, or an sktime adapter: not scikit-learn estimators
    elif data_checks and get_tags(estimator).input_tags.two_d_array:
        tiny = clone(estimator).set_params(**sklearn_params)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sklearn_checks.SkipTestWarning)
            pairs = list(sklearn_checks.estimator_checks_generator(tiny, legacy=True))
        if hasattr(tiny, "_parameter_constraints"):
            # scikit-learn runs it on its own estimators only: every parameter
            # given an invalid value must fail fit with a message naming it.
            check = sklearn_checks.check_param_validation
            pairs.append((tiny, functools.partial(check, _name(tiny))))
    else:
        name = _name(estimator)
        pairs = [(estimator, functools.partial(c, name)) for c in _API_CHECKS]
    return pairs + [(estimator, check) for check in stage_checks(estimator)]


def parametrize_with_checks(
    estimators,
    *,
    expected_failed_checks=None,
    sklearn_params=None,
    data_checks=True,
    strict=True,
):
    """A pytest decorator running scikit-learn's and pdm2learn's checks.

    Like :func:`sklearn.utils.estimator_checks.parametrize_with_checks`, with
    the checks of each estimator's stage added (see :func:`stage_checks`).
    Estimators of tables (``input_tags.two_d_array`` off: calibrators,
    reconstructors) get scikit-learn's checks that generate no data; sources
    get :func:`check_source` only.

    Parameters
    ----------
    estimators : list of estimator or Source
        Instances to check.
    expected_failed_checks : callable or None, default=None
        ``expected_failed_checks(estimator)`` → ``{check_name: reason}`` of
        the checks the estimator cannot pass; those are marked ``xfail``.
    sklearn_params : callable or None, default=None
        ``sklearn_params(estimator)`` → parameters to set for scikit-learn's
        checks only. Those feed tiny random arrays (a few samples a row, two
        random targets): a ToF estimator needs windows and templates of a
        sample or two there, which would not find a real pulse. The stage
        checks use the estimator as given.
    data_checks : bool or callable, default=True
        Whether (``data_checks(estimator)`` → bool: for which estimators) to
        run scikit-learn's checks that fit random arrays; otherwise only those
        that generate no data (what estimators of tables always get). A host
        testing third-party plugins it cannot choose ``sklearn_params`` for
        runs only these; the plugins' own tests run them all.
    strict : bool, default=True
        Whether an expected failure that passes fails the test (so that the
        list of expected failures cannot go stale).

    Returns
    -------
    decorator : pytest.mark.parametrize
        Over ``estimator, check``; the test calls ``check(estimator)``.
    """
    import pytest

    params = []
    for estimator in estimators:
        expected = expected_failed_checks(estimator) if expected_failed_checks else {}
        tiny = sklearn_params(estimator) if sklearn_params else {}
        with_data = data_checks(estimator) if callable(data_checks) else data_checks
        params.extend(
            _marked(pytest, instance, check, expected, strict)
            for instance, check in _checks(estimator, tiny, with_data)
        )
    return pytest.mark.parametrize("estimator, check", params, ids=_check_id)


def _check_id(obj):
    from pdm2learn.sources import Source

    if isinstance(obj, Source):
        return type(obj).__name__
    return sklearn_checks._get_check_estimator_ids(obj)

"""The rig workflow on virtual datasets: ranging → calibration → contours; models."""

import json

import numpy as np
import pandas as pd
import pytest

from pdm2learn.calibration import load_calibration, save_calibration
from pdm2learn.datasets import (
    make_calibration,
    make_materials,
    make_object_scan,
    make_ranging,
)
from pdm2learn.workflow import (
    calibrate,
    fit_ranging,
    load_model,
    predict_materials,
    reconstruct,
    save_model,
    train_classifier,
)


@pytest.fixture(scope="module")
def ranging():
    grid = np.arange(6.0, 18.01, 0.5)
    return fit_ranging(make_ranging(distances=grid, random_state=0))


@pytest.fixture(scope="module")
def calibrated(ranging):
    scan = make_calibration(random_state=1)
    return scan, calibrate(scan, ranging)


def _angle(a, b):
    return np.degrees(np.arccos(np.clip(abs(np.dot(a, b)), 0, 1)))


def test_calibration_of_a_virtual_rig_scan(calibrated):
    scan, result = calibrated
    cal, truth = result.calibrator, scan.truth
    assert _angle(cal.v_, truth["v"]) < 0.4 and _angle(cal.n_, truth["n"]) < 0.3
    offset = cal.center_ - truth["center"]
    assert np.linalg.norm(offset - (offset @ truth["n"]) * truth["n"]) < 0.1
    assert set(result.points["kind"]) == {"tip", "edge"}
    assert (result.raw["amplitude"] >= 0).all() and len(result.raw) == len(scan.shots)


def test_contours_of_a_virtual_object_scan(ranging, calibrated):
    scan = make_object_scan("steel_bottle", n_angles=60, random_state=2)
    result = reconstruct(scan, ranging, calibrated[1].calibrator)
    assert set(result.errors.index) == {"oa", "us"}
    assert (result.errors["mean"] < 0.1).all()  # the paper: OA 0.06, US 0.15 mm
    assert (result.errors["n_points"] == 60).all()
    radius = np.hypot(result.points.x, result.points.y)
    assert abs(np.median(radius) - 35.0) < 0.5  # the bottle's radius, about the axis
    # The calibration's share at the bottle's height (≈ 95 mm, far above the
    # edge rows) bounds the steady error (docs/calibration.md).
    height = result.shots["sz"].mean()
    assert result.axis_std == calibrated[1].calibrator.axis_std(height)
    assert 0.0 < result.axis_std < 0.25
    assert (result.errors["mean"] <= 0.03 + 2 * result.axis_std).all()
    assert {"d_oa", "d_us", "d"} <= set(result.shots.columns)


def test_calibration_file_round_trip(calibrated, tmp_path):
    cal = calibrated[1].calibrator
    path = save_calibration(cal, tmp_path / "rig.json", scan="cal.h5")
    record = json.loads(path.read_text())
    for key in ("v", "n", "center"):
        assert len(record[key]) == 3
    assert np.asarray(record["covariance"]).shape == (9, 9)
    assert record["gauge"]["center_z"] == 0.0 and record["ambiguous"] in (True, False)
    assert record["fit_check"]["dof"] == cal.dof_ > 0
    assert record["fit_check"]["p_value"] == pytest.approx(cal.p_value_)
    again = load_calibration(path)
    shots = pd.DataFrame({"d": [10.0, 11.0], "sx": [230.0, 231.0], "sy": [240.0, 241],
                          "sz": [20.0, 21.0], "theta": [0.0, 1.0]})  # fmt: skip
    pd.testing.assert_frame_equal(again.transform(shots), cal.transform(shots))
    assert again.info_ == {"scan": "cal.h5"}


def test_calibration_file_errors(tmp_path):
    (tmp_path / "a.json").write_text("not json")
    with pytest.raises(ValueError, match="is not a calibration file"):
        load_calibration(tmp_path / "a.json")
    (tmp_path / "b.json").write_text('{"v": [1, 0, 0]}')
    with pytest.raises(ValueError, match="is not a pdm2learn calibration file"):
        load_calibration(tmp_path / "b.json")


def test_model_files_say_what_they_hold(ranging, tmp_path):
    path = save_model(ranging, tmp_path / "ranging.joblib", "ranging", scan="r.h5")
    again = load_model(path, "ranging")
    assert again.pdm2learn_info_["info"] == {"scan": "r.h5"}
    waves = make_ranging(distances=[9.0], n_repeats=2, random_state=5).waveforms
    np.testing.assert_array_equal(again.predict(waves), ranging.predict(waves))
    with pytest.raises(ValueError, match="holds a ranging model, not a classifier"):
        load_model(path, "classifier")
    (tmp_path / "x.joblib").write_bytes(b"\x00garbage")
    with pytest.raises(ValueError, match="is not a pdm2learn model file"):
        load_model(tmp_path / "x.joblib", "ranging")


def test_steps_refuse_the_wrong_scan(ranging):
    objects = make_object_scan("steel_bottle", n_angles=4, random_state=0)
    with pytest.raises(ValueError, match=r"needs shots of kind ranging.*plan ranging"):
        fit_ranging(objects)
    few = make_ranging(distances=[8.0, 9.0], random_state=0)
    with pytest.raises(ValueError, match="three or more known distances; the scan"):
        fit_ranging(few)
    scan = make_calibration(random_state=0)
    tips = scan.shots["kind"] == "tip"
    only_tips = {"waveforms": scan.waveforms[tips], "shots": scan.shots[tips],
                 "fs": scan.fs}  # fmt: skip
    with pytest.raises(ValueError, match="the scan has no edge frames"):
        calibrate(only_tips, ranging)
    other_rate = {**scan, "fs": 5e6}
    with pytest.raises(ValueError, match=r"built for waveforms sampled at 1e\+07 Hz"):
        calibrate(other_rate, ranging)
    with pytest.raises(ValueError, match="A scan needs shots"):
        fit_ranging({"waveforms": [], "fs": 1.0})


def test_material_classifier_cross_validated_and_applied():
    data = make_materials("daily", n_per_class=6, random_state=0)
    result = train_classifier(data, classifier="boss", window=None, cv=3,
                              random_state=0)  # fmt: skip
    assert list(result.labels) == sorted(set(data.target))
    assert result.confusion.shape == (5, 5) and result.accuracy > 0.6  # chance: 0.2
    predicted = predict_materials(data, result.model)
    assert (predicted["predicted"] == predicted["label"]).mean() > 0.9  # seen records
    with pytest.raises(ValueError, match="3-fold cross-validation needs 3 records"):
        train_classifier(make_materials("daily", n_per_class=2, random_state=0),
                         window=None, cv=3)  # fmt: skip
    one = {**data, "shots": data.shots.assign(label="steel")}
    with pytest.raises(ValueError, match="two or more labelled targets"):
        train_classifier(one, window=None)


# Each step's method, chosen by plugin name or given as an estimator.


def test_classifier_by_name_or_instance():
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    from pdm2learn.classification import BOSSClassifier, BOSSEnsemble

    data = make_materials("daily", n_per_class=6, random_state=0)
    calls = []
    by_name = train_classifier(data, classifier="boss", window=None, cv=3,
                               random_state=0,
                               progress=lambda *a: calls.append(a))  # fmt: skip
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]  # 3 folds, then the final fit
    step = by_name.model.named_steps["classifier"]
    assert type(step) is BOSSClassifier and step.random_state == 0
    # Fold by fold, the predictions are cross_val_predict's on the same folds.
    folds = StratifiedKFold(3, shuffle=True, random_state=0)
    y = data.shots["label"].astype(str).to_numpy()
    expected = cross_val_predict(BOSSClassifier(random_state=0), data.waveforms, y,
                                 cv=folds)  # fmt: skip
    np.testing.assert_array_equal(by_name.predicted, expected)
    mine = BOSSClassifier(random_state=0)
    given = train_classifier(data, classifier=mine, window=None, cv=3, random_state=0)
    np.testing.assert_array_equal(given.predicted, by_name.predicted)
    assert given.model.named_steps["classifier"] is not mine
    assert not hasattr(mine, "classes_")  # cloned, the caller's stays unfitted
    ensemble = train_classifier(data, classifier="boss-ensemble", window=None, cv=3,
                                random_state=0, window_step=24)  # fmt: skip
    assert type(ensemble.model.named_steps["classifier"]) is BOSSEnsemble
    assert ensemble.model.named_steps["classifier"].window_step == 24
    with pytest.raises(ValueError, match=r"Unknown pdm2learn\.classifiers plugin "
                       r"'nope'; known: 'boss', 'boss-ensemble'"):  # fmt: skip
        train_classifier(data, classifier="nope", window=None, cv=3)
    with pytest.raises(ValueError, match=r"'boss' \(BOSSClassifier\) has no "
                       "parameter 'windowsize'; its parameters are window_size"):
        train_classifier(data, classifier="boss", window=None, cv=3, windowsize=8)
    with pytest.raises(TypeError, match=r"is a plugin name .* or an estimator"):
        train_classifier(data, classifier=BOSSClassifier, window=None, cv=3)


def test_calibrator_by_name_or_instance(ranging, calibrated):
    from pdm2learn.calibration import BeamCalibrator, TurntableCalibrator

    scan, turntable = calibrated
    assert type(turntable.calibrator) is TurntableCalibrator  # the default
    beam = calibrate(scan, ranging, calibrator="beam")
    assert type(beam.calibrator) is BeamCalibrator
    assert _angle(beam.calibrator.v_, scan.truth["v"]) < 0.5  # from the tips alone
    mine = TurntableCalibrator(refine=False)
    linear = calibrate(scan, ranging, calibrator=mine)
    assert linear.calibrator is not mine and not hasattr(mine, "v_")
    assert linear.calibrator.covariance_ is None  # refine=False was kept
    by_param = calibrate(scan, ranging, refine=False)
    np.testing.assert_allclose(by_param.calibrator.v_, linear.calibrator.v_)
    with pytest.raises(ValueError, match=r"Unknown pdm2learn\.calibrators plugin "
                       r"'tripod'; known: 'beam', .*'turntable'"):  # fmt: skip
        calibrate(scan, ranging, calibrator="tripod")


def test_reconstructor_by_name_or_instance(ranging, calibrated, monkeypatch):
    from pdm2learn.reconstruction import Reconstructor
    from pdm2learn.workflow import _reconstruct

    scan = make_object_scan("steel_bottle", n_angles=12, random_state=2)
    # Without its true contour: scoring against it is another test's (and slow).
    scan = {key: scan[key] for key in ("waveforms", "shots", "fs")}
    cal = calibrated[1].calibrator
    calls = []
    whole = reconstruct(scan, ranging, cal, reconstructor="default",
                        progress=lambda *a: calls.append(a))  # fmt: skip
    assert calls == [(12, 12)]
    monkeypatch.setattr(_reconstruct, "_BATCH", 5)  # ranged 5 shots at a time
    calls.clear()
    batched = reconstruct(scan, ranging, cal, progress=lambda *a: calls.append(a))
    assert calls == [(5, 12), (10, 12), (12, 12)]
    pd.testing.assert_frame_equal(batched.points, whole.points)
    us_only = reconstruct(scan, ranging, cal, reconstructor=Reconstructor(
        modalities=("us",)))  # fmt: skip
    assert set(us_only.points["modality"]) == {"us"}
    assert us_only.reconstructor.calibrator is cal
    oa_only = reconstruct(scan, ranging, cal, modalities=("oa",))
    assert set(oa_only.points["modality"]) == {"oa"}
    with pytest.raises(ValueError, match=r"Unknown pdm2learn\.reconstructors plugin "
                       r"'mesh'; known: 'default'"):  # fmt: skip
        reconstruct(scan, ranging, cal, reconstructor="mesh")


def test_job_refuses_a_calibrator_without_a_turntable_before_scanning(tmp_path):
    from pdm2learn.workflow import run_job

    with pytest.raises(ValueError, match="BeamCalibrator is not a TurntableCalibrator"):
        run_job(tmp_path / "job", calibrator="beam", log=lambda line: None)
    with pytest.raises(ValueError, match=r"Unknown pdm2learn\.classifiers plugin"):
        run_job(tmp_path / "job", classifier="nope", log=lambda line: None)
    assert not (tmp_path / "job").exists()


def test_ranging_parameters_are_checked_by_name():
    data = make_ranging(random_state=0)
    message = "no parameter 'tof__alarm'; its steps' parameters are bandpass__"
    with pytest.raises(ValueError, match=message):
        fit_ranging(data, tof__alarm=1e-5)

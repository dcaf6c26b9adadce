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

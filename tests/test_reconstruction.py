"""Reconstruction: the whole chain on the validation block, metric and exports."""

import pickle
import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import GridSearchCV, KFold, cross_validate

from pdm2learn.calibration import (
    TurntableCalibrator,
    center_points,
    load_calibration,
    raw_points,
    save_calibration,
)
from pdm2learn.datasets import make_calibration, make_object_scan, make_ranging
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.reconstruction import (
    Reconstructor,
    contour_error,
    contour_scorer,
    register_contour,
)


@pytest.fixture(scope="module")
def chain():
    train = make_ranging(distances=np.arange(6.0, 18.01, 0.5), random_state=1)
    ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    rig_scan = make_calibration(random_state=0)
    raw = raw_points(rig_scan.shots, rig_scan.waveforms, ranging, rig_scan.fs)
    points = center_points(raw)
    return ranging, TurntableCalibrator().fit(points)


def reconstruct(chain, name):
    ranging, calibrator = chain
    scan = make_object_scan(name, random_state=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        d = ranging.transform(scan.waveforms)
    shots = scan.shots.assign(d_oa=d[:, 0], d_us=d[:, 1])
    reconstructor = Reconstructor(calibrator).fit(shots)
    return scan, shots, reconstructor, reconstructor.transform(shots)


def test_aluminium_block_within_half_the_papers_error(chain):
    scan, _, _, points = reconstruct(chain, "aluminium_block")
    for modality, (mean, std) in {"oa": (0.03, 0.03), "us": (0.075, 0.055)}.items():
        xy = points.loc[points.modality == modality, ["x", "y"]].to_numpy()
        assert len(xy) >= 30
        error = contour_error(xy, scan.contour)
        assert error.mean() <= mean and error.std() <= std


@pytest.mark.parametrize(
    ("name", "responds"),
    [("glass_bottle", {"us"}), ("black_foam", {"oa"})],
)
def test_modalities_follow_the_material(chain, name, responds):
    _, shots, _, points = reconstruct(chain, name)
    assert set(points["modality"]) == responds
    # A shot without an echo is dropped, not guessed.
    for m in {"oa", "us"} - responds:
        assert shots[f"d_{m}"].isna().all()


def test_contour_error_metric():
    square = np.array([[0, 0], [10, 0], [10, 10], [0, 10.0]])
    points = np.array([[5, 0.1], [10.2, 5], [5, 9.7]])
    np.testing.assert_allclose(
        contour_error(points, square, register=False), [0.1, 0.2, 0.3]
    )
    # Registration finds the pose a caliper cannot give.
    angle = 0.3
    rot = np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
    edge = np.linspace(0, 10, 20)
    outline = np.vstack(
        [np.column_stack([edge, 0 * edge]), np.column_stack([10 + 0 * edge, edge]),
         np.column_stack([edge, 10 + 0 * edge]), np.column_stack([0 * edge, edge])]
    )  # fmt: skip
    moved = outline @ rot + [3.0, -2.0]
    assert contour_error(moved, square - 5.0).max() < 1e-6
    with pytest.raises(ValueError, match="finite"):
        contour_error(np.array([[np.nan, 0.0]]), square)


def test_contours_exports_and_api(chain, tmp_path):
    _, shots, reconstructor, points = reconstruct(chain, "aluminium_block")
    contours = reconstructor.contours(points)
    assert set(contours) == {("oa", 0), ("us", 0)}
    angle = np.arctan2(contours["oa", 0][:, 1], contours["oa", 0][:, 0])
    assert np.all(np.diff(angle) >= 0)
    ply = reconstructor.export(points, tmp_path / "block.ply").read_text()
    assert f"element vertex {len(points)}" in ply
    assert len(ply.strip().splitlines()) == len(points) + 9
    csv = pd.read_csv(reconstructor.export(points, tmp_path / "block.csv"))
    np.testing.assert_allclose(csv[["x", "y", "z"]], points[["x", "y", "z"]])
    restored = pickle.loads(pickle.dumps(reconstructor))
    pd.testing.assert_frame_equal(restored.transform(shots), points)
    assert clone(reconstructor).get_params()["modalities"] == ("oa", "us")
    with pytest.raises(ValueError, match="fitted calibrator"):
        Reconstructor().fit(shots)


def test_bottle_bias_is_the_axis_extrapolated_to_the_scan_height(chain):
    # Regression (issue #4): the bottles (scanned 100 mm up) showed a steady
    # ≈0.10 mm error, the block (20 mm up) 0.017 mm. The rig's edge rows sit
    # 2–8 mm up, so the axis is extrapolated by the scan height times the
    # error of n. Calibrating with the edge rows at the scan height removes it;
    # the ranging and the scanner geometry are not the cause.
    ranging, low = chain
    rig_scan = make_calibration(edge_height=100.0, random_state=0)
    raw = raw_points(rig_scan.shots, rig_scan.waveforms, ranging, rig_scan.fs)
    points = center_points(raw)
    high = TurntableCalibrator().fit(points)
    result = {}
    for label, calibrator in (("low", low), ("high", high)):
        scan, shots, _, xyz = reconstruct((ranging, calibrator), "steel_bottle")
        for m in ("oa", "us"):
            xy = xyz.loc[xyz.modality == m, ["x", "y"]].to_numpy()
            assert len(xy) == len(shots)  # steel answers in both, at every angle
            result[label, m] = contour_error(xy, scan.contour)
    for m in ("oa", "us"):
        # A steady radial bias: the error's spread stays at the noise level.
        assert result["low", m].mean() > 0.06 and result["low", m].std() < 0.02
        assert result["high", m].mean() < 0.025
        assert result["low", m].mean() > 4 * result["high", m].mean()


def test_registration_cannot_absorb_a_radius_error():
    # A circle's pose is free in rotation; a wrong radius still shows in full.
    phi = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    circle = 35.0 * np.column_stack([np.cos(phi), np.sin(phi)])
    seen = phi[::6] + 0.01
    ring = np.column_stack([np.cos(seen), np.sin(seen)])
    placed = register_contour(35.0 * ring + [4.0, -3.0], circle)
    np.testing.assert_allclose(placed.mean(axis=0), [4.0, -3.0], atol=1e-6)
    assert contour_error(35.0 * ring + [4.0, -3.0], circle).max() < 1e-3
    np.testing.assert_allclose(contour_error(35.1 * ring, circle), 0.1, atol=1e-3)


def test_contour_error_accepts_a_closed_polygon_and_refuses_non_finite():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    closed = np.vstack([square, square[:1]])
    points = np.array([[5.0, -1.0], [11.0, 5.0], [5.0, 10.5]])
    for contour in (square, closed):
        np.testing.assert_allclose(
            contour_error(points, contour, register=False), [1.0, 1.0, 0.5]
        )
    with pytest.raises(ValueError, match="contour must hold finite coordinates"):
        contour_error(points, np.vstack([square, [np.nan, 0.0]]), register=False)
    with pytest.raises(ValueError, match="at least 2 distinct polygon vertices"):
        contour_error(points, np.array([[1.0, 1.0], [1.0, 1.0]]), register=False)


def test_registration_from_points_on_part_of_the_outline():
    # US sees a box only near normal incidence: a few points on two faces.
    rng = np.random.default_rng(0)
    box = np.array([[-35.0, -22.5], [35.0, -22.5], [35.0, 22.5], [-35.0, 22.5]])
    long_face = np.column_stack([np.linspace(-10, 10, 5), np.full(5, -22.5)])
    short_face = np.column_stack([np.full(2, 35.0), [-3.0, 3.0]])
    points = np.vstack([long_face, short_face]) + 0.02 * rng.standard_normal((7, 2))
    error = contour_error(points, box)
    assert error.mean() < 0.05 and error.max() < 0.1  # mm


def test_clone_keeps_a_fitted_calibration(chain):
    _, shots, reconstructor, points = reconstruct(chain, "aluminium_block")
    calibrator = reconstructor.calibrator
    cloned = clone(reconstructor)
    assert cloned.calibrator is calibrator and not hasattr(cloned, "modalities_")
    pd.testing.assert_frame_equal(cloned.fit(shots).transform(shots), points)
    restored = pickle.loads(pickle.dumps(cloned))
    pd.testing.assert_frame_equal(clone(restored).fit(shots).transform(shots), points)
    # sklearn's own wrapper for a fitted estimator gives the same points.
    frozen = clone(Reconstructor(FrozenEstimator(calibrator))).fit(shots)
    pd.testing.assert_frame_equal(frozen.transform(shots), points)
    # An unfitted calibrator is cloned as usual, and still refused at fit.
    unfitted = TurntableCalibrator(center_z=2.0)
    cloned = clone(Reconstructor(unfitted))
    assert cloned.calibrator is not unfitted
    assert cloned.calibrator.get_params() == unfitted.get_params()
    with pytest.raises(NotFittedError):
        cloned.fit(shots)


def test_calibrator_parameters_cannot_be_set_through_the_reconstructor(chain):
    calibrator = chain[1]
    with pytest.raises(ValueError, match="does not refit its calibrator, so "
                       "calibrator__center_z would not change"):  # fmt: skip
        Reconstructor(calibrator).set_params(calibrator__center_z=5.0)
    assert calibrator.center_z == 0.0
    other = TurntableCalibrator()
    assert Reconstructor(calibrator).set_params(calibrator=other).calibrator is other


def test_cross_validate_and_grid_search_over_modalities(chain):
    scan, shots, _, points = reconstruct(chain, "aluminium_block")
    score = contour_scorer(scan.contour)
    fitted = Reconstructor(chain[1]).fit(shots)
    assert score(fitted, shots) == pytest.approx(
        -contour_error(points[["x", "y"]].to_numpy(), scan.contour).mean()
    )
    folds = KFold(4, shuffle=True, random_state=0)
    result = cross_validate(Reconstructor(chain[1]), shots, scoring=score, cv=folds)
    # Each fold's points lie within the block's full-scan error (≤ 0.075 mm).
    assert np.all((result["test_score"] < 0) & (result["test_score"] > -0.075))
    grid = {"modalities": [("oa",), ("us",), ("oa", "us")]}
    search = GridSearchCV(Reconstructor(chain[1]), grid, scoring=score, cv=folds)
    search.fit(shots)
    means = search.cv_results_["mean_test_score"]
    assert search.best_params_["modalities"] == grid["modalities"][np.argmax(means)]
    for modalities, mean in zip(grid["modalities"], means, strict=True):
        xy = points.loc[points.modality.isin(modalities), ["x", "y"]].to_numpy()
        full = contour_error(xy, scan.contour).mean()
        assert abs(-mean - full) < 0.01, modalities
    best = search.best_estimator_
    assert best.calibrator is chain[1]
    assert set(best.transform(shots)["modality"]) == set(best.modalities)


def test_calibration_loaded_from_rig_json_survives_clone(chain, tmp_path):
    _, shots, _, points = reconstruct(chain, "aluminium_block")
    loaded = load_calibration(save_calibration(chain[1], tmp_path / "rig.json"))
    cloned = clone(Reconstructor(loaded))
    assert cloned.calibrator is loaded
    again = cloned.fit(shots).transform(shots)
    pd.testing.assert_frame_equal(again, points, check_exact=False, atol=1e-9)
    restored = pickle.loads(pickle.dumps(cloned))
    pd.testing.assert_frame_equal(restored.transform(shots), again)

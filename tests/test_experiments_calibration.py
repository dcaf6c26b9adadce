"""Calibration and reconstruction experiments: Table I, Monte-Carlo, household objects.

Ground truth for the objects is their caliper cross-section; for the
calibration, the rig's hidden v, n, X_R (what a simulated lab is scored on).
"""

import numpy as np
import pytest
from matplotlib.image import imread

from pdm2learn.experiments import (
    calibration_experiment,
    calibration_table,
    format_calibration_table,
    plot_household_objects,
)
from pdm2learn.simulation import CalibrationRig

RESPONDS = {
    "steel_bottle": {"oa", "us"},
    "glass_bottle": {"us"},
    "plastic_box": {"us"},
    "paper_box": {"us"},
    "apple": {"us"},
    "black_foam": {"oa"},
}


@pytest.fixture(scope="module")
def household(tmp_path_factory):
    path = tmp_path_factory.mktemp("figures") / "household.png"
    fig, results = plot_household_objects(path=path, n_angles=60, random_state=0)
    return path, fig, results


@pytest.mark.parametrize("name", list(RESPONDS))
def test_household_modalities_follow_the_materials(household, name):
    _, _, results = household
    result = results[name]
    assert set(result.errors.index) == RESPONDS[name]
    assert set(result.points["modality"]) == RESPONDS[name]
    for m in {"oa", "us"} - RESPONDS[name]:
        assert result.shots[f"d_{m}"].isna().all()


@pytest.mark.parametrize("name", list(RESPONDS))
def test_household_errors_within_documented_bounds(household, name):
    # docs/calibration.md: mean ≤ 0.03 mm + 2σ of the calibrated axis at the
    # scan height (the lever-arm bias), scatter ≤ 0.04 mm + 2σ (a tilted axis
    # makes the error turn with the table: scatter, too), every point ≤ 0.5 mm.
    _, _, results = household
    result = results[name]
    assert 0.0 < result.axis_std < 0.25
    for m, row in result.errors.iterrows():
        assert row["n_points"] >= 20, m
        assert row["mean"] <= 0.03 + 2 * result.axis_std, m
        assert row["std"] <= 0.04 + 2 * result.axis_std, m
        assert row["max"] <= 0.5, m


def test_bottles_bias_grows_with_the_scan_height(household):
    # One calibration, objects at different heights: the error follows the
    # extrapolation of the axis (σ of the axis at the scan height).
    _, _, results = household
    low, high = results["black_foam"], results["steel_bottle"]
    assert high.axis_std > 3 * low.axis_std
    assert high.errors["mean"].min() > 2 * low.errors["mean"].max()


def test_household_figure_is_written(household):
    path, fig, results = household
    image = imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert image[..., :3].std() > 0.05  # not a blank canvas
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert len(titles) == 6
    for name, title in zip(results, titles, strict=True):
        assert name.replace("_", " ") in title
    # Each panel draws the caliper contour and one line per responding modality.
    for ax, name in zip(fig.axes, results, strict=True):
        assert len(ax.lines) == 1 + len(RESPONDS[name])


def test_calibration_experiment_design_and_reported_spread():
    results = calibration_experiment(seeds=30)
    assert len(results) == 60
    assert set(results["fit"]) == {"linear", "joint"}
    joint = results[results["fit"] == "joint"]
    linear = results[results["fit"] == "linear"]
    medians = joint[["v_error", "n_error", "center_error"]].median()
    assert medians["v_error"] <= 0.2 and medians["n_error"] <= 0.15
    assert medians["center_error"] <= 0.03
    assert linear[["v_std", "n_std", "center_std"]].isna().all().all()
    # The joint fit's reported σ matches the Monte-Carlo RMS error.
    for error, std in (("v_error", "v_std"), ("n_error", "n_std"),
                       ("center_error", "center_std")):  # fmt: skip
        rms = np.sqrt(np.mean(joint[error] ** 2))
        assert np.sqrt(np.mean(joint[std] ** 2)) == pytest.approx(rms, rel=0.35)
    # Doubling all noise doubles the errors.
    noisy = calibration_experiment(
        seeds=30, stage_std=0.02, depth_std=0.03, theta_std=np.deg2rad(0.1)
    )
    ratio = (
        noisy.loc[noisy["fit"] == "joint", "center_error"].median()
        / medians["center_error"]
    )
    assert ratio == pytest.approx(2.0, rel=0.2)


def test_calibration_table(household):
    _, _, results = household
    calibrator = results["steel_bottle"].calibrator
    table = calibration_table(calibrator)
    assert list(table.index) == ["v", "n", "X_R (mm)"]
    truth = CalibrationRig().truth
    for name, key in (("v", "v"), ("n", "n"), ("X_R (mm)", "center")):
        row = table.loc[name]
        estimate = row[["x", "y", "z"]].to_numpy(float)
        std = row[["std_x", "std_y", "std_z"]].to_numpy(float)
        free = std > 0
        assert np.all(np.abs(estimate - truth[key])[free] <= 4 * std[free]), name
    assert table.loc["X_R (mm)", "z"] == 0.0 and table.loc["X_R (mm)", "std_z"] == 0
    assert np.linalg.norm(table.loc["v", ["x", "y", "z"]].to_numpy(float)) == (
        pytest.approx(1.0)
    )
    text = format_calibration_table(table, truth=truth)
    assert text.count("truth") == 3
    assert f"{table.loc['X_R (mm)', 'x']:.2f}" in text
    assert "235.21" in text  # the hidden truth row

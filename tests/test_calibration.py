"""Beam and turntable calibration: accuracy, gauge, ambiguity, degenerate input.

Ground truth is what a lab knows at the end of a simulated run: the rig's
hidden ``v``, ``n`` and ``X_R`` (``data.truth``), compared with the estimates.
"""

import pickle
import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils import estimator_checks as checks

from pdm2learn.calibration import (
    BeamCalibrator,
    CalibrationFitWarning,
    TurntableCalibrator,
    center_points,
    raw_points,
    shot_noise,
)
from pdm2learn.datasets import make_calibration, make_ranging
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.simulation._rig import CalibrationRig


def angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(abs(a @ b), 0.0, 1.0)))


def perpendicular_error(center, truth):
    error = center - truth["center"]
    return np.linalg.norm(error - (error @ truth["n"]) * truth["n"])


def errors(v, n, center, truth):
    return (
        angle_deg(v, truth["v"]),
        angle_deg(n, truth["n"]),
        perpendicular_error(center, truth),
    )


@pytest.fixture(scope="module")
def monte_carlo():
    """40 runs of the paper's design: 4 tip centres, 2 × 7 edge centres, θ = π."""
    joint, linear, predicted = [], [], []
    for seed in range(40):
        data = make_calibration(mode="centers", random_state=seed)
        cal = TurntableCalibrator().fit(data.points)
        joint.append(errors(cal.v_, cal.n_, cal.center_, data.truth))
        linear.append(errors(*cal.linear_.values(), data.truth))
        cov = cal.covariance_
        predicted.append(
            [np.trace(cov[0:3, 0:3]), np.trace(cov[3:6, 3:6]), np.trace(cov[6:, 6:])]
        )
    return np.array(joint), np.array(linear), np.array(predicted)


def test_accuracy_meets_acceptance(monte_carlo):
    joint, _, _ = monte_carlo
    v, n, center = np.median(joint, axis=0)
    assert v <= 0.2
    assert n <= 0.15
    assert center <= 0.03


def test_joint_fit_at_least_as_good_as_linear(monte_carlo):
    joint, linear, _ = monte_carlo
    assert np.all(joint.mean(axis=0) <= 1.01 * linear.mean(axis=0))


def test_reported_covariance_matches_spread(monte_carlo):
    joint, _, predicted = monte_carlo
    empirical = np.sqrt(np.mean(np.radians(joint[:, :2]) ** 2, axis=0))
    empirical = np.append(empirical, np.sqrt(np.mean(joint[:, 2] ** 2)))
    reported = np.sqrt(predicted.mean(axis=0))
    np.testing.assert_allclose(reported, empirical, rtol=0.3)


def test_axis_std_matches_the_spread_of_the_axis_along_the_beam():
    # 100 runs: the calibrated axis's crossing with z = height, minus the true
    # one, along the horizontal beam; its RMS is what axis_std predicts (the
    # edge rows are 2–8 mm up, so at 100 mm the n error dominates).
    heights = np.array([5.0, 40.0, 100.0])

    def crossings(n, center):
        return center + np.outer((heights - center[2]) / n[2], n)

    offsets, predicted = [], []
    for seed in range(100, 200):
        data = make_calibration(mode="centers", random_state=seed)
        cal = TurntableCalibrator().fit(data.points)
        truth = data.truth
        beam = np.array([truth["v"][0], truth["v"][1], 0.0])
        beam /= np.linalg.norm(beam)
        error = crossings(cal.n_, cal.center_) - crossings(truth["n"], truth["center"])
        offsets.append(error @ beam)
        predicted.append([cal.axis_std(h) for h in heights])
    empirical = np.sqrt(np.mean(np.square(offsets), axis=0))
    reported = np.sqrt(np.mean(np.square(predicted), axis=0))
    assert empirical[2] > 10 * empirical[0]  # the lever arm
    np.testing.assert_allclose(reported, empirical, rtol=0.2)


def test_angle_noise_of_a_pair_as_the_paper_states_it():
    # The paper gives the noise σ_ik of the angle between a pair of frames.
    # Centre points with exact turntable readings but the second edge frame's
    # reading off by N(0, σ_ik), fitted with theta_std = σ_ik / √2: the
    # reported σ of n and X_R ⊥ n must match their spread over the runs
    # (the angle dominates: 0.5° against 1 µm of stage and depth noise).
    pair_std = np.deg2rad(0.5)
    rng = np.random.default_rng(7)
    found, reported = [], []
    for seed in range(60):
        data = make_calibration(
            mode="centers", stage_std=1e-3, depth_std=1e-3, theta_std=0.0,
            random_state=seed,
        )  # fmt: skip
        # The reading's variance comes from theta_std, not the table.
        points = data.points.drop(columns="var_theta")
        edges = points["kind"] == "edge"
        second = edges & (points["frame"] == points.loc[edges, "frame"].max())
        points.loc[second, "theta"] += pair_std * rng.standard_normal()
        cal = TurntableCalibrator(
            stage_std=1e-3, depth_std=1e-3, theta_std=pair_std / np.sqrt(2)
        ).fit(points)
        found.append(errors(cal.v_, cal.n_, cal.center_, data.truth)[1:])
        cov = cal.covariance_
        reported.append([np.trace(cov[3:6, 3:6]), np.trace(cov[6:, 6:])])
    found = np.array(found)
    empirical = [np.sqrt(np.mean(np.radians(found[:, 0]) ** 2))]
    empirical.append(np.sqrt(np.mean(found[:, 1] ** 2)))
    np.testing.assert_allclose(np.sqrt(np.mean(reported, axis=0)), empirical, rtol=0.25)


def test_covariance_widens_when_the_residuals_exceed_the_noise_model():
    # Centre points drawn with twice the noise the calibrator is told: χ²/dof
    # reads ≈ 4 and the reported σ must follow the real spread, not the
    # stated noise (which would under-report by 2×).
    found, reported, ratio = [], [], []
    for seed in range(40):
        data = make_calibration(
            mode="centers", stage_std=0.02, depth_std=0.03,
            theta_std=np.deg2rad(0.1), random_state=seed,
        )  # fmt: skip
        stated = [c for c in data.points if c.startswith("var_")]
        points = data.points.drop(columns=stated)
        cal = TurntableCalibrator(check_fit="off").fit(points)  # stated: half
        found.append(errors(cal.v_, cal.n_, cal.center_, data.truth))
        cov = cal.covariance_
        blocks = (slice(0, 3), slice(3, 6), slice(6, 9))
        reported.append([np.trace(cov[b, b]) for b in blocks])
        ratio.append(cal.chi2_ / cal.dof_)
    assert 3 < np.median(ratio) < 5
    found = np.array(found)
    empirical = np.sqrt(np.mean(np.radians(found[:, :2]) ** 2, axis=0))
    empirical = np.append(empirical, np.sqrt(np.mean(found[:, 2] ** 2)))
    np.testing.assert_allclose(np.sqrt(np.mean(reported, axis=0)), empirical, rtol=0.3)


def test_axis_std_needs_the_covariance():
    data = make_calibration(mode="centers", random_state=0)
    with pytest.raises(NotFittedError):
        TurntableCalibrator().axis_std(50.0)
    with pytest.raises(ValueError, match=r"covariance_, which is None: fit with "
                       r"TurntableCalibrator\(refine=True\)"):  # fmt: skip
        TurntableCalibrator(refine=False).fit(data.points).axis_std(50.0)


def test_joint_fit_uses_the_weights():
    # One edge frame has five times the depth noise: weighting it down beats
    # the unweighted linear solution.
    rig = CalibrationRig()
    joint, linear = [], []
    for seed in range(30):
        points = rig.centers(angles=(0.0, np.pi / 2, np.pi), random_state=seed)
        noisy = points["frame"] == 5
        rng = np.random.default_rng(seed)
        points.loc[noisy, "d"] += 0.075 * rng.standard_normal(noisy.sum())
        points.loc[noisy, "var_d"] = 0.015**2 + 0.075**2
        cal = TurntableCalibrator().fit(points)
        joint.append(perpendicular_error(cal.center_, rig.truth))
        linear.append(perpendicular_error(cal.linear_["center"], rig.truth))
    assert np.mean(joint) < 0.9 * np.mean(linear)


def test_noise_free_recovery_and_filament_radius():
    rig = CalibrationRig()
    quiet = {"stage_std": 1e-9, "depth_std": 1e-9, "theta_std": 1e-12}
    points = rig.centers(random_state=0, **quiet)
    cal = TurntableCalibrator().fit(points)
    v, n, c = errors(cal.v_, cal.n_, cal.center_, rig.truth)
    assert v < 1e-5 and n < 1e-5 and c < 1e-6
    # Treating surface points as axis points moves X_R by the radius toward
    # the sensor, with no sign of it in the fit.
    naive = TurntableCalibrator(filament_radius=0.0).fit(points)
    shift = naive.center_ - rig.truth["center"]
    assert np.linalg.norm(shift) == pytest.approx(0.25, abs=0.01)
    toward_sensor = -np.array([rig.v[0], rig.v[1], 0.0]) / np.hypot(*rig.v[:2])
    assert shift @ toward_sensor == pytest.approx(0.25, abs=0.01)


def test_gauge_moves_center_along_axis():
    points = make_calibration(mode="centers", random_state=3).points
    low = TurntableCalibrator(center_z=0.0).fit(points)
    high = TurntableCalibrator(center_z=20.0).fit(points)
    step = high.center_ - low.center_
    assert high.center_[2] == pytest.approx(20.0)
    assert angle_deg(step / np.linalg.norm(step), low.n_) < 0.01


def test_half_turn_ambiguity_detected_and_resolved():
    data = make_calibration(mode="centers", random_state=1)
    cal = TurntableCalibrator().fit(data.points)
    assert cal.ambiguous_
    assert abs(cal.alternative_["n"][2]) < 0.05  # the horizontal second solution
    assert angle_deg(cal.n_, data.truth["n"]) < 0.5  # the prior picked the right one
    # A second angle removes the ambiguity.
    two = make_calibration(mode="centers", angles=(0, np.pi / 2, np.pi), random_state=1)
    assert not TurntableCalibrator().fit(two.points).ambiguous_


def test_sense_of_rotation_against_the_prior():
    # Regression: a turntable whose positive theta turns about -z. The sign of
    # n used to be forced toward axis_prior, so with three angles the fit
    # turned the wrong way (n 105° off, X_R 55 mm off). From three angles the
    # data decide; from two the mirror solution fits equally and the prior
    # (here given the right way) decides.
    rig = CalibrationRig(n=(0.0007, -0.0022, -0.9999))
    for seed in range(5):
        three = rig.centers(angles=(0.0, np.pi / 2, np.pi), random_state=seed)
        cal = TurntableCalibrator().fit(three)
        assert np.degrees(np.arccos(cal.n_ @ rig.truth["n"])) < 0.5
        assert perpendicular_error(cal.center_, rig.truth) < 0.05
        two = rig.centers(angles=(0.0, np.pi / 2), random_state=seed)
        cal = TurntableCalibrator(axis_prior=(0, 0, -1)).fit(two)
        assert np.degrees(np.arccos(cal.n_ @ rig.truth["n"])) < 0.5
        assert perpendicular_error(cal.center_, rig.truth) < 0.05


FRAME_SETS = {
    "half turn": (0.0, np.pi),
    "quarter and half": (0.0, np.pi / 2, np.pi),
    "thirds": (0.0, 2 * np.pi / 3, 4 * np.pi / 3),
}


@pytest.mark.parametrize("tilt", [0, 20, 40, 50, 60, 80])
@pytest.mark.parametrize("angles", FRAME_SETS.values(), ids=FRAME_SETS.keys())
def test_edge_lines_oriented_for_any_tilt(tilt, angles):
    # Regression: each edge line was oriented like the first frame's, which
    # is the wrong sense past 45° of tilt for frames far apart in angle (50°,
    # {0, π/2, π}: n 84° and X_R 64 mm off; {0, π}: "axis nearly horizontal").
    rig = CalibrationRig(edge_tilt=np.radians(tilt))
    results = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationFitWarning)
        for seed in range(5):
            points = rig.centers(angles=angles, random_state=seed)
            cal = TurntableCalibrator().fit(points)
            results.append(errors(cal.v_, cal.n_, cal.center_, rig.truth))
    v, n, c = np.median(results, axis=0)
    # Paper design, untilted: 0.13°, 0.09°, 0.02 mm. With half turns only, a
    # filament near ⟂ the axis gives nearly antiparallel lines whose bisector
    # (length 2 cos tilt) carries n: at 80° n 0.16°, X_R 0.07 mm (20 seeds).
    far = tilt == 80 and len(angles) == 2
    assert v < 0.2
    assert n < (0.35 if far else 0.2)
    assert c < (0.15 if far else 0.05)


def test_filament_near_perpendicular_to_the_axis_is_refused():
    points = CalibrationRig(edge_tilt=np.radians(87)).centers(random_state=0)
    with pytest.raises(ValueError, match="perpendicular to the turntable axis"):
        TurntableCalibrator().fit(points)


def test_chi2_follows_the_noise_model():
    chi2 = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationFitWarning)
        for seed in range(30):
            data = make_calibration(mode="centers", random_state=seed)
            cal = TurntableCalibrator().fit(data.points)
            chi2.append(cal.chi2_)
    # 4 tips × 3 + 14 edge points × 2 + 2 readings, minus v, n, X_R (6), X_C
    # (3), the filament line (4) and 2 true angles.
    assert cal.dof_ == 42 - 15
    assert cal.chi2_ == pytest.approx(2 * cal.cost_)
    assert np.mean(chi2) == pytest.approx(27, rel=0.15)
    res = cal.residuals_
    assert res["kind"].value_counts().to_dict() == {"edge": 14, "tip": 4, "theta": 2}
    assert (res["residual"] ** 2).sum() == pytest.approx(cal.chi2_)
    assert 0 < cal.p_value_ < 1
    assert TurntableCalibrator(refine=False).fit(data.points).p_value_ is None


def corrupted(kind, angles):
    points = CalibrationRig().centers(angles=angles, random_state=0)
    if kind == "edge":  # the raster caught another edge 1 mm away
        points.loc[points["frame"] == 5, "sx"] += 1.0
    else:  # tip frame 1 recorded at frame 0's stage position
        stage = ["sx", "sy", "sz"]
        points.loc[points["frame"] == 1, stage] = points.loc[
            points["frame"] == 0, stage
        ].to_numpy()
    return points


QUARTERS = (0.0, np.pi / 2, np.pi, 3 * np.pi / 2)


@pytest.mark.parametrize("kind, number", [("edge", 5), ("tip", 1)])
def test_misfit_warns_naming_the_frame(kind, number):
    points = corrupted(kind, QUARTERS)
    frame = f"{kind} frame {number}"
    with pytest.warns(CalibrationFitWarning, match=f"Without {frame} the others fit"):
        cal = TurntableCalibrator().fit(points)
    assert cal.p_value_ < 1e-20
    # The fit spreads a bad frame over the others (the largest residual of a
    # shifted edge frame sits on another frame's reading), so the warning
    # locates it by refitting without each frame.
    assert cal.residuals_["residual"].max() > 10
    with pytest.raises(ValueError, match=f"scan {frame} again"):
        TurntableCalibrator(check_fit="raise").fit(points)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationFitWarning)
        TurntableCalibrator(check_fit="off").fit(points)


def test_misfit_among_three_edge_frames_cannot_be_located():
    # Any two edge frames fit exactly, so each of three is a suspect.
    points = corrupted("edge", (0.0, np.pi / 2, np.pi))
    with pytest.warns(CalibrationFitWarning, match="frames 4, 5, 6 the others fit"):
        TurntableCalibrator().fit(points)
    with pytest.raises(
        ValueError,
        match=r"The 'check_fit' parameter of TurntableCalibrator must be a str "
        r"among \{.*'warn'.*\}. Got True instead.",
    ):
        TurntableCalibrator(check_fit=True).fit(points)


def test_joint_fit_of_ten_thousand_points():
    # Its speed (< 1 s) is measured by benchmarks/bench_calibration.py.
    rig = CalibrationRig()
    big = rig.centers(
        angles=np.linspace(0, 2 * np.pi, 10, endpoint=False),
        edge_rows=1000,
        row_spacing=0.01,
        random_state=0,
    )
    assert len(big) > 10_000
    cal = TurntableCalibrator().fit(big)
    assert angle_deg(cal.n_, rig.truth["n"]) < 0.05


@pytest.mark.parametrize("theta", [np.pi / 2, np.pi / 6])
def test_other_rotation_angles(theta):
    results = []
    for seed in range(10):
        data = make_calibration(mode="centers", angles=(0, theta), random_state=seed)
        cal = TurntableCalibrator().fit(data.points)
        results.append(errors(cal.v_, cal.n_, cal.center_, data.truth))
    _, n, c = np.median(results, axis=0)
    # Error grows about as 1/sin(θ/2) (reference/physics.md §12).
    assert n < 0.25 / np.sin(theta / 2) and c < 0.05 / np.sin(theta / 2)


def test_beam_calibrator_manipulator_case():
    angular, predicted = [], []
    for seed in range(40):
        data = make_calibration(mode="centers", random_state=seed)
        beam = BeamCalibrator().fit(data.points)
        angular.append(angle_deg(beam.v_, data.truth["v"]))
        predicted.append(np.trace(beam.covariance_))
    assert np.median(angular) <= 0.2
    rms = np.sqrt(np.mean(np.radians(angular) ** 2))
    assert np.sqrt(np.mean(predicted)) == pytest.approx(rms, rel=0.3)
    assert np.linalg.norm(beam.tip_ - data.truth["tip"]) < 0.05


def test_transform_to_object_frame():
    data = make_calibration(mode="centers", random_state=2)
    cal = TurntableCalibrator().fit(data.points)
    xyz = cal.transform(data.points)
    assert list(xyz.columns) == ["x", "y", "z"]
    edges = xyz[data.points["kind"] == "edge"]
    frames = data.points.loc[edges.index, "frame"]
    # Both views of the vertical filament land on the same filament; the two
    # surface lines seen θ = π apart are one diameter apart.
    a, b = (edges[frames == f][["x", "y"]].mean().to_numpy() for f in (4, 5))
    assert np.linalg.norm(a - b) == pytest.approx(0.5, abs=0.05)
    # The axis is the z axis of the object frame, the gauge plane is z = 0.
    assert np.hypot(*edges[["x", "y"]].mean()) == pytest.approx(np.hypot(3, 8), abs=0.3)
    shifted = data.points.assign(d=np.nan)
    assert cal.transform(shifted).isna().all().all()


def test_waveforms_end_to_end():
    data = make_calibration(random_state=0)
    train = make_ranging(distances=np.arange(6.0, 18.01, 0.5), random_state=1)
    ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    raw = raw_points(data.shots, data.waveforms, ranging, data.fs)
    points = center_points(raw)
    assert (points["kind"] == "tip").sum() == 4
    assert (points["kind"] == "edge").sum() == 14
    counts = points.groupby("kind")["n_points"].sum()
    assert 50 <= counts["tip"] <= 120 and 50 <= counts["edge"] <= 120
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationFitWarning)
        cal = TurntableCalibrator().fit(points)
    v, n, c = errors(cal.v_, cal.n_, cal.center_, data.truth)
    assert v < 0.3 and n < 0.3 and c < 0.05


def test_center_points_weighting_and_covariance():
    raw = pd.DataFrame(
        {
            "frame": 0, "kind": "tip", "theta": 0.0,
            "d": [10.0, 10.2, 10.1, 9.0],
            "sx": [1.0, 2.0, 3.0, 50.0], "sy": 5.0, "sz": 0.0,
            "amplitude": [1.0, 1.0, 2.0, 0.1],
        }
    )  # fmt: skip
    points = center_points(raw, threshold=0.5, weighting="amplitude")
    assert len(points) == 1
    row = points.iloc[0]
    assert row["n_points"] == 3  # the weak outlier is thresholded away
    assert row["sx"] == pytest.approx((1 + 2 + 2 * 3) / 4)
    assert row["d"] == pytest.approx((10.0 + 10.2 + 2 * 10.1) / 4)
    # A commanded stage reading carries no direct noise: var_sx is the
    # extraction error, the weights' relative noise moving the centroid.
    quiet = center_points(raw, weighting="amplitude", stage_std=1e-9,
                          amplitude_std=0.1).iloc[0]  # fmt: skip
    spread = np.array([1.0, 2.0, 3.0]) - row["sx"]
    assert quiet["var_sx"] == pytest.approx(
        np.sum((spread * 0.1 * np.array([1.0, 1.0, 2.0])) ** 2) / 4**2
    )
    literal = center_points(raw, stage_std=None, weighting="amplitude").iloc[0]
    assert literal["var_sx"] > row["var_sx"]  # the raster spread, per the paper
    excess = center_points(raw, threshold=0.4).iloc[0]  # weights A − 0.4·2
    assert excess["sx"] == pytest.approx((0.2 * 1 + 0.2 * 2 + 1.2 * 3) / 1.6)


def test_shot_noise_tells_the_landing_error_from_the_amplitude_noise():
    # Rows across a smooth (Lorentzian) spot profile, 0.1 mm raster.
    rng = np.random.default_rng(0)
    x = np.arange(-0.7, 0.75, 0.1)

    def rows(landing, relative):
        true_x = x + landing * rng.standard_normal((300, x.size))
        amplitude = 10 / (1 + (true_x / 0.3) ** 2)
        amplitude *= 1 + relative * rng.standard_normal(amplitude.shape)
        return [
            pd.DataFrame({"sx": x, "sy": 0.0, "sz": 0.0, "d": 10.0, "amplitude": a})
            for a in amplitude
        ]

    stage, amplitude = shot_noise(rows(0.0, 0.05), stage_std=1e-6)
    assert stage == 1e-6 and amplitude == pytest.approx(0.05, rel=0.15)
    # The profile is not quadratic over five steps: a noise-free scan reads
    # 1.5 % of amplitude noise, and the estimates sit on that floor.
    assert shot_noise(rows(0.0, 0.0)) == pytest.approx((0.0, 0.015), abs=0.003)
    # A small landing error under a large amplitude noise is read loosely
    # (it then matters little for the covariances either).
    cases = [(0.02, 0.0, 0.004), (0.02, 0.05, 0.004), (0.04, 0.02, 0.008),
             (0.01, 0.05, 0.006)]  # fmt: skip
    for landing, relative, tolerance in cases:
        stage, amplitude = shot_noise(rows(landing, relative))
        assert stage == pytest.approx(landing, abs=tolerance)
        assert relative <= amplitude <= relative + 0.035
    # A stated amplitude noise leaves only the landing error to estimate.
    stage, amplitude = shot_noise(rows(0.03, 0.05), amplitude_std=0.05)
    assert amplitude == 0.05 and stage == pytest.approx(0.03, rel=0.2)


def test_center_points_estimate_the_shot_noise_they_use():
    data = make_calibration(mode="waveforms", random_state=3, stage_std=0.04)
    train = make_ranging(distances=np.arange(6.0, 18.01, 0.5), random_state=1)
    ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    raw = raw_points(data.shots, data.waveforms, ranging, data.fs)
    auto = center_points(raw)
    assert auto.attrs["stage_std"] == pytest.approx(0.04, rel=0.35)
    stated = center_points(raw, stage_std=0.02)
    assert stated.attrs["stage_std"] == 0.02
    # The larger landing error widens the edge centres' lateral variance.
    edges = auto["kind"] == "edge"
    assert np.median(auto.loc[edges, "var_sx"] / stated.loc[edges, "var_sx"]) > 1.5
    with pytest.raises(ValueError, match="stage_std must be a landing error in mm"):
        center_points(raw, stage_std="estimate")


def test_center_points_one_per_edge_row():
    raw = pd.DataFrame(
        {
            "frame": 1, "kind": "edge", "theta": 0.0, "row": [0, 0, 1, 1, 1],
            "d": [10.0, 10.0, 10.1, np.nan, 10.1], "sx": [0, 1, 0, 1, 2.0],
            "sy": 0.0, "sz": [0, 0, 1, 1, 1.0], "amplitude": 1.0,
        }
    )  # fmt: skip
    points = center_points(raw)
    assert points["row"].tolist() == [0, 1]
    assert points["sx"].tolist() == [0.5, 1.0]
    with pytest.raises(ValueError, match="'row' column"):
        center_points(raw.drop(columns="row"))


def test_degenerate_input_is_named():
    points = make_calibration(mode="centers", random_state=0).points
    tips, edges = points[points.kind == "tip"], points[points.kind == "edge"]
    cases = [
        (pd.concat([tips, edges[edges.frame == 4]]), "two frames at different"),
        (pd.concat([tips, edges.assign(theta=0.0)]), "zero rotation"),
        (pd.concat([tips.iloc[:1], edges]), "at least two"),
        (pd.concat([tips.assign(d=10.0), edges]), "same depth"),
        (points.assign(d=points["d"].where(points.index != 5)), "non-finite"),
        (pd.concat([tips, edges.groupby("frame").head(1)]), "two distinct"),
        (points.drop(columns="kind"), "'kind' column"),
        (points.drop(columns="sy"), "lacks column"),
        # Regressions: these used to return a garbage v or n without a word.
        (pd.concat([tips.assign(sx=1.0, sy=2.0, sz=3.0), edges]), "do not move"),
        (
            CalibrationRig().centers(row_spacing=0.0, random_state=0),
            "do not extend along a line",
        ),
    ]
    for table, message in cases:
        with pytest.raises(ValueError, match=message):
            TurntableCalibrator().fit(table)
    with pytest.raises(ValueError, match="pandas DataFrame"):
        BeamCalibrator().fit(points.to_numpy())


ESTIMATORS = [BeamCalibrator(), TurntableCalibrator()]
# The common checks that do not generate data. The others feed numeric
# arrays, which cannot express this input: a table of named columns with a
# categorical ``kind`` and a frame structure (two frames at distinct depths,
# two at distinct turntable angles), so they are excluded.
API_CHECKS = [
    checks.check_no_attributes_set_in_init,
    checks.check_get_params_invariance,
    checks.check_set_params,
    checks.check_estimator_repr,
    checks.check_estimator_cloneable,
]


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda e: type(e).__name__)
@pytest.mark.parametrize("check", API_CHECKS, ids=lambda c: c.__name__)
def test_sklearn_api_checks(estimator, check):
    check(type(estimator).__name__, estimator)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda e: type(e).__name__)
def test_clone_and_pickle(estimator):
    checks.check_parameters_default_constructible(type(estimator).__name__, estimator)
    data = make_calibration(mode="centers", random_state=4)
    fitted = clone(estimator).fit(data.points)
    restored = pickle.loads(pickle.dumps(fitted))
    np.testing.assert_array_equal(restored.v_, fitted.v_)
    np.testing.assert_allclose(
        restored.transform(data.points), fitted.transform(data.points)
    )

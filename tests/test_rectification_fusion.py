"""Tests of the ToF → distance rectifier, the modality fusion and the rectified
ranging accuracy against commanded distances (paper §V-A/B)."""

import numpy as np
import pandas as pd
import pytest
import sklearn
from sklearn.utils.estimator_checks import parametrize_with_checks

from pdm2learn.datasets import make_ranging
from pdm2learn.exceptions import MissingModalityWarning
from pdm2learn.fusion import ModalityFusion
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.rectification import PolynomialRectifier
from pdm2learn.rectification._variance import measurement_weights

# A made-up but realistic calibration: d = a t² + b t + c (mm, t in s).
TRUE_COEF = np.array([2.0e7, 3.3e5, -16.0])
GRID = np.arange(6.0, 16.01, 1.0)  # commanded distances, mm


def _tof_of(distance, coef=TRUE_COEF):
    """Invert the quadratic: the ToF (s) that reads ``distance`` (mm)."""
    a, b, c = coef
    return (-b + np.sqrt(b * b - 4 * a * (c - distance))) / (2 * a)


# ------------------------------------------------------ PolynomialRectifier


def test_recovers_a_known_quadratic_exactly():
    t = _tof_of(GRID)
    rectifier = PolynomialRectifier().fit(t[:, None], GRID)
    np.testing.assert_allclose(rectifier.coef_[0], TRUE_COEF, rtol=1e-6)
    # Highest power first: np.polyval reproduces transform.
    t_new = np.linspace(t.min(), t.max(), 7)
    d_new = rectifier.transform(t_new[:, None])[:, 0]
    np.testing.assert_allclose(d_new, np.polyval(TRUE_COEF, t_new), atol=1e-9)
    np.testing.assert_allclose(d_new, np.polyval(rectifier.coef_[0], t_new), atol=1e-12)
    assert rectifier.residual_std_[0] < 1e-9


def test_coef_order_is_highest_power_first():
    t = np.array([60e-6, 70e-6, 80e-6, 90e-6])
    rectifier = PolynomialRectifier(degree=1).fit(t[:, None], 343e3 * t - 16.6)
    slope, intercept = rectifier.coef_[0]
    assert slope == pytest.approx(343e3)
    assert intercept == pytest.approx(-16.6)


def test_coef_covariance_shape_and_calibration():
    rng = np.random.default_rng(0)
    t = np.repeat(_tof_of(GRID), 3)
    d = np.polyval(TRUE_COEF, t)
    X = np.column_stack([t, t])
    noise = 0.01  # mm
    coefs, covariances = [], []
    for _ in range(300):
        y = d + noise * rng.standard_normal(d.size)
        # Unit weights: an ordinary least-squares fit of known noise.
        fit = PolynomialRectifier().fit(X, y, sample_weight=np.ones_like(y))
        coefs.append(fit.coef_[0])
        covariances.append(fit.coef_covariance_[0])
    assert fit.coef_.shape == (2, 3)
    assert fit.coef_covariance_.shape == (2, 3, 3)
    cov = fit.coef_covariance_[0]
    np.testing.assert_allclose(cov, cov.T, rtol=1e-10)
    # Positive definite, seen through the correlation matrix (the raw entries
    # span ~20 orders of magnitude).
    scale = np.sqrt(np.diag(cov))
    assert np.all(np.linalg.eigvalsh(cov / np.outer(scale, scale)) > 0)
    # The reported covariance is the spread of the coefficients over draws.
    empirical = np.cov(np.array(coefs).T)
    mean_reported = np.mean(covariances, axis=0)
    np.testing.assert_allclose(np.diag(mean_reported), np.diag(empirical), rtol=0.2)


@pytest.mark.parametrize("variance", ["pooled", "smoothed", "repeats"])
def test_variance_weights_down_weight_a_noisy_distance(variance):
    rng = np.random.default_rng(1)
    distance = np.repeat(GRID, 4)
    t = _tof_of(distance)
    t_measured = t + 1e-9 * rng.standard_normal(t.size)
    # One noisy distance, whose four readings scatter by ~180 ns about a mean
    # 200 ns off the line: enough to pull an unweighted fit.
    t_measured[distance == GRID[-1]] += np.array([400e-9, 100e-9, 300e-9, 0.0])
    weighted = PolynomialRectifier(variance=variance).fit(t_measured[:, None], distance)
    unweighted = PolynomialRectifier(variance="none").fit(t_measured[:, None], distance)
    t_true = _tof_of(GRID)[:, None]
    error_weighted = np.abs(weighted.transform(t_true)[:, 0] - GRID).max()
    error_unweighted = np.abs(unweighted.transform(t_true)[:, 0] - GRID).max()
    assert error_weighted < 0.2 * error_unweighted, (error_weighted, error_unweighted)
    assert error_unweighted > 0.02  # mm: the noisy distance does pull
    assert error_weighted < 0.005  # mm


def test_repeats_weights_are_the_inverse_variance_of_each_distance():
    rng = np.random.default_rng(1)
    distance = np.repeat(GRID, 4)
    t = _tof_of(distance) + 1e-9 * rng.standard_normal(distance.size)
    variance = {g: np.var(t[distance == g], ddof=1) for g in GRID}
    explicit = PolynomialRectifier().fit(
        t[:, None],
        distance,
        sample_weight=np.array([1.0 / variance[g] for g in distance]),
    )
    repeats = PolynomialRectifier(variance="repeats").fit(t[:, None], distance)
    np.testing.assert_allclose(repeats.coef_, explicit.coef_, rtol=1e-8)
    # sample_weight replaces the variance estimate, whichever it is.
    unit = PolynomialRectifier(variance="repeats").fit(
        t[:, None], distance, sample_weight=np.ones(distance.size)
    )
    ordinary = PolynomialRectifier(variance="none").fit(t[:, None], distance)
    np.testing.assert_allclose(unit.coef_, ordinary.coef_, rtol=1e-8)


def _three_shot_weights(sd, seed=0):
    """Weights of three shots a distance with ToF noise ``sd`` (s) per reading."""
    distance = np.repeat(np.arange(6.5, 16.51, 0.5), 3)
    rng = np.random.default_rng(seed)
    t = _tof_of(distance) + sd(distance) * rng.standard_normal(distance.size)
    return distance, {
        m: measurement_weights(t, distance, m)
        for m in ("pooled", "smoothed", "repeats", "none")
    }


def test_three_shots_cannot_make_one_distance_dominate():
    # Equal noise at every distance: the right weights are all equal. Three
    # shots' sample variances put the largest weight tens of times the median;
    # the estimates that borrow strength across distances stay near 1.
    largest = {"pooled": [], "smoothed": [], "repeats": []}
    for seed in range(20):
        _, weights = _three_shot_weights(lambda d: np.full(d.shape, 10e-9), seed)
        np.testing.assert_array_equal(weights["none"], 1.0)
        for method, values in largest.items():
            values.append(weights[method].max())
    assert np.median(largest["repeats"]) > 10, largest["repeats"]
    assert max(largest["pooled"]) < 2.5, largest["pooled"]
    # A quadratic through noisy log variances can still bow: less often.
    assert np.median(largest["smoothed"]) < 2.5, largest["smoothed"]
    assert max(largest["smoothed"]) < 0.1 * max(largest["repeats"])


def test_smoothed_variance_follows_a_real_trend_in_distance():
    # ToF noise growing away from a focus at 11 mm (amplitude ∝ Gaussian):
    # 30 times the variance at the ends. The smoothed log variance recovers the
    # trend far better than three shots' own variances.
    def sd(d):
        return 5e-9 * np.exp(0.5 * ((d - 11.0) / 3.0) ** 2)

    errors = {"smoothed": [], "repeats": []}
    for seed in range(5):
        distance, weights = _three_shot_weights(sd, seed)
        truth = np.log(1.0 / sd(distance) ** 2)
        truth -= np.median(truth)
        for method in errors:
            error = np.log(weights[method]) - truth
            errors[method].append(np.sqrt(np.mean((error - error.mean()) ** 2)))
    assert np.mean(errors["smoothed"]) < 0.5 * np.mean(errors["repeats"]), errors


def test_pooled_variance_is_uniform_when_the_distances_agree():
    # Every distance's shots spread exactly alike: nothing to tell them apart
    # beyond chance, so pooling gives equal weights.
    distance = np.repeat(GRID, 3)
    t = _tof_of(distance) + np.tile([-1e-8, 0.0, 1e-8], GRID.size)
    np.testing.assert_allclose(measurement_weights(t, distance, "pooled"), 1.0)
    # A single-shot distance takes the pooled variance; exact repeats at one
    # distance do not get an infinite weight.
    t[:3] = t[1]
    weights = measurement_weights(t, distance, "pooled")
    assert np.all(np.isfinite(weights)) and weights.max() < 10


_TEMPERATURE = (
    r"The 'temperature' parameter of PolynomialRectifier must be a float in the "
    r"range \[-50, 80\] in degrees Celsius \(°C\), typically 21 °C or None. "
)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        (
            {"variance": "mad"},
            r"The 'variance' parameter of PolynomialRectifier must be a str among "
            r"\{.*'pooled'.*\}. Got 'mad' instead.",
        ),
        ({"loss": "l1"}, r"The 'loss' parameter .* Got 'l1' instead."),
        ({"temperature": "warm"}, _TEMPERATURE + "Got 'warm' instead."),
        ({"temperature": np.nan}, _TEMPERATURE + "Got nan instead."),
        # Kelvin, not °C.
        ({"temperature": 293.15}, _TEMPERATURE + "Got 293.15 instead."),
        (
            {"temperature": 20.0, "humidity": 120.0},
            r"The 'humidity' parameter of PolynomialRectifier must be a float in "
            r"the range \[0, 100\] in percent \(%\), typically 50 %. Got 120.0",
        ),
        (
            {"degree": 1.5},
            r"The 'degree' parameter of PolynomialRectifier must be an int in the "
            r"range \[0, inf\). Got 1.5 instead.",
        ),
    ],
)
def test_parameter_validation(params, message):
    t = _tof_of(GRID)[:, None]
    with pytest.raises(ValueError, match=message):
        PolynomialRectifier(**params).fit(t, GRID)


def test_nan_passes_through_and_is_left_out_of_the_fit():
    rng = np.random.default_rng(2)
    distance = np.repeat(GRID, 3)
    t = _tof_of(distance) + 5e-9 * rng.standard_normal(distance.size)
    X = np.column_stack([t, t + 1e-6])
    missing = np.zeros(distance.size, bool)
    missing[[1, 7, 8, 20]] = True
    X[missing, 0] = np.nan
    rectifier = PolynomialRectifier().fit(X, distance)
    alone = PolynomialRectifier().fit(X[~missing, :1], distance[~missing])
    np.testing.assert_allclose(rectifier.coef_[0], alone.coef_[0], rtol=1e-12)
    out = rectifier.transform(X)
    assert np.all(np.isnan(out[missing, 0]))
    assert np.all(np.isfinite(out[~missing, 0]))
    assert np.all(np.isfinite(out[:, 1]))
    assert np.abs(out[:, 1] - distance).max() < 0.01


def test_all_nan_training_column_warns_and_outputs_nan():
    t = _tof_of(GRID)
    X = np.column_stack([np.full_like(t, np.nan), t])
    # A class to filter by, still caught by the UserWarning filters of old code.
    assert issubclass(MissingModalityWarning, UserWarning)
    with pytest.warns(
        MissingModalityWarning, match="Column 0 has no readings in the training data"
    ):
        rectifier = PolynomialRectifier().fit(X, GRID)
    assert np.all(np.isnan(rectifier.coef_[0]))
    out = rectifier.transform(np.column_stack([t, t]))
    assert np.all(np.isnan(out[:, 0]))
    np.testing.assert_allclose(out[:, 1], GRID, atol=1e-9)


def test_too_few_distinct_distances_raises():
    t = _tof_of(np.array([8.0, 8.0, 9.0, 9.0]))
    with pytest.raises(
        ValueError,
        match=r"A degree-2 polynomial needs readings at 3 or more distinct distances, "
        r"but column 0 has 2 distinct distance\(s\) \(4 sample\(s\)\); record more "
        "distances or lower degree",
    ):
        PolynomialRectifier().fit(t[:, None], [8.0, 8.0, 9.0, 9.0])
    # Counted per column, on that column's readings only.
    X = np.column_stack([_tof_of(GRID), _tof_of(GRID)])
    X[2:, 1] = np.nan
    with pytest.raises(ValueError, match="column 1 has 2 distinct"):
        PolynomialRectifier().fit(X, GRID)


def test_feature_names_map_tof_to_distance():
    t = _tof_of(GRID)
    frame = pd.DataFrame({"tof_oa": t, "tof_us": t})
    rectifier = PolynomialRectifier().fit(frame, GRID)
    assert list(rectifier.get_feature_names_out()) == ["d_oa", "d_us"]
    out = rectifier.set_output(transform="pandas").transform(frame)
    assert list(out.columns) == ["d_oa", "d_us"]
    # Columns taken by position are the ToF stage's, tof_oa and tof_us.
    plain = PolynomialRectifier().fit(np.column_stack([t, t]), GRID)
    assert list(plain.get_feature_names_out()) == ["d_oa", "d_us"]
    # Any other number of columns is not the ToF stage's output.
    single = PolynomialRectifier().fit(t[:, None], GRID)
    assert list(single.get_feature_names_out()) == ["d_x0"]


# ------------------------------------------------------------ robust loss


@pytest.fixture(scope="module")
def calibration_tofs():
    """ToFs (s) of a calibration draw and of three independent draws, with the
    commanded distances (mm) and the sound speed (mm/s) of the calibration."""
    train = make_ranging(random_state=0)
    front = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)[:2]
    tests = [make_ranging(random_state=seed) for seed in (1, 2, 3)]
    return (
        front.transform(train.waveforms),
        train.distance,
        [(front.transform(test.waveforms), test.distance) for test in tests],
        train.sound_speed * 1e3,
    )


def _worst_deviation(rectifier, draws):
    """Largest |rectified − commanded| (mm) per modality over the draws."""
    return np.max(
        [np.abs(rectifier.transform(t) - d[:, None]).max(axis=0) for t, d in draws],
        axis=0,
    )


# Cycle slips in the calibration: the ToF locked one carrier period (≈ 0.65 mm
# one way at 532 kHz; the US ToF is half its round trip) off the true pulse.
OA_SLIPS = {4: 0.65, 20: 0.65, 41: -0.65, 55: 0.65}  # row: mm
US_SLIPS = {9: 0.32, 30: -0.32, 48: 0.32}


def _with_slips(tof, speed):
    slipped = tof.copy()
    for column, slips in enumerate((OA_SLIPS, US_SLIPS)):
        rows = list(slips)
        slipped[rows, column] += np.array(list(slips.values())) / speed
    return slipped


def test_huber_reports_cycle_slips_and_resists_them(calibration_tofs):
    tof, distance, draws, speed = calibration_tofs
    slipped = _with_slips(tof, speed)
    clean = PolynomialRectifier(variance="none").fit(tof, distance)
    squared = PolynomialRectifier(variance="none").fit(slipped, distance)
    robust = PolynomialRectifier(variance="none", loss="huber").fit(slipped, distance)
    # Every slip is reported, and most readings are not.
    assert robust.downweighted_.shape == tof.shape
    assert robust.downweighted_[list(OA_SLIPS), 0].all()
    assert robust.downweighted_[list(US_SLIPS), 1].all()
    assert robust.downweighted_.mean(axis=0).max() < 0.3
    assert not squared.downweighted_.any()
    # On independent draws the robust map ranges as the clean one does, while
    # least squares is pulled by the slips.
    reference = _worst_deviation(clean, draws)
    assert np.all(_worst_deviation(robust, draws) < 1.25 * reference)
    assert np.all(_worst_deviation(squared, draws) > 2 * reference)


def test_huber_with_the_default_variance_reports_the_slips(calibration_tofs):
    tof, distance, draws, speed = calibration_tofs
    robust = PolynomialRectifier(loss="huber").fit(_with_slips(tof, speed), distance)
    assert robust.downweighted_[list(OA_SLIPS), 0].all()
    assert robust.downweighted_[list(US_SLIPS), 1].all()
    assert np.all(_worst_deviation(robust, draws) < [0.05, 0.02])  # mm


def test_huber_on_clean_data_and_missing_readings():
    distance = np.repeat(GRID, 3)
    t = _tof_of(distance) + 2e-9 * np.random.default_rng(3).standard_normal(
        distance.size
    )
    X = np.column_stack([t, t])
    X[[0, 5], 1] = np.nan
    robust = PolynomialRectifier(loss="huber").fit(X, distance)
    squared = PolynomialRectifier().fit(X, distance)
    np.testing.assert_allclose(
        robust.transform(X), squared.transform(X), atol=2e-3, equal_nan=True
    )
    assert not robust.downweighted_[[0, 5], 1].any()  # missing: not weighed


# ------------------------------------------------------------ temperature

# The lab assumes 50 % RH; the air has 40 % (a lab rarely knows RH exactly).
LAB_HUMIDITY = 40.0


@pytest.fixture(scope="module")
def calibrated_at_20():
    train = make_ranging(temperature=20.0, humidity=LAB_HUMIDITY, random_state=0)
    compensated = make_ranging_pipeline(train.fs, rectify__temperature=20.0)
    uncompensated = make_ranging_pipeline(train.fs)
    for pipeline in (compensated, uncompensated):
        pipeline.fit(train.waveforms, train.distance)
    return compensated, uncompensated


@pytest.mark.parametrize("temperature", [28.0, 15.0])
def test_temperature_compensation_keeps_the_calibration(calibrated_at_20, temperature):
    compensated, uncompensated = calibrated_at_20
    assert compensated.named_steps["rectify"].fit_temperature_ == 20.0
    test = make_ranging(temperature=temperature, humidity=LAB_HUMIDITY, random_state=1)
    compensated.set_params(rectify__temperature=temperature)
    try:
        deviation = compensated.transform(test.waveforms) - test.distance[:, None]
    finally:
        compensated.set_params(rectify__temperature=20.0)
    raw = uncompensated.transform(test.waveforms) - test.distance[:, None]
    assert np.all(np.isfinite(deviation))
    worst, worst_raw = np.abs(deviation).max(axis=0), np.abs(raw).max(axis=0)
    assert worst[0] < 0.16 and worst[1] < 0.2, worst  # mm: d_oa, d_us
    # Without compensation the reading moves by ≈ 0.18 %/K of the whole path
    # (target and internal): 5–8 K is 0.2–0.4 mm, well beyond the bounds.
    assert np.all(worst_raw > 0.2), worst_raw
    assert np.all(worst_raw > 4 * worst), (worst_raw, worst)


def test_per_shot_temperatures_through_metadata_routing(calibrated_at_20):
    compensated, _ = calibrated_at_20
    warm = make_ranging(temperature=28.0, humidity=LAB_HUMIDITY, random_state=1)
    cold = make_ranging(temperature=15.0, humidity=LAB_HUMIDITY, random_state=1)
    waveforms = np.concatenate([warm.waveforms, cold.waveforms])
    distance = np.concatenate([warm.distance, cold.distance])
    shot_temperature = np.repeat([28.0, 15.0], warm.distance.size)
    rectify = compensated.named_steps["rectify"]
    with sklearn.config_context(enable_metadata_routing=True):
        rectify.set_transform_request(temperature=True)
        try:
            d = compensated.predict(waveforms, temperature=shot_temperature)
        finally:
            rectify.set_transform_request(temperature=None)
    assert np.abs(d - distance).max() < 0.16
    tof = compensated[:2].transform(waveforms)
    with pytest.raises(ValueError, match=r"one per shot \(126\), got shape \(3,\)"):
        rectify.transform(tof, temperature=[20.0, 21.0, 22.0])


def test_temperature_needs_both_ends():
    t = _tof_of(GRID)[:, None]
    rectifier = PolynomialRectifier().fit(t, GRID)
    assert rectifier.fit_temperature_ is None and rectifier.fit_sound_speed_ is None
    np.testing.assert_allclose(rectifier.transform(t)[:, 0], GRID, atol=1e-9)
    with pytest.raises(
        ValueError,
        match=r"temperature=25.0 °C was given, but PolynomialRectifier was fitted "
        "with temperature=None",
    ):
        rectifier.set_params(temperature=25.0).transform(t)
    with pytest.raises(ValueError, match="Per-shot temperatures were given"):
        rectifier.set_params(temperature=None).transform(t, temperature=25.0)
    warm = PolynomialRectifier(temperature=25.0).fit(t, GRID)
    assert warm.fit_temperature_ == 25.0
    assert warm.fit_sound_speed_ == pytest.approx(347.13, abs=0.01)  # m/s, 50 % RH
    with pytest.raises(
        ValueError,
        match=r"fitted at 25 °C, but temperature=None now: give the air temperature",
    ):
        warm.set_params(temperature=None).transform(t)


# ------------------------------------------------------------ ModalityFusion


def test_fusion_inverse_variance_weighting():
    fusion = ModalityFusion(variances=[0.01, 0.04]).fit([[10.0, 10.0]], [10.0])
    # Weights 100 and 25: (100·10 + 25·10.5) / 125 = 10.1.
    assert fusion.predict([[10.0, 10.5]]) == pytest.approx([10.1])
    assert fusion.predict([[9.0, 11.0]]) == pytest.approx([(100 * 9 + 25 * 11) / 125])


def test_fusion_measures_the_variances_in_fit():
    y = np.array([8.0, 9.0, 10.0, 11.0])
    error = np.array([[0.1, 0.2], [-0.1, -0.2], [0.1, -0.2], [-0.1, 0.2]])
    X = y[:, None] + error
    X[0, 1] = np.nan  # left out of that modality's error
    fusion = ModalityFusion().fit(X, y)
    np.testing.assert_allclose(fusion.variances_, [0.01, 0.04])
    np.testing.assert_allclose(fusion.predict([[10.0, 10.5]]), [10.1])


def test_fusion_falls_back_and_is_nan_without_readings():
    fusion = ModalityFusion(variances=[0.01, 0.04]).fit([[10.0, 10.0]], [10.0])
    X = np.array([[np.nan, 9.0], [12.0, np.nan], [np.nan, np.nan]])
    np.testing.assert_array_equal(fusion.predict(X), [9.0, 12.0, np.nan])
    out = fusion.transform(X)
    assert out.shape == (3, 3)
    np.testing.assert_array_equal(out[:, :2], X)
    np.testing.assert_array_equal(out[:, 2], [9.0, 12.0, np.nan])


def test_fusion_with_a_modality_exact_in_training_stays_finite():
    # Zero training error (e.g. a quadratic through three distances) must not
    # turn the inverse-variance weighted sum into inf.
    fusion = ModalityFusion().fit([[10.0, 10.2], [11.0, 11.1]], [10.0, 11.0])
    fused = fusion.predict([[10.0, 10.2], [np.nan, 11.1], [11.0, np.nan]])
    np.testing.assert_allclose(fused, [10.0, 11.1, 11.0])


def test_fusion_modality_never_seen_in_training_gets_no_weight():
    y = np.array([8.0, 9.0, 10.0])
    X = np.column_stack([np.full(3, np.nan), y + 0.1])
    fusion = ModalityFusion().fit(X, y)
    assert fusion.variances_[0] == np.inf
    assert fusion.predict([[5.0, 9.0]]) == pytest.approx([9.0])


def test_fusion_feature_names():
    frame = pd.DataFrame({"d_oa": [10.0, 11.0], "d_us": [10.2, 11.1]})
    fusion = ModalityFusion().fit(frame, [10.0, 11.0])
    assert list(fusion.get_feature_names_out()) == ["d_oa", "d_us", "d"]
    out = fusion.set_output(transform="pandas").transform(frame)
    assert list(out.columns) == ["d_oa", "d_us", "d"]


@pytest.mark.parametrize(
    "variances", [[0.01], [0.01, 0.0], [0.01, -1.0], [0.01, np.nan], [0.1, 0.1, 0.1]]
)
def test_fusion_variances_validation(variances):
    with pytest.raises(
        ValueError,
        match=r"variances must be 2 positive numbers \(mm²\), one per modality, got",
    ):
        ModalityFusion(variances=variances).fit([[10.0, 10.0]], [10.0])


def test_fusion_all_nan_training_raises():
    with pytest.raises(
        ValueError, match="No modality responded in any training sample"
    ):
        ModalityFusion().fit([[np.nan, np.nan], [np.nan, np.nan]], [8.0, 9.0])


# ---------------------------------------------- acceptance: rectified ranging

DISTANCES = np.arange(6, 18.01, 0.5)


@pytest.fixture(scope="module")
def rectified_deviation():
    """Rectified deviation (mm) from the commanded distance on an independent
    draw: OA from the aluminium block, US from the glass slide (§V-A/B)."""
    deviation = {}
    for target, column in [("aluminium_block", 0), ("glass_slide", 1)]:
        train = make_ranging(target, distances=DISTANCES, random_state=0)
        test = make_ranging(target, distances=DISTANCES, random_state=1)
        ranging = make_ranging_pipeline(train.fs)
        if target == "glass_slide":
            with pytest.warns(UserWarning, match="no readings in the training data"):
                ranging.fit(train.waveforms, train.distance)
        else:
            ranging.fit(train.waveforms, train.distance)
        d = ranging.transform(test.waveforms)[:, column]
        deviation[target] = (test.distance, d - test.distance)
    return deviation


@pytest.mark.parametrize(
    ("target", "bound"), [("aluminium_block", 0.16), ("glass_slide", 0.2)]
)
def test_rectified_deviation_over_the_range(rectified_deviation, target, bound):
    distance, deviation = rectified_deviation[target]
    assert distance.min() == 6.0 and distance.max() == 18.0
    assert np.all(np.isfinite(deviation))
    assert np.abs(deviation).max() < bound, np.abs(deviation).max()
    inside = (distance >= 8) & (distance <= 12.5)
    assert np.abs(deviation[inside]).max() < 0.05, np.abs(deviation[inside]).max()


# ------------------------------------ variance choices on independent draws

# Sensor knobs of the study in docs/rectification.md: the paper's setup, the STM32's
# sampling rate, and twice the electronic noise.
SENSORS = {"paper": {}, "fs=3.6 MHz": {"fs": 3.6e6}, "2× noise": {"noise_std": 0.1}}


def variance_study(sensor, n_draws=21):
    """Worst and RMS deviation (mm) per modality of each variance choice.

    The ToF stage is fitted on draw 0; the rectifier is fitted on each even
    draw and scored against the commanded distances of each odd draw, and the
    figures are averaged over those pairs.
    """
    draws = [make_ranging(random_state=seed, **sensor) for seed in range(n_draws)]
    front = make_ranging_pipeline(draws[0].fs)
    front = front.fit(draws[0].waveforms, draws[0].distance)[:2]
    tofs = [(front.transform(draw.waveforms), draw.distance) for draw in draws]
    results = {}
    for variance in ("pooled", "smoothed", "repeats", "none"):
        worst, rms = [], []
        for tof, distance in tofs[::2]:
            rectifier = PolynomialRectifier(variance=variance).fit(tof, distance)
            for test_tof, test_distance in tofs[1::2]:
                deviation = rectifier.transform(test_tof) - test_distance[:, None]
                worst.append(np.nanmax(np.abs(deviation), axis=0))
                rms.append(np.sqrt(np.nanmean(deviation**2, axis=0)))
        results[variance] = np.mean(worst, axis=0), np.mean(rms, axis=0)
    return results


@pytest.mark.slow
@pytest.mark.parametrize("sensor", list(SENSORS))
def test_variance_choices_on_independent_draws(sensor):
    results = variance_study(SENSORS[sensor])
    pooled, repeats, none = results["pooled"], results["repeats"], results["none"]
    # Pooling is within 3 µm of unweighted least squares at worst (the lack of
    # fit of the quadratic, not shot noise, dominates the residual) ...
    assert np.all(pooled[0] < none[0] + 0.003), (pooled, none)
    assert np.all(pooled[1] < none[1] + 0.001), (pooled, none)
    # ... while three shots' own variances cost more, in OA most.
    assert np.all(pooled[0] < repeats[0]), (pooled, repeats)
    assert repeats[0][0] > pooled[0][0] + 0.003, (pooled, repeats)


# ------------------------------------- estimator checks of the new options


@parametrize_with_checks(
    [
        PolynomialRectifier(
            degree=1, variance="smoothed", loss="huber", temperature=21.0
        )
    ],
    expected_failed_checks=lambda _: {
        "check_sample_weight_equivalence_on_dense_data": (
            "Huber's scale is the median absolute residual, and a median over "
            "repeated rows is not the median over integer-weighted ones"
        ),
    },
    xfail_strict=True,
)
def test_robust_temperature_rectifier_is_sklearn_compatible(estimator, check):
    check(estimator)

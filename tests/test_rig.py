"""The virtual rig and scanner, checked the way a lab checks a real one.

Only what the lab sees is used: stage and turntable readings, waveforms
through the ranging pipeline, and what it built (a 0.5 mm lead standing
upright, a 0.39 mm laser spot, the object's caliper shape); never the
simulator's internal formulas.
"""

import copy

import numpy as np
import pytest

from pdm2learn.calibration import TurntableCalibrator, center_points, raw_points
from pdm2learn.calibration._geometry import fit_line
from pdm2learn.datasets import make_calibration, make_object_scan
from pdm2learn.experiments._calibration import fit_ranging

RADIUS = 0.25  # mm, the 0.5 mm pencil lead


@pytest.fixture(scope="module")
def run():
    ranging = fit_ranging(random_state=1)
    data = make_calibration(angles=(0.0, np.pi / 2, np.pi), random_state=3)
    raw = raw_points(data.shots, data.waveforms, ranging, data.fs)
    return ranging, raw, center_points(raw)


def test_tip_heatmap_peaks_on_the_filament(run):
    _, raw, _ = run
    frame = raw[raw["frame"] == 0]
    grid = frame.pivot_table(index="sz", columns="sx", values="amplitude")
    assert grid.shape == (9, 9)
    peak = np.unravel_index(np.argmax(grid.to_numpy()), grid.shape)
    # The preview centred the raster on the tip: the peak is inside it, at the
    # amplitude-weighted centre, and the corners see (almost) nothing.
    weights = frame["amplitude"].to_numpy()
    centre = weights @ frame[["sx", "sz"]].to_numpy() / weights.sum()
    located = np.array([grid.columns[peak[1]], grid.index[peak[0]]])
    assert np.all(np.abs(located - centre) <= 0.1 + 1e-9)  # one raster step
    assert 0 < peak[0] < 8 and 0 < peak[1] < 8
    corners = grid.to_numpy()[[0, 0, -1, -1], [0, -1, 0, -1]]
    assert corners.max() < 0.25 * grid.to_numpy().max()
    # The half-maximum width across the tip is the lead's diameter blurred by
    # the spot: between the diameter and diameter + 2 × spot FWHM.
    row = grid.iloc[peak[0]].to_numpy()
    width = 0.1 * np.sum(row >= 0.5 * row.max())
    assert 0.4 <= width <= 0.5 + 2 * 0.39


def test_tip_frames_check_the_range_scale(run):
    # ‖S_c − S_k‖ = |d_c − d_k|: a between-frame move of the stage shows one
    # for one in the depth reading (a wrong range scale would not).
    _, _, points = run
    tips = points[points["kind"] == "tip"].sort_values("d")
    stage = tips[["sx", "sy", "sz"]].to_numpy()
    moved = np.linalg.norm(stage[-1] - stage[0])
    ranged = tips["d"].iloc[-1] - tips["d"].iloc[0]
    assert moved / ranged == pytest.approx(1, abs=0.01)


def test_edge_frames_give_one_centre_per_row_on_a_straight_upright_line(run):
    _, raw, points = run
    edges = points[points["kind"] == "edge"]
    assert edges.groupby("frame")["row"].apply(sorted).tolist() == [list(range(7))] * 3
    counts = raw[raw["kind"] == "edge"].groupby(["frame", "row"]).size()
    assert (counts == 10).all()  # ten shots across the lead in each row
    for _, frame in edges.groupby("frame"):
        xyz = frame[["sx", "sy", "sz"]].to_numpy()
        direction, _, centroid = fit_line(xyz)
        across = (xyz - centroid) - np.outer((xyz - centroid) @ direction, direction)
        assert np.sqrt(np.mean(np.sum(across**2, axis=1))) < 0.02
        assert np.degrees(np.arccos(abs(direction[2]))) < 1.0


def axis_points(calibrator, edges):
    """Object-frame points of the lead's axis seen in edge frames."""
    v = calibrator.v_
    toward_lead = np.array([v[0], v[1], 0.0]) / np.hypot(v[0], v[1])
    moved = edges.assign(
        sx=edges["sx"] + RADIUS * toward_lead[0],
        sy=edges["sy"] + RADIUS * toward_lead[1],
    )
    return calibrator.transform(moved).groupby(edges["frame"])[["x", "y"]].mean()


def test_held_out_rotation_lands_where_the_calibrated_axis_predicts(run):
    # Calibrate on the frames at 0 and π; the frame at π/2 is held out. The
    # calibrated axis must bring its view of the lead back onto the others.
    _, _, points = run
    held_out = 5  # tip frames 0–3, edge frames 4 (0), 5 (π/2), 6 (π)
    assert points.loc[points["frame"] == held_out, "theta"].iloc[0] == np.pi / 2
    calibrator = TurntableCalibrator().fit(points[points["frame"] != held_out])
    edges = points[points["kind"] == "edge"]
    xy = axis_points(calibrator, edges)
    others = xy.drop(index=held_out).to_numpy()
    assert np.linalg.norm(others[0] - others[1]) < 0.05
    miss = np.linalg.norm(xy.loc[held_out].to_numpy() - others.mean(axis=0))
    assert miss < 0.05
    # A 0.2 mm error of the centre is visible in the held-out view.
    wrong = copy.deepcopy(calibrator)
    wrong.center_ = wrong.center_ + np.array([0.2, 0.0, 0.0])
    xy = axis_points(wrong, edges)
    miss = np.linalg.norm(xy.loc[held_out].to_numpy() - xy.drop(index=held_out).mean())
    assert miss > 0.1


def test_scanner_tracks_the_standoff_and_us_needs_normal_incidence(run):
    ranging, _, _ = run
    bottle = make_object_scan("steel_bottle", n_angles=36, random_state=4)
    d = ranging.transform(bottle.waveforms)
    # A round bottle faces the sensor at every angle: both echoes, at 10 mm.
    assert np.isfinite(d).all()
    assert np.abs(d[:, :2] - 10.0).max() < 0.3
    # A box faces it only near its face normals: the US echo drops out at the
    # corners, while the OA of the aluminium answers all round.
    block = make_object_scan("aluminium_block", n_angles=36, random_state=4)
    d = ranging.transform(block.waveforms)
    assert np.isfinite(d[:, 0]).all()
    assert 0.2 < np.isfinite(d[:, 1]).mean() < 0.7

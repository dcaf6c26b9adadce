"""Scan plans of the paper's experiments: poses, bookkeeping, storage, errors."""

import json

import numpy as np
import pytest

from pdm2learn import _layout
from pdm2learn.hardware import ScanPlan

CX, CY, _ = _layout.CENTER


def test_ranging_sweep_labels_are_the_commanded_distances():
    plan = ScanPlan.ranging()
    assert len(plan) == 25 and set(plan.kinds) == {"ranging"}
    np.testing.assert_allclose(plan.distances, np.arange(6.0, 18.01, 0.5))
    # The face is at y = CY: the sensor stands `distance` in front of it.
    np.testing.assert_allclose(CY - plan.targets[:, 1], plan.distances)
    np.testing.assert_allclose(plan.targets[:, 0], CX)
    np.testing.assert_allclose(plan.targets[:, 2], _layout.FACE_HEIGHT)
    down = ScanPlan.ranging([18.0, 12.0, 6.0], face_y=100.0)
    np.testing.assert_allclose(down.targets[:, 1], [82.0, 88.0, 94.0])


@pytest.mark.parametrize("bad", [[], [-1.0, 6.0], [6.0, np.nan]])
def test_ranging_refuses_impossible_distances(bad):
    with pytest.raises(ValueError, match="distances must be positive distances in mm"):
        ScanPlan.ranging(bad)


def test_materials_turn_each_target_to_the_sensor():
    plan = ScanPlan.materials(["steel", "black_rubber", "glass"], records=4)
    assert len(plan) == 12 and set(plan.kinds) == {"material"}
    assert plan.labels == ["steel"] * 4 + ["black_rubber"] * 4 + ["glass"] * 4
    sectors = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    np.testing.assert_allclose(plan.angles, np.repeat(sectors, 4))
    np.testing.assert_allclose(plan.distances, 10.0)
    face = CY - _layout.CAROUSEL_RADIUS
    np.testing.assert_allclose(plan.targets[:, 1], face - 10.0)


@pytest.mark.parametrize(
    ("labels", "kwargs", "message"),
    [
        ([], {}, "labels must name each target"),
        (["a b"], {}, "labels must name each target"),
        (["a", ""], {}, "labels must name each target"),
        (["a"], {"records": 0}, "records must be an integer >= 1"),
        (["a", "b"], {"angles": [0.0]}, "angles needs one angle per label"),
        (["é" * 40], {}, "labels are stored in at most 64 bytes"),
    ],
)
def test_materials_refuse_bad_labels(labels, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ScanPlan.materials(labels, **kwargs)


def test_calibration_protocol_frames_rows_and_half_turn():
    plan = ScanPlan.calibration(tip_span=0.3, tip_step=0.15, row_span=0.2,
                                row_step=0.1, edge_rows=3)  # fmt: skip
    frames = np.asarray(plan.frames)
    kinds = np.asarray(plan.kinds)
    # Four tip frames of a 3 x 3 raster, then two edge frames of 3 rows x 3.
    assert np.bincount(frames).tolist() == [9, 9, 9, 9, 9, 9]
    assert (kinds[frames < 4] == "tip").all() and (kinds[frames >= 4] == "edge").all()
    np.testing.assert_array_equal(plan.rows[:9], np.repeat([0, 1, 2], 3))
    tip_y = plan.targets[frames < 4, 1].reshape(4, 9)[:, 0]
    np.testing.assert_allclose(CY - 12.0 - tip_y, [7.0, 7.5, 12.5, 13.0])
    np.testing.assert_allclose(np.unique(plan.angles[frames >= 4]), [0.0, np.pi])
    # At θ = π the edge filament stands mirrored through the axis centre.
    edge0 = plan.targets[frames == 4]
    edge1 = plan.targets[frames == 5]
    assert edge0[:, 0].mean() == pytest.approx(CX + 3.0)
    assert edge1[:, 0].mean() == pytest.approx(CX - 3.0)
    assert edge0[0, 1] == pytest.approx(CY - 8.0 - 0.25 - 10.0)
    assert edge1[0, 1] == pytest.approx(CY + 8.0 - 0.25 - 10.0)
    np.testing.assert_allclose(np.unique(edge0[:, 2]), [4.0, 5.0, 6.0])


def test_object_scan_stands_off_the_nominal_surface():
    plan = ScanPlan.object(heights=[20.0, 40.0], radius=30.0, standoff=8.0)
    assert len(plan) == 240 and set(plan.kinds) == {"object"}
    np.testing.assert_array_equal(np.bincount(plan.slices), [120, 120])
    np.testing.assert_allclose(plan.targets[:, 1], CY - 38.0)
    np.testing.assert_allclose(np.diff(plan.angles[:120]), np.radians(3.0))


def test_wire_and_angle_scans():
    wire = ScanPlan.wire(depths=[9.0, 11.0], span=1.0, step=0.1)
    assert len(wire) == 22 and np.bincount(wire.rows).tolist() == [11, 11]
    np.testing.assert_allclose(CY - wire.targets[:, 1], wire.distances)
    np.testing.assert_allclose(wire.targets[:11, 0] - CX, np.linspace(-0.5, 0.5, 11))
    angle = ScanPlan.angle()
    np.testing.assert_allclose(np.degrees(angle.angles), np.arange(-30, 30.1, 2.5))
    assert np.ptp(angle.targets, axis=0).max() == 0.0


@pytest.mark.parametrize("name", ["ranging", "calibration", "object", "wire", "angle"])
def test_every_plan_round_trips_through_json(name):
    plan = getattr(ScanPlan, name)()
    again = ScanPlan.from_json(plan.to_json())
    assert again == plan
    np.testing.assert_array_equal(np.isnan(again.distances), np.isnan(plan.distances))
    assert again.point(0) == pytest.approx(plan.point(0), nan_ok=True)


def test_plans_from_before_the_shot_table_still_load():
    old = {"name": "scan", "targets": [[1, 2, 3]], "angles": [0.5], "frames": [2],
           "kinds": ["tip"]}  # fmt: skip
    plan = ScanPlan.from_json(json.dumps(old))
    assert plan.point(0) == pytest.approx(
        {"kind": "tip", "frame": 2, "row": 0, "slice": 0, "target_sx": 1.0,
         "target_sy": 2.0, "target_sz": 3.0, "target_theta": 0.5,
         "distance": np.nan, "label": ""}, nan_ok=True,
    )  # fmt: skip

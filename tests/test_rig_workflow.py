"""The rig workflow end to end on the emulated rig: from the command line and
from Python, scored against the emulated scene's truth."""

import json

import numpy as np
import pandas as pd
import pytest

from pdm2learn.cli import main
from pdm2learn.datasets import load_scan, make_object_scan, save_scan


def _circle(xy):
    """Least-squares circle (Kåsa): centre (2,) and radius, in mm."""
    a = np.column_stack([2 * xy, np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    cx, cy, c = np.linalg.lstsq(a, b, rcond=None)[0]
    return np.array([cx, cy]), float(np.sqrt(c + cx**2 + cy**2))


def _angle(a, b):
    return np.degrees(np.arccos(np.clip(abs(np.dot(a, b)), 0.0, 1.0)))


@pytest.mark.slow
def test_command_line_chain_from_scans_to_a_contour(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    steps = [
        ["scan", "--emulate", "--plan", "ranging", "--shots-per-point", "2",
         "-o", "ranging.h5"],
        ["fit", "ranging.h5", "-o", "ranging.joblib"],
        ["scan", "--emulate", "--plan", "calibration", "-o", "cal.h5"],
        ["calibrate", "cal.h5", "--ranging", "ranging.joblib", "-o", "rig.json"],
        ["scan", "--emulate", "--object", "steel_bottle", "--plan", "object",
         "-o", "bottle.h5"],
        ["reconstruct", "bottle.h5", "--ranging", "ranging.joblib",
         "--calibration", "rig.json", "-o", "bottle.csv"],
    ]  # fmt: skip
    for argv in steps:
        assert main(argv) == 0, argv
    out = capsys.readouterr().out
    assert "next: pdm2 calibrate" in out and "figure: bottle.png" in out

    rig = json.loads((tmp_path / "rig.json").read_text())
    scan = load_scan(tmp_path / "bottle.h5")
    truth = scan.attrs["scene"]["truth"]
    radius = truth["objects"][0]["radius"]
    scan.file.close()
    v, n, center = (np.asarray(rig[k]) for k in ("v", "n", "center"))
    assert v.shape == n.shape == center.shape == (3,)
    assert _angle(v, truth["v"]) < 0.4 and _angle(n, truth["n"]) < 0.2  # degrees
    offset = center - truth["center"]
    offset -= (offset @ np.asarray(truth["n"])) * np.asarray(truth["n"])
    across = offset - (offset @ v) * v  # along v it holds the ranging's zero
    assert np.linalg.norm(across) < 0.05  # mm

    points = pd.read_csv(tmp_path / "bottle.csv")
    assert {"x", "y", "z", "modality"} <= set(points.columns)
    assert (tmp_path / "bottle.png").stat().st_size > 0
    for modality, paper in (("oa", 0.06), ("us", 0.15)):  # mean errors, paper §V-D
        xy = points.loc[points.modality == modality, ["x", "y"]].to_numpy()
        assert len(xy) == 120
        middle, r = _circle(xy)
        residual = np.abs(np.hypot(*(xy - middle).T) - radius)
        assert abs(r - radius) < 0.1 and residual.mean() < paper, modality
        assert np.hypot(*middle) < 0.2  # the bottle stands on the axis


@pytest.mark.slow
def test_the_whole_job_from_python(tmp_path):
    from pdm2learn.workflow import run_job

    summary = run_job(tmp_path, records=8, log=lambda line: None)
    assert {p.name for p in tmp_path.iterdir()} >= {
        "scans", "models", "rig.json", "object.csv", "ranging.png",
        "contours.png", "materials.png", "summary.md", "summary.json",
    }  # fmt: skip
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(
        json.dumps(summary)
    )
    for m, paper in summary["paper"]["ranging_max_dev_mm"].items():
        assert summary["ranging"][m]["max_dev_mm"] < paper
    for m, (mean, _) in summary["paper"]["contour_error_mm"].items():
        assert summary["reconstruction"][m]["mean_mm"] < mean
    assert summary["calibration"]["center_error_across_beam_mm"] < 0.05
    assert summary["materials"]["accuracy"] > 0.8  # chance: 0.2
    assert summary["materials"]["object_material"] == "steel"


@pytest.fixture
def object_file(tmp_path):
    return save_scan(tmp_path / "obj.h5", make_object_scan(n_angles=4, random_state=0))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fit", "{obj}", "-o", "r.joblib"],
         "needs shots of kind ranging, but the scan holds object"),
        (["calibrate", "{obj}"], "give the calibration scan, --ranging MODEL"),
        (["reconstruct", "{obj}", "--ranging", "r", "--calibration", "c", "-o",
          "x.txt"], "argument -o/--output: must end in .ply or .csv"),
        (["classify", "{obj}"], "give -o MODEL.joblib to train on the scan"),
        (["calibrate", "{obj}", "--ranging", "{obj}", "-o", "rig.json"],
         "is not a pdm2learn model file"),
    ],
)  # fmt: skip
def test_file_commands_say_what_is_wrong(object_file, tmp_path, capsys, argv, message):
    argv = [a.format(obj=object_file) for a in argv]
    try:
        status = main(argv)
    except SystemExit as exc:  # refused by argparse while parsing
        status = exc.code
    assert status in (1, 2)
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "rig.json").exists()


def test_materials_from_a_scan_to_predictions(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["scan", "--source", "virtual", "--plan", "materials", "--records",
                 "6", "-o", "materials.h5"]) == 0  # fmt: skip
    assert main(["classify", "materials.h5", "--classifier", "boss", "--cv", "3",
                 "-o", "materials.joblib", "--figure", "confusion.png"]) == 0
    out = capsys.readouterr().out
    accuracy = float(out.split("cross-validated accuracy ")[1].split()[0])
    assert accuracy > 0.6  # five targets: chance is 0.2
    assert (tmp_path / "confusion.png").stat().st_size > 0
    assert main(["classify", "materials.h5", "--model", "materials.joblib",
                 "-o", "predicted.csv"]) == 0  # fmt: skip
    predicted = pd.read_csv(tmp_path / "predicted.csv")
    assert len(predicted) == 30
    assert (predicted.predicted == predicted.label).mean() > 0.9


@pytest.mark.slow
def test_demo_writes_the_report(tmp_path, capsys):
    folder = tmp_path / "report"
    assert main(["demo", "--source", "virtual", "--records", "6",
                 "--output-dir", str(folder)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "| contour (steel_bottle), OA |" in out  # the summary table, printed
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["materials"]["object_material"] == "steel"
    assert summary["ranging"]["oa"]["max_dev_in_focus_mm"] < 0.1
    assert summary["calibration"]["v_error_deg"] < 1.0
    data = load_scan(folder / "scans" / "object.h5")
    assert data.attrs["source"] == "virtual"
    data.file.close()

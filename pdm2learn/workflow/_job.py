"""The whole job on a rig with a scene: four scans, a ranging, a calibration, a
contour and a material classifier, written to a report folder."""

import time
import warnings
from pathlib import Path

import numpy as np
from sklearn.utils import Bunch

from pdm2learn.calibration import TurntableCalibrator, save_calibration
from pdm2learn.hardware import ScanPlan
from pdm2learn.workflow._artifacts import save_model
from pdm2learn.workflow._calibrate import calibrate
from pdm2learn.workflow._choose import choose
from pdm2learn.workflow._classify import predict_materials, train_classifier
from pdm2learn.workflow._ranging import fit_ranging
from pdm2learn.workflow._reconstruct import reconstruct
from pdm2learn.workflow._scans import as_scan

__all__ = ["PAPER", "run_job"]

# The paper's figures the job's are set beside (§V-B, §V-C, §V-D).
PAPER = {
    "ranging_max_dev_mm": {"oa": 0.16, "us": 0.20},
    "contour_error_mm": {"oa": [0.06, 0.06], "us": [0.15, 0.11]},
    "material_accuracy": 0.97,
    "calibration": {
        "v": [0.0656, 0.9955, -0.0678],
        "n": [-0.0007, 0.0022, 0.9999],
        "center_mm": [235.21, 288.17, 0.0],
    },
}
_DEPTH_OF_FOCUS = (8.0, 12.5)  # mm, paper §V-B


def _subset(scan, mask):
    """The scan's shots where ``mask`` holds, as a scan Bunch."""
    index = np.flatnonzero(mask).tolist()
    shots = scan.shots.iloc[index].reset_index(drop=True)
    return Bunch(waveforms=np.asarray(scan.waveforms[index]), shots=shots, fs=scan.fs)


def _angle(a, b):
    return float(np.degrees(np.arccos(np.clip(abs(np.dot(a, b)), 0.0, 1.0))))


def run_job(folder, *, source="emulated", object="steel_bottle", records=20,
            classifier="boss", calibrator="turntable", reconstructor="default",
            seed=0, progress=None, log=print,
            **source_options) -> dict:  # fmt: skip
    """Record and process the paper's experiments on a rig with a scene.

    Four scans, each of its own scene: a ranging sweep of a flat aluminium
    target (the ranging is fitted on half of the shots at each distance and
    scored on the other half), the calibration rig (beam and turntable),
    ``object`` on the turntable (its contour) and the material carousel (a
    classifier, cross-validated, which then names the object's material).

    Parameters
    ----------
    folder : str or Path
        The report folder (created): ``scans/`` (the four scan files),
        ``models/`` (the ranging and the classifier), ``rig.json``,
        ``object.csv`` (the contour points), the figures ``ranging.png``,
        ``contours.png``, ``materials.png``, ``summary.md`` and
        ``summary.json`` (our figures beside the paper's). The files of an
        earlier run in the folder are replaced.
    source : str, default="emulated"
        A source plugin that renders scenes (its ``capabilities`` hold
        ``"scene"``), e.g. ``"emulated"`` (the rig's emulator, through the
        serial code).
    object : str, default="steel_bottle"
        The scene scanned for its contour.
    records : int, default=20
        Material records per carousel sample.
    classifier : str or estimator, default="boss"
        The material step's classifier: a plugin name of the ``classifiers``
        stage or an unfitted classifier (see :func:`train_classifier`).
    calibrator : str or estimator, default="turntable"
        The calibration step's calibrator (see :func:`calibrate`); it must
        fit the turntable (``v_``, ``n_``, ``center_``) for the contour step.
    reconstructor : str or estimator, default="default"
        The contour step's reconstructor (see :func:`reconstruct`).
    seed : int, default=0
        Seeds the scenes' noise and the classifier.
    progress : callable or None
        ``progress(label, unit)`` returns the ``progress(done, total)``
        callback of one long step (e.g. a progress bar): each scan counts
        ``"shots"``, the contour step the ``"shots"`` it ranges and the
        classifier's cross-validation its ``"folds"``.
    log : callable, default=print
        Receives one line per step.
    **source_options
        Passed to the source (e.g. ``time_scale=0.1``).

    Returns
    -------
    summary : dict
        What ``summary.json`` holds.
    """
    from pdm2learn.plugins import load
    from pdm2learn.simulation import make_scene

    source_class = load("sources", source)
    if "scene" not in source_class.capabilities:
        raise ValueError(
            f"The job needs a source that renders scenes; {source!r} has "
            f"capabilities {sorted(source_class.capabilities)}. Use 'emulated'."
        )
    # Each step's method is made (and a wrong one refused) before the scans;
    # rig.json holds a turntable.
    classifier = choose("classifiers", classifier, random_state=seed)
    calibrator = choose("calibrators", calibrator)
    reconstructor = choose("reconstructors", reconstructor)
    if not isinstance(calibrator, TurntableCalibrator):
        raise ValueError(
            f"The job calibrates the turntable for its contour and writes rig.json; "
            f"{type(calibrator).__name__} is not a TurntableCalibrator. Use "
            "calibrator='turntable' (or a subclass of TurntableCalibrator)."
        )
    folder = Path(folder)
    for sub in ("scans", "models"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    carousel = make_scene("materials")
    labels = list(carousel.truth["materials"])
    plans = {
        "ranging": ("ranging_target", ScanPlan.ranging(), 4),
        "calibration": ("calibration_rig", ScanPlan.calibration(), 1),
        "object": (object, ScanPlan.object(radius=nominal_radius(object)), 1),
        "materials": ("materials", ScanPlan.materials(labels, records), 1),
    }
    scans, seconds = {}, {}
    for k, (name, (scene, plan, repeats)) in enumerate(plans.items()):
        path = folder / "scans" / f"{name}.h5"
        path.unlink(missing_ok=True)
        started = time.monotonic()
        with source_class(scene=scene, seed=seed + k, shots_per_point=repeats,
                          **source_options) as rig:  # fmt: skip
            rig.acquire(plan, path, progress=_bar(progress, name, "shots"))
        seconds[name] = time.monotonic() - started
        scans[name] = as_scan(path)
        log(f"{name}: {len(scans[name].shots)} shots of {scene} in {path} "
            f"({seconds[name]:.0f} s)")  # fmt: skip

    summary = {"paper": PAPER, "seconds": seconds}
    ranging_scan = scans["ranging"]
    held_out = ranging_scan.shots["repeat"].to_numpy() % 2 == 1
    ranging = fit_ranging(_subset(ranging_scan, ~held_out))
    save_model(ranging, folder / "models" / "ranging.joblib", "ranging",
               scan=str(folder / "scans" / "ranging.h5"))  # fmt: skip
    test = _subset(ranging_scan, held_out)
    distance = test.shots["distance"].to_numpy()
    deviation = ranging.transform(test.waveforms)[:, :2] - distance[:, None]
    inside = test.shots["distance"].between(*_DEPTH_OF_FOCUS).to_numpy()
    summary["ranging"] = {
        m: {"max_dev_mm": float(np.nanmax(np.abs(deviation[:, j]))),
            "max_dev_in_focus_mm": float(np.nanmax(np.abs(deviation[inside, j]))),
            "missed": int(np.isnan(deviation[:, j]).sum())}
        for j, m in enumerate(("oa", "us"))
    }  # fmt: skip
    log("ranging: max |deviation| " + ", ".join(
        f"{m.upper()} {r['max_dev_mm']:.3f} mm" for m, r in summary["ranging"].items()))

    calibrated = calibrate(scans["calibration"], ranging, calibrator=calibrator)
    cal = calibrated.calibrator
    save_calibration(cal, folder / "rig.json",
                     scan=str(folder / "scans" / "calibration.h5"))  # fmt: skip
    truth = scans["calibration"].attrs["scene"]["truth"]
    across, along = center_errors(cal, truth)
    summary["calibration"] = {
        "v": cal.v_.tolist(), "n": cal.n_.tolist(),
        "center_mm": cal.center_.tolist(),
        "std": np.sqrt(np.clip(np.diag(cal.covariance_), 0, None)).tolist(),
        "v_error_deg": _angle(cal.v_, truth["v"]),
        "n_error_deg": _angle(cal.n_, truth["n"]),
        "center_error_across_beam_mm": across,
        "center_error_along_beam_mm": along,
        "centre_points": {k: int(v) for k, v in
                          calibrated.points["kind"].value_counts().items()},
    }  # fmt: skip
    c = summary["calibration"]
    log(f"calibration: v {c['v_error_deg']:.3f}°, n {c['n_error_deg']:.3f}°, "
        f"centre {c['center_error_across_beam_mm']:.3f} mm across the beam, "
        f"{c['center_error_along_beam_mm']:+.3f} mm along it (the ranging's zero) "
        "from the truth")  # fmt: skip

    contour = reconstruct(scans["object"], ranging, cal, reconstructor=reconstructor,
                          progress=_bar(progress, "contour", "shots"))  # fmt: skip
    contour.reconstructor.export(contour.points, folder / "object.csv")
    summary["reconstruction"] = {
        "object": object,
        **{m: {"mean_mm": float(r["mean"]), "std_mm": float(r["std"]),
               "n_points": int(r["n_points"])} for m, r in contour.errors.iterrows()},
    }  # fmt: skip
    log("reconstruction: " + ", ".join(
        f"{m.upper()} {r['mean']:.3f} ± {r['std']:.3f} mm"
        for m, r in contour.errors.iterrows()))

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=RuntimeWarning)
        classified = train_classifier(
            scans["materials"], classifier=classifier, cv=5, random_state=seed,
            progress=_bar(progress, "classifier", "folds"),
        )  # fmt: skip
    save_model(classified.model, folder / "models" / "materials.joblib", "classifier",
               scan=str(folder / "scans" / "materials.h5"))  # fmt: skip
    object_scan = scans["object"]
    as_material = Bunch(waveforms=object_scan.waveforms, fs=object_scan.fs,
                        shots=object_scan.shots.assign(kind="material"))  # fmt: skip
    predicted = predict_materials(as_material, classified.model)["predicted"]
    names, counts = np.unique(predicted, return_counts=True)
    summary["materials"] = {
        "accuracy": classified.accuracy, "labels": classified.labels.tolist(),
        "confusion": classified.confusion.tolist(),
        "object_material": str(names[counts.argmax()]),
        "object_material_share": float(counts.max() / counts.sum()),
        "object_material_truth": object_scan.attrs["scene"]["truth"].get("material"),
    }  # fmt: skip
    log(f"materials: cross-validated accuracy {classified.accuracy:.2f}; the "
        f"{object} reads as {summary['materials']['object_material']}")

    from pdm2learn.workflow._report import write_report

    write_report(folder, summary, test, deviation, contour, classified)
    for scan in scans.values():
        scan.file.close()
    return summary


def _bar(progress, label, unit):
    return progress(label, unit) if progress is not None else None


def center_errors(calibrator, truth):
    """The calibrated centre's error from the truth, across and along the beam.

    A constant offset ``b`` of the ranging's zero (the commanded distances
    are stage travel from where the lab took the target's face to be) moves
    ``X_R`` by ``b v`` and cancels in every reconstruction, so only the error
    across the beam (and ⊥ ``n``) measures the calibration; the share along
    the beam is reported apart.

    Returns
    -------
    across, along : float
        In mm; ``along`` is signed (positive along ``v``).
    """
    n = np.asarray(truth["n"], dtype=float)
    offset = calibrator.center_ - np.asarray(truth["center"], dtype=float)
    offset = offset - (offset @ n) * n
    along = float(offset @ calibrator.v_)
    return float(np.linalg.norm(offset - along * calibrator.v_)), along


def nominal_radius(name):
    """The scan radius of a scene's object: its true contour's mean radius (mm).

    What a lab measures with a ruler before it scans; the object plan stands
    the sensor that far from the axis plus the standoff.
    """
    from pdm2learn.simulation import make_scene

    contour = np.asarray(make_scene(name).truth["contour"], dtype=float)
    return float(np.mean(np.hypot(contour[:, 0], contour[:, 1])))

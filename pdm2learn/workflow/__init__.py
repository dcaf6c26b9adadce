"""The rig workflow: from scans to a fitted ranging, a calibration, contours, labels.

Each step takes a scan — a scan file's path, ``datasets.load_scan(path)`` or a
virtual dataset such as ``datasets.make_ranging(...)`` — and reads the shots
it needs from the shot table (docs/shots.md) by their ``kind``:

1. :func:`fit_ranging` — a ranging sweep (``ranging`` shots, ``distance``
   labels) → the ranging pipeline;
2. :func:`calibrate` — the calibration rig (``tip`` and ``edge`` frames) →
   ``v``, ``n``, ``X_R`` (:func:`~pdm2learn.calibration.save_calibration`);
3. :func:`reconstruct` — an object scan (``object`` shots) → points and
   contours;
4. :func:`train_classifier` / :func:`predict_materials` — material records
   (``material`` shots, ``label`` classes) → a classifier and its predictions.

:func:`save_model` / :func:`load_model` keep fitted models with their
provenance; :func:`run_job` records and runs all four on a rig with a scene
(``make demo``). The ``pdm2 fit``, ``calibrate``, ``reconstruct`` and ``classify``
commands are these functions on files.
"""

from pdm2learn.workflow._artifacts import load_model, save_model
from pdm2learn.workflow._calibrate import calibrate
from pdm2learn.workflow._classify import predict_materials, train_classifier
from pdm2learn.workflow._job import run_job
from pdm2learn.workflow._ranging import fit_ranging
from pdm2learn.workflow._reconstruct import reconstruct

__all__ = [
    "calibrate",
    "fit_ranging",
    "load_model",
    "predict_materials",
    "reconstruct",
    "run_job",
    "save_model",
    "train_classifier",
]

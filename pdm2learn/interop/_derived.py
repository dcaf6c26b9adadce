"""What the fitted models add to shots: distances, object points, materials."""

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from pdm2learn.interop._topics import MODALITIES

__all__ = ["Derivation"]


class Derivation:
    """The ranging, calibration and classifier a publication applies to shots.

    Each is optional; what is missing is not published. Distances come from
    the ranging pipeline, else from the shot table's ``d_oa`` / ``d_us``
    columns if it has them; points need distances and the calibration;
    materials are predicted for ``material`` shots only.

    Parameters
    ----------
    ranging : Pipeline, str, Path or None
        A fitted ranging pipeline (``workflow.fit_ranging``) or its model file
        (``pdm2 fit``).
    calibration : TurntableCalibrator, str, Path or None
        A fitted calibrator or its ``rig.json`` (``pdm2 calibrate``).
    classifier : Pipeline, str, Path or None
        A fitted material classifier (``workflow.train_classifier(...).model``)
        or its model file (``pdm2 classify``).
    """

    def __init__(self, ranging=None, calibration=None, classifier=None):
        from pdm2learn.calibration import load_calibration
        from pdm2learn.workflow import load_model

        self.ranging = _loaded(ranging, lambda p: load_model(p, "ranging"))
        self.calibration = _loaded(calibration, load_calibration)
        self.classifier = _loaded(classifier, lambda p: load_model(p, "classifier"))

    def check(self, fs) -> None:
        """Refuse models built for another sample rate than ``fs`` (Hz)."""
        from pdm2learn.workflow._scans import check_same_rate

        scan = Bunch(fs=fs)
        for model, what in ((self.ranging, "ranging pipeline"),
                            (self.classifier, "classifier")):  # fmt: skip
            if model is not None:
                check_same_rate(scan, model, what)

    def apply(self, shots, waveforms) -> Bunch:
        """Distances, points and materials of some shots.

        Parameters
        ----------
        shots : pandas.DataFrame
            Rows of the shot table (docs/shots.md).
        waveforms : ndarray of shape (n, n_samples)
            Their waveforms in volts.

        Returns
        -------
        derived : Bunch
            ``distances`` (DataFrame ``d_oa``, ``d_us`` in mm, ``NaN`` where
            a modality saw no echo, or None), ``points`` (per row position
            ``row``: ``modality``, ``x``, ``y``, ``z`` in mm in the object
            frame, or None) and ``material`` (array of the predicted label per
            row, ``""`` for shots that are not ``material`` shots, or None).
        """
        shots = shots.reset_index(drop=True)
        distances = self._distances(shots, waveforms)
        return Bunch(
            distances=distances,
            points=self._points(shots, distances),
            material=self._material(shots, waveforms),
        )

    def _distances(self, shots, waveforms):
        if self.ranging is not None:
            with warnings.catch_warnings():
                # A modality the target does not answer is expected: NaN.
                warnings.filterwarnings("ignore", "Column .* has no readings")
                out = self.ranging.transform(np.asarray(waveforms, dtype=float))
            names = list(self.ranging.get_feature_names_out())
            table = pd.DataFrame(out, columns=names)
        else:
            table = shots
        columns = [f"d_{m}" for m in MODALITIES if f"d_{m}" in table.columns]
        return table[columns].astype(float) if columns else None

    def _points(self, shots, distances):
        if self.calibration is None or distances is None:
            return None
        from pdm2learn.reconstruction import Reconstructor

        ranged = shots.drop(columns=distances.columns, errors="ignore").join(distances)
        points = Reconstructor(self.calibration).fit(ranged).transform(ranged)
        points = points.rename(columns={"shot": "row"})
        return points[["row", "modality", "x", "y", "z"]]

    def _material(self, shots, waveforms):
        if self.classifier is None:
            return None
        material = np.full(len(shots), "", dtype=object)
        rows = np.flatnonzero(shots["kind"].to_numpy() == "material")
        if rows.size:
            material[rows] = self.classifier.predict(np.asarray(waveforms)[rows])
        return material


def _loaded(model, load):
    """``model``, or the model its file holds."""
    return load(model) if isinstance(model, str | Path) else model

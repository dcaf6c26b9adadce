"""Calibration of the beam direction and the turntable pose (paper §IV)."""

from pdm2learn.calibration._base import BaseCalibrator
from pdm2learn.calibration._beam import BeamCalibrator
from pdm2learn.calibration._center_points import (
    center_points,
    raw_points,
    shot_noise,
)
from pdm2learn.calibration._io import load_calibration, save_calibration
from pdm2learn.calibration._turntable import TurntableCalibrator
from pdm2learn.exceptions import CalibrationFitWarning

__all__ = [
    "BaseCalibrator",
    "BeamCalibrator",
    "CalibrationFitWarning",
    "TurntableCalibrator",
    "center_points",
    "load_calibration",
    "raw_points",
    "save_calibration",
    "shot_noise",
]

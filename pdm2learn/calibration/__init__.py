"""Calibration of the beam direction and the turntable pose (paper §IV)."""

from pdm2learn.calibration._base import BaseCalibrator
from pdm2learn.calibration._beam import BeamCalibrator
from pdm2learn.calibration._center_points import (
    amplitude_scatter,
    center_points,
    raw_points,
)
from pdm2learn.calibration._io import load_calibration, save_calibration
from pdm2learn.calibration._turntable import TurntableCalibrator
from pdm2learn.exceptions import CalibrationFitWarning

__all__ = [
    "BaseCalibrator",
    "BeamCalibrator",
    "CalibrationFitWarning",
    "TurntableCalibrator",
    "amplitude_scatter",
    "center_points",
    "load_calibration",
    "raw_points",
    "save_calibration",
]

"""The scanning rig over serial: motion, turntable, sensor link, scanner, emulator.

See ``docs/hardware.md`` for the rig and ``docs/protocol.md`` for the sensor
controller's protocol.
"""

from pdm2learn.exceptions import (
    BoardReset,
    FirmwareError,
    MotionError,
    MotionTimeout,
    RigDisconnected,
    RigError,
    SensorError,
    SensorTimeout,
    TurntableError,
)
from pdm2learn.hardware._emulator import Faults, RigEmulator
from pdm2learn.hardware._frames import Frame, FrameParser, encode_frame
from pdm2learn.hardware._gcode import GcodeMotion, Position, parse_reply
from pdm2learn.hardware._plans import ScanPlan
from pdm2learn.hardware._scanner import Scanner, Shot
from pdm2learn.hardware._sensor_link import SensorLink, Waveform
from pdm2learn.hardware._turntable import GcodeAxis, SerialTurntable, Turntable

__all__ = [
    "BoardReset",
    "Faults",
    "FirmwareError",
    "Frame",
    "FrameParser",
    "GcodeAxis",
    "GcodeMotion",
    "MotionError",
    "MotionTimeout",
    "Position",
    "RigDisconnected",
    "RigEmulator",
    "RigError",
    "ScanPlan",
    "Scanner",
    "SensorError",
    "SensorLink",
    "SensorTimeout",
    "SerialTurntable",
    "Shot",
    "Turntable",
    "TurntableError",
    "Waveform",
    "encode_frame",
    "parse_reply",
]

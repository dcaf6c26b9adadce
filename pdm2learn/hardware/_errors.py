"""Exceptions of the rig clients."""

__all__ = [
    "BoardReset",
    "FirmwareError",
    "MotionError",
    "MotionTimeout",
    "RigDisconnected",
    "RigError",
    "SensorError",
    "SensorTimeout",
    "TurntableError",
]


class RigError(RuntimeError):
    """Base class of every scanning-rig error."""


class RigDisconnected(RigError):
    """A serial device vanished (unplugged, powered off, emulator stopped)."""


class MotionError(RigError):
    """The G-code motion controller refused or failed a command."""


class MotionTimeout(MotionError, TimeoutError):
    """The motion controller did not answer a command in time."""


class BoardReset(MotionError):
    """The motion controller rebooted mid-session: its position is lost."""


class FirmwareError(MotionError):
    """The firmware reported a fatal error (halted, stopped, thermal)."""


class TurntableError(RigError):
    """The turntable did not perform a rotation."""


class SensorError(RigError):
    """The sensor controller refused a command or the link failed."""


class SensorTimeout(SensorError, TimeoutError):
    """The sensor controller did not answer or deliver a waveform in time."""

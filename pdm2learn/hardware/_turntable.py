"""The turntable, through whichever wiring the rig has (``docs/hardware.md``)."""

import math
import time
from typing import Self

from pdm2learn.exceptions import TurntableError
from pdm2learn.hardware._gcode import GcodeMotion, check_feedrate
from pdm2learn.hardware._serial import LineReader, open_port, write_all

__all__ = ["GcodeAxis", "SerialTurntable", "Turntable"]

_REFUSALS = ("cold extrusion prevented", "too long extrusion prevented")
MAX_REPLY_LINE = 1024  # bytes; a longer run without a line end is noise


class GcodeAxis:
    """Turntable on an axis of a G-code controller.

    ``axis="E"`` is the printer's extruder driver E0 (the likely wiring of a
    refit): the backend sends ``M302 P1`` (cold-extrusion protection would
    silently swallow the moves), absolute E (``M82``) and splits long moves so
    no single move exceeds ``max_units_per_move`` (Marlin refuses E moves
    longer than ``EXTRUDE_MAXLENGTH``: 600 stock, 700 on 2.1). Any other letter
    (``"A"``) is a Marlin 2.1 rotary axis. The controller may be the printer's
    :class:`GcodeMotion` or a second one on its own port.

    Parameters
    ----------
    motion : GcodeMotion
    axis : str, default="E"
    degrees_per_unit : float, default=1.0
        Table degrees per axis unit (``M92`` steps/unit and gearing decide it).
    max_units_per_move : float, default=500.0
    feedrate : float, default=30.0
        Rotation speed in degrees/s.
    """

    def __init__(
        self, motion, axis="E", degrees_per_unit=1.0, max_units_per_move=500.0,
        feedrate=30.0,
    ):  # fmt: skip
        if not degrees_per_unit or not math.isfinite(degrees_per_unit):
            raise ValueError(
                f"degrees_per_unit must be finite and non-zero, got "
                f"{degrees_per_unit!r}."
            )
        if not max_units_per_move > 0:
            raise ValueError(
                f"max_units_per_move must be > 0, got {max_units_per_move!r}."
            )
        check_feedrate(feedrate, "degrees/s")
        self.motion = motion
        self.axis = axis.upper()
        self.degrees_per_unit = degrees_per_unit
        self.max_units_per_move = max_units_per_move
        self.feedrate = feedrate
        self._units = 0.0

    def setup(self, angle) -> None:
        """Declare the current angle in rad (after every connect or reset)."""
        if not self.motion.is_open:
            self.motion.connect()
        if self.axis == "E":
            self.motion.send("M302 P1")
            self.motion.send("M82")
        self._units = math.degrees(angle) / self.degrees_per_unit
        self.motion.send(f"G92 {self.axis}{self._units:.4f}")

    def rotate_to(self, angle) -> None:
        """Turn to ``angle`` rad; returns when the controller has queued it."""
        target = math.degrees(angle) / self.degrees_per_unit
        rate = abs(self.feedrate / self.degrees_per_unit) * 60
        while abs(target - self._units) > 1e-9:
            step = max(-self.max_units_per_move,
                       min(self.max_units_per_move, target - self._units))  # fmt: skip
            units = self._units + step
            output = self.motion.send(f"G1 {self.axis}{units:.4f} F{rate:.0f}")
            if refused := [t for t in output if any(r in t for r in _REFUSALS)]:
                raise TurntableError(
                    f"the firmware did not turn the table: {refused[0]!r}. For the "
                    "extruder wiring send M302 P1 (done by setup()) and keep "
                    "max_units_per_move below EXTRUDE_MAXLENGTH."
                )
            self._units = units

    def angle_from(self, position) -> float | None:
        """Angle in rad from a :class:`Position` read back (E axis only)."""
        if self.axis != "E":
            return None
        return math.radians(position.e * self.degrees_per_unit)


class SerialTurntable:
    """Turntable with its own controller on a separate serial port.

    It speaks a line protocol given by templates, so a new controller is
    configuration: ``move`` is formatted with ``degrees`` (absolute target),
    ``delta`` (relative, degrees) and ``radians``; the controller must answer
    each line with a line starting with ``ok``, or one starting with ``error``.

    Parameters
    ----------
    port : str
    baudrate : int, default=115200
    move : str, default="ROT {degrees:.3f}"
    zero : str or None, default=None
        Sent by ``setup`` to declare the current angle (same fields).
    ok : str, default="ok"
    timeout : float, default=60.0
        Seconds for one rotation to finish; the wait ends then whatever the
        port sends.
    """

    def __init__(
        self, port, baudrate=115200, move="ROT {degrees:.3f}", zero=None, ok="ok",
        timeout=60.0,
    ):  # fmt: skip
        self.port = port
        self.baudrate = baudrate
        self.move = move
        self.zero = zero
        self.ok = ok
        self.timeout = timeout
        self._ser = None
        self._reader = LineReader(MAX_REPLY_LINE)
        self._angle = 0.0

    def _command(self, template, angle):
        if self._ser is None:
            self._ser = open_port(self.port, self.baudrate)
        degrees = math.degrees(angle)
        line = template.format(
            degrees=degrees, delta=degrees - math.degrees(self._angle), radians=angle
        )
        # Lines left from an earlier command must not answer this one.
        self._reader.clear()
        heard = self._reader.mark()
        write_all(self._ser, (line + "\n").encode())
        deadline = time.monotonic() + self.timeout
        while (text := self._reader.readline(self._ser, deadline)) is not None:
            if text.startswith(self.ok):
                return
            if text.lower().startswith("error"):
                raise TurntableError(f"the turntable refused {line!r}: {text!r}.")
        what = self._reader.heard_since(heard, repr(self.ok))
        raise TurntableError(
            f"the turntable on {self.port!r} did not answer {line!r} within "
            f"{self.timeout:g} s ({what}); check its port and the move template."
        )

    def setup(self, angle) -> None:
        """Declare the current angle in rad."""
        if self.zero is not None:
            self._command(self.zero, angle)
        self._angle = angle

    def rotate_to(self, angle) -> None:
        """Turn to ``angle`` rad and wait for the controller's ``ok``."""
        self._command(self.move, angle)
        self._angle = angle

    def angle_from(self, position) -> None:
        """No read-back: ``None`` (the commanded angle is recorded)."""
        return None

    def close(self) -> None:
        """Close the port (idempotent)."""
        if self._ser is not None:
            self._ser.close()
            self._ser = None


class Turntable:
    """The motorised turntable; angles in rad.

    How the lab's HT03RA100 is wired is configuration: ``backend`` is a
    :class:`GcodeAxis` (printer E0, or a Marlin rotary axis) or a
    :class:`SerialTurntable` (own controller), or build one with
    :meth:`from_config`.

    Attributes
    ----------
    angle : float
        Last commanded angle in rad.
    """

    def __init__(self, backend):
        self.backend = backend
        self.angle = 0.0

    def __repr__(self):
        return f"{type(self).__name__}({type(self.backend).__name__})"

    @classmethod
    def from_config(cls, config, motion=None) -> Self:
        """Build from a mapping, e.g. ``{"wiring": "extruder", "degrees_per_unit": 1}``.

        ``wiring`` is ``"extruder"`` (printer E0; needs ``motion``), ``"axis"``
        (a G-code axis given by ``axis``; on ``motion`` or on a separate board at
        ``port``), or ``"serial"`` (own controller at ``port``, see
        :class:`SerialTurntable`). Other keys go to the backend.
        """
        config = dict(config)
        wiring = config.pop("wiring", "extruder")
        if wiring in ("extruder", "axis"):
            if wiring == "extruder":
                config["axis"] = "E"
            port = config.pop("port", None)
            if port is not None:
                motion = GcodeMotion(port, baudrate=config.pop("baudrate", 250000))
            if motion is None:
                raise ValueError(
                    f"the {wiring!r} wiring needs the printer's GcodeMotion "
                    "(motion=...) or a 'port' of its own controller."
                )
            return cls(GcodeAxis(motion, **config))
        if wiring == "serial":
            if "port" not in config:
                raise ValueError("the 'serial' wiring needs a 'port'.")
            return cls(SerialTurntable(**config))
        raise ValueError(
            f"wiring must be 'extruder', 'axis' or 'serial', got {wiring!r}."
        )

    def setup(self, angle=0.0) -> None:
        """Declare that the table stands at ``angle`` rad (no motion)."""
        self.backend.setup(angle)
        self.angle = angle

    def rotate_to(self, angle) -> None:
        """Turn to the absolute ``angle`` in rad."""
        self.backend.rotate_to(angle)
        self.angle = angle

    def rotate(self, delta) -> None:
        """Turn by ``delta`` rad."""
        self.rotate_to(self.angle + delta)

    def angle_from(self, position) -> float:
        """Angle in rad read back from the controller, or the commanded angle."""
        angle = self.backend.angle_from(position)
        return self.angle if angle is None else angle

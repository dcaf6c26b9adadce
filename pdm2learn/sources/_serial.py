"""The real rig: the Marlin motion board and the sensor controller over serial."""

from typing import TYPE_CHECKING

from pdm2learn.sources._base import Source

if TYPE_CHECKING:
    from pdm2learn.hardware import Scanner

__all__ = ["SerialRig"]


class SerialRig(Source):
    """The scanning rig over two serial ports.

    Parameters
    ----------
    motion_port, sensor_port : str
        Serial devices of the printer board and of the sensor controller.
    baudrate : int, default=250000
        Printer board speed.
    turntable : dict or None, default=None
        Turntable wiring (``Turntable.from_config``; ``None``: on the
        printer's extruder output, 1° per unit).
    motion_options, sensor_options : dict or None, default=None
        More arguments of :class:`~pdm2learn.hardware.GcodeMotion` and
        :class:`~pdm2learn.hardware.SensorLink` (timeouts, retries).
    **settings
        Acquisition settings of :class:`~pdm2learn.hardware.Scanner`
        (``fs``, ``n_samples``, ``n_average``, ``shots_per_point``,
        ``feedrate``, ``settle``, ``home``, ``temperature`` …).
    """

    capabilities = frozenset({"hardware", "resume"})

    def __init__(self, motion_port, sensor_port, *, baudrate=250000,
                 turntable=None, motion_options=None, sensor_options=None,
                 **settings):  # fmt: skip
        self.motion_port = motion_port
        self.sensor_port = sensor_port
        self.baudrate = baudrate
        self.turntable = turntable
        self.motion_options = motion_options
        self.sensor_options = sensor_options
        self.settings = settings
        self._scanner = None

    def __repr__(self):
        return f"{type(self).__name__}({self.motion_port!r}, {self.sensor_port!r})"

    def scanner(self) -> "Scanner":
        if self._scanner is None:
            from pdm2learn.hardware import GcodeMotion, Scanner, SensorLink, Turntable

            motion = GcodeMotion(
                self.motion_port, baudrate=self.baudrate, **(self.motion_options or {})
            )
            sensor = SensorLink(self.sensor_port, **(self.sensor_options or {}))
            wiring = self.turntable or {"wiring": "extruder"}
            table = Turntable.from_config(wiring, motion=motion)
            self._scanner = Scanner(motion, sensor, table, provenance=self.metadata(),
                                    **self.settings)  # fmt: skip
        return self._scanner

    def metadata(self) -> dict:
        return {"source": "serial"}

    def close(self) -> None:
        if self._scanner is not None:
            self._scanner.motion.close()
            self._scanner.sensor.close()
            self._scanner = None

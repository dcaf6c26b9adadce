"""Opening serial ports and reading them with deadlines."""

import termios
import time

import serial

from pdm2learn.hardware._errors import RigDisconnected

__all__ = ["SerialClient", "open_port", "read_available", "write_all"]

POLL = 0.02  # s: read timeout of the port, bounds every blocking read
# How a vanished device shows up in pyserial: USB unplugged mid-read gives
# SerialException/OSError/termios.error; a port closed under a reader gives
# TypeError/AttributeError from pyserial's internals.
_PORT_ERRORS = (
    serial.SerialException,
    OSError,
    termios.error,
    TypeError,
    AttributeError,
)


def open_port(port, baudrate):
    """Open ``port`` (a device path or pyserial URL) with a short read timeout."""
    try:
        return serial.serial_for_url(
            port, baudrate=baudrate, timeout=POLL, write_timeout=2.0
        )
    except (serial.SerialException, OSError, ValueError) as exc:
        raise RigDisconnected(
            f"cannot open serial port {port!r}: {exc}. Check the device path "
            "(ls /dev/ttyACM* /dev/ttyUSB*), that no other program holds it, and "
            "your permissions (group dialout)."
        ) from exc


def read_available(ser, deadline):
    """Bytes waiting on ``ser``, waiting at most until ``deadline`` (monotonic s).

    Returns ``b""`` when nothing arrived. A vanished device raises
    :class:`RigDisconnected`.
    """
    try:
        while True:
            data = ser.read(max(1, ser.in_waiting))
            if data or time.monotonic() >= deadline:
                return data
    except _PORT_ERRORS as exc:
        raise RigDisconnected(
            f"serial port {ser.name!r} failed: {exc}. Check the cable and power, "
            "then reconnect (a scan resumes with acquire(..., resume=True))."
        ) from exc


def write_all(ser, data):
    """Write ``data`` to ``ser``; a vanished device raises :class:`RigDisconnected`."""
    try:
        ser.write(data)
        ser.flush()
    except _PORT_ERRORS as exc:
        raise RigDisconnected(
            f"serial port {ser.name!r} failed while writing: {exc}. Check the cable "
            "and power, then reconnect."
        ) from exc


class SerialClient:
    """What every host-side device client shares: one serial port it owns.

    Subclasses set ``self.port`` and open ``self._ser`` with :func:`open_port`
    in ``open()``; ``with client:`` opens it and always closes it.
    """

    _ser = None

    def __repr__(self):
        return f"{type(self).__name__}({self.port!r})"

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def is_open(self):
        """Whether the port is open."""
        return self._ser is not None

    def close(self):
        """Close the port (idempotent)."""
        if self._ser is not None:
            try:
                self._ser.close()
            finally:
                self._ser = None

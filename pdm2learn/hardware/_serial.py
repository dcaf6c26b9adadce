"""Opening serial ports and reading them with deadlines."""

import termios
import time
from collections import deque

import serial

from pdm2learn.exceptions import RigDisconnected

__all__ = [
    "LineReader",
    "SerialClient",
    "open_port",
    "read_available",
    "write_all",
]

POLL = 0.02  # s: read timeout of the port, bounds every blocking read
# Bytes taken per read: a port that streams faster than the host reads must
# not make one read (and the lines split from it) arbitrarily large.
MAX_READ = 65536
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
            data = ser.read(min(max(1, ser.in_waiting), MAX_READ))
            if data or time.monotonic() >= deadline:
                return data
    except _PORT_ERRORS as exc:
        raise RigDisconnected(
            f"serial port {ser.name!r} failed: {exc}. Check the cable and power, "
            "then reconnect and resume the scan."
        ) from exc


class LineReader:
    """Text lines from a serial port, with deadlines and bounded memory.

    A line is delivered only if it ends within ``max_line`` bytes; a longer
    run without a line end (a port streaming bytes) is dropped and counted,
    so a port can make the reader neither hang nor grow. Every read stops at
    its deadline, however much the port is sending.

    Parameters
    ----------
    max_line : int
        Longest line kept, in bytes.

    Attributes
    ----------
    n_lines, n_bytes, n_dropped : int
        Lines delivered, bytes received and bytes dropped in over-long runs
        since the last :meth:`clear`.
    last_line : str or None
        The latest line delivered.
    """

    def __init__(self, max_line):
        self.max_line = max_line
        self._rx = bytearray()
        self._lines = deque()
        self.clear()

    def clear(self):
        """Forget buffered bytes, queued lines and the counts (a new session)."""
        self._rx.clear()
        self._in_overlong = False  # the rest of a dropped run is dropped too
        self._lines.clear()
        self.n_lines = self.n_bytes = self.n_dropped = 0
        self.last_line = None

    def readline(self, ser, deadline):
        """Next non-empty line, or ``None`` once ``deadline`` (monotonic s) is past.

        The deadline is checked before every read, so a port that never stops
        talking cannot keep the call past it; queued lines stay queued.
        """
        while time.monotonic() < deadline:
            if self._lines:
                self.last_line = self._lines.popleft()
                self.n_lines += 1
                return self.last_line
            data = read_available(ser, deadline)
            self.n_bytes += len(data)
            self._split(data.replace(b"\0", b""))
        return None

    def unread(self, line):
        """Put ``line`` back to be read first."""
        self._lines.appendleft(line)
        self.n_lines -= 1

    def _split(self, data):
        *lines, rest = (self._rx + data).split(b"\n")
        for raw in lines:
            if self._in_overlong or len(raw) > self.max_line:
                # Over-long, or the tail of a dropped run: noise, not a line.
                self._in_overlong = False
                self.n_dropped += len(raw)
                continue
            text = raw.decode("utf-8", errors="replace").strip()
            if text:
                self._lines.append(text)
        if len(rest) > self.max_line:  # no line end in sight: drop, keep none
            self.n_dropped += len(rest)
            self._in_overlong = True
            rest = b""
        self._rx = bytearray(rest)

    def mark(self):
        """Counts now, for :meth:`heard_since`."""
        return (time.monotonic(), self.n_lines, self.n_bytes, self.n_dropped)

    def heard_since(self, mark, expected):
        """What arrived since ``mark``, for an error message.

        ``expected`` names the line that was waited for, e.g. ``"'ok'"``.
        """
        start, lines, nbytes, dropped = mark
        elapsed = time.monotonic() - start
        lines, nbytes = self.n_lines - lines, self.n_bytes - nbytes
        dropped = self.n_dropped - dropped
        if not (nbytes or lines):
            return f"the port was silent for {elapsed:.1f} s"
        text = (
            f"the port kept talking: {lines} lines ({nbytes} bytes) in "
            f"{elapsed:.1f} s, none was {expected}"
        )
        if dropped:
            text += (
                f"; {dropped} bytes dropped, in runs of over {self.max_line} "
                "bytes without a line end"
            )
        if lines:
            text += f"; the last was {self.last_line[:60]!r}"
        return text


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

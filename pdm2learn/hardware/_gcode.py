"""G-code motion client for the Marlin-driven stage (``docs/hardware.md``)."""

import logging
import math
import re
import time
from collections import OrderedDict, deque
from dataclasses import dataclass
from typing import Self

from pdm2learn.exceptions import (
    BoardReset,
    FirmwareError,
    MotionError,
    MotionTimeout,
)
from pdm2learn.hardware._serial import (
    LineReader,
    SerialClient,
    open_port,
    write_all,
)

__all__ = [
    "CHIRON_LIMITS",
    "GcodeMotion",
    "Position",
    "Reply",
    "check_feedrate",
    "check_target",
    "checksum",
    "format_line",
    "parse_reply",
]

logger = logging.getLogger("pdm2learn.hardware.motion")

MAX_LINE = 95  # Marlin MAX_CMD_SIZE 96 incl. NUL
# Marlin's longest replies (the M115 report) are a few hundred characters; a
# longer run without a line end is noise, dropped by the reader.
MAX_REPLY_LINE = 1024
# Lines kept of a banner or of one command's output: Marlin prints at most a
# few hundred (M503, M43); a port that never stops must not fill the memory.
MAX_KEPT = 4096
# Soft endstops of the Chiron (stock and Marlin 2.1 configurations), mm.
CHIRON_LIMITS = {"x": (-10.0, 410.0), "y": (0.0, 410.0), "z": (0.0, 455.0)}
_LONG = ("G28", "G29", "G4", "M400", "M109", "M190")
_FATAL = ("kill()", "halted", "Printer stopped", "MINTEMP", "MAXTEMP", "Thermal")
# Numbers must end the line: a garbled digit must not read as another line.
_RESEND = re.compile(
    r"^(?:resend|rs)\b\s*:?\s*(?:N\s*:?\s*)?(-?\d+)\s*$", re.IGNORECASE
)
_LAST_LINE = re.compile(r"Last Line:\s*(-?\d+)\s*$")
_AXIS = re.compile(r"\b([XYZE])0?:\s*(-?\d+(?:\.\d*)?)")
# The whole part before "Count": a garbled byte must not give a wrong position.
_POSITION = re.compile(r"\s*(?:[XYZE]0?:\s*-?\d+(?:\.\d*)?\s*)+")


@dataclass(frozen=True)
class Reply:
    """One classified line from the firmware.

    ``kind`` is one of ``"ok"``, ``"resend"`` (``line`` = requested number),
    ``"error"`` (``last_line`` if given, ``fatal`` for halts/thermal errors),
    ``"start"``, ``"busy"``, ``"echo"``, ``"position"`` (``position`` =
    mapping of axis letter to mm) and ``"other"``.
    """

    kind: str
    text: str
    line: int | None = None
    last_line: int | None = None
    fatal: bool = False
    position: dict | None = None


def parse_reply(text) -> Reply:
    """Classify one line received from Marlin. Never raises for a ``str``."""
    s = text.strip()
    if s.startswith("ok"):
        return Reply("ok", s)
    if (m := _RESEND.match(s)) is not None:
        return Reply("resend", s, line=int(m.group(1)))
    if s.startswith("Error:") or s.startswith("!!"):
        m = _LAST_LINE.search(s)
        return Reply(
            "error",
            s,
            last_line=int(m.group(1)) if m else None,
            fatal=any(word in s for word in _FATAL),
        )
    if s == "start":
        return Reply("start", s)
    if "busy:" in s:
        return Reply("busy", s)
    if s.startswith("echo:"):
        return Reply("echo", s)
    head = s.split("Count", 1)[0]
    axes = {k.lower(): float(v) for k, v in _AXIS.findall(head)}
    if {"x", "y", "z"} <= axes.keys() and _POSITION.fullmatch(head):
        return Reply("position", s, position=axes)
    return Reply("other", s)


def check_feedrate(feedrate, unit="mm/s"):
    """``feedrate`` as a float if it is a finite speed > 0, else :class:`ValueError`.

    Marlin reads ``Finf`` or ``Fnan`` as garbage, so they are refused before
    anything is sent.
    """
    try:
        value = float(feedrate)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(
            f"feedrate must be a finite speed > 0 {unit}, got {feedrate!r}; give "
            f"the speed in {unit}, e.g. 50."
        )
    return value


def check_target(axis, value, limits=CHIRON_LIMITS):
    """Refuse a stage target outside the soft limits with :class:`ValueError`."""
    low, high = limits[axis]
    if not low <= value <= high:
        raise ValueError(
            f"{axis}={value!r} mm is outside the stage's soft limits "
            f"[{low:g}, {high:g}] mm; Marlin would clamp it silently. Move "
            "the plan inside the limits."
        )


def checksum(data):
    """Marlin's line checksum: XOR of all bytes before the ``*``."""
    cs = 0
    for byte in data.encode("ascii"):
        cs ^= byte
    return cs


def format_line(number, command):
    """``N<number> <command>*<checksum>`` without the newline.

    Comments (``;``) are stripped first; lines longer than Marlin's 95
    characters raise :class:`ValueError`.
    """
    command = command.split(";", 1)[0].strip()
    if not command or "*" in command or "\n" in command:
        raise ValueError(
            f"cannot send {command!r}: give one G-code command without '*' or newlines."
        )
    body = f"N{number} {command}"
    line = f"{body}*{checksum(body)}"
    if len(line) > MAX_LINE:
        raise ValueError(
            f"the line {line!r} is {len(line)} characters; Marlin reads at most "
            f"{MAX_LINE}. Shorten the command (fewer decimals or axes)."
        )
    return line


@dataclass(frozen=True)
class Position:
    """Stage position read back from the firmware: mm (and E in its units)."""

    x: float
    y: float
    z: float
    e: float


class GcodeMotion(SerialClient):
    """Client of a Marlin motion controller over USB serial.

    Follows the practice of mature printer hosts: every line numbered and
    checksummed, one line in flight (the firmware's ``ok`` releases the next),
    ``Resend:``/``rs`` answered from a history of sent lines whether or not an
    ``ok`` follows it (requests for lines never sent are ignored), per-command
    timeouts that end in :class:`MotionTimeout`, and a ``start`` line in the
    middle of a session (or, if it was lost, a request for line 1) reported
    as :class:`BoardReset`. Works with the stock
    Anycubic Chiron firmware (Marlin 1.1, no ``M115`` report, no ``busy:``) and
    with Marlin 2.1.

    Parameters
    ----------
    port : str
        Device path or pyserial URL of the printer board.
    baudrate : int, default=250000
    timeout : float, default=5.0
        Seconds to wait for the ``ok`` of an ordinary command.
    home_timeout : float, default=180.0
        Seconds for ``G28`` (the stock Chiron homes Z at 6 mm/s).
    wait_timeout : float, default=120.0
        Seconds for ``M400`` (the longest move of a scan).
    boot_timeout : float, default=5.0
        Seconds to wait for ``start`` after opening (the board resets on open).
    boot_quiet : float, default=0.3
        Seconds of silence that end the banner after ``start``.
    handshake_timeout : float, default=2.0
        Seconds to wait for the ``ok`` of each of the 3 handshakes.
    probe_after : float, default=3.0
        Seconds of silence after which an ordinary command's line is sent again
        (its ``ok`` may have been lost; Marlin rejects the duplicate by line
        number, which says that the line was received).
    max_probes : int, default=2
        Repetitions of a silent command before :class:`MotionTimeout`.
    resend_ok_wait : float, default=0.5
        Seconds to wait for the ``ok`` that some firmware sends after
        ``Resend:`` before going ahead without it.
    max_resends : int, default=10
        Requests for the same line after which :class:`MotionError` is raised.
    limits : dict, default=CHIRON_LIMITS
        Soft limits ``{"x": (min, max), ...}`` in mm; targets outside raise
        :class:`ValueError` (Marlin would clamp them silently).

    Attributes
    ----------
    banner : list of str
        Lines the firmware printed after its last reset.
    firmware : dict
        ``M115`` fields (``FIRMWARE_NAME`` …); empty for the stock Chiron.
    sent : list of (int, str)
        Every numbered command acknowledged, in order: the audit trail.
    resends : int
        Lines sent again on request.
    """

    def __init__(
        self,
        port,
        baudrate=250000,
        *,
        timeout=5.0,
        home_timeout=180.0,
        wait_timeout=120.0,
        boot_timeout=5.0,
        boot_quiet=0.3,
        handshake_timeout=2.0,
        probe_after=3.0,
        max_probes=2,
        resend_ok_wait=0.5,
        max_resends=10,
        limits=CHIRON_LIMITS,
    ):
        self.port = port
        self.baudrate = baudrate
        self.timeout = timeout
        self.home_timeout = home_timeout
        self.wait_timeout = wait_timeout
        self.boot_timeout = boot_timeout
        self.boot_quiet = boot_quiet
        self.handshake_timeout = handshake_timeout
        self.probe_after = probe_after
        self.max_probes = max_probes
        self.resend_ok_wait = resend_ok_wait
        self.max_resends = max_resends
        self.limits = limits
        self._ser = None
        self._reader = LineReader(MAX_REPLY_LINE)
        self._history = OrderedDict()
        self._next = 1
        self._stale = None
        self.banner = []
        self.firmware = {}
        self.sent = []
        self.resends = 0

    def __enter__(self):  # the handshake is part of opening a printer board
        self.connect()
        return self

    # -- connection --------------------------------------------------------------

    def connect(self) -> Self:
        """Open the port (resetting the board), handshake and configure.

        Waits for ``start`` and the banner (or ``boot_timeout``), sends
        ``N0 M110 N0`` until acknowledged (3 tries of ``handshake_timeout``),
        reads ``M115`` and keeps the motors powered (``M84 S0``) in absolute
        mode (``G90``). Whatever the port sends, the handshake is over within
        ``boot_timeout + 3 * handshake_timeout`` s, and each of the three
        commands after it within its timeout.
        """
        self.close()
        self._ser = open_port(self.port, self.baudrate)
        self._reader.clear()
        # One deadline for banner and handshake: a board that keeps printing
        # 'start' must not restart the wait.
        until = time.monotonic() + self.boot_timeout + 3 * self.handshake_timeout
        self._read_banner(until)
        self._hello(until)
        self.firmware = {}
        for text in self.send("M115"):
            if text.startswith("Cap:"):
                name, _, value = text[4:].partition(":")
                self.firmware["Cap:" + name] = value
            elif "FIRMWARE_NAME:" in text:
                self.firmware.update(
                    re.findall(r"([A-Z_]+):(.*?)(?=\s+[A-Z_]+:|$)", text)
                )
        self.send("M84 S0")
        self.send("G90")
        return self

    def _read_banner(self, until):
        banner = deque(maxlen=MAX_KEPT)
        deadline = min(until, time.monotonic() + self.boot_timeout)
        started = False
        while True:
            now = time.monotonic()
            end = min(deadline, now + self.boot_quiet) if started else deadline
            line = self._readline(end)
            if line is None:
                break
            if line == "start":
                started = True
                banner.clear()
            banner.append(line)
        self.banner = list(banner)

    def _hello(self, until):
        hello = format_line(0, "M110 N0")
        heard = self._reader.mark()
        for _ in range(3):
            if time.monotonic() >= until:
                break
            self._write(hello)
            deadline = min(until, time.monotonic() + self.handshake_timeout)
            while (line := self._readline(deadline)) is not None:
                reply = parse_reply(line)
                if reply.kind == "ok":
                    self._history.clear()
                    self._next = 1
                    self._stale = None
                    return
                if reply.kind == "start":
                    self._read_banner(until)
                    break
        what = self._reader.heard_since(heard, "'ok'")
        raise MotionTimeout(
            f"no answer to the handshake {hello!r} on {self.port!r} at "
            f"{self.baudrate} baud ({what}); "
            "check the port, the baud rate (250000 for the Chiron) and that the "
            "board is powered."
        )

    # -- line I/O ----------------------------------------------------------------

    def _require_open(self):
        if self._ser is None:
            raise MotionError("the motion controller is not connected: call connect().")

    def _write(self, line):
        logger.debug("> %s", line)
        write_all(self._ser, (line + "\n").encode("ascii"))

    def _readline(self, deadline):
        """Next received line, or None once ``deadline`` has passed."""
        line = self._reader.readline(self._ser, deadline)
        if line is not None:
            logger.debug("< %s", line)
        return line

    def _optional_ok(self):
        """Consume an ``ok`` that follows a ``Resend:``, if one comes soon."""
        line = self._readline(time.monotonic() + self.resend_ok_wait)
        if line is not None and parse_reply(line).kind != "ok":
            self._reader.unread(line)

    # -- commands ----------------------------------------------------------------

    def send(self, command, timeout=None) -> list:
        """Send one G-code command and wait for its ``ok``.

        Parameters
        ----------
        command : str
            One command, e.g. ``"G1 X10 F3000"``.
        timeout : float or None
            Seconds to wait; default by command (``home_timeout`` for G28,
            ``wait_timeout`` for M400, else ``timeout``).

        Returns
        -------
        output : list of str
            Lines the firmware printed for the command before its ``ok``.
        """
        self._require_open()
        word = command.split(None, 1)[0].upper() if command.strip() else ""
        long_running = word in _LONG
        if timeout is None:
            timeout = {"G28": self.home_timeout, "M400": self.wait_timeout}.get(
                word, self.timeout
            )
        number = self._next
        line = format_line(number, command)
        self._history[number] = line
        while len(self._history) > 64:
            self._history.popitem(last=False)
        self._next += 1
        self._write(line)
        output = self._await_ok(number, command, timeout, long_running)
        self.sent.append((number, command))
        return output

    def _await_ok(self, number, command, timeout, long_running):
        if self._stale is not None and self._stale[0] < number - 1:
            self._stale = None  # their answers came before the last ok
        start = time.monotonic()
        deadline = start + timeout
        hard_deadline = start + 4 * timeout  # busy: keepalives extend up to this
        cursor = number  # line in flight (earlier lines when asked to resend)
        output = []
        dropped = 0  # output lines beyond MAX_KEPT
        heard = self._reader.mark()
        probes = 0  # consecutive silences answered by sending the line again
        requests = {}
        rejected = None  # Last Line of a line error whose Resend: is still due
        last_heard = start
        while True:
            # Silence is probed by sending the line again; long commands back
            # off (their ok legitimately takes a while) and never run out.
            wait_until = min(deadline, last_heard + self.probe_after * 2 ** (
                probes if long_running else 0))  # fmt: skip
            text = self._readline(wait_until)
            now = time.monotonic()
            if text is not None:
                last_heard = now
                reply, ok_follows = parse_reply(text), True
                if reply.kind == "ok" and rejected is not None:
                    # The Resend: between a line error and this ok was lost:
                    # the ok does not acknowledge the rejected line.
                    reply, ok_follows = Reply("resend", text, line=rejected + 1), False
            elif rejected is not None:
                # A line error, then silence: its Resend: (and ok) were lost.
                last_heard = now
                reply, ok_follows = Reply("resend", "", line=rejected + 1), False
            else:
                if now >= deadline or (probes >= self.max_probes and not long_running):
                    what = self._reader.heard_since(heard, "'ok'")
                    raise MotionTimeout(
                        f"no 'ok' for {command!r} (line {number}) within "
                        f"{now - start:.1f} s on {self.port!r} ({what}); the "
                        "controller is stalled or the link is down. Check the "
                        "printer, reconnect and home again."
                    )
                probes += 1
                line, count = self._stale if self._stale else (cursor, 0)
                self._stale = (cursor, count + 1 if line == cursor else 1)
                self._write(self._history[cursor])
                last_heard = now
                continue
            if reply.kind == "ok":
                probes = 0
                if cursor == number:
                    return self._complete(command, output, dropped)
                cursor += 1
                self._write(self._history[cursor])
            elif reply.kind == "resend":
                probes, rejected = 0, None
                asked = reply.line
                if asked <= 1 < number - 1:
                    raise self._reset(
                        command, f"it asked for line {asked} while at line {number}"
                    )
                if self._stale is not None and asked == self._stale[0] + 1:
                    # The answer to a duplicate sent while waiting: the firmware
                    # has line asked - 1.
                    line, count = self._stale
                    self._stale = (line, count - 1) if count > 1 else None
                    if asked <= cursor:
                        if ok_follows:
                            self._optional_ok()
                        continue
                if asked > number + 1 or (
                    asked <= number and asked not in self._history
                ):
                    logger.info("ignoring request for line %s: not sent", asked)
                    continue
                if asked <= cursor:
                    requests[asked] = requests.get(asked, 0) + 1
                    if requests[asked] > self.max_resends:
                        raise MotionError(
                            f"the firmware asked {requests[asked]} times for line "
                            f"{asked} ({self._history[asked]!r}); the link is too "
                            "noisy. Check the USB cable and grounding."
                        )
                    self.resends += 1
                if ok_follows:
                    self._optional_ok()
                if asked == number + 1:  # the firmware has every line
                    return self._complete(command, output, dropped)
                # The firmware has every line before asked: continue from there.
                cursor = asked
                self._write(self._history[cursor])
            elif reply.kind == "start":
                raise self._reset(command, "it printed 'start'")
            elif reply.kind == "error":
                if reply.fatal:
                    raise FirmwareError(
                        f"the firmware stopped: {reply.text!r}. Fix the cause "
                        "(thermistor, endstops), then reset the board or send M999."
                    )
                if (
                    reply.last_line is not None
                    or "Line Number" in text
                    or "checksum" in text.lower()
                ):
                    # A line error (even garbled, "Last Line:" marks it): a
                    # Resend: follows, except after "No Line Number with
                    # checksum" (stock firmware), which a probe answers.
                    if "No Line Number" not in text and reply.last_line is not None:
                        rejected = reply.last_line
                    continue
                raise MotionError(
                    f"the firmware reported {reply.text!r} for {command!r}."
                )
            elif reply.kind == "busy":
                deadline = min(hard_deadline, max(deadline, now + self.timeout))
            elif len(output) < MAX_KEPT:
                output.append(text)
            else:
                dropped += 1

    @staticmethod
    def _complete(command, output, dropped):
        """The output of an acknowledged command, unless some had to be dropped."""
        if dropped:
            raise MotionError(
                f"the firmware printed {len(output) + dropped} lines for "
                f"{command!r}; only {MAX_KEPT} are kept, so its output is "
                "incomplete. Check that the port is the printer board."
            )
        return output

    def _reset(self, command, evidence):
        """Close the port; return the :class:`BoardReset` to raise."""
        self.close()
        return BoardReset(
            f"the motion controller on {self.port!r} reset while running "
            f"{command!r} ({evidence}): its position is lost. Reconnect, home "
            "(G28) and resume the scan."
        )

    # -- motion ------------------------------------------------------------------

    def home(self, axes="XYZ") -> None:
        """Home the given axes (``G28``); the stock Chiron takes over a minute."""
        axes = "".join(sorted(set(axes.upper())))
        if not axes or set(axes) - set("XYZ"):
            raise ValueError(f"axes must be letters from 'XYZ', got {axes!r}.")
        self.send("G28" if axes == "XYZ" else "G28 " + " ".join(axes))

    def move_to(self, x=None, y=None, z=None, feedrate=None) -> None:
        """Linear move to absolute coordinates in mm at ``feedrate`` mm/s.

        Returns as soon as the firmware has queued the move; call :meth:`wait`
        or :meth:`position` to know that it has finished.
        """
        words = ["G1"]
        for axis, value in (("x", x), ("y", y), ("z", z)):
            if value is None:
                continue
            check_target(axis, value, self.limits)
            words.append(f"{axis.upper()}{value:.3f}")
        if len(words) == 1:
            raise ValueError("give at least one of x, y, z (mm).")
        if feedrate is not None:
            words.append(f"F{check_feedrate(feedrate) * 60:.0f}")
        self.send(" ".join(words))

    def wait(self) -> None:
        """Block until all queued moves have finished (``M400``)."""
        self.send("M400")

    def position(self) -> Position:
        """Wait for the moves to finish (``M400``), then read ``M114``.

        Returns
        -------
        position : Position
            x, y, z in mm and the extruder axis e in its units.
        """
        self.wait()
        for _ in range(3):  # a garbled position line is read again
            for text in self.send("M114"):
                reply = parse_reply(text)
                if reply.kind == "position":
                    p = reply.position
                    return Position(p["x"], p["y"], p["z"], p.get("e", 0.0))
        raise MotionError(
            "M114 returned no position line in 3 tries; is this a Marlin firmware?"
        )

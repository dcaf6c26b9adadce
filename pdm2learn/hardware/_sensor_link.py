"""Host side of the sensor-controller (STM32) protocol, ``docs/protocol.md``."""

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from pdm2learn.exceptions import SensorError, SensorTimeout
from pdm2learn.hardware._frames import (
    FLAG_CLIPPED,
    KIND_LOG,
    KIND_REPLY,
    KIND_WAVEFORM,
    FrameParser,
)
from pdm2learn.hardware._serial import (
    SerialClient,
    open_port,
    read_available,
    write_all,
)

__all__ = ["SensorLink", "Waveform"]

logger = logging.getLogger("pdm2learn.hardware.sensor")

_TAG_MOD = 65536


@dataclass(frozen=True)
class Waveform:
    """One intact, averaged waveform from the sensor controller.

    Attributes
    ----------
    samples : ndarray of int16, shape (n_samples,)
        ADC codes; multiply by the controller's ``lsb`` for volts.
    fs : float
        Sample rate in Hz.
    seq : int
        Frame sequence number.
    t_trigger : float
        Trigger time in s since the controller booted.
    t_host : float
        Host time (Unix epoch, s) when the frame was complete.
    n_average : int
        Shots averaged by the controller.
    clipped : bool
        The ADC clipped in at least one averaged shot.
    lost : tuple of int
        Sequence numbers of frames lost on the link (corrupted or dropped)
        while this waveform was acquired, from the sequence gaps: lost
        waveforms (the acquisition was repeated for each) and lost replies.
    """

    samples: np.ndarray
    fs: float
    seq: int
    t_trigger: float
    t_host: float
    n_average: int
    clipped: bool
    lost: tuple = field(default=())


def _parse_fields(text):
    """``"ok a=1 b=x"`` → ``{"a": "1", "b": "x"}``."""
    return dict(item.split("=", 1) for item in text.split()[1:] if "=" in item)


class SensorLink(SerialClient):
    """Client of the sensor controller that digitises the PDM² waveforms.

    The host sends text commands (``<tag> <VERB> [<arg>]\\n``); the controller
    answers every command with one reply frame carrying the same tag and sends
    waveforms as binary frames (``docs/protocol.md``). The reader resynchronises
    after corrupted bytes, detects lost frames from sequence gaps (see
    :attr:`lost_frames`) and never returns a corrupted waveform; an acquisition
    whose waveform is lost is repeated up to ``retries`` times.

    Parameters
    ----------
    port : str
        Device path (``/dev/ttyACM0``) or pyserial URL.
    baudrate : int, default=2_000_000
        Line rate; ignored by USB CDC devices.
    timeout : float, default=2.0
        Seconds to wait for a reply to a configuration command.
    trigger_timeout : float, default=5.0
        Seconds to wait for an acquisition (all averaged shots) to complete.
    retries : int, default=3
        Repetitions of a command whose reply, or of an acquisition whose
        waveform, was lost.

    Notes
    -----
    Whatever the port sends (silence, noise, a stream of unrelated frames), a
    command ends within ``(retries + 1) * timeout`` s and an acquisition within
    ``(retries + 1) * trigger_timeout`` s, with :class:`SensorTimeout` saying
    what was received.
    """

    def __init__(
        self, port, baudrate=2_000_000, *, timeout=2.0, trigger_timeout=5.0, retries=3
    ):
        self.port = port
        self.baudrate = baudrate
        self.timeout = timeout
        self.trigger_timeout = trigger_timeout
        self.retries = retries
        self._ser = None
        self._parser = FrameParser()
        self._tag = 0
        self._frames = []
        self._n_bytes = 0  # received since open(), for the timeout messages
        self.info = {}
        self.stale_frames = 0

    @property
    def parser(self):
        """The :class:`FrameParser` with the link statistics."""
        return self._parser

    @property
    def lost_frames(self):
        """Sequence numbers of frames lost on the link so far (latest 1024)."""
        return list(self._parser.missing)

    def open(self) -> dict:
        """Open the port and identify the controller; returns :attr:`info`."""
        self.close()
        self._ser = open_port(self.port, self.baudrate)
        self._parser = FrameParser()
        self._frames = []
        self._n_bytes = 0
        return self.identify()

    # -- commands ----------------------------------------------------------------

    def identify(self) -> dict:
        """``ID``: model, firmware, serial number, protocol, ``lsb`` (V per code).

        Returns
        -------
        info : dict of str
        """
        self.info = _parse_fields(self.command("ID"))
        return self.info

    def set_sample_rate(self, fs) -> float:
        """``RATE``: request ``fs`` in Hz; returns the rate the controller chose."""
        if not fs > 0:
            raise ValueError(f"fs must be a positive sample rate in Hz, got {fs!r}.")
        reply = _parse_fields(self.command(f"RATE {round(fs)}"))
        return float(reply["rate"])

    def set_record_length(self, n_samples) -> int:
        """``LEN``: samples per waveform (1 to 65 536); returns the value set."""
        if int(n_samples) != n_samples or not 1 <= n_samples <= 65536:
            raise ValueError(
                f"n_samples must be an integer from 1 to 65536, got {n_samples!r}."
            )
        return int(_parse_fields(self.command(f"LEN {int(n_samples)}"))["len"])

    def set_averaging(self, n_average) -> int:
        """``AVG``: shots averaged into each waveform (1 to 1024)."""
        if int(n_average) != n_average or not 1 <= n_average <= 1024:
            raise ValueError(
                f"n_average must be an integer from 1 to 1024, got {n_average!r}."
            )
        return int(_parse_fields(self.command(f"AVG {int(n_average)}"))["avg"])

    def temperature(self) -> float | None:
        """``TEMP``: air temperature in °C, or ``None`` without a sensor."""
        try:
            return float(_parse_fields(self.command("TEMP"))["temp"])
        except SensorError:
            return None

    def command(self, text, timeout=None) -> str:
        """Send one command; return the text of its ``ok`` reply.

        A lost reply is repeated up to ``retries`` times with a new tag.
        ``error`` replies raise :class:`SensorError`.
        """
        timeout = self.timeout if timeout is None else timeout
        heard = self._mark()
        for _ in range(self.retries + 1):
            tag = self._send(text)
            reply = self._wait_reply({tag}, timeout)
            if reply is not None:
                return self._check(text, reply)
        raise SensorTimeout(
            f"the sensor controller did not answer {text!r} in {self.retries + 1} "
            f"tries of {timeout:g} s ({self._heard_since(heard, 'its reply')}); "
            f"check the port ({self.port!r}) and that its firmware speaks "
            "docs/protocol.md."
        )

    def acquire(self, software_trigger=True, timeout=None) -> Waveform:
        """Acquire one averaged waveform.

        Parameters
        ----------
        software_trigger : bool, default=True
            ``TRIG`` (acquire now) if true, ``ARM`` (wait for the laser's
            hardware trigger) if false.
        timeout : float or None
            Seconds per try; default ``trigger_timeout``.

        Returns
        -------
        waveform : Waveform
            Its ``lost`` lists the frames lost in failed tries.
        """
        timeout = self.trigger_timeout if timeout is None else timeout
        verb = "TRIG" if software_trigger else "ARM"
        lost = []
        lost_before = self._parser.lost
        heard = self._mark()
        for _ in range(self.retries + 1):
            tag = self._send(verb)
            result = self._wait_waveform(verb, tag, timeout)
            if isinstance(result, Waveform):
                # A waveform lost with its reply shows only as a sequence gap.
                n_new = self._parser.lost - lost_before
                gaps = self._parser.missing[-n_new:] if n_new else []
                lost = tuple(sorted(set(lost) | set(gaps)))
                return Waveform(**{**result.__dict__, "lost": lost})
            if result is not None:
                if result >= 0:
                    lost.append(result)
                logger.warning("waveform frame %d lost; acquiring again", result)
        raise SensorTimeout(
            f"no intact waveform in {self.retries + 1} tries of {timeout:g} s "
            f"(lost frames {lost}; {self._heard_since(heard, 'the waveform')}); "
            "check the trigger and the link, or raise trigger_timeout for long "
            "averaging."
        )

    # -- internals ---------------------------------------------------------------

    def _require_open(self):
        if self._ser is None:
            raise SensorError("the sensor link is not open: call open() first.")

    def _send(self, text):
        self._require_open()
        self._tag = self._tag % (_TAG_MOD - 1) + 1
        write_all(self._ser, f"{self._tag} {text}\n".encode())
        return self._tag

    @staticmethod
    def _check(text, reply):
        words = reply.text.split()
        if words and words[0] == "ok":
            return reply.text
        raise SensorError(f"the sensor controller refused {text!r}: {reply.text!r}.")

    def _next_frame(self, deadline):
        """Next intact frame, or None once ``deadline`` (monotonic s) has passed.

        The deadline is checked before every read, so noise or a stream of
        frames cannot hold the call past it (the parser bounds its buffer).
        """
        while time.monotonic() < deadline:
            if self._frames:
                return self._frames.pop(0)
            data = read_available(self._ser, deadline)
            self._n_bytes += len(data)
            self._frames.extend(self._parser.feed(data))
        return None

    def _mark(self):
        p = self._parser
        return (time.monotonic(), self._n_bytes, p.frames, p.bytes_skipped,
                p.crc_errors)  # fmt: skip

    def _heard_since(self, mark, expected):
        """What arrived since ``mark``, for an error message."""
        start, n_bytes, frames, skipped, crc_errors = mark
        p = self._parser
        elapsed = time.monotonic() - start
        n_bytes = self._n_bytes - n_bytes
        if not n_bytes:
            return f"the port was silent for {elapsed:.1f} s"
        return (
            f"the port kept talking: {n_bytes} bytes in {elapsed:.1f} s, "
            f"{p.frames - frames} intact frames, none was {expected}, "
            f"{p.bytes_skipped - skipped} bytes of noise, "
            f"{p.crc_errors - crc_errors} corrupt frames"
        )

    def _wait_reply(self, tags, timeout):
        deadline = time.monotonic() + timeout
        while (frame := self._next_frame(deadline)) is not None:
            if frame.kind == KIND_REPLY and frame.tag in tags:
                return frame
            self._other(frame)
        return None

    def _wait_waveform(self, verb, tag, timeout):
        """A Waveform, the seq of the lost waveform, or None on timeout."""
        deadline = time.monotonic() + timeout
        while (frame := self._next_frame(deadline)) is not None:
            if frame.tag != tag:
                self._other(frame)
            elif frame.kind == KIND_WAVEFORM:
                return Waveform(
                    samples=frame.samples,
                    fs=float(frame.fs_hz),
                    seq=frame.seq,
                    t_trigger=frame.t_trigger * 1e-6,
                    t_host=time.time(),
                    n_average=frame.n_average,
                    clipped=bool(frame.flags & FLAG_CLIPPED),
                )
            elif frame.kind == KIND_REPLY:
                self._check(verb, frame)
                # The reply follows its waveform: if it came alone, it was lost.
                return int(_parse_fields(frame.text).get("seq", -1))
        return None

    def _other(self, frame):
        if frame.kind == KIND_LOG:
            logger.info("sensor: %s", frame.text)
        else:
            self.stale_frames += 1

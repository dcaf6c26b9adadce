"""Binary frames of the sensor-controller link (``docs/protocol.md``).

Every byte the sensor controller sends to the host is part of a frame::

    offset size field      type    notes
         0    4 magic      bytes   ASCII "PDM2"
         4    1 version    uint8   1
         5    1 kind       uint8   1 waveform, 2 reply, 3 log
         6    2 tag        uint16  tag of the command that caused the frame, 0 if none
         8    4 seq        uint32  +1 per frame of any kind, wraps at 2**32
        12    8 t_trigger  uint64  trigger time in µs since controller boot (waveform)
        20    4 fs_hz      uint32  sample rate in Hz (waveform), 0 otherwise
        24    4 count      uint32  int16 samples (waveform) or payload bytes (text)
        28    2 n_average  uint16  shots averaged into the waveform, 0 otherwise
        30    2 flags      uint16  bit 0: the ADC clipped in at least one shot
        32    4 hdr_crc    uint32  CRC-32 of bytes 0-31
        36    L payload            L = 2*count (int16 LE) or count (UTF-8 text)
    36 + L    4 crc        uint32  CRC-32 of bytes 0 .. 35 + L

All integers are little-endian; CRC-32 is IEEE 802.3 (``zlib.crc32``).
"""

import struct
import zlib
from dataclasses import dataclass

import numpy as np

__all__ = [
    "KIND_LOG",
    "KIND_REPLY",
    "KIND_WAVEFORM",
    "MAGIC",
    "MAX_SAMPLES",
    "MAX_TEXT",
    "VERSION",
    "Frame",
    "FrameParser",
    "encode_frame",
]

MAGIC = b"PDM2"
VERSION = 1
KIND_WAVEFORM = 1
KIND_REPLY = 2
KIND_LOG = 3
MAX_SAMPLES = 65536  # longest waveform a reader accepts
MAX_TEXT = 1024  # longest reply or log text in bytes
FLAG_CLIPPED = 0x0001

_HEADER = struct.Struct("<4sBBHIQIIHH")
_CRC = struct.Struct("<I")
HEADER_SIZE = _HEADER.size + _CRC.size  # 36
OVERHEAD = HEADER_SIZE + _CRC.size  # 40 bytes around the payload
_SEQ_MOD = 1 << 32


@dataclass(frozen=True)
class Frame:
    """One intact frame (both CRCs checked).

    Attributes
    ----------
    kind : int
        1 waveform, 2 reply, 3 log.
    tag : int
        Tag of the host command that caused the frame (0 if none).
    seq : int
        Frame sequence number.
    t_trigger : int
        Trigger time in µs since the controller booted (waveforms).
    fs_hz : int
        Sample rate in Hz (waveforms).
    count : int
        Samples (waveform) or text bytes (reply, log).
    n_average : int
        Shots averaged into the waveform.
    flags : int
        Bit 0 set if the ADC clipped.
    payload : bytes
        The raw payload.
    """

    kind: int
    tag: int
    seq: int
    t_trigger: int
    fs_hz: int
    count: int
    n_average: int
    flags: int
    payload: bytes

    @property
    def samples(self):
        """Waveform samples as a read-only int16 array of shape ``(count,)``."""
        return np.frombuffer(self.payload, dtype="<i2")

    @property
    def text(self):
        """Payload of a reply or log frame as text."""
        return self.payload.decode("utf-8", errors="replace")


def _payload_size(kind, count):
    return 2 * count if kind == KIND_WAVEFORM else count


def encode_frame(
    kind, seq, payload=b"", *, tag=0, t_trigger=0, fs_hz=0, n_average=0, flags=0
) -> bytes:
    """Build the bytes of one frame.

    Parameters
    ----------
    kind : int
        ``KIND_WAVEFORM``, ``KIND_REPLY`` or ``KIND_LOG``.
    seq : int
        Sequence number (taken modulo 2**32).
    payload : bytes, str or array-like of int16
        Samples for a waveform, text for a reply or log.
    tag, t_trigger, fs_hz, n_average, flags : int
        Header fields (see the module docstring).

    Returns
    -------
    frame : bytes
    """
    if kind == KIND_WAVEFORM:
        body = np.ascontiguousarray(payload, dtype="<i2").tobytes()
        count = len(body) // 2
        if count > MAX_SAMPLES:
            raise ValueError(
                f"a waveform frame holds at most {MAX_SAMPLES} samples, got {count}."
            )
    elif kind in (KIND_REPLY, KIND_LOG):
        body = payload.encode() if isinstance(payload, str) else bytes(payload)
        count = len(body)
        if count > MAX_TEXT:
            raise ValueError(
                f"a text frame holds at most {MAX_TEXT} bytes, got {count}."
            )
    else:
        raise ValueError(f"kind must be 1, 2 or 3, got {kind!r}.")
    header = _HEADER.pack(
        MAGIC, VERSION, kind, tag, seq % _SEQ_MOD, t_trigger, fs_hz, count,
        n_average, flags,
    )  # fmt: skip
    head = header + _CRC.pack(zlib.crc32(header))
    return head + body + _CRC.pack(zlib.crc32(body, zlib.crc32(head)))


class FrameParser:
    """Incremental, resynchronising reader of the frame stream.

    Feed it bytes as they arrive, in pieces of any size; it returns the intact
    frames and never a corrupted one. On a bad header CRC, an unknown version
    or kind, an impossible length or a bad frame CRC it drops the bytes up to
    one past that magic and searches again, so a corrupted frame costs only
    that frame. Sequence numbers are followed across frames: a gap is counted
    as lost frames and its missing numbers are kept in :attr:`missing` (the
    latest ``max_missing`` of them).

    ``feed`` raises no exception for any input.

    Attributes
    ----------
    frames : int
        Intact frames returned.
    crc_errors : int
        Candidate frames rejected by a CRC or an impossible header.
    bytes_skipped : int
        Bytes discarded while searching for a frame.
    lost : int
        Frames missing according to sequence gaps.
    restarts : int
        Times the sequence went backwards (the controller rebooted).
    missing : list of int
        Sequence numbers of the latest lost frames.
    """

    def __init__(self, max_samples=MAX_SAMPLES, max_missing=1024):
        self.max_samples = max_samples
        self.max_missing = max_missing
        self._buf = bytearray()
        self._next_seq = None
        self.frames = 0
        self.crc_errors = 0
        self.bytes_skipped = 0
        self.lost = 0
        self.restarts = 0
        self.missing = []

    @property
    def buffered(self):
        """Bytes held while waiting for the rest of a frame."""
        return len(self._buf)

    def feed(self, data) -> list:
        """Add received bytes; return the list of frames now complete."""
        buf = self._buf
        buf += data
        out = []
        pos = 0
        n = len(buf)
        while True:
            start = buf.find(MAGIC, pos)
            if start < 0:
                keep = max(pos, n - (len(MAGIC) - 1))
                self.bytes_skipped += keep - pos
                pos = keep
                break
            self.bytes_skipped += start - pos
            pos = start
            if n - start < HEADER_SIZE:
                break
            (_, version, kind, tag, seq, t_trig, fs_hz, count, n_avg, flags) = (
                _HEADER.unpack_from(buf, start)
            )
            (hdr_crc,) = _CRC.unpack_from(buf, start + _HEADER.size)
            limit = self.max_samples if kind == KIND_WAVEFORM else MAX_TEXT
            if (
                hdr_crc != zlib.crc32(memoryview(buf)[start : start + _HEADER.size])
                or version != VERSION
                or kind not in (KIND_WAVEFORM, KIND_REPLY, KIND_LOG)
                or count > limit
            ):
                self.crc_errors += 1
                pos = start + 1
                continue
            size = HEADER_SIZE + _payload_size(kind, count)
            if n - start < size + _CRC.size:
                break
            view = memoryview(buf)
            (crc,) = _CRC.unpack_from(buf, start + size)
            if crc != zlib.crc32(view[start : start + size]):
                view.release()
                self.crc_errors += 1
                pos = start + 1
                continue
            payload = bytes(view[start + HEADER_SIZE : start + size])
            view.release()
            pos = start + size + _CRC.size
            self._track(seq)
            self.frames += 1
            out.append(
                Frame(kind, tag, seq, t_trig, fs_hz, count, n_avg, flags, payload)
            )
        del buf[:pos]
        return out

    def _track(self, seq):
        expected = self._next_seq
        self._next_seq = (seq + 1) % _SEQ_MOD
        if expected is None or seq == expected:
            return
        gap = (seq - expected) % _SEQ_MOD
        if gap >= _SEQ_MOD // 2:
            self.restarts += 1
            return
        self.lost += gap
        first = max(0, gap - self.max_missing)
        self.missing.extend((expected + k) % _SEQ_MOD for k in range(first, gap))
        del self.missing[: max(0, len(self.missing) - self.max_missing)]

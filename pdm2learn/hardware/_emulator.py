"""The whole scanning rig on pseudo-terminals, backed by the virtual sensor.

:class:`RigEmulator` opens two pseudo-terminals — the Marlin motion board and
the sensor controller — and serves them from background threads, so pyserial
(or any serial program) opens the printed device paths like hardware.

**Reset on open.** A pseudo-terminal has no DTR line. The emulator puts the
motion board's master side in packet mode (``TIOCPKT``) and treats a flush of
the port's input queue — which pyserial performs on every ``open()`` — as the
DTR pulse: the board reboots, ignores input for ``boot_delay`` s (the
bootloader) and then prints ``start`` and its banner. :meth:`RigEmulator.reset`
injects a reset at any time.

Time is simulated: moves, homing, shots and the laser's repetition are scaled
by ``time_scale`` (``0`` runs as fast as possible, ``1`` in real time).
"""

import abc
import fcntl
import logging
import math
import os
import re
import select
import struct
import termios
import threading
import time
import tty
import zlib
from dataclasses import dataclass

import numpy as np

from pdm2learn.hardware._frames import KIND_REPLY, KIND_WAVEFORM, encode_frame
from pdm2learn.hardware._gcode import CHIRON_LIMITS, checksum
from pdm2learn.simulation import VirtualSensor

__all__ = ["Faults", "RigEmulator", "Scene"]

logger = logging.getLogger("pdm2learn.hardware.emulator")

_TIOCPKT_FLUSHREAD = 0x01
FLAVOURS = ("stock", "marlin2")
_BANNERS = {
    "stock": [
        "start",
        "echo: External Reset",
        "Marlin 1.1.0-RC8",
        "echo: Last Updated: 2018-11-06 | Author: (Anycubic, Chiron)",
        "Compiled: Nov  6 2018",
        "echo: Free Memory: 3034  PlannerBufferBytes: 1232",
        "echo:  M92 X80.00 Y100.00 Z400.00 E405.00",
    ],
    "marlin2": [
        "start",
        "echo:Marlin 2.1.3",
        "echo: Last Updated: 2024-12-20 | Author: (MarlinFirmware, Chiron)",
        "echo:Compiled: Dec 20 2024",
        "echo: Free Memory: 2912  PlannerBufferBytes: 1232",
        "echo:V90 stored settings retrieved (682 bytes; crc 48121)",
        "echo:  M92 X80.00 Y100.00 Z400.00 E405.00",
    ],
}
_M115_2 = (
    "FIRMWARE_NAME:Marlin 2.1.3 (Dec 20 2024) SOURCE_CODE_URL:github.com/"
    "MarlinFirmware/Marlin PROTOCOL_VERSION:1.0 MACHINE_TYPE:Anycubic Chiron "
    "EXTRUDER_COUNT:1"
)
_CAPS = (
    "EEPROM:1",
    "AUTOREPORT_TEMP:1",
    "HOST_ACTION_COMMANDS:0",
    "EMERGENCY_PARSER:1",
)
_WORD = re.compile(r"([A-Z])\s*(-?\d*\.?\d*)")


@dataclass
class Faults:
    """Faults the emulator injects, each drawn independently per event.

    Parameters
    ----------
    corrupt_rx : float
        Probability that a line received by the motion board has a byte changed
        (noise on the wire; Marlin answers with a checksum or line-number error).
    corrupt_tx, drop_tx : float
        Probability that a line sent by the motion board is garbled / lost.
    resend_storm : float
        Probability that a valid line is rejected 2–5 times in a row, preceded
        by a request for a line never sent.
    stall, stall_time : float
        Probability that the board stalls ``stall_time`` s before answering.
    reset_after, disconnect_after : int or None
        Reset the motion board / close both ports once this many moves (G0/G1)
        have been executed.
    frame_corrupt, frame_drop, frame_garbage : float
        Probability that a sensor frame has a byte flipped / is not sent / is
        preceded by junk bytes (including a partial sync word).
    frame_truncate : float
        Probability that a sensor frame loses 1–64 bytes at a random place
        (bytes dropped on the link).
    """

    corrupt_rx: float = 0.0
    corrupt_tx: float = 0.0
    drop_tx: float = 0.0
    resend_storm: float = 0.0
    stall: float = 0.0
    stall_time: float = 0.5
    reset_after: int | None = None
    disconnect_after: int | None = None
    frame_corrupt: float = 0.0
    frame_drop: float = 0.0
    frame_garbage: float = 0.0
    frame_truncate: float = 0.0


@dataclass
class Scene:
    """What the emulated sensor looks at.

    An upright elliptic cylinder (semi-axes ``a``, ``b`` in mm, from
    ``z_bottom`` to ``z_top``) stands on the turntable whose axis is at
    ``center`` (x, y) and rotates with it. The sensor's beam leaves the
    reported head position along the horizontal unit vector ``beam``; the
    measured distance is to the first surface hit, or ``background`` mm when
    the beam misses.
    """

    center: tuple = (200.0, 200.0)
    a: float = 40.0
    b: float = 25.0
    z_bottom: float = 0.0
    z_top: float = 120.0
    beam: tuple = (0.0, 1.0)
    background: float = 150.0
    material: str = "aluminium_block"

    def distance(self, x, y, z, angle):
        """Distance in mm along the beam from head (x, y, z) at table ``angle`` rad."""
        if not self.z_bottom <= z <= self.z_top:
            return self.background
        c, s = math.cos(-angle), math.sin(-angle)
        px, py = x - self.center[0], y - self.center[1]
        qx, qy = c * px - s * py, s * px + c * py
        dx = c * self.beam[0] - s * self.beam[1]
        dy = s * self.beam[0] + c * self.beam[1]
        ia, ib = 1 / self.a**2, 1 / self.b**2
        qa = dx * dx * ia + dy * dy * ib
        qb = 2 * (qx * dx * ia + qy * dy * ib)
        qc = qx * qx * ia + qy * qy * ib - 1
        disc = qb * qb - 4 * qa * qc
        if disc < 0:
            return self.background
        if qc < 0:  # the head is inside the object: a crash on real hardware
            return 0.5
        t = (-qb - math.sqrt(disc)) / (2 * qa)
        return max(0.5, min(t, self.background)) if t > 0 else self.background


class _Device(threading.Thread, abc.ABC):
    """One emulated serial device on a pseudo-terminal (master side)."""

    packet_mode = False

    def __init__(self, rig, name):
        super().__init__(name=f"pdm2-emulator-{name}", daemon=True)
        self.rig = rig
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        if self.packet_mode:
            fcntl.ioctl(self.master, termios.TIOCPKT, struct.pack("i", 1))
        self.path = os.ttyname(self._slave)
        self.closed = False

    def sleep(self, seconds):
        """Simulated wait; returns False if the emulator is stopping."""
        return not self.rig.stopping.wait(seconds * self.rig.time_scale)

    def write(self, data):
        view = memoryview(data)
        while view and not self.closed and not self.rig.stopping.is_set():
            try:
                n = os.write(self.master, view)
                view = view[n:]
            except BlockingIOError:
                select.select([], [self.master], [], 0.05)
            except OSError:
                return

    def close(self):
        if not self.closed:
            self.closed = True
            for fd in (self.master, self._slave):
                try:
                    os.close(fd)
                except OSError:
                    pass

    def run(self):
        try:
            while not self.rig.stopping.is_set() and not self.closed:
                self.poll()
                readable, _, _ = select.select([self.master], [], [], 0.05)
                if not readable:
                    continue
                try:
                    data = os.read(self.master, 65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    return
                if self.packet_mode:
                    control, data = data[0], data[1:]
                    if control & _TIOCPKT_FLUSHREAD:
                        self.on_open()
                    if control:
                        continue
                self.receive(data)
        except Exception:
            logger.exception("emulated device %s crashed", self.name)
            raise

    def poll(self):
        """Periodic work between reads."""

    def on_open(self):
        """The client flushed its input: it (re)opened the port."""

    @abc.abstractmethod
    def receive(self, data):
        """Handle bytes the client wrote."""


class _Marlin(_Device):
    """Marlin 1.1 (stock Chiron) or 2.1 command processing."""

    packet_mode = True

    def __init__(self, rig, flavour, resend_ok):
        super().__init__(rig, "motion")
        self.flavour = flavour
        self.resend_ok = resend_ok
        self._rx = bytearray()
        self.boot_at = None
        self._storm = {}
        self._reset_state()

    def _reset_state(self):
        self.last_n = 0
        self.absolute = True
        self.absolute_e = True
        self.cold_ok = False
        self.homed = False
        self.busy_until = 0.0
        self.rig.position[:] = [0.0, 0.0, 0.0, 0.0]

    # -- output ------------------------------------------------------------------

    def emit(self, line):
        faults, rng = self.rig.faults, self.rig.rng
        if rng.random() < faults.drop_tx:
            self.rig.record("motion_tx_dropped", line)
            return
        data = line.encode() + b"\n"
        if rng.random() < faults.corrupt_tx:
            i = int(rng.integers(len(data) - 1))
            data = data[:i] + b"\x9f" + data[i + 1 :]
            self.rig.record("motion_tx_corrupted", line)
        self.write(data)

    def reboot(self):
        self._reset_state()
        self._rx.clear()
        self.boot_at = time.monotonic() + self.rig.boot_delay
        self.rig.record("motion_reset", "")

    def on_open(self):
        self.reboot()

    def poll(self):
        if self.boot_at is not None and time.monotonic() >= self.boot_at:
            self.boot_at = None
            for line in _BANNERS[self.flavour]:
                self.emit(line)

    # -- input -------------------------------------------------------------------

    def receive(self, data):
        if self.boot_at is not None:
            return  # the bootloader runs: bytes are lost
        self._rx += data
        while b"\n" in self._rx and not self.closed:
            raw, _, rest = self._rx.partition(b"\n")
            self._rx = bytearray(rest)
            self.process(raw.decode("latin-1").replace("\r", ""))
            if self.boot_at is not None:
                return

    def reject(self, message):
        self.emit(f"Error:{message}, Last Line: {self.last_n}")
        self.emit(f"Resend: {self.last_n + 1}")
        if self.resend_ok == "always":
            self.emit("ok")

    def process(self, line):
        faults, rng = self.rig.faults, self.rig.rng
        if line and rng.random() < faults.corrupt_rx:
            i = int(rng.integers(len(line)))
            line = line[:i] + chr(33 + (ord(line[i]) + 1 - 33) % 94) + line[i + 1 :]
            self.rig.record("motion_rx_corrupted", line)
        line = line.split(";", 1)[0].strip()
        if not line:
            return
        if rng.random() < faults.stall:
            self.rig.record("motion_stall", line)
            if not self.sleep_real(faults.stall_time):
                return
        number = None
        if line[0] == "N":
            m = re.match(r"N(-?\d+)\s*", line)
            if m is None:
                self.reject("Line Number is not Last Line Number+1")
                return
            number = int(m.group(1))
            star = line.rfind("*")
            body = line[: star if star >= 0 else len(line)]
            command = body[m.end() :].strip()
            is_m110 = command.startswith("M110")
            if number != self.last_n + 1 and not is_m110:
                self.reject("Line Number is not Last Line Number+1")
                return
            if star < 0:
                self.reject("No Checksum with line number")
                return
            if line[star + 1 :].strip() != str(checksum(body)):
                self.reject("checksum mismatch")
                return
            storm = self._storm.get(number)
            if storm is None and not is_m110 and rng.random() < faults.resend_storm:
                storm = int(rng.integers(2, 6))
                self.emit(f"Resend: {self.last_n + 7}")
                self.rig.record("motion_resend_storm", f"{number} x{storm}")
            if storm:
                self._storm[number] = storm - 1
                self.reject("Line Number is not Last Line Number+1")
                return
            self._storm.pop(number, None)
            self.last_n = number
        elif "*" in line:
            self.emit(f"Error:No Line Number with checksum, Last Line: {self.last_n}")
            return
        else:
            command = line
        self.execute(number, command)

    def sleep_real(self, seconds):
        return not self.rig.stopping.wait(seconds)

    # -- commands ----------------------------------------------------------------

    def execute(self, number, command):
        words = _WORD.findall(command.upper())
        if not words:
            self.emit(f'echo:Unknown command: "{command}"')
            self.emit("ok")
            return
        code = f"{words[0][0]}{words[0][1]}"
        code = code[0] + str(int(float(code[1:]))) if code[1:] else code
        args = {k: float(v) for k, v in words[1:] if v not in ("", "-", ".")}
        flags = {k for k, v in words[1:]}
        self.rig.record("motion_exec", command, number=number)
        handler = getattr(self, "_" + code, None)
        if handler is None:
            self.emit(f'echo:Unknown command: "{command}"')
        elif handler(args, flags) is False:
            return  # a reset or disconnect happened: no ok
        self.emit("ok")

    def _wait_until(self, until):
        """Block like a long command; Marlin 2.1 sends busy: keepalives."""
        last = time.monotonic()
        while (now := time.monotonic()) < until:
            if self.rig.stopping.wait(min(0.05, until - now)):
                return
            if self.flavour == "marlin2" and now - last >= self.rig.keepalive:
                self.emit("echo:busy: processing")
                last = now

    def _G28(self, args, flags):
        self._wait_until(time.monotonic() + self.rig.home_time * self.rig.time_scale)
        axes = flags & set("XYZ") or set("XYZ")
        for i, axis in enumerate("XYZ"):
            if axis in axes:
                self.rig.position[i] = 0.0
        self.homed = True

    def _G0(self, args, flags):
        return self._G1(args, flags)

    def _G1(self, args, flags):
        pos = self.rig.position
        old = list(pos)
        for i, axis in enumerate("XYZ"):
            if axis in args:
                target = args[axis] if self.absolute else pos[i] + args[axis]
                low, high = CHIRON_LIMITS[axis.lower()]
                pos[i] = min(max(target, low), high)  # soft endstops clamp
        if "E" in args:
            e = args["E"] if self.absolute_e else pos[3] + args["E"]
            delta = e - pos[3]
            if delta and not self.cold_ok:
                self.emit("echo: cold extrusion prevented")
            elif abs(delta) > self.rig.max_extrusion:
                self.emit("echo: too long extrusion prevented")
            else:
                self.rig.table_units += delta
            pos[3] = e
        if "F" in args:
            self.feedrate = args["F"] / 60.0
        dist = math.dist(old[:3], pos[:3])
        rate = getattr(self, "feedrate", 50.0)
        duration = max(dist, abs(pos[3] - old[3])) / rate if rate > 0 else 0.0
        start = max(time.monotonic(), self.busy_until)
        self.busy_until = start + duration * self.rig.time_scale
        self.rig.moves += 1
        faults = self.rig.faults
        if faults.reset_after is not None and self.rig.moves == faults.reset_after:
            self.reboot()
            return False
        if faults.disconnect_after is not None and (
            self.rig.moves == faults.disconnect_after
        ):
            self.rig.record("motion_disconnect", "")
            self.rig.disconnect()
            return False
        return True

    def _G4(self, args, flags):
        seconds = args.get("S", 0.0) + args.get("P", 0.0) / 1000.0
        self._wait_until(max(time.monotonic(), self.busy_until))
        self._wait_until(time.monotonic() + seconds * self.rig.time_scale)

    def _G90(self, args, flags):
        self.absolute = self.absolute_e = True

    def _G91(self, args, flags):
        self.absolute = self.absolute_e = False

    def _G92(self, args, flags):
        for i, axis in enumerate("XYZE"):
            if axis in args:
                self.rig.position[i] = args[axis]

    def _M82(self, args, flags):
        self.absolute_e = True

    def _M83(self, args, flags):
        self.absolute_e = False

    def _M17(self, args, flags):
        """Enable steppers."""

    def _M84(self, args, flags):
        """Disable steppers, or with S0 keep them on (idle timeout off)."""

    _M18 = _M84

    def _M105(self, args, flags):
        self.emit("ok T:21.3 /0.0 B:21.3 /0.0 @:0 B@:0")
        return False

    def _M110(self, args, flags):
        if "N" in args:
            self.last_n = int(args["N"])

    def _M114(self, args, flags):
        x, y, z, e = self.rig.position
        self.emit(
            f"X:{x:.2f} Y:{y:.2f} Z:{z:.2f} E:{e:.2f} Count X: {round(x * 80)} "
            f"Y:{round(y * 100)} Z:{round(z * 400)}"
        )

    def _M115(self, args, flags):
        if self.flavour == "marlin2":
            self.emit(_M115_2)
            for cap in _CAPS:
                self.emit("Cap:" + cap)

    def _M302(self, args, flags):
        if args.get("P") == 1 or args.get("S") == 0:
            self.cold_ok = True
        elif "P" in args or "S" in args:
            self.cold_ok = False
        else:
            state = "disabled" if self.cold_ok else "enabled"
            self.emit(f"echo:Cold extrudes are {state} (min temp 170C)")

    def _M400(self, args, flags):
        self._wait_until(self.busy_until)

    def _M999(self, args, flags):
        """Restart after a stop (nothing to restart here)."""


class _SensorController(_Device):
    """The STM32 digitiser speaking docs/protocol.md, on the virtual sensor."""

    LSB = 1 / 2048  # sensor units per ADC code
    RATES = (2_500_000, 20_000_000)

    def __init__(self, rig):
        super().__init__(rig, "sensor")
        self._rx = bytearray()
        self.rate = 10_000_000
        self.length = 3200
        self.average = 1
        self.seq = 0
        self.booted = time.monotonic()
        self._sensors = {}

    def receive(self, data):
        self._rx += data
        while b"\n" in self._rx and not self.closed:
            raw, _, rest = self._rx.partition(b"\n")
            self._rx = bytearray(rest)
            if len(raw) <= 64:  # longer lines are discarded (docs/protocol.md)
                self.command(raw.decode("latin-1").strip())

    def send_frame(self, kind, payload, tag, **fields):
        frame = encode_frame(kind, self.seq, payload, tag=tag, **fields)
        body = frame[36:-4]  # as meant to arrive, for the log's CRC
        faults, rng = self.rig.faults, self.rig.rng
        fault = None
        if rng.random() < faults.frame_garbage:
            junk = rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8)
            self.write(bytes(junk) + b"PDM")
        if rng.random() < faults.frame_drop:
            fault = "dropped"
        elif rng.random() < faults.frame_corrupt:
            i = int(rng.integers(len(frame)))
            frame = frame[:i] + bytes([frame[i] ^ 0x10]) + frame[i + 1 :]
            fault = "corrupted"
        elif faults.frame_truncate and rng.random() < faults.frame_truncate:
            i = int(rng.integers(len(frame)))
            frame = frame[:i] + frame[i + int(rng.integers(1, 65)) :]
            fault = "truncated"
        self.rig.record(
            "sensor_frame", "", seq=self.seq, kind=kind, tag=tag, fault=fault,
            crc=zlib.crc32(body) if kind == KIND_WAVEFORM else None,
        )  # fmt: skip
        if fault != "dropped":
            self.write(frame)
        self.seq = (self.seq + 1) % (1 << 32)

    def reply(self, tag, text):
        self.send_frame(KIND_REPLY, text, tag)

    def command(self, line):
        parts = line.split()
        if len(parts) < 2 or not parts[0].isdigit():
            return  # not a command: a firmware ignores it
        tag, verb, arg = int(parts[0]) % 65536, parts[1].upper(), parts[2:]
        self.rig.record("sensor_exec", " ".join(parts[1:]), tag=tag)
        try:
            value = int(float(arg[0])) if arg else None
        except ValueError:
            self.reply(tag, f"error bad argument {arg[0]!r}")
            return
        if verb == "ID":
            self.reply(
                tag,
                "ok model=PDM2-DAQ-EMU firmware=emu-1.0 serial=EMU0001 protocol=1 "
                f"lsb={self.LSB:.9g} max_samples=65536",
            )
        elif verb == "RATE" and value is not None:
            if not self.RATES[0] <= value <= self.RATES[1]:
                self.reply(tag, f"error rate must be {self.RATES[0]}..{self.RATES[1]}")
            else:
                self.rate = value
                self.reply(tag, f"ok rate={self.rate}")
        elif verb == "LEN" and value is not None:
            if not 16 <= value <= 65536:
                self.reply(tag, "error len must be 16..65536")
            else:
                self.length = value
                self.reply(tag, f"ok len={self.length}")
        elif verb == "AVG" and value is not None:
            if not 1 <= value <= 1024:
                self.reply(tag, "error avg must be 1..1024")
            else:
                self.average = value
                self.reply(tag, f"ok avg={self.average}")
        elif verb == "TEMP":
            self.reply(tag, f"ok temp={self.rig.temperature:.2f}")
        elif verb in ("TRIG", "ARM"):
            self.trigger(tag, armed=verb == "ARM")
        else:
            self.reply(tag, f"error unknown command {verb!r}")

    def trigger(self, tag, armed):
        key = (self.rate, self.length, self.average)
        if key not in self._sensors:
            self._sensors[key] = VirtualSensor(
                fs=self.rate,
                duration=self.length / self.rate,
                n_average=self.average,
                temperature=self.rig.temperature,
            )
        laser_period = 1.0 / self.rig.laser_rate
        first_shot = time.monotonic() + armed * laser_period * self.rig.time_scale
        if not self.sleep(laser_period * (self.average + armed)):
            return
        distance = self.rig.distance()
        t_trigger = round((first_shot - self.booted) * 1e6)  # µs, first shot
        wave = self._sensors[key].acquire(
            [distance], self.rig.scene.material, random_state=self.rig.noise_rng
        )[0]
        codes = np.round(wave / self.LSB)
        clipped = bool(np.any(np.abs(codes) > 32767))
        samples = np.clip(codes, -32768, 32767).astype("<i2")
        seq = self.seq
        self.send_frame(
            KIND_WAVEFORM, samples, tag, t_trigger=t_trigger, fs_hz=self.rate,
            n_average=self.average, flags=int(clipped),
        )  # fmt: skip
        self.reply(tag, f"ok seq={seq}")


class RigEmulator:
    """The scanning rig — Marlin motion board and sensor controller — on ptys.

    Parameters
    ----------
    flavour : {"stock", "marlin2"}, default="stock"
        ``"stock"``: Anycubic's Marlin 1.1.0-RC8 (``M115`` prints nothing, no
        ``busy:``); ``"marlin2"``: Marlin 2.1.3 (``M115`` report with ``Cap:``
        lines, ``busy: processing`` keepalives during long commands).
    resend_ok : {"always", "never"} or None, default=None
        Whether ``ok`` follows ``Resend:``; ``None`` is ``"always"`` (both
        flavours); ``"never"`` plays the 2021-era Marlin 2.0.x.
    scene : Scene or None
        Object on the turntable (default :class:`Scene`).
    faults : Faults or None
        Faults to inject (default none).
    degrees_per_unit : float, default=1.0
        Turntable degrees per extruder unit (how the table is wired to E0).
    max_extrusion : float, default=600.0
        ``EXTRUDE_MAXLENGTH``: longer single E moves are refused (700 on 2.1).
    time_scale : float, default=0.0
        Factor on simulated durations (1 = real time).
    home_time : float, default=30.0
        Simulated duration of ``G28`` in s (before ``time_scale``).
    boot_delay : float, default=0.05
        Real seconds from a reset to ``start``.
    keepalive : float, default=2.0
        Real seconds between ``busy:`` lines (Marlin 2.1).
    laser_rate : float, default=10.0
        Laser repetition rate in Hz (simulated time per shot).
    temperature : float, default=20.0
        Air temperature in °C.
    seed : int or None, default=0
        Seeds the faults and the sensor noise.

    Attributes
    ----------
    motion_port, sensor_port : str
        Device paths to open.
    log : list of dict
        Every event: ``{"event", "text", "time", ...}``; ``"motion_exec"``
        entries carry the executed command and its line ``number``,
        ``"sensor_frame"`` entries the ``seq``, ``tag``, ``kind``, injected
        ``fault`` and payload ``crc``.
    """

    def __init__(
        self,
        flavour="stock",
        *,
        resend_ok=None,
        scene=None,
        faults=None,
        degrees_per_unit=1.0,
        max_extrusion=600.0,
        time_scale=0.0,
        home_time=30.0,
        boot_delay=0.05,
        keepalive=2.0,
        laser_rate=10.0,
        temperature=20.0,
        seed=0,
    ):
        if flavour not in FLAVOURS:
            raise ValueError(f"flavour must be one of {FLAVOURS}, got {flavour!r}.")
        if resend_ok not in (None, "always", "never"):
            raise ValueError(
                f"resend_ok must be 'always', 'never' or None, got {resend_ok!r}."
            )
        self.flavour = flavour
        self.scene = Scene() if scene is None else scene
        self.faults = Faults() if faults is None else faults
        self.degrees_per_unit = degrees_per_unit
        self.max_extrusion = max_extrusion
        self.time_scale = time_scale
        self.home_time = home_time
        self.boot_delay = boot_delay
        self.keepalive = keepalive
        self.laser_rate = laser_rate
        self.temperature = temperature
        self.rng = np.random.default_rng(seed)
        self.noise_rng = np.random.RandomState(seed)
        self.stopping = threading.Event()
        self.log = []
        self._lock = threading.Lock()
        self.position = [0.0, 0.0, 0.0, 0.0]
        self.table_units = 0.0  # E units the table has really turned
        self.moves = 0
        self._motion = _Marlin(self, flavour, resend_ok or "always")
        self._sensor = _SensorController(self)
        self.motion_port = self._motion.path
        self.sensor_port = self._sensor.path

    def __repr__(self):
        return (
            f"{type(self).__name__}(flavour={self.flavour!r}, "
            f"motion={self.motion_port!r}, sensor={self.sensor_port!r})"
        )

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def start(self):
        """Start serving both devices; returns self."""
        self._motion.start()
        self._sensor.start()
        return self

    def stop(self):
        """Stop serving and close the pseudo-terminals."""
        self.stopping.set()
        for device in (self._motion, self._sensor):
            if device.is_alive():
                device.join(timeout=2.0)
            device.close()

    def reset(self):
        """Inject a reset of the motion board (as a DTR pulse would)."""
        self._motion.reboot()

    def disconnect(self):
        """Close both ports, as if the USB cables were pulled."""
        self._motion.close()
        self._sensor.close()

    def record(self, event, text, **fields):
        """Append an event to :attr:`log` (thread-safe)."""
        entry = {"event": event, "text": text, "time": time.time(), **fields}
        with self._lock:
            self.log.append(entry)
        logger.debug("%s %s %s", event, text, fields or "")

    def events(self, event):
        """Log entries of one kind."""
        with self._lock:
            return [e for e in self.log if e["event"] == event]

    @property
    def angle(self):
        """Angle in rad the turntable has really turned (E moves that ran)."""
        return math.radians(self.table_units * self.degrees_per_unit)

    def distance(self):
        """Distance in mm the sensor sees at the current pose."""
        x, y, z, _ = self.position
        return self.scene.distance(x, y, z, self.angle)

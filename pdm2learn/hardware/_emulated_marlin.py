"""The emulated Marlin motion board: G-code, line numbers, planner, timing.

Marlin 1.1.0-RC8 (the stock Anycubic Chiron) or 2.1.3. Moves take the time
their feedrate implies (constant speed, no acceleration), times
``time_scale``; a ``G0``/``G1`` is queued in the planner buffer and answered
with ``ok`` at once unless the buffer is full, when ``ok`` waits for a block
to finish. ``M400`` answers when every queued move is done; ``G4`` dwells
after the queue drains; ``G28`` waits for the queue, then homes for
``home_time``. ``M114`` reports the position at the end of the queued moves
(Marlin's ``current_position``), never the true one: each move lands off its
target by the rig's positioning errors, which only the rendered waveforms
show.
"""

import math
import re
import time

import numpy as np

from pdm2learn.hardware._emulated_device import PtyDevice
from pdm2learn.hardware._emulated_planner import Planner
from pdm2learn.hardware._gcode import CHIRON_LIMITS, checksum

__all__ = ["FLAVOURS", "EmulatedMarlin"]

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


class EmulatedMarlin(PtyDevice):
    """Marlin 1.1 (stock Chiron) or 2.1 command processing, and the head's motion.

    Attributes
    ----------
    position : list of float
        Marlin's ``current_position`` (x, y, z, e): where the queued moves end.
    table_units : float
        Extruder units the turntable has been commanded to turn (E moves that
        were not refused), without its positioning error.
    planner : Planner
        The queued moves of the true pose.
    """

    packet_mode = True

    def __init__(self, rig, flavour, resend_ok):
        super().__init__(rig, "motion")
        self.flavour = flavour
        self.resend_ok = resend_ok
        self._rx = bytearray()
        self.boot_at = None
        self._storm = {}
        self.planner = Planner()
        self.position = [0.0, 0.0, 0.0, 0.0]
        self.table_units = 0.0
        # true = logical + offset + error: the offset is the logical origin
        # (moved by G92 and resets), the error the last move's landing error
        self._offset = np.zeros(3)
        self._stage_error = np.zeros(3)
        self._table_error = 0.0
        self._reset_state()

    def _reset_state(self):
        self.last_n = 0
        self.absolute = True
        self.absolute_e = True
        self.cold_ok = False
        self.homed = False
        self.feedrate = 50.0  # mm/s until a move sets F
        # The steppers stop where the head is; the firmware forgets where.
        true = self.planner.pose_at(time.monotonic())
        self.planner.stop(true)
        self._offset = true[:3] - self._stage_error
        self.position[:] = [0.0, 0.0, 0.0, 0.0]
        self.table_units = math.degrees(true[3] - self._table_error) / (
            self.rig.degrees_per_unit
        )

    def _true_target(self):
        """True pose the queued moves end at: commanded plus landing errors."""
        angle = math.radians(self.table_units * self.rig.degrees_per_unit)
        xyz = np.asarray(self.position[:3]) + self._offset + self._stage_error
        return np.array([*xyz, angle + self._table_error])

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
        self._wait_until(self.planner.end_time())
        self._wait_until(time.monotonic() + self.rig.home_time * self.rig.time_scale)
        axes = flags & set("XYZ") or set("XYZ")
        for i, axis in enumerate("XYZ"):
            if axis in axes:  # at the endstop: no offset, no landing error
                self.position[i] = self._offset[i] = self._stage_error[i] = 0.0
        self.planner.stop(self._true_target())
        self.homed = True

    def _G0(self, args, flags):
        return self._G1(args, flags)

    def _G1(self, args, flags):
        pos = self.position
        old = list(pos)
        for i, axis in enumerate("XYZ"):
            if axis in args:
                target = args[axis] if self.absolute else pos[i] + args[axis]
                low, high = CHIRON_LIMITS[axis.lower()]
                pos[i] = min(max(target, low), high)  # soft endstops clamp
        turned = 0.0
        if "E" in args:
            e = args["E"] if self.absolute_e else pos[3] + args["E"]
            delta = e - pos[3]
            if delta and not self.cold_ok:
                self.emit("echo: cold extrusion prevented")
            elif abs(delta) > self.rig.max_extrusion:
                self.emit("echo: too long extrusion prevented")
            else:
                turned = delta
            pos[3] = e
        if "F" in args:
            self.feedrate = args["F"] / 60.0
        dist = math.dist(old[:3], pos[:3])
        rate = self.feedrate
        duration = max(dist, abs(turned)) / rate if rate > 0 else 0.0
        # A full buffer holds the ok (and the serial input) until a block ends.
        self._wait_until(self.planner.slot_free_at(time.monotonic()))
        rng = self.rig.pose_rng
        if dist > 0:
            self._stage_error = self.rig.stage_std * rng.standard_normal(3)
        if turned:
            self.table_units += turned
            self._table_error = self.rig.theta_std * rng.standard_normal()
        self.planner.append(
            self._true_target(), duration * self.rig.time_scale, time.monotonic()
        )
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
        self._wait_until(self.planner.end_time())
        self._wait_until(time.monotonic() + seconds * self.rig.time_scale)

    def _G90(self, args, flags):
        self.absolute = self.absolute_e = True

    def _G91(self, args, flags):
        self.absolute = self.absolute_e = False

    def _G92(self, args, flags):
        """Set the logical position; the head does not move."""
        for i, axis in enumerate("XYZE"):
            if axis in args:
                if i < 3:
                    self._offset[i] += self.position[i] - args[axis]
                self.position[i] = args[axis]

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
        x, y, z, e = self.position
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
        self._wait_until(self.planner.end_time())

    def _M999(self, args, flags):
        """Restart after a stop (nothing to restart here)."""

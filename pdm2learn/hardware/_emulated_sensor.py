"""The emulated sensor controller: the STM32 digitiser of docs/protocol.md.

Each trigger renders one waveform of the rig's scene on a
:class:`~pdm2learn.simulation.VirtualSensor` at the rig's *true* pose when
the (first) laser shot fires: the head's real position in its queued moves
(so a scan that triggers before ``M400`` sees a moving head) and the table's
real angle, both including the motion board's positioning errors.
"""

import logging
import time
import zlib

import numpy as np

from pdm2learn.hardware._digitiser import LSB, RATES, SceneDigitiser
from pdm2learn.hardware._emulated_device import PtyDevice
from pdm2learn.hardware._frames import KIND_REPLY, KIND_WAVEFORM, encode_frame

__all__ = ["EmulatedSensorController"]

logger = logging.getLogger("pdm2learn.hardware.emulator")


class EmulatedSensorController(PtyDevice):
    """The STM32 digitiser speaking docs/protocol.md, on the virtual sensor."""

    LSB = LSB  # sensor units per ADC code
    RATES = RATES

    def __init__(self, rig):
        super().__init__(rig, "sensor")
        self._rx = bytearray()
        self.rate = 10_000_000
        self.length = 3200
        self.average = 1
        self.seq = 0
        self.booted = time.monotonic()
        self.digitiser = SceneDigitiser(rig.scene, rig.temperature)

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
        laser_period = 1.0 / self.rig.laser_rate
        first_shot = time.monotonic() + armed * laser_period * self.rig.time_scale
        if not self.sleep(laser_period * (self.average + armed)):
            return
        pose = self.rig.true_pose(first_shot)
        t_trigger = round((first_shot - self.booted) * 1e6)  # µs, first shot
        try:
            samples, clipped = self.digitiser.shoot(
                pose[:3], pose[3], self.rate, self.length, self.average,
                random_state=self.rig.noise_rng,
            )  # fmt: skip
        except ValueError as error:  # a scene that cannot render this pose
            logger.exception("scene %r cannot render %s", self.rig.scene, pose)
            self.reply(tag, f"error render {str(error)[:40]}")
            return
        seq = self.seq
        self.rig.record("sensor_pose", "", seq=seq, stage=pose[:3], theta=pose[3])
        self.send_frame(
            KIND_WAVEFORM, samples, tag, t_trigger=t_trigger, fs_hz=self.rate,
            n_average=self.average, flags=int(clipped),
        )  # fmt: skip
        self.reply(tag, f"ok seq={seq}")

"""The whole scanning rig on pseudo-terminals, backed by the virtual sensor.

:class:`RigEmulator` opens two pseudo-terminals — the Marlin motion board
(:mod:`._emulated_marlin`) and the sensor controller
(:mod:`._emulated_sensor`) — and serves them from background threads, so
pyserial (or any serial program) opens the printed device paths like
hardware. The sensor looks at a scene of :func:`pdm2learn.simulation.make_scene`.

**Reset on open.** A pseudo-terminal has no DTR line. The emulator puts the
motion board's master side in packet mode (``TIOCPKT``) and treats a flush of
the port's input queue — which pyserial performs on every ``open()`` — as the
DTR pulse: the board reboots, ignores input for ``boot_delay`` s (the
bootloader) and then prints ``start`` and its banner. :meth:`RigEmulator.reset`
injects a reset at any time.

Time is simulated: moves, homing, shots and the laser's repetition are scaled
by ``time_scale`` (``0`` runs as fast as possible, ``1`` in real time).
"""

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Self

import numpy as np

from pdm2learn._layout import THETA_STD
from pdm2learn.hardware._emulated_marlin import FLAVOURS, EmulatedMarlin
from pdm2learn.hardware._emulated_sensor import EmulatedSensorController
from pdm2learn.simulation import RigScene, make_scene

__all__ = ["Faults", "RigEmulator"]

logger = logging.getLogger("pdm2learn.hardware.emulator")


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
    scene : RigScene or str, default="aluminium_block"
        What the sensor looks at: a scene of
        :func:`~pdm2learn.simulation.make_scene` or its name (one of
        ``pdm2learn.simulation.SCENES``). Wire and angled-block scenes are
        rendered with the aperture beam model (slower, tens of ms a shot).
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
    stage_std : float, default=0.01
        Positioning error of the stage in mm per axis, drawn anew by every
        move that moves the stage.
    theta_std : float, default=8.73e-4
        Positioning error of the turntable in rad (0.05°), drawn anew by every
        move that turns it.
    seed : int or None, default=0
        Seeds the faults, the positioning errors and the sensor noise.

    Attributes
    ----------
    motion_port, sensor_port : str
        Device paths to open.
    log : list of dict
        Every event: ``{"event", "text", "time", ...}``; ``"motion_exec"``
        entries carry the executed command and its line ``number``,
        ``"sensor_frame"`` entries the ``seq``, ``tag``, ``kind``, injected
        ``fault`` and payload ``crc``; ``"sensor_pose"`` entries the true
        ``stage`` (mm) and ``theta`` (rad) a waveform ``seq`` was rendered at.
    """

    def __init__(
        self,
        flavour="stock",
        *,
        resend_ok=None,
        scene="aluminium_block",
        faults=None,
        degrees_per_unit=1.0,
        max_extrusion=600.0,
        time_scale=0.0,
        home_time=30.0,
        boot_delay=0.05,
        keepalive=2.0,
        laser_rate=10.0,
        temperature=20.0,
        stage_std=0.01,
        theta_std=THETA_STD,
        seed=0,
    ):
        if flavour not in FLAVOURS:
            raise ValueError(f"flavour must be one of {FLAVOURS}, got {flavour!r}.")
        if resend_ok not in (None, "always", "never"):
            raise ValueError(
                f"resend_ok must be 'always', 'never' or None, got {resend_ok!r}."
            )
        self.flavour = flavour
        if isinstance(scene, str):
            scene = make_scene(scene)
        elif not isinstance(scene, RigScene):
            raise ValueError(
                "scene must be a RigScene or the name of one (see "
                f"pdm2learn.simulation.SCENES), got {scene!r}."
            )
        self.scene = scene
        self.faults = Faults() if faults is None else faults
        self.degrees_per_unit = degrees_per_unit
        self.max_extrusion = max_extrusion
        self.time_scale = time_scale
        self.home_time = home_time
        self.boot_delay = boot_delay
        self.keepalive = keepalive
        self.laser_rate = laser_rate
        self.temperature = temperature
        self.stage_std = stage_std
        self.theta_std = theta_std
        self.rng = np.random.default_rng(seed)
        self.pose_rng = np.random.default_rng(None if seed is None else seed + 1)
        self.noise_rng = np.random.RandomState(seed)
        self.stopping = threading.Event()
        self.log = []
        self._lock = threading.Lock()
        self.moves = 0
        self._motion = EmulatedMarlin(self, flavour, resend_ok or "always")
        self._sensor = EmulatedSensorController(self)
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

    def start(self) -> Self:
        """Start serving both devices; returns self."""
        self._motion.start()
        self._sensor.start()
        return self

    def stop(self) -> None:
        """Stop serving and close the pseudo-terminals."""
        self.stopping.set()
        for device in (self._motion, self._sensor):
            if device.is_alive():
                device.join(timeout=2.0)
            device.close()

    def reset(self) -> None:
        """Inject a reset of the motion board (as a DTR pulse would)."""
        self._motion.reboot()

    def disconnect(self) -> None:
        """Close both ports, as if the USB cables were pulled."""
        self._motion.close()
        self._sensor.close()

    def record(self, event, text, **fields) -> None:
        """Append an event to :attr:`log` (thread-safe)."""
        entry = {"event": event, "text": text, "time": time.time(), **fields}
        with self._lock:
            self.log.append(entry)
        logger.debug("%s %s %s", event, text, fields or "")

    def events(self, event) -> list:
        """Log entries of one kind."""
        with self._lock:
            return [e for e in self.log if e["event"] == event]

    @property
    def angle(self):
        """Commanded turntable angle in rad (E moves not refused), without error."""
        return math.radians(self._motion.table_units * self.degrees_per_unit)

    def true_pose(self, t=None) -> np.ndarray:
        """True head position (mm) and table angle (rad) at ``time.monotonic()`` t.

        Returns
        -------
        pose : ndarray of shape (4,)
            ``x, y, z, theta``: where the moving head is (positioning errors
            included), which the emulator never reports over serial.
        """
        return self._motion.planner.pose_at(time.monotonic() if t is None else t)

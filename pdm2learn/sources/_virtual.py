"""The simulated rig in-process: the scanner drives virtual devices, no serial."""

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from pdm2learn._layout import THETA_STD
from pdm2learn.sources._base import Source

if TYPE_CHECKING:
    from pdm2learn.hardware import Scanner

__all__ = ["VirtualRig"]


class _Pose:
    """Where the rig truly is: the commanded pose plus the last moves' landing errors.

    Like the emulated motion board, every move that moves the stage draws a
    new stage error (mm per axis) and every turn a new table error (rad);
    homing puts the stage on its endstops, without error. Only the rendered
    waveforms see the errors: the read-back is the commanded pose.
    """

    def __init__(self, stage_std, theta_std, seed):
        self.stage_std = stage_std
        self.theta_std = theta_std
        # The emulator's seeding: poses from seed + 1, the noise from seed.
        self.rng = np.random.default_rng(None if seed is None else seed + 1)
        self.stage = np.zeros(3)  # commanded, mm
        self.stage_error = np.zeros(3)
        self.angle = 0.0  # commanded, rad
        self.angle_error = 0.0

    def true_stage(self):
        return self.stage + self.stage_error

    def true_angle(self):
        return self.angle + self.angle_error


class _Motion:
    """The stage: moves arrive at once at their target, off by the landing error."""

    is_open = False

    def __init__(self, pose):
        self.pose = pose
        self.firmware = {}
        self.banner = ["pdm2learn virtual rig (in-process, no firmware)"]

    def connect(self):
        self.is_open = True

    def home(self):
        self.pose.stage[:] = 0.0
        self.pose.stage_error[:] = 0.0

    def move_to(self, x=None, y=None, z=None, feedrate=None):
        from pdm2learn.hardware._gcode import check_feedrate, check_target

        target = self.pose.stage.copy()
        for i, (axis, value) in enumerate((("x", x), ("y", y), ("z", z))):
            if value is not None:
                check_target(axis, value)
                target[i] = value
        if feedrate is not None:
            check_feedrate(feedrate)
        pose = self.pose
        if np.any(target != pose.stage):
            pose.stage = target
            pose.stage_error = pose.stage_std * pose.rng.standard_normal(3)

    def position(self):
        from pdm2learn.hardware import Position

        x, y, z = (float(v) for v in self.pose.stage)
        # The extruder wiring's read-back: E in degrees of table angle.
        return Position(x, y, z, math.degrees(self.pose.angle))

    def close(self):
        self.is_open = False


class _Table:
    """Turntable backend: turns at once to the commanded angle, off by its error."""

    def __init__(self, pose):
        self.pose = pose

    def setup(self, angle):
        """Declare the angle (rad): the table stands there, as the operator says."""
        self.pose.angle = float(angle)

    def rotate_to(self, angle):
        pose = self.pose
        if angle != pose.angle:
            pose.angle = float(angle)
            pose.angle_error = pose.theta_std * pose.rng.standard_normal()

    def angle_from(self, position):
        return self.pose.angle


class _Sensor:
    """The sensor controller: renders the scene at the true pose, digitised to codes."""

    is_open = False

    def __init__(self, pose, scene, temperature, seed):
        from pdm2learn.hardware._digitiser import LSB, SceneDigitiser

        self.pose = pose
        self.digitiser = SceneDigitiser(scene, temperature)
        self.noise = np.random.RandomState(seed)
        self.info = {"model": "PDM2-DAQ-VIRTUAL", "firmware": "virtual",
                     "lsb": f"{LSB:.9g}", "max_samples": "65536"}  # fmt: skip
        self.rate, self.length, self.average = 10_000_000, 3200, 1
        self.seq = 0
        self.booted = time.monotonic()

    def open(self):
        self.is_open = True
        return self.info

    def set_sample_rate(self, fs):
        from pdm2learn.hardware import SensorError
        from pdm2learn.hardware._digitiser import RATES

        if not RATES[0] <= round(fs) <= RATES[1]:
            raise SensorError(
                f"the virtual sensor controller samples at {RATES[0]:g} to "
                f"{RATES[1]:g} Hz, not fs={fs!r}; choose a rate in that range."
            )
        self.rate = round(fs)
        return float(self.rate)

    def set_record_length(self, n_samples):
        if int(n_samples) != n_samples or not 16 <= n_samples <= 65536:
            raise ValueError(
                f"n_samples must be an integer from 16 to 65536, got {n_samples!r}."
            )
        self.length = int(n_samples)
        return self.length

    def set_averaging(self, n_average):
        if int(n_average) != n_average or not 1 <= n_average <= 1024:
            raise ValueError(
                f"n_average must be an integer from 1 to 1024, got {n_average!r}."
            )
        self.average = int(n_average)
        return self.average

    def temperature(self):
        return self.digitiser.temperature

    def acquire(self, software_trigger=True, timeout=None):
        from pdm2learn.hardware import SensorError, Waveform

        fired = time.monotonic()
        stage, theta = self.pose.true_stage(), self.pose.true_angle()
        try:
            samples, clipped = self.digitiser.shoot(
                stage, theta, self.rate, self.length, self.average,
                random_state=self.noise,
            )  # fmt: skip
        except ValueError as error:
            raise SensorError(
                f"the scene {self.digitiser.scene.name!r} cannot render the head "
                f"at {np.round(stage, 3).tolist()} mm, table at {theta:.4f} rad: "
                f"{error}"
            ) from error
        seq, self.seq = self.seq, (self.seq + 1) % (1 << 32)
        return Waveform(
            samples=samples, fs=float(self.rate), seq=seq,
            t_trigger=fired - self.booted, t_host=time.time(),
            n_average=self.average, clipped=clipped,
        )  # fmt: skip

    def close(self):
        self.is_open = False


class VirtualRig(Source):
    """The simulated rig without serial: the scanner drives in-process devices.

    The same :class:`~pdm2learn.hardware.Scanner` as for the rig runs the
    plan (so the scan file has the same shot table, lock, checksums and
    resume), on a stage and turntable that arrive at once where they are sent
    — off by seeded positioning errors the read-back never shows — and a
    sensor controller that renders the scene at that true pose and digitises
    it exactly as the emulator's does. Much faster than
    :class:`~pdm2learn.sources.EmulatedRig` (no pseudo-terminals, no G-code),
    it skips the serial path: use the emulated rig to test that path.

    Parameters
    ----------
    scene : str or RigScene, default="aluminium_block"
        What stands on the turntable (``pdm2learn.simulation.SCENES``).
    seed : int or None, default=0
        Seeds the positioning errors and the sensor noise.
    stage_std : float, default=0.01
        Positioning error of the stage in mm per axis, drawn anew by every
        move that moves it.
    theta_std : float, default=8.73e-4
        Positioning error of the turntable in rad (0.05°), drawn anew by every
        turn.
    temperature : float, default=20.0
        Air temperature in °C.
    **settings
        Acquisition settings of :class:`~pdm2learn.hardware.Scanner`
        (``fs``, ``n_samples``, ``n_average``, ``shots_per_point`` …).
    """

    capabilities = frozenset({"scene", "resume"})

    def __init__(self, scene="aluminium_block", *, seed=0, stage_std=0.01,
                 theta_std=THETA_STD, temperature=20.0,
                 **settings):  # fmt: skip
        self.scene = scene
        self.seed = seed
        self.stage_std = stage_std
        self.theta_std = theta_std
        self.temperature = temperature
        self.settings = settings
        self._scanner = None
        self._built_scene = None

    def __repr__(self):
        name = self.scene if isinstance(self.scene, str) else self.scene.name
        return f"{type(self).__name__}({name!r})"

    def _scene(self):
        """The scene object (built once from its name)."""
        from pdm2learn.simulation import RigScene, make_scene

        if self._built_scene is None:
            if isinstance(self.scene, str):
                self._built_scene = make_scene(self.scene)
            elif isinstance(self.scene, RigScene):
                self._built_scene = self.scene
            else:
                raise ValueError(
                    "scene must be a RigScene or the name of one (see "
                    f"pdm2learn.simulation.SCENES), got {self.scene!r}."
                )
        return self._built_scene

    def scanner(self) -> "Scanner":
        if self._scanner is None:
            from pdm2learn.hardware import Scanner, Turntable

            pose = _Pose(self.stage_std, self.theta_std, self.seed)
            sensor = _Sensor(pose, self._scene(), self.temperature, self.seed)
            self._scanner = Scanner(
                _Motion(pose), sensor, Turntable(_Table(pose)),
                provenance=self.metadata(), **self.settings,
            )  # fmt: skip
        return self._scanner

    def metadata(self) -> dict:
        return {"source": "virtual", "scene": self._scene().to_dict()}

    def close(self) -> None:
        if self._scanner is not None:
            self._scanner.motion.close()
            self._scanner.sensor.close()
            self._scanner = None

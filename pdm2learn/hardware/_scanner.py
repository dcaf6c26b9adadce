"""The hardware source: runs a scan plan on the rig, shot by shot, to disk."""

import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sklearn.utils import Bunch

from pdm2learn.hardware._gcode import check_feedrate
from pdm2learn.hardware._plans import LABEL_BYTES, ScanPlan
from pdm2learn.hardware._sensor_link import Waveform

__all__ = ["Scanner", "Shot"]

logger = logging.getLogger("pdm2learn.hardware.scanner")


@dataclass(frozen=True)
class Shot:
    """One recorded shot.

    Attributes
    ----------
    shot, point, repeat : int
        Index of the shot in the scan, of its plan point, and of the shot at
        that point.
    plan : dict
        The plan point's columns of the shot table (``kind``, ``frame``,
        ``row``, ``slice``, commanded ``target_sx`` … ``target_theta``,
        ``distance``, ``label``: :meth:`ScanPlan.point`).
    position : ndarray (3,)
        Stage position read back (``M400`` then ``M114``) in mm.
    angle : float
        Turntable angle read back in rad.
    waveform : Waveform
        What the sensor controller delivered: ADC codes (``samples``), sample
        rate, sequence number, trigger and host times, averaging, clipping and
        the frames lost on the link meanwhile (``lost``).
    """

    shot: int
    point: int
    repeat: int
    plan: dict
    position: np.ndarray
    angle: float
    waveform: Waveform

    def record(self) -> dict:
        """The shot as a row of the shot table (docs/shots.md) plus its waveform."""
        sx, sy, sz = (float(v) for v in self.position)
        wave = self.waveform
        return {
            "shot": self.shot, "point": self.point, "repeat": self.repeat,
            **self.plan, "sx": sx, "sy": sy, "sz": sz, "theta": float(self.angle),
            "seq": wave.seq, "t_trigger": wave.t_trigger, "t_host": wave.t_host,
            "n_average": wave.n_average, "clipped": wave.clipped,
            "waveforms": wave.samples,
        }  # fmt: skip


class Scanner:
    """Runs scan plans on the rig: move, wait, read back, trigger, record.

    For each plan point the scanner turns the table (if the angle changed),
    moves the stage, waits for the motion to finish and reads the position back
    (``M400``, ``M114``), waits ``settle`` s and acquires ``shots_per_point``
    averaged waveforms.

    Parameters
    ----------
    motion : GcodeMotion
    sensor : SensorLink
    turntable : Turntable or None
    fs : float, default=10e6
        Requested sample rate in Hz.
    n_samples : int, default=3200
        Samples per waveform.
    n_average : int, default=1
        Shots the controller averages into each waveform.
    shots_per_point : int, default=1
        Waveforms recorded at each point.
    feedrate : float, default=50.0
        Stage speed in mm/s.
    settle : float, default=0.0
        Seconds to wait after arriving before the first shot.
    home : bool, default=True
        Home the stage (``G28``) at the start of every scan and resume.
    software_trigger : bool, default=True
        ``TRIG`` the controller (true) or ``ARM`` it for the laser's hardware
        trigger (false).
    temperature : float or None, default=None
        Air temperature in °C to record if the controller has no sensor.
    provenance : dict or None, default=None
        What made the scans, recorded in every file (JSON-able): the source's
        name and, for a simulated scene, the scene with its truth.
    """

    def __init__(
        self, motion, sensor, turntable=None, *, fs=10e6, n_samples=3200,
        n_average=1, shots_per_point=1, feedrate=50.0, settle=0.0, home=True,
        software_trigger=True, temperature=None, provenance=None,
    ):  # fmt: skip
        if int(shots_per_point) != shots_per_point or shots_per_point < 1:
            raise ValueError(
                f"shots_per_point must be an integer >= 1, got {shots_per_point!r}."
            )
        self.motion = motion
        self.sensor = sensor
        self.turntable = turntable
        self.fs = fs
        self.n_samples = n_samples
        self.n_average = n_average
        self.shots_per_point = int(shots_per_point)
        self.feedrate = feedrate
        self.settle = settle
        self.home = home
        self.software_trigger = software_trigger
        self.temperature = temperature
        self.provenance = provenance
        self.metadata = {}

    def __repr__(self):
        return f"{type(self).__name__}({self.motion!r}, {self.sensor!r})"

    def n_shots(self, plan) -> int:
        """Shots a plan takes."""
        return len(plan) * self.shots_per_point

    def prepare(self, angle=0.0) -> dict:
        """Connect, home, declare the table's ``angle`` (rad), configure the sensor.

        Returns
        -------
        metadata : dict
            What a scan file records about the rig.
        """
        if not self.motion.is_open:
            self.motion.connect()
        if self.home:
            self.motion.home()
        if self.turntable is not None:
            self.turntable.setup(angle)
        if not self.sensor.is_open:
            self.sensor.open()
        fs = self.sensor.set_sample_rate(self.fs)
        self.sensor.set_record_length(self.n_samples)
        self.sensor.set_averaging(self.n_average)
        temperature = self.sensor.temperature()
        from pdm2learn import __version__

        self.metadata = {
            "fs": fs,
            "n_samples": int(self.n_samples),
            "n_average": int(self.n_average),
            "waveform_scale": float(self.sensor.info.get("lsb", 1.0)),
            "temperature": self.temperature if temperature is None else temperature,
            "sensor": dict(self.sensor.info),
            "motion_firmware": dict(self.motion.firmware)
            or {"banner": self.motion.banner},
            "software_version": __version__,
        }
        return self.metadata

    def scan(self, plan, start=0, angle=0.0, indices=None) -> Iterator[Shot]:
        """Run ``plan`` from shot ``start``; yield each :class:`Shot` as it comes.

        ``angle`` (rad) is where the table stands now (0 for a new scan).
        ``indices`` (ascending shot indices), if given, are the shots taken
        instead of ``start`` onwards: a resume re-records the missing ones.
        """
        if not isinstance(plan, ScanPlan):
            raise TypeError(f"plan must be a ScanPlan, got {type(plan).__name__}.")
        self.prepare(angle)
        spp = self.shots_per_point
        if indices is None:
            indices = range(start, self.n_shots(plan))
        here, here_point = None, None
        for index in indices:
            point, repeat = divmod(int(index), spp)
            if point != here_point:
                here, here_point = self._go(plan, point), point
            position, read_angle = here
            yield Shot(
                shot=index, point=point, repeat=repeat, plan=plan.point(point),
                position=position, angle=read_angle,
                waveform=self.sensor.acquire(software_trigger=self.software_trigger),
            )  # fmt: skip

    def _go(self, plan, point):
        target_angle = float(plan.angles[point])
        if self.turntable is not None and target_angle != self.turntable.angle:
            self.turntable.rotate_to(target_angle)
        x, y, z = plan.targets[point]
        self.motion.move_to(x=x, y=y, z=z, feedrate=self.feedrate)
        pos = self.motion.position()
        angle = (
            self.turntable.angle_from(pos)
            if self.turntable is not None
            else target_angle
        )
        if self.settle:
            time.sleep(self.settle)
        return np.array([pos.x, pos.y, pos.z]), angle

    def acquire(self, plan, path, resume=False, progress=None, salvage=False,
                on_shot=None) -> Bunch:  # fmt: skip
        """Run ``plan``, appending every shot to the scan file ``path``.

        Each shot is written with its checksum and flushed as it arrives, so
        an interruption (Ctrl-C, a lost device, a killed process) leaves a
        valid file with every completed shot. The file's write lock is held
        from the start to the end, so a second scan or resume of the same
        path is refused at once. ``resume=True`` continues from what the file
        holds, and only with the same acquisition: the plan, ``fs``,
        ``n_samples``, ``n_average``, ``shots_per_point`` and the sensor's
        sample rate and volts per code must match the file's. Every planned
        shot the file does not hold (its ``shot`` column says which it holds)
        is recorded, in plan order, after those it holds.

        Parameters
        ----------
        plan : ScanPlan
        path : str or Path
        resume : bool, default=False
            Continue an existing file; without it an existing file is an error.
        progress : callable or None
            Called as ``progress(done, total)`` after every shot is flushed
            (``done``: shots in the file).
        salvage : bool, default=False
            On resume, a damaged file (torn, zeroed or truncated shots) is
            rewritten with only its intact shots, under the write lock and
            without a moment where neither the old nor the new file is
            complete (see ``ScanWriter.open``); the dropped shots are then
            recorded again with the others missing.
        on_shot : callable or None
            Called as ``on_shot(shot, attrs)`` after every shot is flushed,
            with the :class:`Shot` and the scan file's metadata (``fs``,
            ``waveform_scale``, ``plan`` …), e.g. by a live view
            (:class:`pdm2learn.interop.LiveView`).

        Returns
        -------
        summary : Bunch
            ``path``, ``n_shots`` (planned), ``n_recorded`` (in the file),
            ``lost_frames`` (seq numbers lost during this run) and ``complete``.

        Raises
        ------
        FileExistsError
            ``path`` exists and ``resume`` is false.
        ValueError
            On resume, the file was recorded with other settings (each
            difference is named).
        pdm2learn.datasets.ScanFileDamaged
            On resume, the file is damaged and ``salvage`` is false (or its
            structures are lost); nothing is appended to it.
        pdm2learn.datasets.ScanFileInUse
            Another process is writing ``path``.
        """
        from pdm2learn.datasets._scan import ScanLock, ScanWriter

        path = Path(path)
        total = self.n_shots(plan)
        check_feedrate(self.feedrate)  # before the rig is homed, not at the first move
        if not path.parent.is_dir():
            raise ValueError(
                f"cannot write {path}: the folder {path.parent} does not exist; "
                "create it or choose another output path."
            )
        with ScanLock(path) as lock:
            writer, todo, angle = None, range(total), 0.0
            if path.exists():
                if not resume:
                    raise FileExistsError(
                        f"{path} exists; pass resume=True to continue it or "
                        "choose another path."
                    )
                writer = ScanWriter.open(path, lock=lock, salvage=salvage)
                try:
                    self._check_same(path, writer.attrs, self._requested(plan))
                    self._check_fields(path, writer)
                except BaseException:
                    writer.close()
                    raise
                if len(writer):
                    todo = np.setdiff1d(todo, writer.column("shot"))
                    angle = float(writer.column("theta")[-1])
            lost, attrs = [], None
            try:
                # A complete file has nothing left to do: the rig is not touched.
                shots = self.scan(plan, angle=angle, indices=todo) if len(todo) else ()
                for shot in shots:
                    if writer is None:
                        writer = ScanWriter(
                            path, self._fields(), self._attrs(plan), lock=lock
                        )
                    elif shot.shot == todo[0]:  # the sensor is configured now
                        self._check_same(path, writer.attrs, self._measured())
                    writer.append(shot.record(), shot.waveform.lost)
                    lost.extend(shot.waveform.lost)
                    if progress is not None:
                        progress(len(writer), total)
                    if on_shot is not None:
                        attrs = attrs or writer.attrs  # read once: they stay
                        on_shot(shot, attrs)
                n_recorded = len(writer) if writer is not None else 0
            finally:
                if writer is not None:
                    writer.close()
        return Bunch(
            path=path, n_shots=total, n_recorded=n_recorded, lost_frames=lost,
            complete=n_recorded == total,
        )  # fmt: skip

    def _requested(self, plan):
        """The settings that define the data, as this scanner was given them."""
        return {
            "plan": plan.to_json(),
            "fs_requested": float(self.fs),
            "n_samples": int(self.n_samples),
            "n_average": int(self.n_average),
            "shots_per_point": self.shots_per_point,
        }

    def _measured(self):
        """The settings that define the data, as the sensor reports them."""
        return {key: self.metadata[key] for key in ("fs", "waveform_scale")}

    @staticmethod
    def _check_same(path, stored, settings):
        """Raise ValueError naming every setting that differs from the file's."""
        differences = []
        for key, now in settings.items():
            if key not in stored:  # a file from before this setting was kept
                continue
            before = stored[key]
            if key == "plan":
                if ScanPlan.from_json(before) != ScanPlan.from_json(now):
                    differences.append(
                        f"plan: file {ScanPlan.from_json(before)!r}, "
                        f"now {ScanPlan.from_json(now)!r}"
                    )
            elif not np.isclose(float(before), float(now), rtol=1e-9, atol=0.0):
                unit = {"fs": " Hz", "fs_requested": " Hz",
                        "waveform_scale": " V/code"}.get(key, "")  # fmt: skip
                differences.append(
                    f"{key}: file {_number(before)}{unit}, now {_number(now)}{unit}"
                )
        if differences:
            raise ValueError(
                f"{path} was recorded with other settings ({'; '.join(differences)}); "
                "resume it with the settings it was started with "
                "(datasets.load_scan(path).attrs) or start a new file."
            )

    def _check_fields(self, path, writer):
        """Refuse to append shot-table rows to a file with other per-shot fields."""
        missing = sorted(set(self._fields()) - set(writer.fields))
        if missing:
            raise ValueError(
                f"{path} was written by an older pdm2learn without the shot "
                f"table's {', '.join(missing)}; it can be read (load_scan) but "
                "not continued: record the rest into a new file."
            )

    def _fields(self):
        n = int(self.n_samples)
        # The shot table's columns (docs/shots.md), then the waveforms.
        return {
            "shot": ("i8", ()), "point": ("i8", ()), "repeat": ("i4", ()),
            "kind": ("S8", ()), "frame": ("i4", ()), "row": ("i4", ()),
            "slice": ("i4", ()), "target_sx": ("f8", ()), "target_sy": ("f8", ()),
            "target_sz": ("f8", ()), "target_theta": ("f8", ()),
            "distance": ("f8", ()), "label": (f"S{LABEL_BYTES}", ()), "sx": ("f8", ()),
            "sy": ("f8", ()), "sz": ("f8", ()), "theta": ("f8", ()),
            "seq": ("u4", ()), "t_trigger": ("f8", ()), "t_host": ("f8", ()),
            "n_average": ("u2", ()), "clipped": ("?", ()),
            "waveforms": ("i2", (n,)),
        }  # fmt: skip

    def _attrs(self, plan):
        return {
            **self.metadata,
            **self._requested(plan),
            "n_planned": self.n_shots(plan),
            "feedrate": self.feedrate,
            "source": "scanner",
            **(self.provenance or {}),
        }


def _number(value):
    """A setting's value for a message: integers without a decimal point."""
    value = float(value)
    return str(int(value)) if value.is_integer() else f"{value:.9g}"

"""Playing a recorded scan file back through the scanner, as if it were the rig."""

from typing import TYPE_CHECKING

import numpy as np

from pdm2learn.sources._base import Source

if TYPE_CHECKING:
    from pdm2learn.hardware import Scanner

__all__ = ["ReplayRig"]


class _Tape:
    """The recorded shots, by shot number, and the shot the devices are at."""

    def __init__(self, data, path):
        self.path = path
        self.data = data
        shots = data.shots
        self.rows = {int(s): i for i, s in enumerate(shots["shot"])}
        self.shots = shots
        self.cursor = 0

    def row(self):
        if self.cursor not in self.rows:
            from pdm2learn.hardware import SensorError

            raise SensorError(
                f"the recording {self.path} holds no shot {self.cursor} (it has "
                f"{len(self.rows)}); replay a complete scan or stop earlier."
            )
        return self.rows[self.cursor]


class _Motion:
    """The stage as recorded: every move arrives where the file says it did."""

    is_open = False

    def __init__(self, tape):
        self.tape = tape
        self.firmware = dict(tape.data.attrs.get("motion_firmware") or {})
        self.banner = "replay"

    def connect(self):
        self.is_open = True

    def home(self):
        """Nothing moves."""

    def move_to(self, x=None, y=None, z=None, feedrate=None):
        """Nothing moves: the read-back comes from the file."""

    def position(self):
        from pdm2learn.hardware import Position

        shot = self.tape.shots.iloc[self.tape.row()]
        return Position(float(shot.sx), float(shot.sy), float(shot.sz), 0.0)

    def close(self):
        self.is_open = False


class _Table:
    """Turntable backend reading the recorded angle back."""

    def __init__(self, tape):
        self.tape = tape

    def setup(self, angle):
        """Nothing turns."""

    def rotate_to(self, angle):
        """Nothing turns."""

    def angle_from(self, position):
        return float(self.tape.shots["theta"].iloc[self.tape.row()])


class _Sensor:
    """The sensor controller as recorded: each trigger returns the next waveform."""

    is_open = False

    def __init__(self, tape):
        self.tape = tape
        attrs = tape.data.attrs
        self.info = {**(attrs.get("sensor") or {}),
                     "lsb": float(attrs.get("waveform_scale", 1.0))}  # fmt: skip
        self.fs = float(tape.data.fs)

    def open(self):
        self.is_open = True
        return self.info

    def set_sample_rate(self, fs):
        return self.fs

    def set_record_length(self, n_samples):
        recorded = self.tape.data.waveforms.shape[1]
        if int(n_samples) != recorded:
            raise ValueError(
                f"the recording has {recorded} samples per waveform, not {n_samples}."
            )

    def set_averaging(self, n_average):
        """The recording's averaging is what it is."""

    def temperature(self):
        return self.tape.data.attrs.get("temperature")

    def acquire(self, software_trigger=True, timeout=None):
        from pdm2learn.hardware import Waveform

        i = self.tape.row()
        shot = self.tape.shots.iloc[i]
        samples = np.asarray(self.tape.data.waveforms.raw[i], dtype="<i2")
        self.tape.cursor += 1
        return Waveform(
            samples=samples, fs=self.fs, seq=int(shot.get("seq", i)),
            t_trigger=float(shot.get("t_trigger", 0.0)),
            t_host=float(shot.get("t_host", 0.0)),
            n_average=int(shot.get("n_average", 1)),
            clipped=bool(shot.get("clipped", False)),
        )  # fmt: skip

    def close(self):
        self.is_open = False


class ReplayRig(Source):
    """A recorded scan file played back through the scanner as if it were the rig.

    Every move arrives where the file says the stage did, every trigger
    returns the next recorded waveform, so a replay runs the acquisition code
    of a real scan — the file it writes has the recording's shots, pose and
    settings (use it to re-record an old file in the current format, or to
    test a pipeline on a lab's data through ``pdm2 scan``).

    Parameters
    ----------
    path : str or Path
        The recorded scan file (checked by ``load_scan``).

    Attributes
    ----------
    plan : ScanPlan
        The recording's plan: replays run it (or a plan equal to it).
    """

    capabilities = frozenset({"replay", "resume"})

    def __init__(self, path):
        self.path = path
        self._data = None
        self._scanner = None

    def __repr__(self):
        return f"{type(self).__name__}({str(self.path)!r})"

    @property
    def data(self):
        if self._data is None:
            from pdm2learn.datasets import load_scan

            self._data = load_scan(self.path)
        return self._data

    @property
    def plan(self):
        from pdm2learn.hardware import ScanPlan

        if "plan" not in self.data.attrs:
            raise ValueError(f"{self.path} records no plan: it cannot be replayed.")
        return ScanPlan.from_json(self.data.attrs["plan"])

    def scanner(self) -> "Scanner":
        if self._scanner is None:
            from pdm2learn.hardware import Scanner, Turntable

            class _ReplayScanner(Scanner):
                def scan(self, plan, start=0, angle=0.0, indices=None):
                    if indices is None:
                        indices = range(start, self.n_shots(plan))
                    # One shot at a time, so that the devices read the
                    # recording at that shot (in-process: preparing is free).
                    for index in indices:
                        tape.cursor = int(index)
                        yield from super().scan(plan, angle=angle, indices=[index])

            tape = _Tape(self.data, self.path)
            attrs = self.data.attrs
            self._scanner = _ReplayScanner(
                _Motion(tape), _Sensor(tape), Turntable(_Table(tape)),
                fs=float(attrs.get("fs_requested", self.data.fs)),
                n_samples=self.data.waveforms.shape[1],
                n_average=int(attrs.get("n_average", 1)),
                shots_per_point=int(attrs.get("shots_per_point", 1)),
                home=False, provenance=self.metadata(),
            )  # fmt: skip
        return self._scanner

    def metadata(self) -> dict:
        recorded = {k: self.data.attrs[k] for k in ("scene",) if k in self.data.attrs}
        return {"source": "replay", "replayed": str(self.path), **recorded}

    def close(self) -> None:
        if self._data is not None:
            self._data.file.close()
            self._data = None
            self._scanner = None

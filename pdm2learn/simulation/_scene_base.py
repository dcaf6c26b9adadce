"""What every rig scene shares: the hidden pose, the truth, the JSON form.

A scene is what the sensor looks at on the scanning rig: objects on the
turntable, whose axis (``n`` through ``center``) and the sensor's beam
direction ``v`` in the stage frame are hidden from the algorithms. It renders
the waveform of one shot from the *true* head position and table angle; the
emulated or virtual rig adds its positioning errors before it asks.
"""

import abc
import inspect

import numpy as np

from pdm2learn import _layout
from pdm2learn.simulation._rig import _rotation, _unit
from pdm2learn.simulation._scaled_shots import scaled_shots
from pdm2learn.simulation._scene import _SILENT, MAX_RANGE

__all__ = ["RigScene", "background", "sensor_frame"]


def _jsonable(value):
    """Arrays and tuples as lists, recursively, so ``json.dumps`` takes it."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray | list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def background(sensor, rng):
    """A shot that hits nothing in range: the sensor's reverberation and noise."""
    return scaled_shots(sensor, [MAX_RANGE], _SILENT, [0.0], [0.0], rng)[0]


def sensor_frame(v):
    """Rows x, y, z of the sensor frame in stage coordinates.

    ``z`` is the beam ``v``; ``x`` is the stage X axis made perpendicular to
    it; ``y = z × x`` (about stage −Z for a beam along +Y).
    """
    z = _unit(v)
    x = _unit(np.array([1.0, 0.0, 0.0]) - z[0] * z)
    return np.array([x, np.cross(z, x), z])


class RigScene(abc.ABC):
    """Base of the rig scenes: hidden pose, truth and JSON description.

    Parameters
    ----------
    v, n : array-like of shape (3,)
        True beam direction and turntable axis in the stage frame.
    center : array-like of shape (3,)
        A point of the true axis in mm.

    Attributes
    ----------
    beam : {"formula", "aperture"}
        The sensor beam model :meth:`render` needs: ``"aperture"`` scenes
        (wires, tilted surfaces) need ``VirtualSensor(aperture=FocusedAperture())``.
    """

    beam = "formula"
    _fixed = ()  # constructor parameters that the scene's name determines

    def __init__(self, v=_layout.V, n=_layout.N, center=_layout.CENTER):
        self.v = v
        self.n = n
        self.center = center

    @property
    @abc.abstractmethod
    def name(self):
        """The scene's name, one of ``SCENES``."""

    @property
    def pose(self):
        """Unit ``v``, ``n`` and the axis point ``center`` in the gauge ``z = 0``."""
        v, n = _unit(self.v), _unit(self.n)
        center = np.asarray(self.center, dtype=float)
        return v, n, center - center[2] / n[2] * n

    @property
    def truth(self):
        """Ground truth of a scan of this scene: ``v``, ``n``, ``center`` and more."""
        v, n, center = self.pose
        return {"v": v, "n": n, "center": center, **self._truth()}

    def _truth(self):
        return {}

    def get_params(self) -> dict:
        """Constructor parameters, as given."""
        names = inspect.signature(type(self).__init__).parameters
        return {k: getattr(self, k) for k in names if k != "self"}

    def to_dict(self) -> dict:
        """JSON-able description: ``name``, ``params`` and ``truth``.

        :func:`scene_from_dict` rebuilds the scene from it.
        """
        params = {k: v for k, v in self.get_params().items() if k not in self._fixed}
        return _jsonable({"name": self.name, "params": params, "truth": self.truth})

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"

    def _check_sensor(self, sensor):
        if self.beam == "aperture" and sensor.aperture is None:
            raise ValueError(
                f"The {self.name!r} scene needs the aperture beam model (the "
                "formula beams model only a flat target square to the beam): "
                "render it with VirtualSensor(aperture=FocusedAperture())."
            )

    def _table(self, theta):
        """Rotation of the turntable by true angle ``theta`` rad."""
        return _rotation(self.pose[1], float(theta))

    @abc.abstractmethod
    def render(self, stage, theta, sensor, random_state=None) -> np.ndarray:
        """The waveform ``sensor`` records with the head truly at ``stage``.

        Parameters
        ----------
        stage : array-like of shape (3,)
            True stage (head) position in mm.
        theta : float
            True turntable angle in rad.
        sensor : VirtualSensor
        random_state : int, RandomState instance or None, default=None
            Seeds the sensor noise.

        Returns
        -------
        waveform : ndarray of shape (sensor.n_samples,)
        """

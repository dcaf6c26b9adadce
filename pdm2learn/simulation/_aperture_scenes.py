"""Scenes the formula beams cannot model: wires and a surface the table tilts.

They render through the aperture beam model: the sensor must have
``aperture=FocusedAperture()``. The target's geometry is expressed in the
sensor frame of :func:`sensor_frame` (beam axis ``z``; ``x`` the stage X
axis made square to it), as :meth:`VirtualSensor.acquire` takes it.
"""

import numpy as np
from sklearn.utils import check_random_state

from pdm2learn import _layout
from pdm2learn.simulation._materials import get_material
from pdm2learn.simulation._scene import MAX_RANGE
from pdm2learn.simulation._scene_base import RigScene, background, sensor_frame

__all__ = ["AngledBlockScene", "WireScene"]

_WIRES = {"copper_wire": ("copper", 0.35), "tungsten_wire": ("tungsten", 0.2)}
_MAX_TILT = np.deg2rad(80.0)  # rad: a grazing face returns nothing worth modelling


def _in_range(sensor, distance):
    return sensor.aperture.depth < distance <= MAX_RANGE


class WireScene(RigScene):
    """A straight vertical wire along the turntable axis (beam-profile scans).

    The paper's wires: 0.7 mm copper (US) and 0.4 mm tungsten (OA).

    Parameters
    ----------
    wire : {"copper_wire", "tungsten_wire"}, default="copper_wire"
        Which wire; also the scene's name.
    radius : float or None, default=None
        Wire radius in mm; ``None`` is the paper's (0.35 mm copper, 0.2 mm
        tungsten).
    offset : array-like of shape (2,), default=(0.0, 0.0)
        Wire position from the axis at table angle 0 (stage X, Y) in mm; the
        wire turns with the table.
    v, n, center : array-like of shape (3,)
        Hidden pose; default the rig layout.

    Notes
    -----
    ``truth`` holds ``material``, ``radius`` and ``position`` (where the wire's
    axis crosses the gauge plane at table angle 0, stage frame, mm); the
    wire runs along ``n``.
    """

    beam = "aperture"
    _fixed = ("wire",)

    def __init__(
        self, wire="copper_wire", radius=None, offset=(0.0, 0.0), v=_layout.V,
        n=_layout.N, center=_layout.CENTER,
    ):  # fmt: skip
        if wire not in _WIRES:
            raise ValueError(f"Unknown wire {wire!r}; choose from {', '.join(_WIRES)}.")
        super().__init__(v, n, center)
        self.wire = wire
        self.radius = radius
        self.offset = offset

    @property
    def name(self):
        return self.wire

    @property
    def _radius(self):
        return _WIRES[self.wire][1] if self.radius is None else float(self.radius)

    def geometry(self, stage, theta) -> tuple:
        """Near-surface distance (mm), lateral offset (mm) and tilt (rad).

        The wire's axis meets the sensor's ``y = 0`` plane at ``offset_x``
        across the beam and ``distance + radius`` along it; ``tilt_x`` is the
        wire's lean toward the beam in the sensor frame.
        """
        v, n, center = self.pose
        rot = self._table(theta)
        point = center + rot @ np.array([*self.offset, 0.0])
        frame = sensor_frame(v)
        p = frame @ (point - np.asarray(stage, dtype=float))
        q = frame @ (rot @ n)  # the wire's direction
        q = q if q[1] > 0 else -q  # either way along the wire; this one: tilt ≈ 0
        a = p - p[1] / q[1] * q  # the axis point in the plane y = 0
        return a[2] - self._radius, a[0], float(np.arctan2(q[2], q[1]))

    def render(self, stage, theta, sensor, random_state=None) -> np.ndarray:
        self._check_sensor(sensor)
        rng = check_random_state(random_state)
        distance, offset, tilt = self.geometry(stage, theta)
        if not _in_range(sensor, distance) or abs(offset) > 10 * self._radius + 5:
            return background(sensor, rng)
        return sensor.acquire(
            [distance], get_material(_WIRES[self.wire][0]), random_state=rng,
            wire_radius=self._radius, wire_angle=np.pi / 2, offset_x=offset,
            tilt_x=tilt,
        )[0]  # fmt: skip

    def _truth(self):
        center = self.pose[2]
        return {
            "material": _WIRES[self.wire][0],
            "radius": self._radius,
            "position": center + np.array([*self.offset, 0.0]),
        }


class AngledBlockScene(RigScene):
    """An aluminium block whose front face contains the turntable axis.

    At table angle 0 the face looks along stage −Y; turning the table by θ
    tilts it by θ about the axis, so an angle plan measures the response to
    incidence. Faces turned more than 80° from the beam return nothing.

    Parameters
    ----------
    width, height : float, default=40.0, 40.0
        Face size in mm (centred on the axis, standing on the table).
    material : str, default="aluminium_block"
    v, n, center : array-like of shape (3,)
        Hidden pose; default the rig layout.

    Notes
    -----
    ``truth`` holds ``material``, ``width``, ``height`` and ``face_normal``
    (at table angle 0, stage frame); the face normal at angle θ is it turned
    by θ about ``n``.
    """

    name = "angled_block"
    beam = "aperture"

    def __init__(
        self, width=40.0, height=40.0, material="aluminium_block", v=_layout.V,
        n=_layout.N, center=_layout.CENTER,
    ):  # fmt: skip
        super().__init__(v, n, center)
        self.width = width
        self.height = height
        self.material = material
        get_material(material)

    def _normal(self):
        n = self.pose[1]
        m = np.array([0.0, -1.0, 0.0]) - n[1] * n  # −Y made square to the axis
        return m / np.linalg.norm(m)

    def geometry(self, stage, theta) -> tuple:
        """Distance (mm) to the face along the beam, tilts (rad), and the hit.

        Returns ``(distance, tilt_x, tilt_y, lateral, height)``: ``lateral`` is
        the hit's distance from the axis along the face and ``height`` its
        height above the table (mm), to tell a miss.
        """
        v, n, center = self.pose
        rot = self._table(theta)
        m = rot @ self._normal()  # outward, toward the sensor at θ = 0
        stage = np.asarray(stage, dtype=float)
        distance = float((center - stage) @ m / (v @ m))
        hit = stage + distance * v - center
        height = float(hit @ n)
        lateral = float(np.linalg.norm(hit - height * n))
        away = sensor_frame(v) @ (-m)  # the normal away from the sensor
        tilt_y = float(np.arcsin(np.clip(away[0], -1.0, 1.0)))
        tilt_x = float(np.arctan2(-away[1], away[2]))
        return distance, tilt_x, tilt_y, lateral, height

    def render(self, stage, theta, sensor, random_state=None) -> np.ndarray:
        self._check_sensor(sensor)
        rng = check_random_state(random_state)
        distance, tilt_x, tilt_y, lateral, height = self.geometry(stage, theta)
        if (
            not _in_range(sensor, distance)
            or max(abs(tilt_x), abs(tilt_y)) > _MAX_TILT
            or lateral > self.width / 2
            or not 0.0 <= height <= self.height
        ):
            return background(sensor, rng)
        return sensor.acquire(
            [distance], get_material(self.material), random_state=rng,
            tilt_x=tilt_x, tilt_y=tilt_y,
        )[0]  # fmt: skip

    def _truth(self):
        return {
            "material": self.material,
            "width": self.width,
            "height": self.height,
            "face_normal": self._normal(),
        }

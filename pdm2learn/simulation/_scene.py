"""A virtual scanner: the beam ray-cast onto objects on the turntable.

Objects are given in the turntable (object) frame: origin on the true axis in
the plane ``z = 0`` of the stage frame, ``z`` along the true axis, ``x`` the
stage X axis made perpendicular to it. The true axis and centre are hidden in
the scanner; the algorithms see stage readings, turntable readings and
waveforms.

Response to incidence [G]: the OA source strength falls as the cosine of the
incidence angle (absorbed fluence per area); the specular US echo returns into
the focused aperture only near normal incidence, modelled as
``exp(-(α / us_acceptance)²)``.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.utils import check_random_state

from pdm2learn._layout import THETA_STD
from pdm2learn.simulation._materials import get_material
from pdm2learn.simulation._rig import _rotation, _unit
from pdm2learn.simulation._scaled_shots import scaled_shots
from pdm2learn.simulation._sensor import VirtualSensor

__all__ = ["Box", "Cylinder", "Sphere", "VirtualScanner", "render_hits"]

_MISS = np.inf
US_ACCEPTANCE = float(np.deg2rad(12.0))  # rad
MAX_RANGE = 30.0  # mm: farther surfaces leave no echo in a record worth modelling
# The target of a shot that hits nothing, rendered with both gains at 0: any
# material would do; this is the sensor's reference target.
_SILENT = "aluminium_block"


@dataclass(frozen=True)
class Box:
    """Axis-aligned box (after a yaw about z) in the object frame, sizes in mm."""

    center: tuple
    size: tuple
    material: str
    yaw: float = 0.0

    def intersect(self, origin, direction) -> tuple:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])  # object → box
        o = (origin - np.asarray(self.center)) @ rot.T
        d = direction @ rot.T
        half = 0.5 * np.asarray(self.size)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-half - o) / d, (half - o) / d
        near = np.nanmax(np.minimum(t1, t2), axis=1)
        far = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (near <= far) & (near > 0)
        t = np.where(hit, near, _MISS)
        face = np.argmax(np.minimum(t1, t2), axis=1)
        normal = np.zeros_like(o)
        rows = np.arange(len(o))
        normal[rows, face] = -np.sign(d[rows, face])
        return t, normal @ rot


@dataclass(frozen=True)
class Cylinder:
    """Upright cylinder: base centre ``(x, y, z_bottom)``, radius and height in mm."""

    center: tuple
    radius: float
    height: float
    material: str

    def intersect(self, origin, direction) -> tuple:
        o = origin - np.asarray(self.center)
        a = direction[:, 0] ** 2 + direction[:, 1] ** 2
        b = 2 * (o[:, 0] * direction[:, 0] + o[:, 1] * direction[:, 1])
        c = o[:, 0] ** 2 + o[:, 1] ** 2 - self.radius**2
        disc = b * b - 4 * a * c
        root = np.sqrt(np.maximum(disc, 0.0))
        t = (-b - root) / (2 * a)
        z = o[:, 2] + t * direction[:, 2]
        hit = (disc > 0) & (t > 0) & (z >= 0) & (z <= self.height)
        point = o + t[:, None] * direction
        normal = _unit(point * np.array([1.0, 1.0, 0.0]) + 1e-300)
        return np.where(hit, t, _MISS), normal


@dataclass(frozen=True)
class Sphere:
    """Sphere of a centre and radius in mm."""

    center: tuple
    radius: float
    material: str

    def intersect(self, origin, direction) -> tuple:
        o = origin - np.asarray(self.center)
        b = np.einsum("ij,ij->i", o, direction)
        c = np.einsum("ij,ij->i", o, o) - self.radius**2
        disc = b * b - c
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        hit = (disc > 0) & (t > 0)
        normal = _unit(o + t[:, None] * direction)
        return np.where(hit, t, _MISS), normal


class VirtualScanner:
    """The scanning system: stage, turntable with hidden pose, objects, sensor.

    Parameters
    ----------
    objects : sequence of Box, Cylinder or Sphere
        The scene in the object frame (mm).
    v, n, center : array-like of shape (3,)
        Hidden beam direction, turntable axis and a centre point on it (mm),
        e.g. a :class:`CalibrationRig`'s ``truth``.
    sensor : VirtualSensor or None, default=None
    stage_std : float, default=0.01
        Stage positioning error in mm per axis and shot.
    theta_std : float, default=8.73e-4
        Turntable angle error in rad per shot (0.05°).
    us_acceptance : float, default=0.21
        Incidence angle in rad (12°) scale of the US echo's fall-off.
    """

    def __init__(
        self,
        objects,
        v,
        n,
        center,
        sensor=None,
        stage_std=0.01,
        theta_std=THETA_STD,
        us_acceptance=US_ACCEPTANCE,
    ):
        self.objects = list(objects)
        self.v, self.n = _unit(v), _unit(n)
        self.center = np.asarray(center, dtype=float)
        self.sensor = VirtualSensor() if sensor is None else sensor
        self.stage_std = stage_std
        self.theta_std = theta_std
        self.us_acceptance = us_acceptance
        z = self.n
        x = _unit(np.array([1.0, 0.0, 0.0]) - z[0] * z)
        self._basis = np.column_stack([x, np.cross(z, x), z])

    def cast(self, stage, theta) -> tuple:
        """Ray-cast shots: distance (mm, inf on a miss), incidence (rad), object.

        Parameters
        ----------
        stage : ndarray of shape (n, 3)
            True stage positions in mm.
        theta : ndarray of shape (n,)
            True turntable angles in rad.
        """
        back = np.transpose(_rotation(self.n, theta), (0, 2, 1))
        origin = np.einsum("nij,nj->ni", back, stage - self.center) @ self._basis
        direction = np.einsum("nij,j->ni", back, self.v) @ self._basis
        best = np.full(len(stage), _MISS)
        incidence = np.zeros(len(stage))
        which = np.full(len(stage), -1)
        for k, shape in enumerate(self.objects):
            t, normal = shape.intersect(origin, direction)
            closer = t < best
            best[closer] = t[closer]
            cos = np.abs(np.einsum("ij,ij->i", normal, direction))
            incidence[closer] = np.arccos(np.clip(cos[closer], 0.0, 1.0))
            which[closer] = k
        return best, incidence, which

    def follow(
        self, angles, height, standoff=10.0, lateral=0.0, start=None
    ) -> pd.DataFrame:
        """Commanded stage path of a contour scan that tracks the surface.

        At each turntable angle the stage Y is moved by the previous shot's
        range error (distance − standoff), the loop a lab runs on its
        readings; X is ``center_x + lateral`` and Z ``height``.

        Returns
        -------
        plan : pandas.DataFrame
            ``theta`` (rad), ``sx``, ``sy``, ``sz`` (mm).
        """
        y = self.center[1] - 200.0 if start is None else start
        found = 0
        for _ in range(80):  # approach the surface before the first shot
            t, _, _ = self.cast(np.array([[self.center[0] + lateral, y, height]]),
                                np.array([angles[0]]))  # fmt: skip
            if not np.isfinite(t[0]):
                y += 5.0
                continue
            # The beam is not along Y: a Y move shifts where it lands, so the
            # approach repeats until the range reads the standoff.
            found += 1
            y += t[0] - standoff
            if abs(t[0] - standoff) < 1e-3 or found >= 20:
                break
        rows = []
        for theta in angles:
            stage = np.array([self.center[0] + lateral, y, height])
            rows.append((theta, *stage))
            t, _, _ = self.cast(stage[None], np.array([theta]))
            if np.isfinite(t[0]) and abs(t[0] - standoff) < 6.0:
                y += t[0] - standoff
        return pd.DataFrame(rows, columns=["theta", "sx", "sy", "sz"])

    def scan(self, plan, random_state=None) -> tuple:
        """Waveforms of a plan's shots, with stage and turntable noise.

        Returns
        -------
        waveforms : ndarray of shape (n_shots, n_timepoints)
        distance : ndarray of shape (n_shots,)
            True distance along the beam in mm (``inf`` on a miss): for scoring.
        """
        rng = check_random_state(random_state)
        stage = plan[["sx", "sy", "sz"]].to_numpy(float)
        stage = stage + self.stage_std * rng.standard_normal(stage.shape)
        theta = plan["theta"].to_numpy(float)
        theta = theta + self.theta_std * rng.standard_normal(theta.shape)
        distance, incidence, which = self.cast(stage, theta)
        waveforms = render_hits(
            self.sensor, self.objects, distance, incidence, which,
            self.us_acceptance, rng,
        )  # fmt: skip
        return waveforms, distance


def render_hits(sensor, objects, distance, incidence, which, us_acceptance, rng):
    """Waveforms of ray-cast shots (see :meth:`VirtualScanner.cast`).

    A miss, or a surface farther than 30 mm (out of the record's useful
    range), gives the sensor's own reverberation and noise only. The gains
    follow the incidence angle as described in the module docstring.

    Parameters
    ----------
    sensor : VirtualSensor
    objects : sequence of Box, Cylinder or Sphere
    distance, incidence, which : ndarray of shape (n,)
        What :meth:`VirtualScanner.cast` returns.
    us_acceptance : float
        Incidence angle in rad scale of the US echo's fall-off.
    rng : RandomState

    Returns
    -------
    waveforms : ndarray of shape (n, n_samples)
    """
    miss = (np.asarray(which) < 0) | (np.asarray(distance) > MAX_RANGE)
    incidence = np.where(miss, 0.0, incidence)  # a miss has no incidence angle
    material = [
        _SILENT if out else get_material(objects[k].material)
        for out, k in zip(miss, which, strict=True)
    ]
    return scaled_shots(
        sensor,
        np.where(miss, MAX_RANGE, distance),
        material,
        np.where(miss, 0.0, np.cos(incidence)),
        np.where(miss, 0.0, np.exp(-((incidence / us_acceptance) ** 2))),
        rng,
    )

"""The virtual calibration rig: a graphite filament on the turntable (paper §IV-D).

A 0.5 mm pencil lead on a 3-D printed base stands on the turntable, held
horizontally with its tip toward the sensor (tip scans, for the beam direction
``v``) or vertically (edge scans, for the turntable axis ``n`` and centre
``X_R``). The sensor is raster-scanned in X–Z within a frame (in-frame motion)
and moved along Y between frames; the turntable turns between edge frames.
The true ``v``, ``n`` and ``X_R`` are hidden in the rig; the algorithms see
only stage readings, turntable readings and waveforms.

Geometry of one shot [G: stated modelling choices]:

* The beam is the ray ``S + t v`` from the true stage position.
* Tip: the end face is a disc of the filament radius normal to the filament;
  the OA amplitude is the fraction of the Gaussian laser spot (FWHM
  ``spot_fwhm``) on the disc; the depth is the distance to the face.
* Edge: the OA reaching the focused receiver comes from the part of the
  cylinder whose normal faces the sensor (within the receiver aperture), so
  the depth is that of the surface line nearest the sensor (axis minus one
  radius); the amplitude is the fraction of the spot on the filament's
  projected strip.
"""

import numpy as np
import pandas as pd
from scipy.special import erf
from sklearn.utils import check_random_state

from pdm2learn import _layout
from pdm2learn._layout import THETA_STD
from pdm2learn.simulation._materials import get_material
from pdm2learn.simulation._scaled_shots import scaled_shots

__all__ = ["CalibrationRig", "filament_waveforms"]


def _unit(x):
    x = np.asarray(x, dtype=float)
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def _rotation(axis, angle):
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    angle = np.asarray(angle, dtype=float)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


class CalibrationRig:
    """A pencil-lead calibration rig on a turntable, with hidden true geometry.

    Parameters
    ----------
    v : array-like of shape (3,), default=the paper's Table I value
        True beam direction in the stage frame (normalised; the default rig
        layout, ``pdm2learn._layout``).
    n : array-like of shape (3,), default=the paper's Table I value
        True turntable axis (normalised).
    center : array-like of shape (3,), default=(235.21, 288.17, 0.0)
        A point of the true turntable axis in mm.
    filament_radius : float, default=0.25
        Radius of the pencil lead in mm.
    tip : array-like of shape (3,), default=(2.0, -12.0, 5.0)
        Tip of the horizontal filament relative to ``center`` in mm (stage
        axes).
    edge_offset : array-like of shape (2,), default=(3.0, -8.0)
        Horizontal position of the vertical filament relative to the axis at
        turntable angle 0, in mm (stage X, Y).
    edge_tilt : float, default=0.0
        Tilt of the vertical filament from the turntable axis in rad (about
        the stage X axis).
    spot_fwhm : float, default=0.39
        Laser spot FWHM in mm (the paper's OA lateral resolution).
    """

    def __init__(
        self,
        v=_layout.V,
        n=_layout.N,
        center=_layout.CENTER,
        filament_radius=0.25,
        tip=(2.0, -12.0, 5.0),
        edge_offset=_layout.EDGE_OFFSET,
        edge_tilt=0.0,
        spot_fwhm=0.39,
    ):
        self.v = _unit(v)
        self.n = _unit(n)
        self.center = np.asarray(center, dtype=float)
        self.filament_radius = float(filament_radius)
        self.tip = self.center + np.asarray(tip, dtype=float)
        self.edge_offset = np.asarray(edge_offset, dtype=float)
        self.edge_tilt = float(edge_tilt)
        self.spot_fwhm = float(spot_fwhm)

    @property
    def truth(self):
        """The hidden parameters, with ``center`` in the gauge ``z = 0``."""
        shift = -self.center[2] / self.n[2]
        return {
            "v": self.v,
            "n": self.n,
            "center": self.center + shift * self.n,
            "tip": self.tip,
            "filament_radius": self.filament_radius,
        }

    @property
    def _sigma(self):
        return self.spot_fwhm / (2 * np.sqrt(2 * np.log(2)))

    def _tip_axis(self):
        """Horizontal filament direction, pointing from the tip to the sensor."""
        return _unit(-np.array([self.v[0], self.v[1], 0.0]))

    def _edge_line(self, theta):
        """Axis point and direction of the vertical filament at true angle θ."""
        base = self.center + np.array([*self.edge_offset, 0.0])
        direction = _rotation(np.array([1.0, 0.0, 0.0]), self.edge_tilt) @ self.n
        rot = _rotation(self.n, theta)
        return self.center + rot @ (base - self.center), rot @ direction

    def tip_shot(self, stage, theta=0.0) -> tuple:
        """True distance (mm) and relative OA amplitude of tip shots.

        The horizontal filament stands on the turntable: at true angle
        ``theta`` (rad, scalar) its tip and axis are turned about the axis
        (tip frames are taken at 0).
        """
        stage = np.atleast_2d(stage)
        rot = _rotation(self.n, theta)
        a = rot @ self._tip_axis()
        tip = self.center + rot @ (self.tip - self.center)
        t = ((tip - stage) @ a) / (self.v @ a)
        hit = stage + t[:, None] * self.v
        rho = np.linalg.norm(hit - tip, axis=1)
        # Fraction of a Gaussian spot on a disc (offset rho), by quadrature.
        s = self._sigma
        grid = np.linspace(-3 * s, 3 * s, 25)
        gx, gy = np.meshgrid(grid, grid)
        weight = np.exp(-(gx**2 + gy**2) / (2 * s * s)).ravel()
        weight /= weight.sum()
        inside = np.hypot(rho[:, None] + gx.ravel(), gy.ravel()) <= self.filament_radius
        return t, inside.astype(float) @ weight

    def edge_shot(self, stage, theta) -> tuple:
        """True distance (mm) and relative OA amplitude of edge shots at angle θ."""
        stage = np.atleast_2d(stage)
        point, q = self._edge_line(theta)
        across = _unit(self.v - (self.v @ q) * q)  # toward the filament, ⟂ axis
        side = _unit(np.cross(q, across))
        rel = stage - point
        lateral = rel @ side  # signed beam offset from the axis
        # Axis point nearest each beam ray, then the surface line facing it.
        b = self.v @ q
        s_axis = (rel @ q - b * (rel @ self.v)) / (1.0 - b * b)
        apex = point + s_axis[:, None] * q - self.filament_radius * across
        t = np.einsum("ij,j->i", apex - stage, self.v)
        s, r = self._sigma * np.sqrt(2), self.filament_radius
        amplitude = 0.5 * (erf((r - lateral) / s) - erf((-r - lateral) / s))
        return t, amplitude

    def plan(
        self,
        tip_depths=(7.0, 7.5, 12.5, 13.0),
        tip_grid=(9, 9),
        tip_step=0.1,
        angles=(0.0, np.pi),
        edge_rows=7,
        row_spacing=1.0,
        row_points=10,
        row_step=0.1,
        edge_depth=10.0,
        edge_height=5.0,
    ) -> pd.DataFrame:
        """Commanded stage positions of a calibration run.

        Tip frames: a ``tip_grid`` X–Z raster of ``tip_step`` spacing around
        the tip, at each nominal depth, reached by Y (between-frame) moves.
        Edge frames: at each turntable angle the stage moves in Y so that the
        filament is at ``edge_depth``, then scans ``edge_rows`` rows
        ``row_spacing`` apart in Z, each with ``row_points`` X positions
        ``row_step`` apart across the filament. The rasters are centred where
        a coarse preview scan would find the filament.

        Returns
        -------
        plan : pandas.DataFrame
            ``frame``, ``kind``, ``row``, ``theta`` (rad), ``sx``, ``sy``, ``sz``
            (commanded, mm).
        """
        rows = []
        frame = 0
        gx = (np.arange(tip_grid[0]) - (tip_grid[0] - 1) / 2) * tip_step
        gz = (np.arange(tip_grid[1]) - (tip_grid[1] - 1) / 2) * tip_step
        for depth in tip_depths:
            aim = self.tip - depth * self.v
            for k, dz in enumerate(gz):
                for dx in gx:
                    rows.append(
                        (frame, "tip", k, 0.0, aim[0] + dx, aim[1], aim[2] + dz)
                    )
            frame += 1
        heights = (np.arange(edge_rows) - (edge_rows - 1) / 2) * row_spacing
        gx = (np.arange(row_points) - (row_points - 1) / 2) * row_step
        for theta in angles:
            point, q = self._edge_line(theta)
            for k, dz in enumerate(heights):
                on_axis = point + (edge_height + dz - point[2]) / q[2] * q
                apex = on_axis - self.filament_radius * _unit(
                    self.v - (self.v @ q) * q
                )
                aim = apex - edge_depth * self.v
                for dx in gx:
                    rows.append(
                        (frame, "edge", k, float(theta), aim[0] + dx, aim[1], aim[2])
                    )
            frame += 1
        return pd.DataFrame(
            rows, columns=["frame", "kind", "row", "theta", "sx", "sy", "sz"]
        )

    def shoot(
        self, plan, stage_std=0.02, theta_std=THETA_STD, random_state=None
    ) -> np.ndarray:
        """True distances and OA amplitudes of a plan's shots, with motion noise.

        The stage reaches its commanded position with error ``stage_std`` (mm,
        per axis and shot) and reports the commanded one; the turntable turns
        by its reading plus an error ``theta_std`` (rad, per frame).

        Returns
        -------
        distance, amplitude : ndarray of shape (n_shots,)
        """
        rng = check_random_state(random_state)
        stage = plan[["sx", "sy", "sz"]].to_numpy(float)
        stage = stage + stage_std * rng.standard_normal(stage.shape)
        distance = np.empty(len(plan))
        amplitude = np.empty(len(plan))
        for (_, kind), index in plan.groupby(["frame", "kind"]).indices.items():
            if kind == "tip":
                distance[index], amplitude[index] = self.tip_shot(stage[index])
            else:
                theta = plan["theta"].iloc[index[0]] + theta_std * rng.standard_normal()
                distance[index], amplitude[index] = self.edge_shot(stage[index], theta)
        return distance, amplitude

    def centers(
        self,
        tip_depths=(7.0, 7.5, 12.5, 13.0),
        angles=(0.0, np.pi),
        edge_rows=7,
        row_spacing=1.0,
        edge_depth=10.0,
        edge_height=5.0,
        stage_std=0.01,
        depth_std=0.015,
        theta_std=THETA_STD,
        random_state=None,
    ) -> pd.DataFrame:
        """Centre points drawn directly with per-centre-point noise (fast mode).

        Each centre point is where the beam meets the tip, or an edge row's
        nearest surface line, with reading noise ``stage_std`` (mm per axis),
        ``depth_std`` (mm) and, per edge frame, ``theta_std`` (rad) between
        the turntable's reading and its true angle.

        Returns
        -------
        points : pandas.DataFrame
            The centre-point table of
            :class:`~pdm2learn.calibration.TurntableCalibrator`
            with the noise variances in ``var_*`` (and ``var_theta``).
        """
        rng = check_random_state(random_state)
        rows = []
        for frame, depth in enumerate(tip_depths):
            stage = self.tip - depth * self.v
            rows.append((frame, "tip", 0, 0.0, depth, *stage))
        heights = (np.arange(edge_rows) - (edge_rows - 1) / 2) * row_spacing
        for j, theta in enumerate(angles):
            true_theta = theta + theta_std * rng.standard_normal()
            point, q = self._edge_line(true_theta)
            apex_offset = -self.filament_radius * _unit(self.v - (self.v @ q) * q)
            for k, dz in enumerate(heights):
                on_axis = point + (edge_height + dz - point[2]) / q[2] * q
                stage = on_axis + apex_offset - edge_depth * self.v
                rows.append(
                    (len(tip_depths) + j, "edge", k, float(theta), edge_depth, *stage)
                )
        points = pd.DataFrame(
            rows, columns=["frame", "kind", "row", "theta", "d", "sx", "sy", "sz"]
        )
        noise = rng.standard_normal((len(points), 4))
        points["d"] += depth_std * noise[:, 0]
        points[["sx", "sy", "sz"]] += stage_std * noise[:, 1:]
        points["var_d"] = depth_std**2
        for c in ("sx", "sy", "sz"):
            points[f"var_{c}"] = stage_std**2
        points["var_theta"] = theta_std**2
        return points


def filament_waveforms(sensor, distance, amplitude, filament_radius, rng):
    """Waveforms of graphite-filament shots from their distance and OA amplitude.

    The OA gain scales with the share of the laser spot on the lead
    (``amplitude``); a thin filament intercepts the US beam (about twice the
    laser spot wide) in proportion to its projected width.

    Parameters
    ----------
    sensor : VirtualSensor
    distance, amplitude : ndarray of shape (n,)
        What :meth:`CalibrationRig.tip_shot` / :meth:`~CalibrationRig.edge_shot`
        return.
    filament_radius : float
        In mm.
    rng : RandomState

    Returns
    -------
    waveforms : ndarray of shape (n, n_samples)
    """
    lead = get_material("graphite")
    us_share = np.clip(2 * filament_radius / 0.75, 0, 1) * amplitude**0.25
    return scaled_shots(sensor, distance, lead, amplitude, us_share, rng)

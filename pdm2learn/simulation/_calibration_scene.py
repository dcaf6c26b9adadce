"""The calibration rig as a scene: both pencil-lead filaments on the turntable."""

import numpy as np
from sklearn.utils import check_random_state

from pdm2learn import _layout
from pdm2learn.simulation._rig import CalibrationRig, filament_waveforms
from pdm2learn.simulation._scene import MAX_RANGE
from pdm2learn.simulation._scene_base import RigScene, background

__all__ = ["CalibrationScene"]

_VISIBLE = 1e-3  # share of the laser spot below which a filament leaves no echo


class CalibrationScene(RigScene):
    """The pencil-lead rig of :class:`CalibrationRig`, both filaments at once.

    A lab swaps a horizontal filament (tip frames) for a vertical one (edge
    frames); the emulated rig shows both, the tip held above the top of the
    vertical filament so that a tip raster sees only the tip and an edge
    raster (rows up to ``edge_length``) only the edge. Both turn with the
    table. A shot renders the filament that intercepts more of the laser spot.

    Parameters
    ----------
    tip : array-like of shape (3,), default=``_layout.TIP``
        Tip of the horizontal filament from ``center`` in mm (stage axes,
        table angle 0).
    edge_offset : array-like of shape (2,), default=``_layout.EDGE_OFFSET``
        Vertical filament's position from the axis at table angle 0 (stage
        X, Y) in mm.
    edge_length : float, default=``_layout.EDGE_LENGTH``
        Height in mm of the vertical filament's top above the table.
    filament_radius, edge_tilt, spot_fwhm
        As in :class:`CalibrationRig`.
    v, n, center : array-like of shape (3,)
        Hidden pose; default the rig layout.

    Notes
    -----
    ``truth`` holds ``tip`` (stage frame at table angle 0, mm),
    ``filament_radius``, ``edge_offset`` and ``edge_length``.
    """

    name = "calibration_rig"

    def __init__(
        self, tip=_layout.TIP, edge_offset=_layout.EDGE_OFFSET,
        edge_length=_layout.EDGE_LENGTH, filament_radius=0.25, edge_tilt=0.0,
        spot_fwhm=0.39, v=_layout.V, n=_layout.N, center=_layout.CENTER,
    ):  # fmt: skip
        super().__init__(v, n, center)
        self.tip = tip
        self.edge_offset = edge_offset
        self.edge_length = edge_length
        self.filament_radius = filament_radius
        self.edge_tilt = edge_tilt
        self.spot_fwhm = spot_fwhm

    @property
    def rig(self):
        """The :class:`CalibrationRig` of this scene's geometry."""
        v, n, center = self.pose
        return CalibrationRig(
            v, n, center, filament_radius=self.filament_radius, tip=self.tip,
            edge_offset=self.edge_offset, edge_tilt=self.edge_tilt,
            spot_fwhm=self.spot_fwhm,
        )  # fmt: skip

    def shot(self, stage, theta) -> tuple:
        """True distance (mm) and OA spot share of the filament a shot renders."""
        rig = self._rig()
        stage = np.asarray(stage, dtype=float).reshape(1, 3)
        t_tip, a_tip = rig.tip_shot(stage, theta)
        t_edge, a_edge = rig.edge_shot(stage, theta)
        height = (stage + t_edge[:, None] * rig.v)[:, 2] - rig.center[2]
        if not 0.0 <= height[0] <= self.edge_length:
            a_edge = np.zeros(1)
        if a_tip[0] >= a_edge[0]:
            return float(t_tip[0]), float(a_tip[0])
        return float(t_edge[0]), float(a_edge[0])

    def _rig(self):
        if getattr(self, "_cached", None) is None:
            self._cached = self.rig
        return self._cached

    def render(self, stage, theta, sensor, random_state=None) -> np.ndarray:
        rng = check_random_state(random_state)
        distance, amplitude = self.shot(stage, theta)
        if amplitude < _VISIBLE or not 0.0 < distance <= MAX_RANGE:
            return background(sensor, rng)
        return filament_waveforms(
            sensor, np.array([distance]), np.array([amplitude]),
            self.filament_radius, rng,
        )[0]  # fmt: skip

    def _truth(self):
        rig = self._rig()
        return {
            "tip": rig.tip,
            "filament_radius": self.filament_radius,
            "edge_offset": np.asarray(self.edge_offset, dtype=float),
            "edge_length": self.edge_length,
        }

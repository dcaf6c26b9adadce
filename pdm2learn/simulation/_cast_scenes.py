"""Scenes of solid shapes on the turntable, rendered by ray casting.

The objects of ``OBJECTS``, the flat ranging targets and the material
carousel are boxes, cylinders and spheres in the turntable (object) frame of
:class:`VirtualScanner`; a shot casts the beam from the true head position
and renders the first surface with the formula beams, the gains following
the incidence angle.
"""

import numpy as np
from sklearn.utils import check_random_state

from pdm2learn import _layout
from pdm2learn.simulation._material_sets import MATERIAL_SETS
from pdm2learn.simulation._materials import get_material
from pdm2learn.simulation._objects import OBJECTS, object_contour
from pdm2learn.simulation._scene import (
    US_ACCEPTANCE,
    Box,
    VirtualScanner,
    render_hits,
)
from pdm2learn.simulation._scene_base import RigScene

__all__ = ["CarouselScene", "FlatTargetScene", "ObjectScene"]

_FLAT_TARGETS = {
    # name: (material, size (width, thickness, height) in mm)
    "ranging_target": ("aluminium_block", (80.0, 5.0, 2 * _layout.FACE_HEIGHT)),
    # a 75 × 25 × 1 mm microscope slide standing on its short edge
    "glass_slide": ("glass_slide", (25.0, 1.0, 75.0)),
}


def _describe(shape):
    kind = type(shape).__name__.lower()
    fields = {k: getattr(shape, k) for k in shape.__dataclass_fields__}
    return {"shape": kind, **fields}


class _CastScene(RigScene):
    """A scene of shapes in the object frame, rendered by ray casting."""

    def __init__(self, v, n, center, us_acceptance):
        super().__init__(v, n, center)
        self.us_acceptance = us_acceptance

    def _scanner(self):
        # Built once per scene: the scene's parameters are not changed after.
        if getattr(self, "_cached", None) is None:
            v, n, center = self.pose
            self._cached = VirtualScanner(self._shapes(), v, n, center)
        return self._cached

    def cast(self, stage, theta):
        """Distance (mm, ``inf`` on a miss), incidence (rad) and object of shots.

        Parameters
        ----------
        stage : array-like of shape (n, 3)
            True head positions in mm.
        theta : array-like of shape (n,)
            True table angles in rad.
        """
        stage = np.asarray(stage, dtype=float).reshape(-1, 3)
        theta = np.asarray(theta, dtype=float).reshape(-1)
        return self._scanner().cast(stage, theta)

    def render(self, stage, theta, sensor, random_state=None):
        rng = check_random_state(random_state)
        scanner = self._scanner()
        distance, incidence, which = self.cast(stage, theta)
        return render_hits(
            sensor, scanner.objects, distance, incidence, which,
            self.us_acceptance, rng,
        )[0]  # fmt: skip

    def _truth(self):
        return {"objects": [_describe(s) for s in self._shapes()]}


class ObjectScene(_CastScene):
    """One of the paper's objects (``OBJECTS``) standing centred on the turntable.

    Parameters
    ----------
    object : str, default="aluminium_block"
        A key of ``OBJECTS``: ``"aluminium_block"`` (the validation block),
        ``"steel_bottle"``, ``"glass_bottle"``, ``"plastic_box"``,
        ``"paper_box"``, ``"apple"``, ``"black_foam"``; also the scene's name.
    v, n, center : array-like of shape (3,)
        Hidden beam direction, table axis and axis point (mm); default the rig
        layout.
    us_acceptance : float, default=0.21
        Incidence angle in rad (12°) scale of the US echo's fall-off.

    Notes
    -----
    ``truth`` holds ``height`` (the paper's scan height in mm above the table)
    and ``contour``, the true cross-section there as a polygon in the object
    frame (mm; turn it by the table angle about ``center`` for the stage
    frame); :meth:`contour` gives it at any height.
    """

    _fixed = ("object",)

    def __init__(
        self, object="aluminium_block", v=_layout.V, n=_layout.N,
        center=_layout.CENTER, us_acceptance=US_ACCEPTANCE,
    ):  # fmt: skip
        if object not in OBJECTS:
            raise ValueError(
                f"Unknown object {object!r}; choose from {', '.join(OBJECTS)}."
            )
        super().__init__(v, n, center, us_acceptance)
        self.object = object

    @property
    def name(self):
        return self.object

    def _shapes(self):
        return OBJECTS[self.object][0]

    def contour(self, height) -> np.ndarray:
        """True cross-section at ``height`` mm above the table (object frame, mm)."""
        return object_contour(self._shapes()[0], height)

    def _truth(self):
        height = OBJECTS[self.object][1]
        shape = self._shapes()[0]
        return {
            **super()._truth(),
            "height": height,
            "contour": self.contour(height),
            "material": shape.material,
        }


class FlatTargetScene(_CastScene):
    """A flat target whose front face contains the turntable axis.

    At table angle 0 the face is square to the stage Y axis (the beam hits it
    near normal incidence); ranging plans step the head along Y in front of
    it at ``FACE_HEIGHT``.

    Parameters
    ----------
    target : {"ranging_target", "glass_slide"}, default="ranging_target"
        An aluminium plate (thick: a half-space for the sensor) or a 1 mm
        microscope slide (US ranging); also the scene's name.
    v, n, center, us_acceptance
        As in :class:`ObjectScene`.
    """

    _fixed = ("target",)

    def __init__(
        self, target="ranging_target", v=_layout.V, n=_layout.N,
        center=_layout.CENTER, us_acceptance=US_ACCEPTANCE,
    ):  # fmt: skip
        if target not in _FLAT_TARGETS:
            raise ValueError(
                f"Unknown flat target {target!r}; choose from "
                f"{', '.join(_FLAT_TARGETS)}."
            )
        super().__init__(v, n, center, us_acceptance)
        self.target = target

    @property
    def name(self):
        return self.target

    def _shapes(self):
        material, (width, thickness, height) = _FLAT_TARGETS[self.target]
        # object frame y ≈ stage Y: the face at y = 0 looks toward the sensor
        return [Box((0.0, thickness / 2, height / 2), (width, thickness, height),
                    material)]  # fmt: skip

    def _truth(self):
        material, (_, _, height) = _FLAT_TARGETS[self.target]
        return {
            **super()._truth(),
            "material": material,
            # the face plane in the object frame: points p with p·normal = 0
            "face_normal": np.array([0.0, -1.0, 0.0]),
            "face_height": height,
        }


class CarouselScene(_CastScene):
    """A carousel of flat material samples, one per angular sector.

    ``K`` square-faced samples stand around the axis, their front faces
    ``radius`` mm from it; turning the table to ``2πk/K`` brings sample ``k``
    square in front of the sensor (its face normal along stage −Y).

    Parameters
    ----------
    materials : sequence of str or None, default=None
        Material of each sample (``MATERIALS`` names); ``None`` is the paper's
        daily objects, ``MATERIAL_SETS["daily"]``.
    radius : float, default=15.0
        Distance in mm from the axis to each face (``CAROUSEL_RADIUS``).
    v, n, center, us_acceptance
        As in :class:`ObjectScene`.

    Notes
    -----
    ``truth`` holds ``materials``, ``angles`` (table angle presenting each
    sample, rad), ``sector_width`` (rad) and ``radius``: a shot at table angle
    θ sees the sample whose angle is nearest θ (modulo 2π).
    """

    name = "materials"
    _THICKNESS = 2.0  # mm; the material's own thickness sets its acoustics

    def __init__(
        self, materials=None, radius=_layout.CAROUSEL_RADIUS, v=_layout.V,
        n=_layout.N, center=_layout.CENTER, us_acceptance=US_ACCEPTANCE,
    ):  # fmt: skip
        super().__init__(v, n, center, us_acceptance)
        self.materials = materials
        self.radius = radius
        for m in self._materials:
            get_material(m)  # a clear error for an unknown name
        if not len(self._materials) >= 2:
            raise ValueError("materials must name at least 2 samples.")

    @property
    def _materials(self):
        materials = self.materials
        return tuple(MATERIAL_SETS["daily"] if materials is None else materials)

    @property
    def angles(self):
        """Table angle in rad that presents each sample."""
        k = len(self._materials)
        return 2 * np.pi * np.arange(k) / k

    def _shapes(self):
        k = len(self._materials)
        width = 0.9 * 2 * self.radius * np.tan(np.pi / k)  # fits the polygon
        height = 2 * _layout.FACE_HEIGHT
        shapes = []
        for material, angle in zip(self._materials, self.angles, strict=True):
            # at table angle θ the sample at azimuth φ stands at φ + θ: sample
            # k faces the sensor (azimuth −π/2) at θ = 2πk/K
            phi = -np.pi / 2 - angle
            out = np.array([np.cos(phi), np.sin(phi)])
            middle = (self.radius - self._THICKNESS / 2) * out  # face at radius
            shapes.append(Box((*middle, height / 2), (width, self._THICKNESS, height),
                              material, yaw=float(phi - np.pi / 2)))  # fmt: skip
        return shapes

    def _truth(self):
        return {
            **super()._truth(),
            "materials": list(self._materials),
            "angles": self.angles,
            "sector_width": 2 * np.pi / len(self._materials),
            "radius": self.radius,
        }

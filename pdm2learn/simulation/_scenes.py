"""The rig scenes by name: ``make_scene``, ``SCENES`` and ``scene_from_dict``."""

from pdm2learn.simulation._aperture_scenes import _WIRES, AngledBlockScene, WireScene
from pdm2learn.simulation._calibration_scene import CalibrationScene
from pdm2learn.simulation._cast_scenes import (
    _FLAT_TARGETS,
    CarouselScene,
    FlatTargetScene,
    ObjectScene,
)
from pdm2learn.simulation._objects import OBJECTS
from pdm2learn.simulation._scene_base import RigScene

__all__ = ["SCENES", "make_scene", "scene_from_dict"]

# name -> (class, the constructor arguments the name sets)
_REGISTRY = {
    **{name: (ObjectScene, {"object": name}) for name in OBJECTS},
    "calibration_rig": (CalibrationScene, {}),
    **{name: (FlatTargetScene, {"target": name}) for name in _FLAT_TARGETS},
    "materials": (CarouselScene, {}),
    **{name: (WireScene, {"wire": name}) for name in _WIRES},
    "angled_block": (AngledBlockScene, {}),
}
SCENES = tuple(_REGISTRY)


def make_scene(name, **params) -> RigScene:
    """A rig scene by name.

    Parameters
    ----------
    name : str
        One of ``SCENES``: the objects of ``OBJECTS`` (``"aluminium_block"``,
        ``"steel_bottle"``, …), ``"calibration_rig"``, ``"ranging_target"``,
        ``"glass_slide"``, ``"materials"`` (the carousel), ``"copper_wire"``,
        ``"tungsten_wire"``, ``"angled_block"``.
    **params
        Parameters of the scene's class (e.g. ``materials=`` of the carousel,
        ``v``, ``n``, ``center`` of every scene).

    Returns
    -------
    scene : RigScene

    Examples
    --------
    >>> from pdm2learn.simulation import make_scene
    >>> scene = make_scene("steel_bottle")
    >>> scene.truth["material"], round(scene.truth["height"])
    ('steel', 100)
    """
    if name not in _REGISTRY:
        raise ValueError(f"Unknown scene {name!r}; choose from {', '.join(SCENES)}.")
    cls, fixed = _REGISTRY[name]
    if clash := sorted(set(fixed) & set(params)):
        raise ValueError(
            f"{', '.join(clash)} is set by the scene name {name!r}; do not pass it."
        )
    return cls(**fixed, **params)


def scene_from_dict(description) -> RigScene:
    """Inverse of :meth:`RigScene.to_dict` (e.g. a scan file's ``scene``).

    Parameters
    ----------
    description : dict
        ``name`` and ``params`` (``truth`` is recomputed, not read).

    Returns
    -------
    scene : RigScene
    """
    try:
        name, params = description["name"], description.get("params", {})
    except (TypeError, KeyError):
        raise ValueError(
            "description must be a mapping with a 'name' (and 'params'), as "
            f"RigScene.to_dict returns; got {description!r:.80}."
        ) from None
    return make_scene(name, **params)

"""The virtual PDM² sensor: a physics-based forward model, to work without hardware."""

from pdm2learn.simulation._air import air_absorption, sound_speed
from pdm2learn.simulation._aperture import FocusedAperture
from pdm2learn.simulation._aperture_scenes import AngledBlockScene, WireScene
from pdm2learn.simulation._beam import OA_BEAM, US_BEAM, FocusedBeam
from pdm2learn.simulation._calibration_scene import CalibrationScene
from pdm2learn.simulation._cast_scenes import (
    CarouselScene,
    FlatTargetScene,
    ObjectScene,
)
from pdm2learn.simulation._material_sets import MATERIAL_SETS
from pdm2learn.simulation._materials import MATERIALS, Material, get_material
from pdm2learn.simulation._modes import TransducerModes
from pdm2learn.simulation._objects import OBJECTS, object_contour
from pdm2learn.simulation._rig import CalibrationRig
from pdm2learn.simulation._scene import Box, Cylinder, Sphere, VirtualScanner
from pdm2learn.simulation._scene_base import RigScene
from pdm2learn.simulation._scenes import SCENES, make_scene, scene_from_dict
from pdm2learn.simulation._sensor import VirtualSensor

__all__ = [
    "MATERIALS",
    "MATERIAL_SETS",
    "OA_BEAM",
    "OBJECTS",
    "SCENES",
    "US_BEAM",
    "AngledBlockScene",
    "Box",
    "CalibrationRig",
    "CalibrationScene",
    "CarouselScene",
    "Cylinder",
    "FlatTargetScene",
    "FocusedAperture",
    "FocusedBeam",
    "Material",
    "ObjectScene",
    "RigScene",
    "Sphere",
    "TransducerModes",
    "VirtualScanner",
    "VirtualSensor",
    "WireScene",
    "air_absorption",
    "get_material",
    "make_scene",
    "object_contour",
    "scene_from_dict",
    "sound_speed",
]

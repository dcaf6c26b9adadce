"""Dataset generators on the virtual sensor, in the style of ``sklearn.datasets``."""

from pdm2learn.datasets._calibration import make_calibration
from pdm2learn.datasets._materials import MATERIAL_SETS, make_materials
from pdm2learn.datasets._objects import make_object_scan
from pdm2learn.datasets._ranging import make_ranging
from pdm2learn.datasets._scan import load_scan, save_scan
from pdm2learn.datasets._ts import load_ts, save_ts
from pdm2learn.exceptions import ScanFileDamaged, ScanFileInUse

__all__ = [
    "MATERIAL_SETS",
    "ScanFileDamaged",
    "ScanFileInUse",
    "load_scan",
    "load_ts",
    "make_calibration",
    "make_materials",
    "make_object_scan",
    "make_ranging",
    "save_scan",
    "save_ts",
]

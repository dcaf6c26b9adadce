"""Sources: what records scans (the rig over serial, its emulator, a replay …).

Every source runs a :class:`~pdm2learn.hardware.ScanPlan` into a scan file
through the same :class:`~pdm2learn.hardware.Scanner` (or yields its shots),
and says what it can do (``capabilities``). The built-in sources are
registered in the ``pdm2learn.sources`` entry-point group like any third
party's, so ``pdm2 scan --source NAME`` finds both alike.
"""

from pdm2learn.sources._base import CAPABILITIES, Source
from pdm2learn.sources._emulated import EmulatedRig
from pdm2learn.sources._replay import ReplayRig
from pdm2learn.sources._rosbag import RosbagReplay
from pdm2learn.sources._serial import SerialRig
from pdm2learn.sources._virtual import VirtualRig

__all__ = [
    "CAPABILITIES",
    "EmulatedRig",
    "ReplayRig",
    "RosbagReplay",
    "SerialRig",
    "Source",
    "VirtualRig",
]

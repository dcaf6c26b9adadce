"""Interoperability: scans as ROS 2 bags and as a live stream for Foxglove.

:func:`export_rosbag` writes a scan file as a rosbag2 (MCAP storage) with
standard ROS 2 messages — ranges, joint states, frames, point clouds,
waveforms — and :func:`load_rosbag` reads such a bag back as a scan (the
``rosbag`` source plays it through the scanner). :class:`LiveView` serves the
same messages of a running scan over the Foxglove WebSocket protocol. Topics,
frames and units: docs/interop.md.
"""

from pdm2learn.interop._clock import TriggerClock
from pdm2learn.interop._derived import Derivation
from pdm2learn.interop._follow import follow_scan
from pdm2learn.interop._live import LiveView
from pdm2learn.interop._rosbag import export_rosbag, load_rosbag
from pdm2learn.interop._topics import FRAMES, TOPICS

__all__ = [
    "FRAMES",
    "TOPICS",
    "Derivation",
    "LiveView",
    "TriggerClock",
    "export_rosbag",
    "follow_scan",
    "load_rosbag",
]

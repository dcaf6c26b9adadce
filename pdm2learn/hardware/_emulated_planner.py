"""The emulated motion board's planner buffer and the head's real motion.

Marlin queues each ``G0``/``G1`` as a block in a ring buffer of
``BLOCK_BUFFER_SIZE`` (16) blocks and acknowledges it at once; the steppers
then run the blocks one after the other. Here a block is a straight segment
of the true pose ``(x, y, z, table angle)`` run at constant speed from its
start time to its end time (no acceleration ramps: a stated simplification);
a block leaves the buffer when its segment ends.
"""

import threading

import numpy as np

__all__ = ["BLOCK_BUFFER_SIZE", "Planner"]

BLOCK_BUFFER_SIZE = 16


class Planner:
    """Queued segments of the true pose, with times in ``time.monotonic()`` s.

    Parameters
    ----------
    size : int, default=16
        Blocks the buffer holds.
    """

    def __init__(self, size=BLOCK_BUFFER_SIZE):
        self.size = size
        self._lock = threading.Lock()
        self._segments = []  # (t0, t1, pose0, pose1), in order
        self._rest = np.zeros(4)  # true pose once every segment has run

    def stop(self, pose):
        """Drop every queued block: the head stands at ``pose`` (x, y, z, rad)."""
        with self._lock:
            self._segments.clear()
            self._rest = np.asarray(pose, dtype=float).copy()

    def end_time(self):
        """When the last queued block finishes (0 if none was queued)."""
        with self._lock:
            return self._segments[-1][1] if self._segments else 0.0

    def slot_free_at(self, now):
        """When a block can be queued: ``now``, or when the oldest one ends."""
        with self._lock:
            self._prune(now)
            if len(self._segments) < self.size:
                return now
            return self._segments[len(self._segments) - self.size][1]

    def append(self, pose, duration, now):
        """Queue a block to true ``pose`` taking ``duration`` s, after the others."""
        pose = np.asarray(pose, dtype=float)
        with self._lock:
            self._prune(now)
            start, origin = now, self._rest
            if self._segments:
                start = max(now, self._segments[-1][1])
                origin = self._segments[-1][3]
            self._segments.append((start, start + duration, origin, pose))

    def pose_at(self, t):
        """True pose ``(x, y, z, angle)`` (mm, rad) at time ``t``."""
        with self._lock:
            for t0, t1, a, b in self._segments:
                if t <= t0:
                    return a.copy()
                if t < t1:
                    return a + (b - a) * ((t - t0) / (t1 - t0))
            return (self._segments[-1][3] if self._segments else self._rest).copy()

    def _prune(self, now):
        """Retire the blocks that have run by ``now``."""
        while self._segments and self._segments[0][1] <= now:
            self._rest = self._segments.pop(0)[3]

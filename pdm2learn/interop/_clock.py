"""Shot times on the host clock: the controller's trigger times, offset once.

``t_trigger`` is the sensor controller's clock (s since it booted): exact
between shots, but not a date. ``t_host`` is the host's Unix time when the
waveform arrived: a date, but late by the link's delivery time, which varies
from shot to shot. The trigger instant on the host clock is ``t_trigger`` plus
the smallest ``t_host - t_trigger`` seen — the delivery of the fastest frame,
the least delayed estimate of the clocks' offset. A controller that booted
again (a resumed scan) starts a new offset: the offset then jumps by far more
than any delivery time varies.
"""

import numpy as np

__all__ = ["TriggerClock"]

# s: a change of t_host - t_trigger larger than this is a new controller boot.
REBOOT_JUMP = 1.0


class TriggerClock:
    """Maps each shot's trigger time onto the host clock, shot by shot.

    The offset is the smallest ``t_host - t_trigger`` seen since the last
    reboot, so a stamp is never later than its shot's arrival (``t_host``)
    and stamps grow with ``t_host``.
    """

    def __init__(self):
        self.offset = None

    def stamp(self, t_trigger, t_host) -> int:
        """The shot's trigger instant as Unix time in integer ns."""
        self._update(float(t_host) - float(t_trigger))
        return _ns(t_trigger) + _ns(self.offset)

    def _update(self, offset):
        """Take one shot's offset in; whether it starts a new boot."""
        rebooted = self.offset is not None and abs(offset - self.offset) > REBOOT_JUMP
        if self.offset is None or rebooted:
            self.offset = offset
        self.offset = min(self.offset, offset)
        return rebooted

    @classmethod
    def stamps(cls, t_trigger, t_host) -> np.ndarray:
        """Stamps of a whole recording: each boot's offset from all its shots.

        Returns
        -------
        stamps : ndarray of int64
            Unix time in ns, one per shot.
        """
        t_trigger = np.asarray(t_trigger, dtype=float)
        offset = np.asarray(t_host, dtype=float) - t_trigger
        clock = cls()  # finds the boots as the live clock does
        boot = np.cumsum([clock._update(value) for value in offset])
        stamps = np.empty(offset.size, dtype=np.int64)
        for k in np.unique(boot):
            rows = np.flatnonzero(boot == k)
            best = _ns(offset[rows].min())
            stamps[rows] = [_ns(t) + best for t in t_trigger[rows]]
        return stamps

def _ns(seconds):
    return round(float(seconds) * 1e9)

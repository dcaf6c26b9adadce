"""A text progress bar for long acquisitions."""

import math
import sys
import time

__all__ = ["Progress"]


class Progress:
    """Text progress bar: shots done of total, rate and time left.

    Parameters
    ----------
    stream : file-like, default=None
        Where the bar is drawn; ``sys.stderr`` when None.
    width : int, default=30
        Characters of the bar.
    label : str, default=""
        Printed before the bar (e.g. the scan's name).
    """

    def __init__(self, stream=None, width=30, label=""):
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.label = label
        self._t0 = None
        self._first = None

    def __call__(self, done, total):
        now = time.monotonic()
        if self._t0 is None:
            self._t0, self._first = now, done - 1
        n = done - self._first
        rate = n / (now - self._t0) if now > self._t0 else 0.0
        left = (total - done) / rate if rate > 0 else math.inf
        fill = round(self.width * done / total)
        eta = f"{left:5.0f} s left" if math.isfinite(left) else "  ... s left"
        label = f"{self.label} " if self.label else ""
        bar = "#" * fill + "." * (self.width - fill)
        self.stream.write(
            f"\r{label}[{bar}] {done}/{total} shots {rate:6.1f} shots/s {eta}"
        )
        if done == total:
            self.stream.write("\n")
        self.stream.flush()

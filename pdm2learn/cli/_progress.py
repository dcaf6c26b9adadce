"""A text progress bar for long acquisitions."""

import math
import sys
import time

__all__ = ["Progress"]


class Progress:
    """Text progress bar: shots done of total, rate and time left.

    On a terminal the bar is redrawn in place, at most every ``interval`` s;
    into a file or a pipe (a log) it writes one line per tenth of the work,
    so logs stay short.

    Parameters
    ----------
    stream : file-like, default=None
        Where the bar is drawn; ``sys.stderr`` when None.
    width : int, default=30
        Characters of the bar.
    label : str, default=""
        Printed before the bar (e.g. the scan's name).
    interval : float, default=0.1
        Least time in s between two redraws on a terminal.
    """

    def __init__(self, stream=None, width=30, label="", interval=0.1):
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.label = label
        self.interval = interval
        self._t0 = None
        self._first = None
        self._shown = (-math.inf, -1)  # time, tenth of the last line drawn

    def __call__(self, done, total):
        now = time.monotonic()
        if self._t0 is None:
            self._t0, self._first = now, done - 1
        tty = getattr(self.stream, "isatty", lambda: False)()
        tenth = 10 * done // total
        last = done == total
        if tty and now - self._shown[0] < self.interval and not last:
            return
        if not tty and tenth == self._shown[1] and not last:
            return
        self._shown = (now, tenth)
        n = done - self._first
        rate = n / (now - self._t0) if now > self._t0 else 0.0
        left = (total - done) / rate if rate > 0 else math.inf
        fill = round(self.width * done / total)
        eta = f"{left:5.0f} s left" if math.isfinite(left) else "  ... s left"
        label = f"{self.label} " if self.label else ""
        bar = "#" * fill + "." * (self.width - fill)
        text = f"{label}[{bar}] {done}/{total} shots {rate:6.1f} shots/s {eta}"
        self.stream.write(f"\r{text}" if tty else f"{text}\n")
        if tty and last:
            self.stream.write("\n")
        self.stream.flush()

"""What a long command shows while it works: a progress bar, or a timed step.

Both write to stderr, so stdout keeps only the results. On a terminal the bar
is redrawn in place; into a file or a pipe (a log) it writes one line per
tenth of the work, so logs stay short and still say where a run stopped.
``--quiet`` turns both off (:func:`progress_bar` and :func:`step` then stay
silent).
"""

import contextlib
import math
import sys
import time

__all__ = ["Progress", "progress_bar", "step"]


class Progress:
    """Text progress bar: items done of total, rate and time left.

    Called as ``progress(done, total)``, the callback the scanner and the
    workflow functions take.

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
    unit : str, default="shots"
        What is counted (``shots``, ``folds``, ``trials``).
    """

    def __init__(self, stream=None, width=30, label="", interval=0.1, unit="shots"):
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.label = label
        self.interval = interval
        self.unit = unit
        self._t0 = None
        self._first = None
        self._shown = (-math.inf, -1)  # time, tenth of the last line drawn

    def __call__(self, done, total):
        now = time.monotonic()
        if self._t0 is None:
            self._t0, self._first = now, done  # the rate counts items after it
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
        # Folds and trials take seconds each: a rate below 1/s needs decimals;
        # before a second call there is no rate yet.
        speed = f"{rate:6.1f}" if rate >= 1 else f"{rate:6.3f}" if rate else "   ..."
        text = f"{label}[{bar}] {done}/{total} {self.unit} {speed} {self.unit}/s {eta}"
        self.stream.write(f"\r{text}" if tty else f"{text}\n")
        if tty and last:
            self.stream.write("\n")
        self.stream.flush()


def progress_bar(args, label="", unit="shots"):
    """A :class:`Progress` on stderr, or None with ``--quiet``."""
    return None if args.quiet else Progress(label=label, unit=unit)


@contextlib.contextmanager
def step(args, what):
    """Announce a step that gives no count (``what ...``), then its duration.

    Silent with ``--quiet``. An error or Ctrl-C inside ends the line, so the
    message that follows starts on a line of its own.
    """
    if args.quiet:
        yield
        return
    stream = sys.stderr
    stream.write(f"{what} ...")
    stream.flush()
    started = time.monotonic()
    try:
        yield
    except BaseException:
        stream.write(" stopped\n")
        raise
    stream.write(f" {time.monotonic() - started:.1f} s\n")
    stream.flush()

"""Argument types shared by the subcommands, and the usage error they raise.

A type refuses a bad value while the command line is parsed, so argparse prints
``pdm2 COMMAND: error: argument --NAME: ...`` and exits with status 2 before
anything runs.
"""

import argparse
import json
import math
from pathlib import Path

__all__ = [
    "FIGURE_SUFFIXES",
    "UsageError",
    "angle",
    "assignment",
    "at_least",
    "count",
    "feedrate",
    "json_object",
    "n_jobs",
    "nonnegative",
    "number",
    "number_list",
    "output_file",
    "plugin",
    "positive",
]

# What matplotlib's Agg canvas writes (Figure.savefig picks it by the suffix).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".tif", ".tiff",
                   ".webp", ".eps", ".ps")  # fmt: skip


class UsageError(Exception):
    """Arguments that parse one by one but do not fit together (exit status 2)."""


def number(text, kind):
    """``text`` as ``kind`` (int or float), or an argparse error naming it."""
    try:
        return kind(text)
    except ValueError:
        name = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"must be {name}, got {text!r}") from None


def positive(unit):
    """A type for finite numbers > 0 in ``unit``."""

    def parse(text):
        value = number(text, float)
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be > 0 {unit}, got {text!r}")
        return value

    return parse


def nonnegative(unit=""):
    """A type for finite numbers >= 0 in ``unit`` (none for a factor)."""

    def parse(text):
        value = number(text, float)
        if not (math.isfinite(value) and value >= 0):
            where = f" {unit}" if unit else ""
            raise argparse.ArgumentTypeError(f"must be >= 0{where}, got {text!r}")
        return value

    return parse


def at_least(least):
    """A type for integers >= ``least``."""

    def parse(text):
        value = number(text, int)
        if value < least:
            raise argparse.ArgumentTypeError(
                f"must be an integer >= {least}, got {text!r}"
            )
        return value

    return parse


# An integer >= 1: how many (records, trials, repeats).
count = at_least(1)


def tcp_port(text):
    """A TCP port to listen on: 1–65535."""
    value = number(text, int)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a TCP port 1-65535, got {text!r}")
    return value


def n_jobs(text):
    """joblib's ``n_jobs``: processes (>= 1), or -1 for every core, -2 all but one."""
    value = number(text, int)
    if value == 0:
        raise argparse.ArgumentTypeError(
            "must be a number of processes >= 1, or -1 for every core, got '0'"
        )
    return value


def output_file(*suffixes):
    """A type for a file to write: named with one of ``suffixes``, in a folder
    that exists — checked before any work, not after it."""

    def parse(text):
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(
                f"must end in {' or '.join(suffixes)} (the format is chosen by "
                f"the extension), got {text!r}"
            )
        if not path.parent.is_dir():
            raise argparse.ArgumentTypeError(
                f"the folder {str(path.parent)!r} does not exist; create it or "
                f"write elsewhere, got {text!r}"
            )
        return text

    return parse


def plugin(stage):
    """A type for the name of an installed plugin of ``stage`` (``pdm2 plugins``).

    Reads package metadata only; the plugin is imported when the command runs.
    """

    def parse(text):
        from pdm2learn.plugins import available

        names = available(stage)
        if text not in names:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not an installed {stage} plugin; installed: "
                f"{', '.join(names) or 'none'} (pdm2 plugins lists them)"
            )
        return text

    return parse


def angle(text):
    """An angle in degrees strictly within ±90."""
    value = number(text, float)
    if not abs(value) < 90:
        raise argparse.ArgumentTypeError(
            f"must be an angle in degrees within ±90, got {text!r}"
        )
    return value


def number_list(text):
    """``"0:360:30"`` (start:stop:step, stop excluded) or ``"1,2,3"``, as an array.

    Returns
    -------
    values : ndarray of float, at least one finite value
    """
    import numpy as np

    usage = f"must be start:stop:step or numbers separated by commas, got {text!r}"
    try:
        if ":" in text:
            start, stop, step = (float(v) for v in text.split(":"))
            if not (math.isfinite(start) and math.isfinite(stop)):
                raise argparse.ArgumentTypeError(usage)
            if not (math.isfinite(step) and step != 0):
                raise argparse.ArgumentTypeError(
                    f"the step must be a finite number other than 0, got {text!r}"
                )
            values = np.arange(start, stop - 1e-9 * step, step)
        else:
            values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(usage) from None
    if values.size == 0:
        raise argparse.ArgumentTypeError(f"gives no values, got {text!r}")
    if not np.isfinite(values).all():
        raise argparse.ArgumentTypeError(f"must be finite numbers, got {text!r}")
    return values


def feedrate(text):
    """A feedrate in mm/s the rig can run (refused before any port is opened)."""
    from pdm2learn.hardware._gcode import check_feedrate

    try:
        return check_feedrate(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def assignment(text):
    """``KEY=VALUE`` as a pair, VALUE read as JSON when it parses (numbers …)."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"must be KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except ValueError:
        return key, value


def json_object(text):
    """A JSON object (``{"key": value, ...}``) as a dict."""
    try:
        value = json.loads(text)
    except ValueError:
        value = None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object, got {text!r}")
    return value

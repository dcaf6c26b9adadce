"""Parameter constraints that name the unit: scikit-learn's, for physical quantities.

scikit-learn validates an estimator's parameters against its
``_parameter_constraints`` (``BaseEstimator._validate_params``) and says which
range a bad value left. A physical parameter is most often wrong by its unit
(a window margin of 5 meant as µs, a temperature in kelvin), which a range
alone does not reveal: these constraints say the unit and a typical value, and
bound the range to what is physically plausible, so that a value in the wrong
unit is refused rather than silently used.
"""

from numbers import Integral, Real

import numpy as np

from pdm2learn._compat import Constraint, Interval, Options

__all__ = ["Quantity", "Span"]

# How a unit is spelled out in messages.
_UNIT_NAMES = {
    "s": "seconds",
    "Hz": "hertz",
    "mm": "millimetres",
    "rad": "radians",
    "°C": "degrees Celsius",
    "%": "percent",
    "dB": "decibels",
}


def _unit_phrase(unit, typical):
    name = _UNIT_NAMES.get(unit, unit)
    return f"in {name} ({unit}), typically {typical:g} {unit}"


def _bound(value):
    return f"{value:g}" if isinstance(value, Real) else str(value)


class Quantity(Interval):
    """An :class:`~sklearn.utils._param_validation.Interval` with a unit.

    Parameters
    ----------
    type : {numbers.Integral, numbers.Real}
        The set of numbers the value belongs to.
    left, right : float or None
        Bounds of the plausible range (``None``: unbounded).
    closed : {"left", "right", "both", "neither"}
        Which bounds belong to the range.
    unit : str
        Symbol of the unit (``"s"``, ``"Hz"``, ``"mm"``, ``"°C"`` …).
    typical : float
        A typical value in that unit, quoted in the message.

    Examples
    --------
    >>> from numbers import Real
    >>> from pdm2learn.utils import Quantity
    >>> margin = Quantity(Real, 0, 1e-4, closed="both", unit="s", typical=5e-6)
    >>> print(margin)
    a float in the range [0, 0.0001] in seconds (s), typically 5e-06 s
    >>> margin.is_satisfied_by(0.5)
    False
    """

    def __init__(self, type, left, right, *, closed, unit, typical):
        super().__init__(type, left, right, closed=closed)
        self.unit = unit
        self.typical = typical

    def __str__(self):
        kind = "an int" if self.type is Integral else "a float"
        opening = "[" if self.closed in ("left", "both") else "("
        closing = "]" if self.closed in ("right", "both") else ")"
        left = "-inf" if self.left is None else _bound(self.left)
        right = "inf" if self.right is None else _bound(self.right)
        return (
            f"{kind} in the range {opening}{left}, {right}{closing} "
            f"{_unit_phrase(self.unit, self.typical)}"
        )


# An Options subclass only because scikit-learn's validation takes instances of
# its own constraint classes as they are and refuses any other constraint.
class Span(Options):
    """A ``(start, stop)`` pair of numbers with ``low <= start < stop <= high``.

    For search windows (times) and working ranges (distances).

    Parameters
    ----------
    low, high : float
        Plausible bounds of both ends.
    unit : str
        Symbol of the unit of both ends.
    typical : tuple of float
        A typical pair in that unit, quoted in the message.
    what : str, default="start, stop"
        Names of the two ends in the message.

    Examples
    --------
    >>> from pdm2learn.utils import Span
    >>> window = Span(0, 0.01, unit="s", typical=(60e-6, 90e-6))
    >>> window.is_satisfied_by((60e-6, 90e-6)), window.is_satisfied_by((60, 90))
    (True, False)
    """

    def __init__(self, low, high, *, unit, typical, what="start, stop"):
        Constraint.__init__(self)  # not Options': no set of options
        self.low = low
        self.high = high
        self.unit = unit
        self.typical = typical
        self.what = what

    def is_satisfied_by(self, val) -> bool:
        if isinstance(val, (str, bytes)):
            return False
        try:
            values = np.asarray(val, dtype=float)
        except (TypeError, ValueError):
            return False
        if values.shape != (2,) or not np.all(np.isfinite(values)):
            return False
        start, stop = values
        return bool(self.low <= start < stop <= self.high)

    def __str__(self):
        first, second = self.what.split(", ")
        name = _UNIT_NAMES.get(self.unit, self.unit)
        typical = ", ".join(f"{v:g}" for v in self.typical)
        return (
            f"a ({self.what}) pair in {name} ({self.unit}) with "
            f"{_bound(self.low)} <= {first} < {second} <= {_bound(self.high)}, "
            f"typically ({typical}) {self.unit}"
        )

"""Tools for writing pdm2learn stages: parameter constraints and estimator checks.

An estimator declares what its parameters may be in ``_parameter_constraints``,
as scikit-learn's do, and the stage base classes check them in ``fit``.
Besides scikit-learn's :class:`Interval`, :class:`RealNotInt`,
:class:`HasMethods`, :class:`StrOptions` and :class:`Options`,
:class:`Quantity` and :class:`Span` describe physical parameters: their
messages name the unit and a typical value. :func:`squeeze_channel` accepts
waveforms in both shapes the stages take. The checks a plugin runs in its own
tests are in :mod:`pdm2learn.utils.estimator_checks`.
"""

from pdm2learn._compat import HasMethods, Interval, Options, RealNotInt, StrOptions
from pdm2learn.utils._param_validation import Quantity, Span
from pdm2learn.utils._shapes import squeeze_channel

__all__ = [
    "HasMethods",
    "Interval",
    "Options",
    "Quantity",
    "RealNotInt",
    "Span",
    "StrOptions",
    "squeeze_channel",
]

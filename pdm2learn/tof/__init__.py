"""Time-of-flight estimation of the OA and US pulses.

:class:`BaseToFEstimator` is the contract of the ToF stage; a plugin subclasses
it and may use the helpers that the built-in estimator is made of: the search
windows from labelled shots (:func:`find_search_windows`, on the arrival-time
line of :func:`find_arrival_line`), reference pulses (:func:`learn_template`,
:func:`learn_references`) and the US search around twice the OA time
(:func:`us_search_window`).
"""

from pdm2learn.tof._base import TOF_COLUMNS, BaseToFEstimator, us_search_window
from pdm2learn.tof._cross_correlation import CrossCorrelationToF
from pdm2learn.tof._discovery import (
    ROUND_TRIPS,
    SearchWindows,
    find_arrival_line,
    find_search_windows,
    learn_template,
)
from pdm2learn.tof._references import References, learn_references

__all__ = [
    "ROUND_TRIPS",
    "TOF_COLUMNS",
    "BaseToFEstimator",
    "CrossCorrelationToF",
    "References",
    "SearchWindows",
    "find_arrival_line",
    "find_search_windows",
    "learn_references",
    "learn_template",
    "us_search_window",
]

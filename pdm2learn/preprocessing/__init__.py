"""Preprocessing of raw waveforms: band-pass filtering, time windows, averaging."""

from pdm2learn.preprocessing._averaging import average_shots
from pdm2learn.preprocessing._bandpass import BandPassFilter
from pdm2learn.preprocessing._window import TimeWindow

__all__ = ["BandPassFilter", "TimeWindow", "average_shots"]

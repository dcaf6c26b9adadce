"""Preprocessing of raw waveforms: band-pass filtering and shot averaging."""

from pdm2learn.preprocessing._averaging import average_shots
from pdm2learn.preprocessing._bandpass import BandPassFilter

__all__ = ["BandPassFilter", "average_shots"]

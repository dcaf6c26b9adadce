"""Time-of-flight estimation of the OA and US pulses."""

from pdm2learn.tof._cross_correlation import CrossCorrelationToF

__all__ = ["CrossCorrelationToF"]

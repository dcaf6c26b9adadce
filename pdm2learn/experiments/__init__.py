"""The paper's experiments, runnable on the virtual sensor or on recorded data."""

from pdm2learn.experiments._ranging import plot_ranging, ranging_experiment

__all__ = ["plot_ranging", "ranging_experiment"]

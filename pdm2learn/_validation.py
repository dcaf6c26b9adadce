"""Input checks shared by the stages, with messages that say how to fix the input."""

import numbers

import numpy as np

__all__ = ["check_fs", "check_waveforms"]


def check_fs(fs):
    """Return ``fs`` as a float, or raise if it is not a positive sample rate."""
    if (
        isinstance(fs, bool)
        or not isinstance(fs, numbers.Real)
        or not np.isfinite(fs)
        or fs <= 0
    ):
        raise ValueError(f"fs must be a positive sample rate in Hz, got {fs!r}.")
    return float(fs)


def check_waveforms(X):
    """Reduce validated waveforms to 2-D ``(n_waveforms, n_timepoints)``.

    Accepts the scikit-learn 2-D shape and the time-series 3-D shape
    ``(n_waveforms, 1, n_timepoints)`` with a single channel.
    """
    if X.ndim == 3:
        if X.shape[1] != 1:
            raise ValueError(
                "Expected one channel in 3-D waveforms (n_waveforms, 1, "
                f"n_timepoints), got {X.shape[1]} channels; process each channel "
                "separately."
            )
        return X[:, 0, :]
    if X.ndim != 2:
        raise ValueError(
            f"Expected waveforms of shape (n_waveforms, n_timepoints), got {X.ndim}-D "
            f"input of shape {X.shape}."
        )
    return X

"""The waveform shapes every stage accepts."""

import numpy as np

__all__ = ["squeeze_channel"]


def squeeze_channel(X) -> "np.ndarray | object":
    """Waveforms as 2-D ``(n_waveforms, n_timepoints)``, before validation.

    Accepts the scikit-learn 2-D shape and the time-series 3-D shape
    ``(n_waveforms, 1, n_timepoints)`` with a single channel, so that a stage
    fitted on one shape accepts the other. Other inputs are returned as they
    are, for ``validate_data`` to check.
    """
    ndim = getattr(X, "ndim", None)
    if ndim is None:
        X = np.asarray(X)
        ndim = X.ndim
    if ndim == 3:
        if X.shape[1] != 1:
            raise ValueError(
                "Expected one channel in 3-D waveforms (n_waveforms, 1, "
                f"n_timepoints), got {X.shape[1]} channels; process each channel "
                "separately."
            )
        return X[:, 0, :]
    if ndim > 3:
        raise ValueError(
            "Expected waveforms of shape (n_waveforms, n_timepoints), got "
            f"{ndim}-D input of shape {X.shape}."
        )
    return X

"""Input checks shared by the stages, with messages that say how to fix the input."""

import numbers

import numpy as np
from sklearn.utils.validation import (
    _check_feature_names,
    _check_n_features,
    validate_data,
)

__all__ = ["check_fs", "squeeze_channel", "validate_for_transform"]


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


def squeeze_channel(X):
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


def validate_for_transform(estimator, X, *, allow_nan=False, **check_params):
    """``validate_data(estimator, X, reset=False, ...)`` for the per-shot path.

    scikit-learn's array checks cost about 0.15 ms a call, a large share of a
    single shot's latency budget across four pipeline steps. A 2-D float
    ``ndarray`` that already passes them (non-empty; finite, or NaN allowed
    when ``allow_nan``) only has its feature count and names checked, as
    ``validate_data`` checks them; any other
    input gets the full checks, with their messages.
    """
    if (
        type(X) is np.ndarray
        and X.ndim == 2
        and X.dtype in (np.float64, np.float32)
        and X.size > 0
        and (not np.isinf(X).any() if allow_nan else np.isfinite(X).all())
    ):
        # What validate_data(..., skip_check_array=True) checks, without its
        # dataframe detection (≈ 45 µs): a bare ndarray has no feature names, so
        # the names check can only warn, and only if fit saw names.
        if getattr(estimator, "feature_names_in_", None) is not None:
            _check_feature_names(estimator, X, reset=False)
        _check_n_features(estimator, X, reset=False)
        return X
    return validate_data(
        estimator,
        X,
        reset=False,
        ensure_all_finite="allow-nan" if allow_nan else True,
        **check_params,
    )

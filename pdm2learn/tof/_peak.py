"""Locating a cross-correlation peak to a fraction of a sample.

Measured against the Cramér–Rao bound (``benchmarks/bench_subsample.py``,
reference/physics.md §11): the three-point cosine fit reaches the bound on
oscillatory correlation peaks with a bias below 0.1 ns at 10 MHz, while the
parabola is biased when there are few samples per carrier cycle and the bare
argmax (the paper's eq. 2) has a bias of up to half a sample.
"""

import numpy as np

__all__ = ["SUBSAMPLE_METHODS", "refine_peak"]

SUBSAMPLE_METHODS = ("cosine", "parabolic", "none")


def _parabolic(left, centre, right):
    curvature = left - 2.0 * centre + right
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = 0.5 * (left - right) / curvature
    return np.where(curvature < 0, offset, 0.0)


def _cosine(left, centre, right):
    # Fit y(k) = A cos(ωk + θ) through the three samples; the peak is at -θ/ω.
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_w = (left + right) / (2.0 * centre)
        valid = (centre > 0) & (np.abs(cos_w) < 1.0)
        omega = np.arccos(np.where(valid, cos_w, 0.0))
        theta = np.arctan2(left - right, 2.0 * centre * np.sin(omega))
        offset = -theta / omega
    # Outside the cosine model's domain the parabola is the honest fallback.
    return np.where(
        valid & (np.abs(offset) <= 1.0), offset, _parabolic(left, centre, right)
    )


def refine_peak(left, centre, right, method="cosine"):
    """Fractional offset (in samples, within ±1) of a peak from its three samples.

    Parameters
    ----------
    left, centre, right : ndarray
        Correlation values at lags ``k - 1``, ``k`` and ``k + 1`` around an
        integer maximum ``k``.
    method : {"cosine", "parabolic", "none"}, default="cosine"

    Returns
    -------
    offset : ndarray
        The peak lies at ``k + offset``.
    """
    if method == "cosine":
        offset = _cosine(left, centre, right)
    elif method == "parabolic":
        offset = _parabolic(left, centre, right)
    elif method == "none":
        offset = np.zeros_like(centre)
    else:
        raise ValueError(
            f"subsample must be one of {SUBSAMPLE_METHODS}, got {method!r}."
        )
    return np.clip(offset, -1.0, 1.0)

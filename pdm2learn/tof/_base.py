"""The contract of a time-of-flight estimator, and what every one shares."""

from abc import ABCMeta, abstractmethod
from typing import ClassVar, Self

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from pdm2learn._validation import (
    SAMPLE_RATE,
    check_magnitude,
    validate_for_transform,
)
from pdm2learn.utils import squeeze_channel

__all__ = ["TOF_COLUMNS", "BaseToFEstimator", "us_search_window"]

TOF_COLUMNS = ("tof_oa", "tof_us")
# What ``_estimate`` must return besides the times of flight.
_QUALITY_COLUMNS = ("quality_oa", "quality_us")
# Waveforms are volts or ADC counts: samples beyond this are a unit or file
# error (and overflow the single-precision correlations of some estimators).
_MAX_SAMPLE = 1e30


def us_search_window(oa_arrival, window_margin) -> tuple[np.ndarray, np.ndarray]:
    """Where the US echo can arrive, given the OA pulse's arrival.

    The US echo travels the OA pulse's path twice, so it arrives at about
    twice the OA time. Searching only there keeps the second OA echo (at
    three times the OA time) out of the US search at short range.

    Parameters
    ----------
    oa_arrival : ndarray of shape (n_waveforms,)
        Arrival of each shot's OA pulse in s from the trigger; ``NaN`` where
        there is none.
    window_margin : float
        Half-width of the search in s.

    Returns
    -------
    start, stop : ndarray of shape (n_waveforms,)
        The US search of each shot in s from the trigger: ``2 · oa_arrival ∓
        window_margin``; ``-inf, inf`` (search the whole US window) where the
        OA pulse was not found.
    """
    centre = 2.0 * np.asarray(oa_arrival, dtype=float)
    found = np.isfinite(centre)
    start = np.where(found, centre - window_margin, -np.inf)
    stop = np.where(found, centre + window_margin, np.inf)
    return start, stop


class BaseToFEstimator(TransformerMixin, BaseEstimator, metaclass=ABCMeta):
    """Base class of the ToF estimators: waveforms in, one-way times of flight out.

    The contract of the ToF stage, which this class enforces:

    - input: band-passed waveforms of shape ``(n_waveforms, n_timepoints)`` or
      the time-series shape ``(n_waveforms, 1, n_timepoints)``, sampled at
      the parameter ``fs`` in Hz; ``fit`` takes the target distances ``y`` in
      mm when it needs them (labelled calibration shots);
    - output: ``transform`` gives the one-way times of flight ``tof_oa``,
      ``tof_us`` in s, shape ``(n_waveforms, 2)`` (the US round trip halved);
      ``NaN`` where a modality has no pulse, never a guess; ``estimate``
      gives them with ``quality_oa``, ``quality_us`` (how well each pulse
      matches what the estimator looks for, in [-1, 1], higher is better) and
      any other columns the estimator reports.

    A subclass defines ``__init__`` with its parameters (``fs`` among them,
    stored verbatim), declares them in ``_parameter_constraints`` (extending
    this class's), and implements ``_fit(X, y)`` and ``_estimate(X)``. Both
    receive validated waveforms ``X``, a 2-D float ndarray, and ``y`` is
    ``None`` or a float array of distances in mm; ``_estimate`` returns a
    dict of arrays of shape ``(n_waveforms,)`` with at least the keys
    ``tof_oa``, ``tof_us``, ``quality_oa`` and ``quality_us``. Helpers for
    what most estimators need are public: :func:`find_search_windows`,
    :func:`learn_template`, :func:`learn_references` and
    :func:`us_search_window`.

    Parameters
    ----------
    fs : float
        Sampling rate of the waveforms in Hz (subclasses give the default).

    Attributes
    ----------
    n_features_in_ : int
        Samples per waveform.
    """

    _parameter_constraints: ClassVar[dict] = {
        "fs": [SAMPLE_RATE],
    }

    def fit(self, X, y=None) -> Self:
        """Validate the parameters and waveforms, then fit.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed training waveforms.
        y : array-like of shape (n_waveforms,), default=None
            Target distance in mm of each waveform, for estimators that learn
            from labelled shots.

        Returns
        -------
        self : object
        """
        self._validate_params()
        X = squeeze_channel(X)
        if y is None:
            X = validate_data(self, X, dtype=[np.float64, np.float32])
        else:
            X, y = validate_data(
                self, X, y, dtype=[np.float64, np.float32], y_numeric=True
            )
            y = np.asarray(y, dtype=float)
        waveforms = X.astype(np.float64, copy=False)
        check_magnitude(waveforms, _MAX_SAMPLE, "The waveforms")
        return self._fit(waveforms, y)

    def transform(self, X) -> np.ndarray:
        """One-way times of flight.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed waveforms.

        Returns
        -------
        tof : ndarray of shape (n_waveforms, 2)
            Columns ``tof_oa`` and ``tof_us`` in s; the US round trip is halved.
            ``NaN`` where the modality has no pulse.
        """
        result = self._checked_estimate(X)
        return np.column_stack([result["tof_oa"], result["tof_us"]])

    def estimate(self, X) -> pd.DataFrame:
        """Times of flight with their quality, and what else the estimator reports.

        Parameters
        ----------
        X : array-like of shape (n_waveforms, n_timepoints) or (n_waveforms, 1, n_t)
            Band-passed waveforms.

        Returns
        -------
        result : pandas.DataFrame
            Columns ``tof_oa`` and ``tof_us`` (one-way, s; ``NaN`` = no pulse),
            ``quality_oa`` and ``quality_us`` (in [-1, 1], higher is better) and
            the estimator's own columns.
        """
        return pd.DataFrame(self._checked_estimate(X))

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """Output column names: ``tof_oa``, ``tof_us``."""
        check_is_fitted(self, "n_features_in_")
        return np.asarray(TOF_COLUMNS, dtype=object)

    def _checked_estimate(self, X):
        # A named attribute spares check_is_fitted its scan of every attribute.
        check_is_fitted(self, "n_features_in_")
        waveforms = validate_for_transform(
            self, squeeze_channel(X), dtype=[np.float64, np.float32]
        )
        check_magnitude(waveforms, _MAX_SAMPLE, "The waveforms")
        result = self._estimate(waveforms)
        missing = [c for c in (*TOF_COLUMNS, *_QUALITY_COLUMNS) if c not in result]
        if missing:
            raise RuntimeError(
                f"{type(self).__name__}._estimate returned no {', '.join(missing)}: "
                "a ToF estimator reports tof_oa, tof_us, quality_oa and quality_us."
            )
        return result

    @abstractmethod
    def _fit(self, X, y):
        """Fit on validated waveforms ``X`` (2-D float) and distances ``y`` (or None).

        Returns ``self``.
        """

    @abstractmethod
    def _estimate(self, X):
        """Dict of per-shot arrays: ``tof_oa``, ``tof_us``, ``quality_*`` and more."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        return tags

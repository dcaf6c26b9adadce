"""What every rectifier shares: inputs, weights, robustness, temperature, names."""

import warnings
from abc import ABCMeta, abstractmethod
from numbers import Real
from typing import ClassVar, Self

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import (
    check_is_fitted,
    validate_data,
)

from pdm2learn._compat import check_sample_weight, validate_parameter_constraints
from pdm2learn._validation import (
    modality_columns,
    modality_feature_names_in,
    validate_for_transform,
)
from pdm2learn.acoustics import sound_speed
from pdm2learn.exceptions import MissingModalityWarning
from pdm2learn.rectification._robust import LOSSES, fit_robustly
from pdm2learn.rectification._variance import VARIANCE_METHODS, measurement_weights
from pdm2learn.utils import Quantity, StrOptions

__all__ = ["BaseRectifier"]


def _distance_name(name):
    """``tof_oa`` → ``d_oa``; any other input name ``x`` → ``d_x``."""
    return "d_" + str(name).removeprefix("tof_")


class BaseRectifier(TransformerMixin, BaseEstimator, metaclass=ABCMeta):
    """Base class of the rectifiers: one map per modality from ToF to distance.

    A subclass supplies the map; this class does the rest, the same way for
    every rectifier:

    - input checks: times of flight ``(n_samples, n_modalities)`` in s, ``NaN``
      where a modality did not respond (left out of that modality's fit, and
      ``NaN`` in the output); a modality without any reading in training
      warns and is reported ``NaN``;
    - the weight of each reading: ``sample_weight`` if given, else the inverse
      of its measurement variance, estimated from the repeated shots at each
      commanded distance as ``variance`` says (``docs/rectification.md``,
      Rectification, compares the choices);
    - ``loss="huber"``: Huber's robust fit by iteratively reweighted least
      squares, reporting the readings it down-weighted in ``downweighted_``;
    - temperature compensation: ``temperature`` is the air temperature of the
      shots being processed. ``fit`` records it; when ``transform`` runs with
      another one, every ToF is scaled by ``c(T_now) / c(T_fit)`` (Cramer's
      sound speed, :func:`pdm2learn.acoustics.sound_speed`) before the map, as
      the whole acoustic path, inside the sensor and out to the target, is
      air. Both ``None``: no compensation. One ``None`` and not the other is
      an error, because compensation needs both ends;
    - column names: inputs ``tof_oa``, ``tof_us`` give outputs ``d_oa``,
      ``d_us``; columns seen by position are those of the ToF stage, in that
      order, so the names are the same whether or not ``fit`` saw a frame.

    A subclass defines ``__init__`` with its own parameters plus ``variance``,
    ``loss``, ``temperature`` and ``humidity`` (stored verbatim), declares
    its own in ``_parameter_constraints`` (extending this class's; ``fit``
    validates them all) and implements ``_fit_column(t, d, weight,
    previous)``: the weighted least-squares fit of one modality, returning a
    callable that maps finite ToFs in s (1-D array) to distances in mm.
    ``previous`` is ``None``, or during a robust fit the map of the previous
    reweighting step: a map that tunes itself to the data (a smoothing
    parameter, say) keeps that tuning from it, so that the reweighting
    converges. Optionally ``_check_column(column, t, d)`` raises a
    ``ValueError`` if a modality has too few readings.

    Attributes
    ----------
    maps_ : list of callable or None, of length ``n_features_in_``
        The fitted map of each column (``None`` for a column that had no
        readings in training).
    downweighted_ : ndarray of bool of shape ``(n_samples, n_features_in_)``
        Over the training rows: ``True`` where the Huber fit down-weighted
        the reading (its residual was beyond 1.345 robust standard
        deviations). All ``False`` for ``loss="squared"`` and for missing
        readings.
    fit_temperature_ : float or None
        Air temperature in °C given in ``fit`` (``temperature``).
    fit_sound_speed_ : float or None
        Sound speed in m/s at ``fit_temperature_`` and ``humidity``.
    n_features_in_ : int
        Number of input columns (ToF modalities).
    feature_names_in_ : ndarray of shape ``(n_features_in_,)``
        Input column names, when the input had them.
    """

    _parameter_constraints: ClassVar[dict] = {
        "variance": [StrOptions(set(VARIANCE_METHODS))],
        "loss": [StrOptions(set(LOSSES))],
        # Kelvin or Fahrenheit by mistake lie beyond the range.
        "temperature": [
            Quantity(Real, -50, 80, closed="both", unit="°C", typical=21),
            None,
        ],
        "humidity": [Quantity(Real, 0, 100, closed="both", unit="%", typical=50)],
    }

    def fit(self, X, y, sample_weight=None) -> Self:
        """Fit one map per column of times of flight.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Times of flight in s; ``NaN`` where a modality did not respond.
        y : array-like of shape (n_samples,)
            True (commanded) distance in mm.
        sample_weight : array-like of shape (n_samples,), default=None
            Weights of the readings, used instead of the measurement variances.

        Returns
        -------
        self : object
        """
        self._validate_params()
        X, y = validate_data(self, X, y, ensure_all_finite="allow-nan", y_numeric=True)
        if sample_weight is not None:
            sample_weight = check_sample_weight(sample_weight, X)
        self.fit_temperature_ = self._temperature()
        self.fit_sound_speed_ = self._sound_speed()
        self.downweighted_ = np.zeros(X.shape, dtype=bool)
        self.maps_ = []
        for j in range(X.shape[1]):
            observed = np.isfinite(X[:, j])
            if not observed.any():
                warnings.warn(
                    f"Column {j} has no readings in the training data (all NaN): that "
                    "modality will be reported as NaN.",
                    MissingModalityWarning,
                    stacklevel=2,
                )
                self.maps_.append(None)
                continue
            t, d = X[observed, j], y[observed]
            self._check_column(j, t, d)
            weight = (
                sample_weight[observed]
                if sample_weight is not None
                else measurement_weights(t, d, self.variance)
            )
            column_map, robust_weight = fit_robustly(
                self._fit_column, t, d, weight, self.loss
            )
            self.downweighted_[observed, j] = robust_weight < 1
            self.maps_.append(column_map)
        return self

    def transform(self, X, temperature=None) -> np.ndarray:
        """Distances from times of flight.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_modalities)
            Times of flight in s; ``NaN`` passes through.
        temperature : float or array-like of shape (n_samples,), default=None
            Air temperature in °C of each shot, for shots taken while the air
            drifts; ``None`` takes the ``temperature`` parameter for all of
            them. In a pipeline it is passed as metadata: enable
            ``sklearn.set_config(enable_metadata_routing=True)`` and call
            ``set_transform_request(temperature=True)`` on the rectifier.

        Returns
        -------
        d : ndarray of shape (n_samples, n_modalities)
            Distance in mm per modality.
        """
        check_is_fitted(self, "maps_")  # named: no attribute scan
        X = validate_for_transform(
            self,
            X,
            allow_nan=True,
            positional_names=modality_columns("tof", self.n_features_in_),
        )
        scale = self._tof_scale(temperature, X.shape[0])
        if np.ndim(scale) or scale != 1.0:
            X = X * np.reshape(scale, (-1, 1))
        out = np.full(X.shape, np.nan)
        for j, column_map in enumerate(self.maps_):
            t = X[:, j]
            finite = np.isfinite(t)
            if column_map is None or not finite.any():
                continue
            # Maps see finite ToFs only; indexing is skipped when all are (the
            # per-shot path).
            if finite.all():
                out[:, j] = column_map(t)
            else:
                out[finite, j] = column_map(t[finite])
        return out

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """``d_oa``, ``d_us`` for ``tof_oa``, ``tof_us`` inputs; ``d_<name>`` else."""
        check_is_fitted(self)
        names = modality_feature_names_in(self, input_features, "tof")
        return np.asarray([_distance_name(n) for n in names], dtype=object)

    @abstractmethod
    def _fit_column(self, t, d, weight, previous):
        """The map of one column: a callable from finite ToFs (s) to mm."""

    def _check_column(self, column, t, d):
        """Raise a ``ValueError`` if one column's readings cannot be fitted."""

    def _temperature(self):
        """``temperature`` as a float in °C, or ``None``.

        Checked here as well as in ``fit``: it is set between ``fit`` and
        ``transform`` when the air changes.
        """
        self._check_air()
        return None if self.temperature is None else float(self.temperature)

    def _check_air(self):
        names = ("temperature", "humidity")
        validate_parameter_constraints(
            {n: BaseRectifier._parameter_constraints[n] for n in names},
            {n: getattr(self, n) for n in names},
            caller_name=type(self).__name__,
        )

    def _sound_speed(self):
        """Sound speed in m/s at ``temperature`` and ``humidity``, or ``None``."""
        temperature = self._temperature()
        return None if temperature is None else sound_speed(temperature, self.humidity)

    def _tof_scale(self, temperature, n_samples):
        """Factor (scalar or per shot) taking ToFs to the fit's temperature."""
        if temperature is None:
            now = self._sound_speed()
        else:
            temperature = np.asarray(temperature, dtype=float)
            if temperature.shape not in ((), (n_samples,)) or not np.all(
                np.isfinite(temperature)
            ):
                raise ValueError(
                    "transform's temperature must be one finite air temperature in "
                    f"°C, or one per shot ({n_samples}), got shape "
                    f"{temperature.shape}."
                )
            self._check_air()
            now = sound_speed(temperature, self.humidity)
        if now is None and self.fit_sound_speed_ is None:
            return 1.0
        if self.fit_sound_speed_ is None:
            given = (
                f"temperature={self.temperature!r} °C was given"
                if temperature is None
                else "Per-shot temperatures were given"
            )
            raise ValueError(
                f"{given}, but {type(self).__name__} was fitted with "
                "temperature=None, so there is no calibration "
                "temperature to compensate from: refit with temperature set to "
                "the air temperature of the calibration shots, or set "
                "temperature=None."
            )
        if now is None:
            raise ValueError(
                f"{type(self).__name__} was fitted at {self.fit_temperature_:g} °C, "
                "but temperature=None now: give the air temperature in °C of these "
                "shots (the calibration's, if it has not changed)."
            )
        return now / self.fit_sound_speed_

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        tags.target_tags.required = True
        return tags

"""Input checks shared by the stages, with messages that say how to fix the input."""

from numbers import Real

import numpy as np
from sklearn.utils import check_array, get_tags

from pdm2learn._compat import (
    check_feature_names,
    check_n_features,
    feature_names_in,
    get_feature_names,
)
from pdm2learn.utils import Quantity

__all__ = [
    "MODALITIES",
    "SAMPLE_RATE",
    "check_magnitude",
    "modality_columns",
    "modality_feature_names_in",
    "validate_for_transform",
]

# The ToF stage's output columns, in order: tof_oa, tof_us. The stages after it
# take their columns by position in this order, and name them after it.
MODALITIES = ("oa", "us")

# The constraint of every ``fs`` parameter: a rate in kHz or MHz by mistake
# lies below the range.
SAMPLE_RATE = Quantity(Real, 1e3, 1e11, closed="both", unit="Hz", typical=10e6)


def modality_columns(prefix, n_columns):
    """Names ``<prefix>_oa``, ``<prefix>_us`` of positional modality columns.

    ``None`` when ``n_columns`` is not the number of modalities: such columns
    are not the ToF stage's output, so they get no modality names.
    """
    if n_columns != len(MODALITIES):
        return None
    return np.asarray([f"{prefix}_{m}" for m in MODALITIES], dtype=object)


def modality_feature_names_in(estimator, input_features, prefix):
    """Input names of a stage whose columns are the modalities.

    As :func:`pdm2learn._compat.feature_names_in`, except that a
    stage fitted without names calls its columns ``<prefix>_oa``,
    ``<prefix>_us`` (their position in the ToF stage's output) rather than
    ``x0``, ``x1``, so that its output is named the same whether or not a
    frame reached it in ``fit``.
    """
    if input_features is None and getattr(estimator, "feature_names_in_", None) is None:
        input_features = modality_columns(prefix, estimator.n_features_in_)
    return feature_names_in(estimator, input_features)


def _takes_waveforms(estimator):
    """Whether the estimator's columns are the time samples of waveforms.

    Stages that accept 3-D time-series input (``(n, 1, n_timepoints)``) read
    their 2-D columns as time samples.
    """
    return get_tags(estimator).input_tags.three_d_array


def _check_column_names(estimator, X, positional_names):
    """``check_feature_names(estimator, X, reset=False)``, minus false alarms.

    scikit-learn warns when names were seen in ``fit`` but not now, or now but
    not in ``fit``. No warning is due when the named side only spells out what
    the columns mean by position: any names of waveform samples (their meaning
    is their order), or the ``positional_names`` of a stage's columns (e.g.
    ``tof_oa``, ``tof_us``). Names on both sides must still match.
    """
    fitted = getattr(estimator, "feature_names_in_", None)
    given = None if type(X) is np.ndarray else get_feature_names(X)
    if fitted is None and given is None:
        return
    if (fitted is None) != (given is None):
        named = given if fitted is None else fitted
        if _takes_waveforms(estimator) or (
            positional_names is not None and np.array_equal(named, positional_names)
        ):
            return
    check_feature_names(estimator, X, reset=False)


def validate_for_transform(
    estimator, X, *, allow_nan=False, positional_names=None, **check_params
):
    """``validate_data(estimator, X, reset=False, ...)`` for the per-shot path.

    Two differences. Column names are checked by :func:`_check_column_names`,
    which does not warn about names that only restate what the columns mean
    by position (``positional_names``, or a waveform's samples). And
    scikit-learn's array checks cost about 0.15 ms a call, a large share of a
    single shot's latency budget across four pipeline steps: a 2-D float
    ``ndarray`` that already passes them (non-empty; finite, or NaN allowed
    when ``allow_nan``) only has its names and feature count checked. Any
    other input gets the full checks, with their messages.
    """
    _check_column_names(estimator, X, positional_names)
    if not (
        type(X) is np.ndarray
        and X.ndim == 2
        and X.dtype in (np.float64, np.float32)
        and X.size > 0
        and (not np.isinf(X).any() if allow_nan else np.isfinite(X).all())
    ):
        X = check_array(
            X,
            input_name="X",
            estimator=estimator,
            ensure_all_finite="allow-nan" if allow_nan else True,
            **check_params,
        )
    check_n_features(estimator, X, reset=False)
    return X


def check_magnitude(X, limit, what):
    """Raise if a validated array holds values beyond ``limit`` in magnitude.

    Waveforms are volts or ADC counts; values beyond any such scale are a unit
    or file error, and would otherwise end as overflow warnings and NaN.
    """
    largest = float(np.max(np.abs(X))) if X.size else 0.0
    if largest > limit:
        raise ValueError(
            f"{what} hold values up to {largest:.3g}, beyond the {limit:.0e} this "
            "stage computes with; rescale them (to volts or ADC counts, say)."
        )

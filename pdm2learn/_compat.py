"""The private scikit-learn and scipy helpers the package uses, in one place.

scikit-learn's feature-name and sample-weight checks and scipy's compiled
``sosfilt`` kernel are not public API: a release may rename, move or change
them. Every use goes through this module, which looks each one up on first use
(not at import) and caches the answer. Where a public route exists, a missing
helper falls back to it; the private paths stay the default because they give
scikit-learn's own messages and, for ``sosfilt``, a large share of a single
shot's filtering time.
"""

import functools
import importlib
import numbers

import numpy as np
from scipy import signal

# scikit-learn's parameter-validation vocabulary, which every estimator's
# ``_parameter_constraints`` is written in (as in scikit-learn itself and
# imbalanced-learn). Constraints are built in class bodies, so these are
# imported with the package: a release that moves them fails here, in one
# place, rather than in every module.
from sklearn.utils._param_validation import (
    HasMethods,
    Interval,
    Options,
    RealNotInt,
    StrOptions,
    _Constraint,
    make_constraint,
    validate_parameter_constraints,
)
from sklearn.utils.validation import validate_data

__all__ = [
    "Constraint",
    "HasMethods",
    "Interval",
    "Options",
    "RealNotInt",
    "StrOptions",
    "check_feature_names",
    "check_n_features",
    "check_sample_weight",
    "feature_names_in",
    "get_feature_names",
    "make_constraint",
    "sosfilt_rows",
    "validate_parameter_constraints",
]

Constraint = _Constraint  # the base class of a custom constraint

_SKLEARN_VALIDATION = "sklearn.utils.validation"


@functools.cache
def _private(module, name):
    """``module.name``, or ``None`` if this version of the library lacks it."""
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return None


def get_feature_names(X):
    """Column names of ``X`` as an object array, or ``None`` if it has none.

    Parameters
    ----------
    X : array-like
        Any input; only data frames carry names.

    Returns
    -------
    names : ndarray of str or None
        The column names when they are all strings.
    """
    private = _private(_SKLEARN_VALIDATION, "_get_feature_names")
    if private is not None:
        return private(X)
    columns = getattr(X, "columns", None)
    if columns is None or not all(isinstance(c, str) for c in columns):
        return None
    return np.asarray(columns, dtype=object)


def check_feature_names(estimator, X, *, reset):
    """Record (``reset=True``) or check the column names of ``X``.

    Parameters
    ----------
    estimator : BaseEstimator
    X : array-like
    reset : bool
        Whether this is ``fit`` (names are stored) or a later call (names are
        compared with those of ``fit``, warning or raising as scikit-learn does).
    """
    private = _private(_SKLEARN_VALIDATION, "_check_feature_names")
    if private is not None:
        private(estimator, X, reset=reset)
    else:
        # The public validate_data checks the names first; skipping the array
        # checks and the 2-D requirement leaves only that step.
        validate_data(estimator, X, reset=reset, skip_check_array=True, ensure_2d=False)


def check_n_features(estimator, X, *, reset):
    """Record (``reset=True``) or check the number of columns of a 2-D ``X``.

    Parameters
    ----------
    estimator : BaseEstimator
    X : ndarray of shape (n_samples, n_features)
    reset : bool

    Raises
    ------
    ValueError
        When ``reset`` is false and ``X`` has another number of columns than
        in ``fit``.
    """
    private = _private(_SKLEARN_VALIDATION, "_check_n_features")
    if private is not None:
        private(estimator, X, reset=reset)
        return
    n_features = X.shape[1]
    if reset:
        estimator.n_features_in_ = n_features
        return
    expected = estimator.n_features_in_
    if n_features != expected:
        raise ValueError(
            f"X has {n_features} features, but {type(estimator).__name__} is "
            f"expecting {expected} features as input."
        )


def feature_names_in(estimator, input_features=None):
    """The input feature names of a fitted estimator, as ``get_feature_names_out``.

    Parameters
    ----------
    estimator : BaseEstimator
        Fitted, with ``n_features_in_`` and possibly ``feature_names_in_``.
    input_features : array-like of str or None, default=None
        Names to check against those seen in ``fit``; ``None`` uses them, or
        ``x0``, ``x1``, … when ``fit`` saw none.

    Returns
    -------
    names : ndarray of str
    """
    private = _private(_SKLEARN_VALIDATION, "_check_feature_names_in")
    if private is not None:
        return private(estimator, input_features)
    fitted = getattr(estimator, "feature_names_in_", None)
    if input_features is None:
        if fitted is not None:
            return fitted
        return np.asarray([f"x{i}" for i in range(estimator.n_features_in_)], object)
    names = np.asarray(input_features, dtype=object)
    if fitted is not None and not np.array_equal(fitted, names):
        raise ValueError("input_features is not equal to feature_names_in_")
    if fitted is None and len(names) != estimator.n_features_in_:
        raise ValueError(
            f"input_features should have length equal to number of features "
            f"({estimator.n_features_in_}), got {len(names)}"
        )
    return names


def check_sample_weight(sample_weight, X):
    """Sample weights as a float array of one weight per row of ``X``.

    Parameters
    ----------
    sample_weight : float, array-like of shape (n_samples,) or None
        ``None`` weighs every sample 1, a number weighs every sample by it.
    X : ndarray of shape (n_samples, n_features)

    Returns
    -------
    sample_weight : ndarray of shape (n_samples,)
    """
    private = _private(_SKLEARN_VALIDATION, "_check_sample_weight")
    if private is not None:
        return private(sample_weight, X)
    n_samples = X.shape[0]
    if sample_weight is None or isinstance(sample_weight, numbers.Number):
        return np.full(n_samples, 1.0 if sample_weight is None else sample_weight)
    weight = np.asarray(sample_weight, dtype=np.float64)
    if weight.ndim != 1:
        raise ValueError("Sample weights must be 1D array or scalar")
    if weight.shape != (n_samples,):
        raise ValueError(
            f"sample_weight.shape == {weight.shape}, expected {(n_samples,)}!"
        )
    if not np.isfinite(weight).all():
        raise ValueError("Input sample_weight contains NaN or infinity.")
    return weight


def sosfilt_rows(sos, y, state):
    """``scipy.signal.sosfilt`` along the rows of ``y``, in place.

    On one waveform the public function's argument handling costs twice its
    filtering, so scipy's compiled kernel behind it is called directly when
    this scipy has one that agrees with the public function.

    Parameters
    ----------
    sos : ndarray of float64, shape (n_sections, 6)
        Writeable second-order sections.
    y : ndarray of float64, shape (n, n_samples)
        C-contiguous; filtered in place.
    state : ndarray of float64, shape (n, n_sections, 2)
        Initial conditions of every row; overwritten.
    """
    kernel = _sosfilt_kernel()
    if kernel is not None:
        kernel(sos, y, state)
    else:
        y[...], _ = signal.sosfilt(sos, y, axis=1, zi=state.transpose(1, 0, 2))


@functools.cache
def _sosfilt_kernel():
    """scipy's compiled sosfilt kernel, if this scipy has one that behaves."""
    kernel = _private("scipy.signal._sosfilt", "_sosfilt")
    return kernel if kernel is not None and _agrees_with_sosfilt(kernel) else None


def _agrees_with_sosfilt(kernel):
    """Whether ``kernel(sos, x, state)`` filters ``x`` in place as ``sosfilt``.

    The kernel is private to scipy (behind ``signal.sosfilt`` since 1.2); a
    change of its signature or meaning must fall back to the public path, so
    it is checked once, on a small signal, before its first use.
    """
    sos = signal.butter(2, [0.1, 0.3], btype="bandpass", output="sos")
    x = np.random.default_rng(0).standard_normal((2, 32))
    state = np.ones((2, len(sos), 2))
    expected, _ = signal.sosfilt(sos, x, axis=1, zi=state.transpose(1, 0, 2))
    got = x.copy()
    try:
        kernel(sos, got, state.copy())
    except Exception:  # any failure at all means: do not use it
        return False
    return np.array_equal(got, expected)

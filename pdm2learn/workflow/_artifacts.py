"""Fitted models on disk: joblib files that say what they are and what made them."""

from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import joblib

if TYPE_CHECKING:
    from sklearn.base import BaseEstimator

__all__ = ["load_model", "save_model"]

FORMAT = "pdm2learn-model"
KINDS = ("ranging", "classifier")


def save_model(model, path, kind, **info) -> Path:
    """Write a fitted model with its provenance (joblib).

    Parameters
    ----------
    model : estimator
        Fitted, e.g. the ranging pipeline of :func:`fit_ranging`.
    path : str or Path
    kind : {"ranging", "classifier"}
        What the model does; :func:`load_model` checks it.
    **info
        Facts to record, e.g. ``scan="ranging.h5"``, ``fs=10e6``.

    Returns
    -------
    path : Path
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}.")
    from pdm2learn import __version__

    record = {
        "format": FORMAT, "kind": kind, "model": model,
        "software_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"), "info": info,
    }  # fmt: skip
    path = Path(path)
    joblib.dump(record, path)
    return path


def load_model(path, kind) -> "BaseEstimator":
    """Read a model written by :func:`save_model`, checking that it is a ``kind``.

    Only load files you trust: joblib files can run code when loaded.

    Returns
    -------
    model : estimator
        With the file's provenance in ``model.pdm2learn_info_`` (a dict).
    """
    path = Path(path)
    try:
        record = joblib.load(path)
    except FileNotFoundError:
        raise
    except Exception as exc:  # joblib raises many kinds on a foreign file
        raise ValueError(
            f"{path} is not a pdm2learn model file ({type(exc).__name__}: {exc})."
        ) from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ValueError(
            f"{path} is not a pdm2learn model file; write one with pdm2 fit, "
            "pdm2 classify or save_model."
        )
    if record.get("kind") != kind:
        raise ValueError(
            f"{path} holds a {record.get('kind')} model, not a {kind} model; "
            f"give the {kind} model's file."
        )
    model = record["model"]
    model.pdm2learn_info_ = {
        k: record.get(k) for k in ("software_version", "created", "info")
    }
    return model

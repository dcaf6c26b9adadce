"""Fitting the ranging pipeline on a labelled ranging scan (paper §V-B)."""

from typing import TYPE_CHECKING

import numpy as np

from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.workflow._scans import as_scan, select

if TYPE_CHECKING:
    from sklearn.pipeline import Pipeline

__all__ = ["fit_ranging"]


def fit_ranging(
    scan, tof="cross-correlation", rectifier="polynomial", **params
) -> "Pipeline":
    """The ranging pipeline fitted on the ``ranging`` shots of a scan.

    The targets are the shots' commanded ``distance`` (the labels of a
    ranging sweep, ``ScanPlan.ranging``); shots without one are left out.

    Parameters
    ----------
    scan : str, Path or Bunch
        A scan file, ``load_scan(path)``, or a virtual dataset such as
        ``make_ranging(...)``.
    tof, rectifier : str
        Plugin names of the ToF estimator and the rectifier (``pdm2 plugins``).
    **params
        Step parameters, e.g. ``tof__false_alarm=1e-5`` (see
        :func:`~pdm2learn.pipeline.make_ranging_pipeline`).

    Returns
    -------
    pipeline : Pipeline
        Fitted; ``transform(waveforms)`` gives ``d_oa``, ``d_us`` and ``d`` in mm.
    """
    scan = as_scan(scan)
    shots, waveforms = select(scan, ("ranging",), "A ranging fit")
    distance = shots["distance"].to_numpy(float)
    labelled = np.isfinite(distance)
    if np.unique(distance[labelled]).size < 3:
        raise ValueError(
            f"A ranging fit needs shots at three or more known distances; the "
            f"scan has {np.unique(distance[labelled]).size}. Record a sweep with "
            "pdm2 scan --plan ranging."
        )
    pipeline = make_ranging_pipeline(float(scan.fs), tof, rectifier)
    known = pipeline.get_params()
    unknown = sorted(set(params) - set(known))
    if unknown:
        steps = sorted(key for key in known if "__" in key and key.count("__") == 1)
        raise ValueError(
            f"The ranging pipeline has no parameter {', '.join(map(repr, unknown))}; "
            f"its steps' parameters are {', '.join(steps)}."
        )
    pipeline.set_params(**params)
    return pipeline.fit(waveforms[labelled], distance[labelled])

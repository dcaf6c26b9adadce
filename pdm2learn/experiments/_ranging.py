"""The paper's ranging experiment (§V-A/B): fit on one draw, score on another."""

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from pdm2learn.pipeline import make_ranging_pipeline

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_ranging", "ranging_experiment"]

MODALITIES = ("oa", "us")


def ranging_experiment(train, test, **params) -> pd.DataFrame:
    """Fit the ranging pipeline on one draw and evaluate it on another.

    Parameters
    ----------
    train, test : Bunch
        Ranging datasets from :func:`pdm2learn.datasets.make_ranging` (or a
        recorded scan with the same fields: ``waveforms``, ``distance`` in mm,
        ``fs``, ``sound_speed`` in m/s, and optionally
        ``tof_oa_label``/``tof_us_label`` in s).
    **params
        Passed to :func:`~pdm2learn.pipeline.make_ranging_pipeline`.

    Returns
    -------
    results : pandas.DataFrame
        One row per test shot: ``distance`` (mm); per modality ``m``:
        ``tof_m`` (s), ``tof_error_m`` (s, against the label, when labels
        exist), ``raw_m`` (mm, sound speed × ToF minus the internal-path offset
        found on the training draw, i.e. without rectification), ``d_m`` (mm,
        rectified) and their deviations ``raw_dev_m`` and ``dev_m`` (mm); and
        the fused ``d`` and ``dev`` (mm).
    """
    pipeline = make_ranging_pipeline(train.fs, **params)
    pipeline.fit(train.waveforms, train.distance)
    front = pipeline[:2]  # band-pass + ToF
    train_tof = front.transform(train.waveforms)
    tof = front.transform(test.waveforms)
    rectified = pipeline[2:].transform(tof)  # rectify + fuse the same ToFs
    # Raw ranging: distance = sound speed × ToF, with one offset for the internal
    # path set on the training draw; what the rectification improves on.
    speed = train.sound_speed * 1e3  # mm/s
    excess = speed * train_tof - train.distance[:, None]
    offset = [
        np.median(e[np.isfinite(e)]) if np.isfinite(e).any() else np.nan
        for e in excess.T
    ]
    raw = speed * tof - offset
    results = {"distance": test.distance}
    for j, m in enumerate(MODALITIES):
        results[f"tof_{m}"] = tof[:, j]
        label = test.get(f"tof_{m}_label")
        if label is not None:
            results[f"tof_error_{m}"] = tof[:, j] - label
        results[f"raw_{m}"] = raw[:, j]
        results[f"raw_dev_{m}"] = raw[:, j] - test.distance
        results[f"d_{m}"] = rectified[:, j]
        results[f"dev_{m}"] = rectified[:, j] - test.distance
    results["d"] = rectified[:, -1]
    results["dev"] = rectified[:, -1] - test.distance
    return pd.DataFrame(results)


def plot_ranging(results, modality, title=None) -> "Figure":
    """Measured vs real distance and the raw/rectified deviations (paper Figs. 8–9).

    Parameters
    ----------
    results : pandas.DataFrame
        Output of :func:`ranging_experiment`.
    modality : {"oa", "us"}
    title : str, default=None

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    by_distance = results.groupby("distance").mean(numeric_only=True)
    d = by_distance.index.to_numpy()
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6), layout="constrained")
    left.plot(d, d, color="tab:red", label="real")
    left.plot(d, by_distance[f"d_{modality}"], "k.", label="measured (rectified)")
    left.set(xlabel="real distance (mm)", ylabel="measured distance (mm)")
    left.legend()
    right.axhline(0, color="0.7", lw=0.8)
    right.plot(d, by_distance[f"raw_dev_{modality}"], "o-", color="tab:red", ms=3,
               label="raw (c × ToF)")  # fmt: skip
    right.plot(d, by_distance[f"dev_{modality}"], "o-", color="tab:blue", ms=3,
               label="rectified")  # fmt: skip
    right.set(xlabel="real distance (mm)", ylabel="deviation (mm)")
    right.legend()
    fig.suptitle(title or f"{modality.upper()} ranging")
    return fig

"""Ranging against surface angle (paper §V-B): the angled aluminium block.

The paper ranges an aluminium block whose faces are machined at ±3°, ±6° and
±9°, scanned along X and along Y, from 6 to 18 mm, with the rectification of
its ranging experiment, and finds every deviation below 0.2 mm. Here the
ranging pipeline is fitted once on the untilted block and then reads the
tilted faces, so any change the tilt makes to the pulses shows up as a
deviation (or a lost echo) rather than being fitted away.
"""

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from sklearn.utils import Bunch, check_random_state

from pdm2learn.datasets import make_ranging
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.simulation import FocusedAperture, TransducerModes

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "PAPER_MAX_TILT_DEVIATION",
    "plot_surface_angle",
    "surface_angle_experiment",
]

#: The paper's largest |deviation| (mm), US and OA, 6–18 mm, every angle.
PAPER_MAX_TILT_DEVIATION = 0.2

MODALITIES = ("oa", "us")
AXES = ("x", "y")


def _check_tilts(tilts):
    tilts = np.asarray(tilts, dtype=float)
    if tilts.ndim != 1 or tilts.size == 0 or not np.all(np.isfinite(tilts)):
        raise ValueError(
            f"tilts must be a non-empty 1-D sequence of angles in rad, got {tilts!r}."
        )
    if np.any(np.abs(tilts) >= np.pi / 2):
        raise ValueError(
            "tilts are in rad and must lie within ±π/2; got "
            f"{tilts!r} (use np.deg2rad for angles in degrees)."
        )
    return tilts


def surface_angle_experiment(
    tilts=None,
    distances=None,
    axes=AXES,
    *,
    n_repeats=3,
    random_state=None,
    pipeline_params=None,
    **sensor_params,
) -> Bunch:
    """Range a tilted aluminium block with a pipeline fitted on the untilted one.

    The paper applies "the aforementioned ranging rectification", the one
    fitted in its ranging experiment on a block square to the beam; so here
    :func:`~pdm2learn.pipeline.make_ranging_pipeline` is fitted once, on an
    untilted block at ``distances``, and every tilted face is read with it.
    Ground truth is the commanded distance, where the beam axis meets the
    face.

    Parameters
    ----------
    tilts : array-like of float or None, default=None
        Face angles in rad. ``None``: the paper's 0, ±3°, ±6°, ±9°.
    distances : array-like of float or None, default=None
        Distances in mm. ``None``: 6–18 mm in 0.5 mm steps.
    axes : sequence of {"x", "y"}, default=("x", "y")
        Axes the block is tilted about (``tilt_x``, ``tilt_y``).
    n_repeats : int, default=3
        Shots per distance (the paper's three), for the training block and
        for every face.
    random_state : int, RandomState instance or None, default=None
        Seeds the training draw and then every face's, in order.
    pipeline_params : dict or None, default=None
        Passed to :func:`~pdm2learn.pipeline.make_ranging_pipeline`.
    **sensor_params
        :class:`~pdm2learn.simulation.VirtualSensor` (and ``make_ranging``)
        parameters; by default ``aperture=FocusedAperture()`` and
        ``modes=TransducerModes()`` (the formula beams cannot be tilted).

    Returns
    -------
    result : Bunch
        ``shots``: one row per shot — ``axis``, ``tilt`` (rad), ``tilt_deg``,
        ``distance`` (mm), ``repeat``, per modality ``m``: ``tof_m`` (s),
        ``snr_m`` (matched-filter SNR, dB), ``cycles_m`` (carrier cycles the
        ToF stage removed to reconcile the two modalities), ``d_m`` and
        ``dev_m`` (mm; ``NaN`` where the echo was not found); and the fused
        ``d`` and ``dev`` (mm). The untilted face appears once per axis.
        ``summary``: one row per axis, tilt and modality — ``max_abs_dev``
        (mm, over the distances), ``missing`` (shots without a reading),
        ``reconciled`` (shots with ``cycles_m != 0``), ``n_shots``,
        ``mean_snr`` (dB) and ``paper_max_dev`` (mm).
        ``pipeline``: the fitted ranging pipeline.

    Examples
    --------
    >>> from pdm2learn.experiments import surface_angle_experiment
    >>> result = surface_angle_experiment(
    ...     np.deg2rad([0.0, 6.0]), distances=[8.0, 10.0, 12.0], axes=["x"],
    ...     random_state=0,
    ... )
    >>> result.summary[["tilt_deg", "modality", "missing"]].values.tolist()
    [[0.0, 'oa', 0], [0.0, 'us', 0], [6.0, 'oa', 0], [6.0, 'us', 0]]
    >>> bool(result.summary.max_abs_dev.max() < 0.2)
    True
    """
    tilts = _check_tilts(np.deg2rad([-9, -6, -3, 0, 3, 6, 9]) if tilts is None
                         else tilts)  # fmt: skip
    if distances is None:
        distances = np.arange(6.0, 18.0 + 1e-9, 0.5)
    axes = tuple(axes)
    if not axes or not set(axes) <= set(AXES) or len(set(axes)) != len(axes):
        raise ValueError(
            f"axes must be distinct names among {list(AXES)}, got {list(axes)!r}."
        )
    params = {"aperture": FocusedAperture(), "modes": TransducerModes(),
              **sensor_params}  # fmt: skip
    rng = check_random_state(random_state)
    draw = {"target": "aluminium_block", "distances": distances,
            "n_repeats": n_repeats, **params}  # fmt: skip
    train = make_ranging(random_state=rng, **draw)
    pipeline = make_ranging_pipeline(train.fs, **(pipeline_params or {}))
    pipeline.fit(train.waveforms, train.distance)
    faces = []
    for axis in axes:
        for tilt in tilts:
            face = make_ranging(random_state=rng, **{f"tilt_{axis}": tilt}, **draw)
            faces.append(_read_face(pipeline, face, axis, tilt))
    shots = pd.concat(faces, ignore_index=True)
    return Bunch(shots=shots, summary=_summarise(shots), pipeline=pipeline)


def _degrees(angle):
    """An angle in rad as degrees for tables, without float noise (3.0, not 3.0…04)."""
    return round(float(np.rad2deg(angle)), 9)


def _read_face(pipeline, face, axis, tilt):
    """Per-shot readings of one tilted face by the fitted pipeline."""
    bandpassed = pipeline[:1].transform(face.waveforms)
    estimate = pipeline.named_steps["tof"].estimate(bandpassed)
    tof = estimate[["tof_oa", "tof_us"]].to_numpy()
    d = pipeline[2:].transform(tof)  # rectify + fuse those same ToFs
    shots = {"axis": axis, "tilt": tilt, "tilt_deg": _degrees(tilt),
             "distance": face.distance, "repeat": face.repeat}  # fmt: skip
    for j, m in enumerate(MODALITIES):
        for name in ("tof", "snr", "cycles"):
            shots[f"{name}_{m}"] = estimate[f"{name}_{m}"].to_numpy()
        # against the simulated lab's label: did the pulse move, or its reading?
        shots[f"tof_error_{m}"] = shots[f"tof_{m}"] - face[f"tof_{m}_label"]
        shots[f"d_{m}"] = d[:, j]
        shots[f"dev_{m}"] = d[:, j] - face.distance
    shots["d"] = d[:, -1]
    shots["dev"] = d[:, -1] - face.distance
    return pd.DataFrame(shots)


def _summarise(shots):
    """One row per face (axis, tilt) and modality: worst deviation, losses, SNR."""
    rows = []
    for (axis, tilt), face in shots.groupby(["axis", "tilt"], sort=False):
        for m in MODALITIES:
            dev = face[f"dev_{m}"]
            rows.append({
                "axis": axis, "tilt": tilt, "tilt_deg": _degrees(tilt),
                "modality": m,
                "max_abs_dev": dev.abs().max(),
                "missing": int(dev.isna().sum()),
                "reconciled": int((face[f"cycles_{m}"] != 0).sum()),
                "n_shots": len(face),
                "mean_snr": face[f"snr_{m}"].mean(),
                "paper_max_dev": PAPER_MAX_TILT_DEVIATION,
            })  # fmt: skip
    return pd.DataFrame(rows)


def plot_surface_angle(result) -> "Figure":
    """Deviation against face angle at each distance (paper Fig. 10c–f).

    Rows: US, then OA; columns: the tilt axes. Each line is one distance, the
    mean over its shots, and the dots are the shots themselves (a whole-cycle
    slip of one shot stands out from its mean); the dashed lines are the
    paper's ±0.2 mm, and the numbers along the top count the shots without an
    echo at each angle.

    Parameters
    ----------
    result : Bunch
        Output of :func:`surface_angle_experiment`.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    shots = result.shots
    axes_names = list(dict.fromkeys(shots.axis))
    fig, panels = plt.subplots(
        2, len(axes_names), figsize=(4.6 * len(axes_names), 6.8),
        layout="constrained", squeeze=False, sharey=True,
    )  # fmt: skip
    colours = ScalarMappable(
        Normalize(shots.distance.min(), shots.distance.max()), "viridis"
    )
    for row, m in zip(panels, ("us", "oa"), strict=True):
        for ax, axis in zip(row, axes_names, strict=True):
            face = shots[shots.axis == axis]
            dev = face[f"dev_{m}"]
            ax.scatter(face.tilt_deg, dev, s=4, alpha=0.5,
                       c=colours.to_rgba(face.distance.to_numpy()))  # fmt: skip
            mean = face.groupby(["distance", "tilt_deg"])[f"dev_{m}"].mean()
            for distance, line in mean.groupby(level="distance"):
                line = line.droplevel("distance")
                ax.plot(line.index, line.to_numpy(), "-", lw=0.8,
                        color=colours.to_rgba(distance))  # fmt: skip
            for bound in (-PAPER_MAX_TILT_DEVIATION, PAPER_MAX_TILT_DEVIATION):
                ax.axhline(bound, color="tab:red", ls="--", lw=1)
            ax.axhline(0, color="0.7", lw=0.8)
            lost = dev.isna().groupby(face.tilt_deg).sum()
            top = ("data", "axes fraction")  # x at the angle, y at the top edge
            for angle, count in lost.items():
                ax.annotate(f"{count}", (angle, 1.0), xycoords=top, xytext=(0, 2),
                            textcoords="offset points", ha="center", va="bottom",
                            fontsize="x-small", color="0.3")  # fmt: skip
            ax.set(xlabel=f"surface angle about {axis.upper()} (°)",
                   ylabel="deviation (mm)")  # fmt: skip
            ax.set_title(f"{m.upper()}, tilted about {axis.upper()} "
                         "(lost echoes above)", pad=14)  # fmt: skip
    fig.colorbar(colours, ax=panels, label="distance (mm)")
    return fig

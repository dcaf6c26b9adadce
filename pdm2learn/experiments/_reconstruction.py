"""The paper's reconstruction experiments (§V-D/E): block and household objects."""

import numpy as np
from sklearn.utils import Bunch, check_random_state

from pdm2learn.datasets import make_object_scan
from pdm2learn.experiments._calibration import calibrate_rig, fit_ranging
from pdm2learn.reconstruction import register_contour
from pdm2learn.workflow import reconstruct

__all__ = [
    "HOUSEHOLD_OBJECTS",
    "plot_household_objects",
    "reconstruct_object",
]

HOUSEHOLD_OBJECTS = (
    "steel_bottle",
    "glass_bottle",
    "plastic_box",
    "paper_box",
    "apple",
    "black_foam",
)


def reconstruct_object(
    name,
    ranging=None,
    calibrator=None,
    n_angles=120,
    rig=None,
    fs=10e6,
    random_state=None,
) -> Bunch:
    """Scan and reconstruct one object through the whole chain.

    Ranging pipeline fitted on a ranging draw → calibration from a virtual rig
    run → turntable contour scan waveforms
    (:func:`~pdm2learn.datasets.make_object_scan`) → ToF → rectified
    distance per modality → calibrated object-frame points → contours, scored
    with :func:`~pdm2learn.reconstruction.contour_error` against the
    object's caliper cross-section (registered per modality).

    Parameters
    ----------
    name : str
        An object of :func:`~pdm2learn.datasets.make_object_scan`.
    ranging : Pipeline or None, default=None
        A fitted ranging pipeline; ``None`` fits one (:func:`fit_ranging`).
    calibrator : TurntableCalibrator or None, default=None
        A fitted calibrator; ``None`` calibrates the rig from waveforms
        (:func:`calibrate_rig`).
    n_angles : int, default=120
        Turntable angles of the scan.
    rig : CalibrationRig or None, default=None
        Hidden geometry of the scanner, shared by the rig run and the scan.
    fs : float, default=10e6
        Sampling rate in Hz.
    random_state : int, RandomState instance or None, default=None

    Returns
    -------
    result : Bunch
        ``points`` (:meth:`Reconstructor.transform` output plus ``error``, mm),
        ``errors`` (one row per responding modality: ``n_points``, ``mean``,
        ``std``, ``max`` in mm), ``axis_std`` (mm,
        :meth:`TurntableCalibrator.axis_std` at the scan height: the
        calibration's share of the error), ``contour`` (the
        caliper cross-section, mm), ``shots`` (with ``d_oa``, ``d_us``),
        ``calibrator``, ``ranging``, ``name`` and ``DESCR``.
    """
    rng = check_random_state(random_state)
    if ranging is None:
        ranging = fit_ranging(fs, random_state=rng)
    if calibrator is None:
        calibrator = calibrate_rig(ranging, rig=rig, fs=fs, random_state=rng)
        calibrator = calibrator.calibrator
    scan = make_object_scan(name, n_angles=n_angles, rig=rig, fs=fs, random_state=rng)
    result = reconstruct(scan, ranging, calibrator, contour=scan.contour)
    return Bunch(
        points=result.points,
        errors=result.errors,
        axis_std=result.axis_std,
        contour=scan.contour,
        shots=result.shots,
        calibrator=calibrator,
        ranging=ranging,
        name=name,
        DESCR=(
            f"Reconstruction of {name}: {len(result.shots)} shots, responding "
            f"modalities {', '.join(result.errors.index) or 'none'}."
        ),
    )


def plot_household_objects(
    results=None, path=None, n_angles=120, random_state=0
) -> tuple:
    """The paper's household-object figure: reconstructed contours of six objects.

    OA points are marked ``□`` (red) and US points ``×`` (blue), with lines
    between adjacent points of a modality, over the caliper cross-section
    (black) placed at the pose that fits all the object's points.

    Parameters
    ----------
    results : dict or None, default=None
        ``{name: reconstruct_object(...)}``; ``None`` runs the chain for
        ``HOUSEHOLD_OBJECTS`` with one ranging fit and one calibration.
    path : str, Path or None, default=None
        Where to save the figure (PNG); not saved when ``None``.
    n_angles : int, default=120
        Turntable angles per scan (when ``results`` is ``None``).
    random_state : int, RandomState instance or None, default=0
        Seeds the chain (when ``results`` is ``None``).

    Returns
    -------
    fig : matplotlib.figure.Figure
    results : dict
        The reconstructions drawn.
    """
    import matplotlib.pyplot as plt

    if results is None:
        rng = check_random_state(random_state)
        ranging = fit_ranging(random_state=rng)
        calibrator = calibrate_rig(ranging, random_state=rng).calibrator
        results = {
            name: reconstruct_object(
                name, ranging, calibrator, n_angles=n_angles, random_state=rng
            )
            for name in HOUSEHOLD_OBJECTS
        }
    columns = min(len(results), 3)
    rows = -(-len(results) // columns)
    fig, axes = plt.subplots(
        rows, columns, figsize=(3.4 * columns, 3.3 * rows), layout="constrained",
        squeeze=False,
    )  # fmt: skip
    style = {
        "oa": {"marker": "s", "color": "tab:red", "mfc": "none", "label": "OA"},
        "us": {"marker": "x", "color": "tab:blue", "label": "US"},
    }
    for ax, (name, result) in zip(axes.flat, results.items(), strict=False):
        points = result.points
        contour = register_contour(points[["x", "y"]], result.contour)
        closed = np.vstack([contour, contour[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color="k", lw=0.8, label="caliper")
        for m, group in points.groupby("modality"):
            xy = group[["x", "y"]].to_numpy()
            xy = xy[np.argsort(np.arctan2(xy[:, 1], xy[:, 0]))]
            ax.plot(*xy.T, ms=3.5, lw=0.6, **style[m])
        summary = ", ".join(
            f"{m.upper()} {row['mean']:.2f}±{row['std']:.2f}"
            for m, row in result.errors.iterrows()
        )
        ax.set_title(f"{name.replace('_', ' ')}\n{summary} mm", fontsize=9)
        ax.set(xlabel="x (mm)", ylabel="y (mm)", aspect="equal")
        ax.legend(fontsize=7, loc="upper right")
    for ax in list(axes.flat)[len(results) :]:
        ax.set_visible(False)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig, results

"""The paper's calibration experiment (§IV, §V-D): Monte-Carlo study and Table I."""

import numpy as np
import pandas as pd
from sklearn.utils import check_random_state

from pdm2learn import workflow
from pdm2learn.calibration import TurntableCalibrator
from pdm2learn.datasets import make_calibration, make_ranging

__all__ = [
    "calibrate_rig",
    "calibration_errors",
    "calibration_experiment",
    "calibration_table",
    "fit_ranging",
    "format_calibration_table",
]

RANGING_DISTANCES = np.arange(6.0, 18.01, 0.5)  # mm, the ranging draw's grid
PARAMETERS = ("v", "n", "X_R (mm)")


def fit_ranging(fs=10e6, random_state=None):
    """The ranging pipeline fitted on one ranging draw (6–18 mm, 0.5 mm steps).

    Parameters
    ----------
    fs : float, default=10e6
        Sampling rate in Hz.
    random_state : int, RandomState instance or None, default=None

    Returns
    -------
    pipeline : Pipeline
        A fitted :func:`~pdm2learn.pipeline.make_ranging_pipeline`.
    """
    train = make_ranging(distances=RANGING_DISTANCES, fs=fs, random_state=random_state)
    return workflow.fit_ranging(train)


def calibrate_rig(ranging, rig=None, fs=10e6, random_state=None, **design):
    """Calibrate ``v``, ``n``, ``X_R`` from a simulated rig run, waveforms up.

    The chain of the paper's §IV-D: rig waveforms → ranging pipeline →
    :func:`~pdm2learn.calibration.raw_points` →
    :func:`~pdm2learn.calibration.center_points` →
    :class:`~pdm2learn.calibration.TurntableCalibrator`.

    Parameters
    ----------
    ranging : Pipeline
        A fitted ranging pipeline (see :func:`fit_ranging`).
    rig : CalibrationRig or None, default=None
        The rig with its hidden geometry; ``None`` uses the paper's Table I.
    fs : float, default=10e6
        Sampling rate in Hz.
    random_state : int, RandomState instance or None, default=None
    **design
        Passed to :func:`~pdm2learn.datasets.make_calibration` (``tip_depths``,
        ``angles``, ``edge_rows``, ``edge_height``, ...).

    Returns
    -------
    result : Bunch
        ``calibrator`` (fitted), ``points`` (centre points), ``raw`` (raw
        points) and ``truth`` (the rig's hidden parameters, for scoring).
    """
    data = make_calibration(rig=rig, fs=fs, random_state=random_state, **design)
    result = workflow.calibrate(data, ranging)
    result.truth = data.truth
    return result


def calibration_errors(v, n, center, truth):
    """Errors of a calibration against the truth.

    Returns
    -------
    errors : tuple of float
        Angle of ``v`` and of ``n`` from the truth in degrees, and the
        distance of ``center`` from the true axis (perpendicular to it) in mm.
    """

    def angle(a, b):
        return float(np.degrees(np.arccos(np.clip(abs(a @ b), 0.0, 1.0))))

    offset = np.asarray(center) - truth["center"]
    perpendicular = offset - (offset @ truth["n"]) * truth["n"]
    distance = float(np.linalg.norm(perpendicular))
    return angle(v, truth["v"]), angle(n, truth["n"]), distance


def calibration_experiment(seeds=100, rig=None, **design) -> pd.DataFrame:
    """Monte-Carlo study of the calibration on centre-point draws.

    Each seed draws a centre-point table of the design with
    :func:`~pdm2learn.datasets.make_calibration` (``mode="centers"``: per-centre
    noise of the stage, the depth and the turntable) and fits it with
    :class:`~pdm2learn.calibration.TurntableCalibrator`.

    Parameters
    ----------
    seeds : int or iterable of int, default=100
        Number of seeds (``0 … seeds − 1``) or the seeds themselves.
    rig : CalibrationRig or None, default=None
        The rig with its hidden geometry; ``None`` uses the paper's Table I.
    **design
        Passed to :func:`~pdm2learn.datasets.make_calibration`: the layout
        (``tip_depths``, ``angles``, ``edge_rows``, ``edge_height``) and the
        noise (``stage_std``, ``depth_std``, ``theta_std``). The defaults are
        the paper's design: 4 tip frames, two edge frames θ = π apart with 7
        rows each.

    Returns
    -------
    results : pandas.DataFrame
        Two rows per seed, ``fit`` = ``"linear"`` (the closed-form solution) and
        ``"joint"`` (the maximum-likelihood fit), with ``seed``, the errors
        ``v_error``, ``n_error`` (deg) and ``center_error`` (mm, ⊥ n), and the
        standard deviations the joint fit reports from its covariance,
        ``v_std``, ``n_std`` (deg, RMS angle) and ``center_std`` (mm); ``NaN``
        for the linear fit, which reports none.
    """
    seeds = range(seeds) if isinstance(seeds, int | np.integer) else seeds
    rows = []
    for seed in seeds:
        data = make_calibration(mode="centers", rig=rig, random_state=seed, **design)
        cal = TurntableCalibrator().fit(data.points)
        linear = calibration_errors(*cal.linear_.values(), data.truth)
        rows.append((seed, "linear", *linear, np.nan, np.nan, np.nan))
        joint = calibration_errors(cal.v_, cal.n_, cal.center_, data.truth)
        cov = cal.covariance_
        reported = (
            np.degrees(np.sqrt(np.trace(cov[0:3, 0:3]))),
            np.degrees(np.sqrt(np.trace(cov[3:6, 3:6]))),
            np.sqrt(np.trace(cov[6:9, 6:9])),
        )
        rows.append((seed, "joint", *joint, *reported))
    columns = ["seed", "fit", "v_error", "n_error", "center_error"]
    return pd.DataFrame(rows, columns=[*columns, "v_std", "n_std", "center_std"])


def calibration_table(
    calibrator=None, fs=10e6, random_state=0, **design
) -> pd.DataFrame:
    """The analogue of the paper's Table I: calibrated ``v``, ``n``, ``X_R`` ± 1σ.

    Parameters
    ----------
    calibrator : TurntableCalibrator or None, default=None
        A fitted calibrator to tabulate. ``None`` runs the paper's calibration
        on the virtual rig from waveforms up (:func:`fit_ranging` on one draw,
        then :func:`calibrate_rig`).
    fs : float, default=10e6
        Sampling rate in Hz (when simulating).
    random_state : int, RandomState instance or None, default=0
        Seeds the simulated ranging draw and rig run.
    **design
        Passed to :func:`calibrate_rig` (when simulating).

    Returns
    -------
    table : pandas.DataFrame
        Index ``"v"``, ``"n"``, ``"X_R (mm)"``; columns ``x``, ``y``, ``z`` and
        their standard deviations ``std_x``, ``std_y``, ``std_z`` from the
        joint fit's covariance (``X_R,z`` is the gauge, so its ``std_z`` is 0).
        Print it with :func:`format_calibration_table`.
    """
    if calibrator is None:
        rng = check_random_state(random_state)
        ranging = fit_ranging(fs, random_state=rng)
        calibrator = calibrate_rig(ranging, fs=fs, random_state=rng, **design)
        calibrator = calibrator.calibrator
    if calibrator.covariance_ is None:
        raise ValueError(
            "The calibrator reports no covariance (refine=False); fit it with "
            "refine=True to tabulate standard deviations."
        )
    std = np.sqrt(np.clip(np.diag(calibrator.covariance_), 0.0, None))
    values = np.vstack([calibrator.v_, calibrator.n_, calibrator.center_])
    return pd.DataFrame(
        np.hstack([values, std.reshape(3, 3)]),
        index=pd.Index(PARAMETERS, name="parameter"),
        columns=["x", "y", "z", "std_x", "std_y", "std_z"],
    )


def format_calibration_table(table, truth=None) -> str:
    """Text of a :func:`calibration_table`, laid out like the paper's Table I.

    Parameters
    ----------
    table : pandas.DataFrame
        Output of :func:`calibration_table`.
    truth : dict or None, default=None
        Hidden ``v``, ``n``, ``center`` of a simulated rig; adds a row per
        parameter for comparison.

    Returns
    -------
    text : str
    """
    lines = ["Estimated calibration parameters (± 1σ of the joint fit)"]
    rule = "-" * 72
    lines.append(rule)
    keys = {"v": "v", "n": "n", "X_R (mm)": "center"}
    known = {} if truth is None else keys
    for name, row in table.iterrows():
        digits = 2 if name == "X_R (mm)" else 4
        cells = [
            f"{row[c]:{digits + 5}.{digits}f} ± {row['std_' + c]:.{digits}f}"
            for c in ("x", "y", "z")
        ]
        lines.append(f"{name:9s} [{'; '.join(cells)}]")
        if name in known:
            true = "; ".join(
                f"{x:{digits + 5}.{digits}f}{'':{digits + 5}s}"
                for x in truth[known[name]]
            )
            lines.append(f"{'  truth':9s} [{true}]")
    lines.append(rule)
    return "\n".join(lines)

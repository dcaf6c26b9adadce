"""Goodness of fit of the turntable calibration: χ² of the whitened residuals."""

import warnings

import numpy as np
import pandas as pd
from scipy import stats

from pdm2learn.exceptions import CalibrationFitWarning

__all__ = [
    "check_fit",
    "chi2_test",
    "gross_misfit",
    "residual_table",
]

P_THRESHOLD = 1e-3  # p-value below which the model does not explain the data
# Good runs on physics the noise model was not built on reach χ²/dof ≈ 3.9
# (the scene renderer's tips are not points; measured in docs/calibration.md),
# so the warning allows the variances to be this many times too small: it flags
# a bad measurement, while a modest model error only widens covariance_.
NOISE_ALLOWANCE = 4.0
CHECK_FIT = ("warn", "raise", "off")


def residual_table(tips, frames, residuals):
    """Per-point whitened residual norms of the joint fit.

    Parameters
    ----------
    tips : pandas.DataFrame
        The tip centre points, in the joint fit's order.
    frames : list of _Frame
        The edge frames, in the joint fit's order.
    residuals : ndarray
        The joint fit's residual vector: 3 per tip point, the two normal-plane
        components of every edge point (all first, then all second), one
        turntable-reading residual per edge frame.

    Returns
    -------
    table : pandas.DataFrame
        ``frame``, ``kind`` (``"tip"``, ``"edge"`` or ``"theta"``), ``row``
        (the table's ``row``, missing for tips without one and for
        ``"theta"``), ``residual`` (whitened norm, dimensionless) and ``dof``
        (residual components: 3, 2 or 1).
    """
    n_tip = len(tips)
    edge_tables = [f.table for f in frames]
    n_edge = sum(len(t) for t in edge_tables)
    tip_res = residuals[: 3 * n_tip].reshape(n_tip, 3)
    z1 = residuals[3 * n_tip : 3 * n_tip + n_edge]
    z2 = residuals[3 * n_tip + n_edge : 3 * n_tip + 2 * n_edge]
    theta_res = residuals[3 * n_tip + 2 * n_edge :]
    edges = pd.concat(edge_tables, ignore_index=True)
    parts = [
        _part(tips, "tip", np.linalg.norm(tip_res, axis=1), 3),
        _part(edges, "edge", np.hypot(z1, z2), 2),
        pd.DataFrame({
            "frame": [f.frame for f in frames],
            "kind": "theta",
            "row": pd.NA,
            "residual": np.abs(theta_res),
            "dof": 1,
        }),
    ]
    table = pd.concat(parts, ignore_index=True)
    table["row"] = table["row"].astype("Int64")
    return table


def _part(table, kind, norm, dof):
    missing = pd.Series(pd.NA, index=table.index)
    row = table["row"] if "row" in table.columns else missing
    return pd.DataFrame({
        "frame": table["frame"].to_numpy(),
        "kind": kind,
        "row": pd.to_numeric(row, errors="coerce").to_numpy(),
        "residual": norm,
        "dof": dof,
    })


def chi2_test(residuals, n_free):
    """χ², its degrees of freedom and the upper-tail p-value."""
    chi2 = float(residuals @ residuals)
    dof = int(residuals.size - n_free)
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else np.nan
    return chi2, dof, p_value


def gross_misfit(chi2, dof):
    """Whether ``chi2`` is a gross misfit: p < :data:`P_THRESHOLD` after the
    :data:`NOISE_ALLOWANCE` (the noise model may understate the variances)."""
    return dof > 0 and stats.chi2.sf(chi2 / NOISE_ALLOWANCE, dof) < P_THRESHOLD


def check_fit(mode, chi2, dof, p_value, table, ambiguous, refit):
    """Warn or raise on a gross misfit, naming the frame to scan again.

    ``refit(frame)`` returns ``(chi2, dof)`` of the fit without that frame, or
    ``None`` when the rest cannot be fitted.
    """
    if mode == "off" or not gross_misfit(chi2, dof):
        return
    message = _diagnosis(chi2, dof, p_value, table, ambiguous, refit)
    if mode == "raise":
        raise ValueError(message)
    warnings.warn(message, CalibrationFitWarning, stacklevel=3)


def _diagnosis(chi2, dof, p_value, table, ambiguous, refit):
    """The misfit's size, the frame that carries it and what to repeat."""
    kinds = table[table["kind"] != "theta"].groupby("frame")["kind"].first()
    # A frame is the culprit when the fit without it is no gross misfit.
    restoring = [
        f for f in kinds.index
        if (rest := refit(f)) is not None and not gross_misfit(*rest)
    ]  # fmt: skip
    text = [
        f"The calibration's joint fit does not explain its centre points: "
        f"χ² = {chi2:.1f} on {dof} degrees of freedom (p = {p_value:.2g}; "
        f"below {P_THRESHOLD:g} even with the variances ×{NOISE_ALLOWANCE:g}), "
        "so v, n, X_R and their covariance are not to be trusted."
    ]
    target = None
    if len(restoring) == 1:
        frame = restoring[0]
        text.append(f"Without {kinds[frame]} frame {frame} the others fit.")
    else:
        squared = table.assign(chi2=table["residual"] ** 2)
        frame = squared.groupby("frame")["chi2"].sum().idxmax()
        if restoring:
            names = ", ".join(str(f) for f in restoring)
            target = f"one of frames {names} or add a frame"
            text.append(
                f"Without any one of frames {names} the others fit, so the "
                "misfit cannot be located: with so few frames a bad one is "
                "not told from a good one; add a frame of that kind (three "
                "edge frames fit any two, four locate a bad one)."
            )
        else:
            text.append(
                "No single frame's removal makes the others fit: several frames "
                "are off, or the noise model is far too optimistic."
            )
        text.append(f"Frame {frame} carries the largest share of the χ².")
    kind = kinds[frame]
    target = target or f"{kind} frame {frame}"
    points = table[(table["frame"] == frame) & (table["kind"] != "theta")]
    worst = points.loc[points["residual"].idxmax()]
    if not pd.isna(worst["row"]) and kind == "edge":
        row, size = worst["row"], worst["residual"]
        text.append(f"Its worst point is row {row} ({size:.1f}σ).")
    if kind == "tip":
        text.append(
            "Its tip centre is off the beam line through the other tip frames: "
            "a static tip (the stage did not move to this depth, or the frame "
            f"repeats another), a wrong depth or a tip the raster missed; scan "
            f"{target} again."
        )
    else:
        text.append(
            "Its edge points are off the filament line turned with the other "
            "frames: an edge the raster missed or clipped, a filament that moved, "
            "or a wrong turntable reading; scan "
            f"{target} again."
        )
    if ambiguous:
        text.append(
            "The edge frames are half turns of a filament parallel to the axis "
            "(θ = π ambiguity, see alternative_); add an edge frame at a second "
            "angle such as π/2."
        )
    text.append(
        "If the scan is sound, the noise model (stage_std, depth_std, theta_std "
        "or the table's var_* columns) is too optimistic."
    )
    return " ".join(text)

"""Validation of centre-point tables: the columns the calibrators need, with fixes."""

import numbers

import numpy as np
import pandas as pd

__all__ = [
    "check_positive",
    "check_table",
    "measurement_covariance",
    "measurement_variances",
    "observed",
    "point_covariance",
]

STAGE = ("sx", "sy", "sz")
VARIANCES = ("var_d", "var_sx", "var_sy", "var_sz")


def check_positive(name, value, allow_zero=False):
    """Return ``value`` as a float or raise a ValueError naming the parameter."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    ok = ok and np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}.")
    return float(value)


def check_table(table, columns, what, kind=None):
    """A copy of ``table`` with ``columns`` checked to be present and finite.

    Parameters
    ----------
    table : pandas.DataFrame
    columns : sequence of str
        Columns that must be present and finite in every row.
    what : str
        Name of the table in error messages (e.g. ``"centre-point table"``).
    kind : str or None
        When given, keep only rows whose ``kind`` column equals it (all rows
        when the column is absent).
    """
    if not isinstance(table, pd.DataFrame):
        raise ValueError(
            f"Expected the {what} as a pandas DataFrame with columns "
            f"{', '.join(columns)}; got {type(table).__name__}. Build it with "
            "pdm2learn.calibration.center_points or pandas.DataFrame(...)."
        )
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(
            f"The {what} lacks column(s) {', '.join(missing)}; it needs "
            f"{', '.join(columns)} (lengths in mm, angles in rad)."
        )
    if kind is not None and "kind" in table.columns:
        table = table[table["kind"] == kind]
    table = table.reset_index(drop=True)
    optional = [c for c in (*VARIANCES, "var_theta") if c in table.columns]
    for column in list(columns) + optional:
        values = pd.to_numeric(table[column], errors="coerce").to_numpy(float)
        bad = ~np.isfinite(values)
        if bad.any():
            rows = ", ".join(str(r) for r in np.flatnonzero(bad)[:5])
            raise ValueError(
                f"The {what} has {bad.sum()} non-finite value(s) in column "
                f"{column!r} (rows {rows}); drop those rows (a shot without a "
                "depth reading cannot be a centre point) or fill in the "
                "measurement."
            )
        if column.startswith("var_") and np.any(values <= 0):
            raise ValueError(
                f"Column {column!r} must hold positive variances (mm² or rad²)."
            )
    return table


def observed(table, v):
    """Points ``X = S + d·v`` (paper eq. 5), shape ``(n, 3)``, in mm."""
    stage = table[list(STAGE)].to_numpy(float)
    return stage + table["d"].to_numpy(float)[:, None] * v


def measurement_variances(table, stage_std, depth_std):
    """Stage and depth variances of each centre point, in mm².

    Variance columns of the table are used where present; otherwise the
    documented per-centre-point noise ``stage_std`` / ``depth_std`` (mm).
    Returns ``stage_var`` of shape ``(n, 3)`` and ``depth_var`` of shape ``(n,)``.
    """
    n = len(table)
    stage_var = np.column_stack(
        [
            table[f"var_{c}"].to_numpy(float)
            if f"var_{c}" in table.columns
            else np.full(n, stage_std**2)
            for c in STAGE
        ]
    )
    depth_var = (
        table["var_d"].to_numpy(float)
        if "var_d" in table.columns
        else np.full(n, depth_std**2)
    )
    return stage_var, depth_var


def point_covariance(stage_var, depth_var, v):
    """Covariance of each observed point ``S + d·v``: ``Σ_S + σ_d² v vᵀ``.

    ``stage_var`` (n, 3) and ``depth_var`` (n,) in mm² (see
    :func:`measurement_variances`); returns shape ``(n, 3, 3)`` in mm².
    """
    cov = np.zeros((len(depth_var), 3, 3))
    cov[:, [0, 1, 2], [0, 1, 2]] = stage_var
    cov += depth_var[:, None, None] * np.outer(v, v)
    return cov


def measurement_covariance(table, v, stage_std, depth_std):
    """Covariance of each observed point ``S + d·v`` of a table, at beam ``v``.

    See :func:`measurement_variances` and :func:`point_covariance`; returns
    an array of shape ``(n, 3, 3)`` in mm².
    """
    return point_covariance(*measurement_variances(table, stage_std, depth_std), v)

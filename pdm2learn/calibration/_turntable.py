"""Beam direction, turntable axis and centre from rig scans (paper §IV, eqs. 5–12)."""

from numbers import Real
from typing import ClassVar

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from sklearn.base import clone
from sklearn.utils.validation import check_is_fitted

from pdm2learn._layout import THETA_STD
from pdm2learn.calibration._base import BaseCalibrator
from pdm2learn.calibration._beam import (
    DEPTH_STD,
    STAGE_STD,
    linear_beam_direction,
    tip_rows,
    whitening,
)
from pdm2learn.calibration._fit_check import (
    CHECK_FIT,
    check_fit,
    chi2_test,
    residual_table,
)
from pdm2learn.calibration._geometry import (
    cross_matrix,
    fit_line,
    object_basis,
    rotation,
    tangent_basis,
    unit,
)
from pdm2learn.calibration._table import (
    STAGE,
    check_table,
    measurement_variances,
    observed,
    point_covariance,
)
from pdm2learn.utils import Quantity, StrOptions

__all__ = ["TurntableCalibrator"]

EDGE_COLUMNS = ("frame", "theta", "d", *STAGE)
_MIN_HALF_SINE = 1e-3  # |sin(Δθ/2)| below this a pair carries no rotation
_NEAR_HALF_TURN = 0.02  # |cos(Δθ/2)| below this a pair is a half turn
_LINE_SPREAD = 0.2  # singular-value ratio above which edge points are no line
_PARALLEL = np.deg2rad(5.0)  # filament this close to the axis: θ = π ambiguity
_MIN_AXIS_ANGLE = np.deg2rad(5.0)  # filament this close to ⟂ axis: no sense
WIDEN_BELOW_P = 0.05  # χ² p-value below which covariance_ widens by χ²/dof


class TurntableCalibrator(BaseCalibrator):
    """Beam direction ``v``, turntable axis ``n`` and centre ``X_R`` from rig scans.

    The steps of the paper's §IV-F, with what it leaves open made explicit:

    1. ``v`` by SVD from the ``tip`` centre points (eq. 6, see
       :class:`BeamCalibrator`).
    2. Each ``edge`` frame's points ``X = S + d v`` are fitted with a Plücker
       line by SVD (eqs. 7–8). The OA edge point lies on the filament's
       surface facing the sensor, not on its axis, so each point is moved by
       ``filament_radius`` along the horizontal viewing direction onto the
       axis before any fit (without it ``X_R`` moves by the radius toward the
       sensor, invisibly in the residuals).
    3. ``n`` from every pair of edge frames ``(i, k)`` rotated by
       ``Δθ = θ_k − θ_i`` through the Cayley form of eq. 10,
       ``−sin(Δθ/2) [q_i + q_k]× n = cos(Δθ/2) (q_k − q_i)``, linear in ``n``
       and exact at any angle including π (where it reduces to the bisector
       ``n ∥ q_i + q_k``); the unit-norm root nearest ``axis_prior`` is kept.
    4. ``X_R`` from the point-on-line conditions of eq. 11,
       ``[q_k]× (I − R) X_R = [q_k]× (X̄_k − R X_ij)``, by linear least squares.
    5. With ``refine=True``, the joint maximum-likelihood fit of eq. 12 by
       Levenberg–Marquardt (``scipy.optimize.least_squares(method="lm")``):
       parameters ``v``, ``n``, ``X_R`` and the nuisances tip ``X_C``, the
       filament line and the true turntable angle of each edge frame;
       residuals, each whitened by its covariance (Mahalanobis weights), are
       ``X_C − (S_c + d_c v)`` for tip points, the perpendicular offset of
       every radius-corrected edge point from the rotated filament line
       (covariance ``Σ_S + σ_d² v vᵀ`` projected on the line's normal plane)
       and ``(θ_i − θ_read,i)/σ_θ``. The parameter covariance is
       ``(JᵀJ)⁻¹`` at the solution.

    **Gauge.** A rotation about an axis does not change when its centre slides
    along the axis, so ``X_R`` is determined only up to a shift along ``n``.
    ``center_`` is the point where the axis crosses the plane
    ``z = center_z`` of the stage frame (the paper's ``X_R,z = 0``).

    **Half-turn ambiguity.** When every rotation is θ = π and the filament is
    parallel to the axis, a second exact solution exists: a horizontal axis
    perpendicular to the offset between the two edge lines, centred between
    them. It is resolved by keeping the axis nearest ``axis_prior`` (a
    turntable's axis is near vertical) and reported in ``alternative_``; a
    second rotation angle (e.g. π/2) or a tilted filament removes it.

    **Sense of rotation.** With edge frames at two angles only, the edge lines
    are fitted equally well by the mirror solution that turns the other way
    (about ``≈ −n``, centre reflected across the two lines), so
    ``axis_prior`` fixes which way the turntable turns. From three or more
    angles the data decide: the candidate axis whose point-on-line conditions
    fit best is kept, whatever the prior's sign.

    Parameters
    ----------
    refine : bool, default=True
        Run the joint maximum-likelihood fit after the linear solution.
    filament_radius : float, default=0.25
        Radius in mm of the filament seen in edge scans (0.5 mm pencil lead);
        0 treats edge points as axis points, as the paper does.
    center_z : float, default=0.0
        Stage-frame ``z`` in mm of the plane that fixes the gauge of ``X_R``.
    axis_prior : tuple of float, default=(0.0, 0.0, 1.0)
        Approximate turntable axis, right-handed with ``theta``; breaks the
        ties the data leave (the sign of ``n`` from two edge angles, the
        half-turn second solution).
    stage_std : float, default=0.01
        Stage-position standard deviation in mm per coordinate of a centre
        point, where the table has no ``var_sx``/``var_sy``/``var_sz``.
    depth_std : float, default=0.015
        Depth standard deviation in mm of a centre point, where the table has
        no ``var_d``.
    theta_std : float, default=8.73e-4
        Standard deviation in rad of a turntable reading (0.05°), where the
        table has no ``var_theta`` column (rad²). The paper states the noise
        of the angle ``θ_ik`` between a pair of frames, ``σ_ik``; two readings
        with independent errors give ``σ_ik = √2 · theta_std``, so pass
        ``σ_ik / √2``. The noise is kept per reading, not per pair, because
        with three or more frames the pair angles share readings
        (``θ_ik + θ_kl = θ_il``), which independent pair errors would break.
    check_fit : {"warn", "raise", "off"}, default="warn"
        What to do when the joint fit's χ² test fails (p-value below 1e-3:
        the noise model does not explain the residuals): issue a
        :class:`CalibrationFitWarning` or raise a ``ValueError``, each naming
        the frame that carries the misfit and what to scan again; ``"off"``
        skips the test (the attributes are still set).

    Attributes
    ----------
    v_ : ndarray of shape (3,)
        Unit beam direction in the stage frame.
    n_ : ndarray of shape (3,)
        Unit turntable axis in the stage frame (right-handed with ``theta``).
    center_ : ndarray of shape (3,)
        Turntable centre ``X_R`` in mm, in the gauge ``z = center_z``.
    covariance_ : ndarray of shape (9, 9) or None
        Covariance of ``(v_, n_, center_)`` stacked (mm² for the centre; rank
        6), from the Jacobian of the joint fit, multiplied by ``chi2_ /
        dof_`` when ``p_value_`` is below 0.05 (the residuals then show more
        scatter than the noise model states); ``None`` if ``refine=False``.
    linear_ : dict
        The linear solution: ``"v"``, ``"n"``, ``"center"``.
    tip_ : ndarray of shape (3,)
        Filament tip ``X_C`` in mm (stage frame).
    theta_ : pandas.Series
        Estimated true turntable angle of each edge frame in rad.
    ambiguous_ : bool
        Whether the data admit the half-turn second solution.
    alternative_ : dict or None
        That second solution (``"n"``, ``"center"``) when ``ambiguous_``.
    cost_ : float or None
        Half the sum of squared whitened residuals of the joint fit.
    chi2_ : float or None
        Sum of squared whitened residuals of the joint fit (``2 cost_``);
        ``None`` if ``refine=False``.
    dof_ : int or None
        Its degrees of freedom: residuals minus free parameters (the rank of
        the fit's Jacobian).
    p_value_ : float or None
        Upper-tail probability of ``chi2_`` under χ²(``dof_``): small when the
        noise model does not explain the data.
    residuals_ : pandas.DataFrame or None
        One row per tip point, edge point and edge-frame reading: ``frame``,
        ``kind`` (``"tip"``, ``"edge"``, ``"theta"``), ``row`` (the table's
        ``row``, if any), ``residual`` (whitened norm) and ``dof`` (3, 2, 1).
    n_edge_frames_ : int
        Number of edge frames used.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.datasets import make_calibration
    >>> from pdm2learn.calibration import TurntableCalibrator
    >>> data = make_calibration(mode="centers", random_state=0)
    >>> cal = TurntableCalibrator().fit(data.points)
    >>> bool(np.degrees(np.arccos(cal.n_ @ data.truth["n"])) < 0.5)
    True
    """

    _parameter_constraints: ClassVar[dict] = {
        "refine": ["boolean"],
        # A pencil lead or a wire: a radius beyond 5 mm is one in µm.
        "filament_radius": [
            Quantity(Real, 0, 5, closed="both", unit="mm", typical=0.25)
        ],
        "center_z": [Quantity(Real, -1e3, 1e3, closed="both", unit="mm", typical=0)],
        "axis_prior": ["array-like"],
        "stage_std": [STAGE_STD],
        "depth_std": [DEPTH_STD],
        # A turntable reads to ~0.05°: beyond 0.1 rad (5.7°) it is in degrees.
        "theta_std": [
            Quantity(Real, 0, 0.1, closed="right", unit="rad", typical=THETA_STD)
        ],
        "check_fit": [StrOptions(set(CHECK_FIT))],
    }
    _transform_columns: ClassVar[tuple] = ("d", *STAGE, "theta")

    def __init__(
        self,
        refine=True,
        filament_radius=0.25,
        center_z=0.0,
        axis_prior=(0.0, 0.0, 1.0),
        stage_std=0.01,
        depth_std=0.015,
        theta_std=THETA_STD,
        check_fit="warn",
    ):
        self.refine = refine
        self.filament_radius = filament_radius
        self.center_z = center_z
        self.axis_prior = axis_prior
        self.stage_std = stage_std
        self.depth_std = depth_std
        self.theta_std = theta_std
        self.check_fit = check_fit

    def _fit(self, points):
        """Calibrate ``v``, ``n`` and ``X_R`` from a centre-point table.

        One row per centre point: ``frame`` (int), ``kind`` (``"tip"`` or
        ``"edge"``), ``theta`` (turntable reading, rad), ``d`` (depth, mm),
        ``sx``, ``sy``, ``sz`` (stage position, mm) and optionally ``var_d``,
        ``var_sx``, ``var_sy``, ``var_sz`` (mm²) and ``var_theta`` (rad²).
        Needs tip frames at two or more depths and two or more edge frames at
        different turntable angles, each with two or more centre points.
        """
        radius = float(self.filament_radius)
        stds = [
            float(getattr(self, n)) for n in ("stage_std", "depth_std", "theta_std")
        ]
        prior = np.asarray(self.axis_prior, dtype=float)
        if prior.shape != (3,) or not np.linalg.norm(prior) > 0:
            raise ValueError("axis_prior must be a non-zero 3-vector.")
        prior = unit(prior)
        center_z = float(self.center_z)
        if "kind" not in getattr(points, "columns", ()):
            raise ValueError(
                "The centre-point table needs a 'kind' column ('tip' or 'edge') "
                "to tell beam (tip) frames from turntable (edge) frames."
            )
        tips = tip_rows(points)
        edges = _edge_rows(points)
        v = linear_beam_direction(tips)
        frames = _edge_frames(edges, v, radius, prior)
        n, center, pairs = _linear_turntable(frames, prior, center_z)
        axis = n if n @ prior >= 0 else -n
        if any((f.direction @ axis) * (f.direction @ prior) < 0 for f in frames):
            # The prior sat on the wrong side of a line nearly ⟂ the axis:
            # orient the lines by the estimated axis and solve again.
            frames = _edge_frames(edges, v, radius, axis)
            n, center, pairs = _linear_turntable(frames, prior, center_z)
        self.linear_ = {"v": v, "n": n, "center": center}
        self.ambiguous_, self.alternative_ = _half_turn_alternative(frames, pairs, n)
        self.tip_ = observed(tips, v).mean(axis=0)
        self.theta_ = pd.Series(
            [f.theta for f in frames], index=[f.frame for f in frames], name="theta"
        )
        self.covariance_ = self.cost_ = None
        self.chi2_ = self.dof_ = self.p_value_ = self.residuals_ = None
        if self.refine:
            fit = _JointFit(tips, edges, frames, v, n, center, radius, stds)
            v, n, center = fit.solve()
            self.tip_, self.covariance_, self.cost_ = fit.tip, fit.covariance, fit.cost
            self.theta_ = pd.Series(fit.theta, index=self.theta_.index, name="theta")
            # Free parameters: the rank of the Jacobian (every parameter of
            # eq. 12 unless the design leaves one unobservable).
            n_free = np.linalg.matrix_rank(fit.result.jac)
            self.chi2_, self.dof_, self.p_value_ = chi2_test(fit.result.fun, n_free)
            # Residuals larger than the noise model allows (p < 5 %) mean the
            # model (a point-like tip, a straight filament, the stated noise)
            # explains the data less well than it claims: widen the
            # covariance by χ²/dof (the Birge ratio²). Below that the excess
            # is within chance, and widening would only make good fits
            # over-cautious.
            if self.dof_ > 0 and self.p_value_ < WIDEN_BELOW_P:
                self.covariance_ = self.covariance_ * (self.chi2_ / self.dof_)
            self.residuals_ = residual_table(tips, frames, fit.result.fun)
            check_fit(
                self.check_fit, self.chi2_, self.dof_, self.p_value_,
                self.residuals_, self.ambiguous_,
                lambda frame: self._refit_without(points, frame),
            )  # fmt: skip
        self.v_, self.n_, self.center_ = v, n, center
        self.n_edge_frames_ = len(frames)
        return self

    def _refit_without(self, points, frame):
        """``(chi2, dof)`` of the joint fit without ``frame``, or ``None``."""
        rest = points[points["frame"] != frame]
        try:
            fit = clone(self).set_params(check_fit="off").fit(rest)
        except ValueError:  # too few frames of that kind remain
            return None
        return fit.chi2_, fit.dof_

    def _transform(self, points):
        """Points in the turntable (object) frame.

        ``X = S + d v`` is rotated back by the turntable reading and expressed
        in the object frame: origin ``center_``, ``z`` along ``n_``, ``x`` the
        stage ``X`` axis made perpendicular to ``n_``. Rows with a missing
        value give ``NaN``.
        """
        stage = points[list(STAGE)].to_numpy(float)
        world = stage + points["d"].to_numpy(float)[:, None] * self.v_
        back = rotation(self.n_, -points["theta"].to_numpy(float))
        local = np.einsum("nij,nj->ni", back, world - self.center_)
        return local @ object_basis(self.n_)

    def axis_std(self, height) -> float | np.ndarray:
        """Standard deviation of the calibrated axis position at a stage height.

        The turntable axis is measured where the filament was scanned and
        extrapolated along ``n_`` to other heights, so its position error
        grows with the height difference times the error of ``n_``. This is
        the standard deviation of the axis's crossing with the plane
        ``z = height`` along the horizontal beam direction, propagated from
        ``covariance_``; a centre error along the beam shows as a radial
        bias of the reconstructed contour, so it is the calibration's share
        of a reconstruction's error at that height.

        Parameters
        ----------
        height : float
            Stage ``z`` in mm.

        Returns
        -------
        std : float
            In mm.
        """
        check_is_fitted(self)
        if self.covariance_ is None:
            raise ValueError(
                "axis_std needs the joint fit's covariance_, which is None: "
                "fit with TurntableCalibrator(refine=True)."
            )
        n, center = self.n_, self.center_
        lever = (float(height) - center[2]) / n[2]
        d_axis_d_n = lever * (np.eye(3) - np.outer(n, [0.0, 0.0, 1.0]) / n[2])
        jacobian = np.hstack([d_axis_d_n, np.eye(3)])
        cov = jacobian @ self.covariance_[3:9, 3:9] @ jacobian.T
        beam = unit(np.array([self.v_[0], self.v_[1], 0.0]))
        return float(np.sqrt(beam @ cov @ beam))


class _Frame:
    """One edge frame: its points, reading and radius-corrected line."""

    def __init__(self, frame, theta, table, points, direction, centroid):
        self.frame, self.theta, self.table = frame, theta, table
        self.points, self.direction, self.centroid = points, direction, centroid


def _edge_rows(points):
    edges = check_table(points, EDGE_COLUMNS, "centre-point table", kind="edge")
    if edges["frame"].nunique() < 2:
        raise ValueError(
            "The turntable axis n and centre X_R need edge centre points from at "
            f"least two frames at different turntable angles; got "
            f"{edges['frame'].nunique()} edge frame(s). Rotate the turntable "
            "(the paper uses θ = π) and scan the vertical filament again."
        )
    return edges


def _viewing_offset(v, direction, radius):
    """Vector from an observed edge point to the filament axis, per frame."""
    across = v - (v @ direction) * direction
    return radius * unit(across)


def _edge_frames(edges, v, radius, axis):
    """Radius-corrected edge lines, each oriented along ``axis`` (see the rule)."""
    frames = []
    for frame, table in edges.groupby("frame", sort=True):
        theta = table["theta"].to_numpy(float)
        if np.ptp(theta) > 1e-9:
            raise ValueError(
                f"Edge frame {frame} has several turntable readings; a frame is "
                "scanned at one angle, so give each angle its own frame number."
            )
        xyz = observed(table, v)
        if len(table) < 2 or np.ptp(xyz, axis=0).max() < 1e-6:
            raise ValueError(
                f"Edge frame {frame} needs at least two distinct edge centre points "
                "to define the filament line; scan more rows of the filament."
            )
        spread = np.linalg.svd(xyz - xyz.mean(axis=0), compute_uv=False)
        if len(spread) > 1 and spread[1] > _LINE_SPREAD * spread[0]:
            raise ValueError(
                f"Edge frame {frame}'s centre points do not extend along a line "
                "(their spread across the best line is comparable to the spread "
                "along it), so they do not define the filament direction; scan "
                "rows at several heights along the filament."
            )
        direction = fit_line(xyz)[0]
        if abs(direction @ axis) < np.sin(_MIN_AXIS_ANGLE):
            raise ValueError(
                f"Edge frame {frame}'s filament is within "
                f"{np.degrees(_MIN_AXIS_ANGLE):g}° of perpendicular to the turntable "
                "axis, so the sense of its line cannot be told from its component "
                "along the axis; tilt the filament toward the axis (up to 80° from "
                "it is safe) or give a closer axis_prior."
            )
        # A rotation about n keeps a direction's component along n, so every
        # frame's line has the same sense as the others when its component
        # along the axis is positive (agreeing with the first frame fails once
        # the filament is tilted more than 45° from the axis).
        direction = direction if direction @ axis >= 0 else -direction
        xyz = xyz + _viewing_offset(v, direction, radius)
        frames.append(_Frame(frame, theta[0], table, xyz, direction, xyz.mean(axis=0)))
    return frames


def _linear_turntable(frames, prior, center_z):
    """The linear ``n`` (eq. 10) and ``X_R`` (eq. 11) and the frame pairs used."""
    candidates, pairs = _linear_axis(frames)
    n, center = _best_axis(frames, pairs, candidates, prior, center_z)
    return n, center, pairs


def _pairs(frames):
    pairs = []
    for i in range(len(frames)):
        for k in range(i + 1, len(frames)):
            half = 0.5 * (frames[k].theta - frames[i].theta)
            if abs(np.sin(half)) > _MIN_HALF_SINE:
                pairs.append((i, k, half))
    if not pairs:
        raise ValueError(
            "All edge frames have the same turntable reading (zero rotation), so "
            "the turntable axis is not observable; rotate the turntable between "
            "edge frames (θ = π is the most accurate single angle)."
        )
    return pairs


def _linear_axis(frames):
    """Candidate ``n`` from the Cayley form of eq. 10, stacked over frame pairs.

    The unit-norm condition has two roots. For a filament near the axis they
    are close to ``±n``: the edge directions alone do not tell which way the
    turntable turns, the edge positions do (see :func:`_best_axis`).
    """
    pairs = _pairs(frames)
    rows = []
    for i, k, half in pairs:
        qi, qk = frames[i].direction, frames[k].direction
        a = -np.sin(half) * cross_matrix(qi + qk)
        rows.append(np.column_stack([a, -np.cos(half) * (qk - qi)]))
    basis = np.linalg.svd(np.vstack(rows))[2][-2:].T  # two least singular vectors
    top, last = basis[:3], basis[3]
    if np.linalg.norm(last) < 1e-12:
        candidates = unit(np.array([top[:, 1], -top[:, 1]]))
    else:
        c0 = last / (last @ last)
        along = np.array([-last[1], last[0]])
        p, u = top @ c0, top @ along
        a, b, c = u @ u, 2 * p @ u, p @ p - 1.0
        disc = b * b - 4 * a * c
        if disc < 0:
            roots = np.array([-b / (2 * a)])
        else:
            roots = (-b + np.array([1.0, -1.0]) * np.sqrt(disc)) / (2 * a)
        candidates = unit(p + roots[:, None] * u)
    return candidates, pairs


def _best_axis(frames, pairs, candidates, prior, center_z):
    """The candidate axis whose point-on-line conditions fit best, and its ``X_R``.

    A root turning the wrong way maps the edge lines millimetres off; only
    exact half turns, where ``R(n, π) = R(−n, π)``, leave a tie, which the
    axis nearest ``prior`` breaks.
    """
    candidates = [n for n in candidates if abs(n[2]) >= 0.1]
    if not candidates:
        raise ValueError(
            "The estimated turntable axis is nearly horizontal, so the gauge "
            "'axis crosses z = center_z' cannot fix X_R; check the frames' "
            "theta readings and the edge scans."
        )
    fits = [_linear_center(frames, pairs, n, center_z) for n in candidates]
    residuals = np.array([residual for _, residual in fits])
    if not np.isfinite(residuals.min()):
        raise ValueError(
            "The edge lines do not fix the turntable centre (collinear edge "
            "points, or a filament on the rotation axis); place the filament "
            "away from the turntable centre."
        )
    tied = np.flatnonzero(residuals <= residuals.min() * (1 + 1e-6) + 1e-12)
    best = tied[np.argmax([candidates[j] @ prior for j in tied])]
    return candidates[best], fits[best][0]


def _linear_center(frames, pairs, n, center_z):
    """``X_R`` (gauge ``z = center_z``) from the point-on-line conditions, eq. 11.

    Returns the centre and the RMS residual of the conditions in mm
    (``(None, inf)`` when they do not fix the centre).
    """
    lhs, rhs = [], []
    for i, k, half in pairs:
        r = rotation(n, 2 * half)
        for src, dst, rot in ((i, k, r), (k, i, r.T)):
            skew = cross_matrix(frames[dst].direction)
            a = skew @ (np.eye(3) - rot)
            moved = frames[dst].centroid - frames[src].points @ rot.T
            lhs.append(np.repeat(a[None], len(moved), axis=0).reshape(-1, 3))
            rhs.append((moved @ skew.T).ravel())
    lhs, rhs = np.vstack(lhs), np.concatenate(rhs)
    rhs = rhs - lhs[:, 2] * center_z
    singular = np.linalg.svd(lhs[:, :2], compute_uv=False)
    if singular[-1] < 1e-9 * max(singular[0], 1.0):
        return None, np.inf
    xy = np.linalg.lstsq(lhs[:, :2], rhs, rcond=None)[0]
    residual = np.sqrt(np.mean((lhs[:, :2] @ xy - rhs) ** 2))
    return np.array([xy[0], xy[1], center_z]), residual


def _half_turn_alternative(frames, pairs, n):
    """The second solution of half turns with the filament parallel to the axis."""
    half_turns = all(abs(np.cos(h)) < _NEAR_HALF_TURN for _, _, h in pairs)
    parallel = all(
        np.arccos(min(abs(f.direction @ n), 1.0)) < _PARALLEL for f in frames
    )
    if not (half_turns and parallel):
        return False, None
    i, k, _ = pairs[0]
    q = unit(frames[i].direction + frames[k].direction)
    offset = frames[k].centroid - frames[i].centroid
    offset -= (offset @ q) * q
    if np.linalg.norm(offset) < 1e-9:
        return False, None
    midpoint = 0.5 * (frames[i].centroid + frames[k].centroid)
    return True, {"n": unit(np.cross(q, offset)), "center": midpoint}


class _JointFit:
    """The joint maximum-likelihood problem of eq. 12 (see TurntableCalibrator)."""

    def __init__(self, tips, edges, frames, v, n, center, radius, stds):
        stage_std, depth_std, theta_std = stds
        self.v0, self.n0, self.c0, self.radius = v, n, center, radius
        self.ev = np.column_stack(tangent_basis(v))
        self.en = np.column_stack(tangent_basis(n))
        self.tip_stage = tips[list(STAGE)].to_numpy(float)
        self.tip_depth = tips["d"].to_numpy(float)
        # Point covariances Σ_S + σ_d² v vᵀ depend on v: kept as variances and
        # rebuilt with the current v at every evaluation.
        self.tip_var = measurement_variances(tips, stage_std, depth_std)
        self.tip0 = observed(tips, v).mean(axis=0)
        table = pd.concat([f.table for f in frames], ignore_index=True)
        self.index = np.repeat(np.arange(len(frames)), [len(f.table) for f in frames])
        self.stage = table[list(STAGE)].to_numpy(float)
        self.depth = table["d"].to_numpy(float)
        self.edge_var = measurement_variances(table, stage_std, depth_std)
        self.theta_read = np.array([f.theta for f in frames])
        theta_var = (
            np.array([f.table["var_theta"].iloc[0] for f in frames])
            if "var_theta" in table.columns
            else np.full(len(frames), theta_std**2)
        )
        self.theta_scale = 1.0 / np.sqrt(theta_var)
        # The filament line at turntable angle 0, from the first edge frame.
        first = frames[0]
        back = rotation(n, -first.theta)
        self.q0 = back @ first.direction
        self.p0 = center + back @ (first.centroid - center)
        self.eq = np.column_stack(tangent_basis(self.q0))
        # Fixed helper axis per frame for a smooth normal-plane basis.
        self.helper = np.eye(3)[[np.argmin(np.abs(f.direction)) for f in frames]]

    def _unpack(self, p):
        v = unit(self.v0 + self.ev @ p[0:2])
        n = unit(self.n0 + self.en @ p[2:4])
        center = self.c0 + np.array([p[4], p[5], 0.0])
        tip = self.tip0 + p[6:9]
        q = unit(self.q0 + self.eq @ p[9:11])
        point = self.p0 + self.eq @ p[11:13]
        theta = self.theta_read + p[13:]
        return v, n, center, tip, q, point, theta

    def residuals(self, p):
        v, n, center, tip, q, point, theta = self._unpack(p)
        tip_error = tip - self.tip_stage - self.tip_depth[:, None] * v
        tip_white = whitening(point_covariance(*self.tip_var, v))
        tip_res = np.einsum("nij,nj->ni", tip_white, tip_error).ravel()
        rot = rotation(n, theta)
        qf = rot @ q
        pf = center + (rot @ (point - center))
        b1 = unit(np.cross(qf, self.helper))
        b2 = np.cross(qf, b1)
        across = v - (qf @ v)[:, None] * qf
        offset = self.radius * unit(across)
        xyz = self.stage + self.depth[:, None] * v + offset[self.index]
        error = xyz - pf[self.index]
        u1, u2 = b1[self.index], b2[self.index]
        r1 = np.einsum("ni,ni->n", u1, error)
        r2 = np.einsum("ni,ni->n", u2, error)
        cov = point_covariance(*self.edge_var, v)
        s11 = np.einsum("ni,nij,nj->n", u1, cov, u1)
        s12 = np.einsum("ni,nij,nj->n", u1, cov, u2)
        s22 = np.einsum("ni,nij,nj->n", u2, cov, u2)
        l11 = np.sqrt(s11)
        l21 = s12 / l11
        l22 = np.sqrt(s22 - l21**2)
        z1 = r1 / l11
        z2 = (r2 - l21 * z1) / l22
        theta_res = (theta - self.theta_read) * self.theta_scale
        return np.concatenate([tip_res, z1, z2, theta_res])

    def solve(self):
        start = np.zeros(13 + self.theta_read.size)
        fit = least_squares(self.residuals, start, method="lm")
        v, n, center, tip, _, _, theta = self._unpack(fit.x)
        self.tip, self.theta, self.cost = tip, theta, float(fit.cost)
        self.result = fit
        cov_p = np.linalg.pinv(fit.jac.T @ fit.jac)[:6, :6]
        g = np.zeros((9, 6))
        g[0:3, 0:2] = _sphere_jacobian(self.v0 + self.ev @ fit.x[0:2], self.ev)
        g[3:6, 2:4] = _sphere_jacobian(self.n0 + self.en @ fit.x[2:4], self.en)
        g[6, 4] = g[7, 5] = 1.0
        self.covariance = g @ cov_p @ g.T
        return v, n, center


def _sphere_jacobian(w, basis):
    """Jacobian of ``unit(w)`` with respect to the tangent coordinates."""
    u = unit(w)
    return (basis - np.outer(u, u @ basis)) / np.linalg.norm(w)

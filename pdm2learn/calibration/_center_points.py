"""From a frame's raw OA points to centre points with covariances (paper §IV-D)."""

import numpy as np
import pandas as pd
from scipy import optimize
from scipy.signal import hilbert

from pdm2learn.calibration._table import STAGE, check_positive

__all__ = ["center_points", "raw_points", "shot_noise"]

RAW_COLUMNS = ("frame", "kind", "theta", "d", *STAGE, "amplitude")


def raw_points(shots, waveforms, pipeline, fs, window=(-4e-6, 4e-6)) -> pd.DataFrame:
    """Depth and OA amplitude of every raw shot of a rig scan.

    The depth is the ranging pipeline's rectified OA distance; the amplitude
    is the OA pulse's own size, read off the waveform after the pipeline's
    preprocessing: the largest magnitude of its analytic signal (the
    envelope) within ``window`` of the OA time of flight. Only the pipeline's
    public outputs are used (``transform`` of the steps up to ``tof``, whose
    ``tof_oa`` column is the one-way OA time in s), so any ToF plugin works.

    Parameters
    ----------
    shots : pandas.DataFrame
        The scan's shot table (docs/shots.md): ``frame``, ``kind``, ``theta``
        (rad), ``sx``, ``sy``, ``sz`` (stage readings, mm) and, for edge
        frames, ``row``.
    waveforms : array-like of shape (n_shots, n_timepoints)
        The shots' waveforms.
    pipeline : Pipeline
        A fitted ranging pipeline (:func:`pdm2learn.pipeline.make_ranging_pipeline`)
        with steps ``tof`` and ``rectify``.
    fs : float
        Sampling rate of the waveforms in Hz.
    window : (float, float), default=(-4e-6, 4e-6)
        Start and end in s, relative to the OA time of flight, of the span
        searched for the pulse's envelope peak; it must hold the pulse.

    Returns
    -------
    raw : pandas.DataFrame
        ``shots`` with ``d`` (rectified OA distance, mm; ``NaN`` where no OA
        echo was found) and ``amplitude`` (OA envelope peak in the
        waveform's units after preprocessing; 0 without an echo).
    """
    waveforms = np.asarray(waveforms, dtype=float)
    if len(shots) != len(waveforms):
        raise ValueError(
            f"shots has {len(shots)} rows but waveforms has {len(waveforms)}; pass "
            "one table row per waveform."
        )
    fs = check_positive("fs", fs)
    low, high = (float(t) for t in window)
    if not low < high:
        raise ValueError(
            f"window must be (start, end) in s with start < end, got {window!r}."
        )
    names = list(pipeline.named_steps)
    if "tof" not in names:
        raise ValueError("raw_points needs a ranging pipeline with a 'tof' step.")
    upto = names.index("tof") + 1
    filtered = np.asarray(pipeline[: upto - 1].transform(waveforms), dtype=float)
    filtered = filtered.reshape(len(waveforms), -1)
    times = np.asarray(pipeline[:upto].transform(waveforms), dtype=float)
    tof_names = list(pipeline[:upto].get_feature_names_out())
    if "tof_oa" not in tof_names:
        raise ValueError(
            "The ranging pipeline's ToF step gives no 'tof_oa' column, so it "
            "cannot range the graphite filament's OA; use a ToF method with "
            "an OA output."
        )
    tof_oa = times[:, tof_names.index("tof_oa")]
    distances = pipeline.transform(waveforms)
    columns = list(pipeline[:-1].get_feature_names_out())
    raw = shots.reset_index(drop=True).copy()
    raw["d"] = distances[:, columns.index("d_oa")]
    if not np.isfinite(raw["d"]).any():
        raise ValueError(
            "The ranging pipeline found no OA echo in any shot of the scan; "
            "check that the ranging was fitted on an OA target (an aluminium "
            "block) and that the scan saw the graphite filament."
        )
    envelope = np.abs(hilbert(filtered, axis=1))
    n = filtered.shape[1]
    amplitude = np.zeros(len(raw))
    for i in np.flatnonzero(np.isfinite(raw["d"].to_numpy()) & np.isfinite(tof_oa)):
        start = max(int(np.floor((tof_oa[i] + low) * fs)), 0)
        stop = min(int(np.ceil((tof_oa[i] + high) * fs)) + 1, n)
        if start < stop:
            amplitude[i] = envelope[i, start:stop].max()
    raw["amplitude"] = amplitude
    return raw


def center_points(
    raw, threshold=0.5, min_points=2, stage_std="auto", amplitude_std=None,
    weighting="excess",
) -> pd.DataFrame:  # fmt: skip
    """Centre points of tip and edge frames, with their covariances.

    In each group — a whole frame for ``kind="tip"`` (one centre per frame),
    one raster row (``row`` column) of a frame for ``kind="edge"`` (one centre
    per row) — the raw points with a depth reading and an amplitude of at least
    ``threshold`` times the group's largest are kept, and the centre is their
    weighted mean stage position and depth.

    The covariance of a centre is that of a weighted mean whose weights are
    noisy (the extraction error), by the delta method over the group's own raw
    points: with ``y_i = (S_i, d_i)`` and weights ``w_i``,
    ``Var(ȳ) = Σ_i D_i D_iᵀ σ²(A_i) + s_d² / n_eff`` (depth only), where
    ``D_i = ∂ȳ/∂A_i`` and ``σ²(A_i) = stage_std² |∇A_i|² + (amplitude_std A_i)²``.
    The first term is the amplitude change when the stage lands
    ``stage_std`` off its commanded (reported) position; ``∇A_i`` is the
    amplitude gradient along the raster, by least squares over each point's
    raster neighbours. ``s_d²`` is the weighted spread of the depths (the
    ranging noise plus the depth change of a mislanded shot) and ``n_eff =
    (Σw)² / Σw²``. The stage reading is the commanded position, so it adds no
    direct term: a mislanded shot is seen only through its amplitude and depth.

    Parameters
    ----------
    raw : pandas.DataFrame
        Raw points with columns ``frame``, ``kind`` (``"tip"`` or ``"edge"``),
        ``theta`` (rad), ``d`` (mm, ``NaN`` = no echo), ``sx``, ``sy``,
        ``sz`` (mm), ``amplitude`` (OA amplitude, any linear unit) and, for
        edge rows, ``row`` (raster line index within the frame). See
        :func:`raw_points`.
    threshold : float, default=0.5
        Fraction of a group's peak amplitude a point needs to count.
    min_points : int, default=2
        Groups with fewer points above the threshold give no centre point.
    stage_std : float, "auto" or None, default="auto"
        Landing error in mm of the stage per axis and shot (actual minus
        reported position). ``"auto"`` estimates it from the scan itself,
        together with ``amplitude_std`` if that is ``None`` (see
        :func:`shot_noise`). ``None`` follows the paper literally: the
        covariance is ``Σ_P / n_eff`` with ``Σ_P`` the sample covariance of the
        group's raw stage readings (their raster spread: conservative in X and
        Z, nearly zero in Y), without the extraction error.
    amplitude_std : float or None, default=None
        Relative standard deviation of one shot's OA amplitude beyond the
        landing error (pulse-energy instability, electronic noise). ``None``
        estimates it from the scan (see :func:`shot_noise`): the scatter of
        each kept amplitude about a local quadratic fit to its raster
        neighbours (leave-one-out), pooled over all groups of the scan.
    weighting : {"excess", "amplitude"}, default="excess"
        ``"excess"``: weights ``A_i − threshold·A_peak``, the amplitude above
        the threshold, so that a point crossing the threshold enters with zero
        weight and the centre is continuous in the amplitudes (the delta
        method then holds). ``"amplitude"``: weights ``A_i`` (the paper); a
        point crossing the threshold makes the centre jump, which the
        covariance does not include (over-confident by about 1.5× laterally
        with a 0.1 mm raster under a 0.39 mm laser spot).

    Returns
    -------
    points : pandas.DataFrame
        One row per centre point with columns ``frame``, ``kind``, ``theta``,
        ``d``, ``sx``, ``sy``, ``sz``, ``var_d``, ``var_sx``, ``var_sy``,
        ``var_sz`` (mm²), ``n_points`` and, for edges, ``row``: the table
        :class:`TurntableCalibrator` fits. ``points.attrs`` holds the shot
        noise the covariances use: ``stage_std`` (mm) and ``amplitude_std``
        (relative), estimated or as given.
    """
    if not isinstance(raw, pd.DataFrame):
        raise ValueError("raw must be a pandas DataFrame of raw points.")
    missing = [c for c in RAW_COLUMNS if c not in raw.columns]
    if missing:
        raise ValueError(
            f"The raw-point table lacks column(s) {', '.join(missing)}; build it "
            "with pdm2learn.calibration.raw_points."
        )
    if not 0 < threshold <= 1:
        raise ValueError(f"threshold must be in (0, 1], got {threshold!r}.")
    if int(min_points) != min_points or min_points < 1:
        raise ValueError(f"min_points must be a positive integer, got {min_points!r}")
    if stage_std is not None and not (isinstance(stage_std, str)
                                      and stage_std == "auto"):  # fmt: skip
        if isinstance(stage_std, str):
            raise ValueError(
                f"stage_std must be a landing error in mm, 'auto' (estimate it "
                f"from the scan) or None (the paper's raster spread), got "
                f"{stage_std!r}."
            )
        stage_std = check_positive("stage_std", stage_std)
    if amplitude_std is not None:
        amplitude_std = check_positive("amplitude_std", amplitude_std, allow_zero=True)
    if weighting not in ("excess", "amplitude"):
        raise ValueError(
            f"weighting must be 'excess' or 'amplitude', got {weighting!r}."
        )
    if weighting == "excess" and threshold == 1:
        raise ValueError(
            "weighting='excess' weighs the amplitude above threshold × peak, "
            "which is nothing at threshold=1; lower the threshold (0.5) or use "
            "weighting='amplitude'."
        )
    kinds = set(raw["kind"].unique()) - {"tip", "edge"}
    if kinds:
        raise ValueError(f"kind must be 'tip' or 'edge', got {sorted(kinds)}.")
    if (raw["kind"] == "edge").any() and "row" not in raw.columns:
        raise ValueError(
            "Edge frames give one centre point per raster row: the raw-point "
            "table needs a 'row' column numbering the rows of each frame."
        )
    groups = [
        (frame, kind, row, part)
        for (frame, kind), group in raw.groupby(["frame", "kind"], sort=True)
        for row, part in ([(None, group)] if kind == "tip" else group.groupby("row"))
    ]
    if stage_std is not None:
        parts = [part for *_, part in groups]
        stage_std, amplitude_std = shot_noise(parts, threshold, stage_std,
                                              amplitude_std)  # fmt: skip
    noise = (stage_std, amplitude_std)
    rows = []
    for frame, kind, row, part in groups:
        centre = _centre(part, threshold, min_points, noise, weighting)
        if centre is not None:
            centre.update(frame=frame, kind=kind)
            if kind == "edge":
                centre["row"] = row
            rows.append(centre)
    columns = ["frame", "kind", "theta", "d", *STAGE, "var_d"]
    columns += [f"var_{c}" for c in STAGE] + ["n_points", "row"]
    points = pd.DataFrame(rows, columns=columns)
    # The shot noise the covariances rest on, for the report and rig.json.
    points.attrs.update(stage_std=stage_std, amplitude_std=amplitude_std)
    return points


def _centre(part, threshold, min_points, noise, weighting):
    stage_std, amplitude_std = noise
    depth = part["d"].to_numpy(float)
    amplitude = part["amplitude"].to_numpy(float)
    valid = np.isfinite(depth) & np.isfinite(amplitude) & (amplitude > 0)
    if not valid.any():
        return None
    peak = amplitude[valid].max()
    keep = valid & (amplitude >= threshold * peak)
    if keep.sum() < min_points:
        return None
    stage_all = part[list(STAGE)].to_numpy(float)
    y = np.column_stack([stage_all, depth])[keep]  # (S, d) per kept point
    a = amplitude[keep]
    excess = weighting == "excess"
    w = a - threshold * peak if excess else a
    if w.sum() <= 0:  # every kept point exactly at the threshold
        w = a
    total = w.sum()
    mean = w @ y / total
    n_eff = total**2 / np.sum(w**2)
    spread_d = np.sum(w * (y[:, 3] - mean[3]) ** 2) / total
    spread_d *= n_eff / max(n_eff - 1, 1)
    centre = {"theta": float(part["theta"].iloc[0]), "n_points": int(keep.sum())}
    centre["d"] = mean[3]
    if stage_std is None:
        spread = (w @ (y[:, :3] - mean[:3]) ** 2) / total * n_eff / max(n_eff - 1, 1)
        cov = np.diag([*spread, 0.0]) / n_eff
    else:
        # ∂ȳ/∂A_i: (y_i − ȳ)/Σw, and with excess weights the peak amplitude
        # also sets every weight through the threshold.
        grad = (y - mean) / total
        if excess:
            grad[np.argmax(a)] -= threshold * grad.sum(axis=0)
        slope = _amplitude_gradient(stage_all, np.nan_to_num(amplitude))[keep]
        var_a = stage_std**2 * np.sum(slope**2, axis=1) + (amplitude_std * a) ** 2
        cov = (grad * var_a[:, None]).T @ grad
    centre["var_d"] = max(spread_d / n_eff + cov[3, 3], 1e-12)
    for j, c in enumerate(STAGE):
        centre[c] = mean[j]
        centre[f"var_{c}"] = max(cov[j, j], 1e-12)
    return centre


def _amplitude_gradient(stage, amplitude):
    """Amplitude gradient (per mm) at each raw point of a group's raster.

    Least squares over the point's neighbours within 1.5 raster steps (the
    median nearest-neighbour distance), in the span of their offsets: a row
    gives the slope along the row, an X–Z raster the gradient in its plane.
    """
    offset = stage[None, :, :] - stage[:, None, :]
    distance = np.linalg.norm(offset, axis=2)
    np.fill_diagonal(distance, np.inf)
    if len(stage) < 2:
        return np.zeros_like(stage)
    step = np.median(distance.min(axis=1))
    slope = np.zeros_like(stage)
    for i in range(len(stage)):
        near = distance[i] <= 1.5 * step
        if near.any():
            change = amplitude[near] - amplitude[i]
            slope[i] = np.linalg.lstsq(offset[i, near], change, rcond=None)[0]
    return slope


def shot_noise(
    groups, threshold=0.5, stage_std="auto", amplitude_std=None
) -> tuple[float, float]:
    """Landing error and relative amplitude noise of one shot, from a scan.

    Each group's kept amplitudes (at least ``threshold`` × its peak, with a
    depth) are predicted from their raster neighbours within 2.5 steps by a
    quadratic least-squares fit that leaves the point out. One shot's
    amplitude varies by ``σ²(A) = stage_std² |∇A|² + amplitude_std² A²``: a
    stage landing off its reported position moves the amplitude along its
    slope, and pulse energy and electronics scale it. A residual
    ``r_i = A_i − Σ_j W_ij A_j`` then has variance ``σ²(A_i) + Σ_j W_ij²
    σ²(A_j)`` (its own noise and its neighbours'), linear in the two unknown
    squares, with the slope ``∇A`` taken from the neighbours' fit (the
    point's own noise does not inflate it). The two terms grow differently
    over the raster (the slope vanishes at the peak, the amplitude at the
    flanks), so the unknown ones are found by non-negative least squares of
    ``r_i²`` on them, pooled over all groups of the scan. A profile that is
    not locally quadratic over five raster steps reads as a little extra
    amplitude noise (about 1.5 % on a Lorentzian 0.6 mm wide at 0.1 mm
    steps), which errs on the safe side.

    Parameters
    ----------
    groups : list of pandas.DataFrame
        The raw-point groups (tip frames, edge rows) of one scan.
    threshold : float, default=0.5
        Fraction of a group's peak amplitude a point needs to count.
    stage_std : float or "auto", default="auto"
        Landing error of the stage in mm per axis and shot; ``"auto"``
        estimates it.
    amplitude_std : float or None, default=None
        Relative amplitude noise of one shot; ``None`` estimates it.

    Returns
    -------
    stage_std : float
        Landing error in mm (the given one, or the estimate).
    amplitude_std : float
        Relative standard deviation of one shot's amplitude (the given one,
        or the estimate; 0 when the landing error explains it all).
    """
    # Per kept point: its residual², and the two noise terms' shares of its
    # variance — its own plus its neighbours' through the prediction weights.
    slope_share, power_share, scatter = [], [], []
    for part in groups:
        stage = part[list(STAGE)].to_numpy(float)
        depth = part["d"].to_numpy(float)
        amplitude = np.nan_to_num(part["amplitude"].to_numpy(float))
        valid = np.isfinite(depth) & (amplitude > 0)
        if not valid.any():
            continue
        keep = valid & (amplitude >= threshold * amplitude[valid].max())
        r, weights, slope2 = _leave_one_out(stage, amplitude)
        near = np.sum(_amplitude_gradient(stage, amplitude) ** 2, axis=1)
        slope2 = np.where(np.isfinite(slope2), slope2, near)
        use = keep & np.isfinite(r)
        squared = weights[use] ** 2
        slope_share.append(slope2[use] + squared @ slope2)
        power_share.append(amplitude[use] ** 2 + squared @ amplitude**2)
        scatter.append(r[use] ** 2)
    slope_share, power_share, scatter = (
        np.concatenate(x or [np.empty(0)])
        for x in (slope_share, power_share, scatter)
    )
    known = np.zeros_like(scatter)
    design, unknown = [], []
    for name, value, column in (("stage", stage_std, slope_share),
                                ("amplitude", amplitude_std, power_share)):  # fmt: skip
        if value is None or value == "auto":
            design.append(column)
            unknown.append(name)
        else:
            known += value**2 * column
    found = dict.fromkeys(unknown, 0.0)
    if unknown and scatter.size and np.any(np.column_stack(design) > 0):
        coef, _ = optimize.nnls(np.column_stack(design), scatter - known)
        found = dict(zip(unknown, np.sqrt(coef).tolist(), strict=True))
    return (
        float(found.get("stage", stage_std)),
        float(found.get("amplitude", amplitude_std)),
    )


def _leave_one_out(stage, amplitude, radius=2.5):
    """Leave-one-out predictions of a local quadratic raster fit.

    Coordinates are the raster's principal directions (a row is 1-D, an
    X–Z raster 2-D), in raster steps. Returns the residuals ``r``, the
    prediction weights ``W`` (``r_i = A_i − W_i · A``, zero on the diagonal)
    and the fit's slope ``|∇A|²`` in (amplitude/mm)²; points with too few
    neighbours for the fit get ``NaN``.
    """
    n = len(stage)
    residual, slope2 = np.full(n, np.nan), np.full(n, np.nan)
    weights = np.zeros((n, n))
    if n < 2:
        return residual, weights, slope2
    centred = stage - stage.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    u = centred @ vt[sv > 1e-6 * sv[0]].T
    distance = np.linalg.norm(u[:, None] - u[None], axis=2)
    np.fill_diagonal(distance, np.inf)
    step = np.median(distance.min(axis=1))  # mm
    u = u / step
    distance = distance / step
    dims = u.shape[1]
    pairs = [(a, b) for a in range(dims) for b in range(a, dims)]

    def basis(x):
        quadratic = [x[:, a] * x[:, b] for a, b in pairs]
        return np.column_stack([np.ones(len(x)), x, *quadratic])

    for i in range(n):
        near = distance[i] <= radius
        design = basis(u[near] - u[i])
        if len(design) <= design.shape[1]:
            continue
        # Rows of the pseudo-inverse: the fit's value (row 0) and slope
        # (rows 1..dims) at the point as weights on the neighbours.
        solve = np.linalg.pinv(design)
        weights[i, near] = solve[0]
        residual[i] = amplitude[i] - solve[0] @ amplitude[near]
        slope2[i] = np.sum((solve[1 : 1 + dims] @ amplitude[near]) ** 2) / step**2
    return residual, weights, slope2

"""Calibrating beam and turntable from a recorded calibration-rig scan (§IV-D)."""

from sklearn.utils import Bunch

from pdm2learn.calibration import center_points, raw_points
from pdm2learn.workflow._choose import choose
from pdm2learn.workflow._scans import as_scan, check_same_rate, select

__all__ = ["calibrate"]


def calibrate(
    scan, ranging, threshold=0.5, calibrator="turntable", **params
) -> Bunch:
    """Beam direction, turntable axis and centre from a calibration scan.

    The paper's chain: the ``tip`` and ``edge`` shots (``ScanPlan.calibration``)
    are ranged by ``ranging``; :func:`~pdm2learn.calibration.raw_points` gives
    each shot's OA depth and amplitude, :func:`~pdm2learn.calibration.center_points`
    the amplitude-weighted centre of each tip frame and edge row, and the
    calibrator fits ``v``, ``n`` and ``X_R`` to them.

    Parameters
    ----------
    scan : str, Path or Bunch
        A scan file, ``load_scan(path)`` or ``make_calibration(...)``.
    ranging : Pipeline
        A fitted ranging pipeline (:func:`fit_ranging`) at the scan's rate.
    threshold : float, default=0.5
        Fraction of a group's peak OA amplitude a shot needs to count.
    calibrator : str or estimator, default="turntable"
        A plugin name of the ``calibrators`` stage (``pdm2 plugins``:
        ``"turntable"`` fits ``v``, ``n`` and ``X_R``; ``"beam"`` only ``v``,
        the manipulator case), or an unfitted calibrator (cloned).
    **params
        Parameters of the calibrator, e.g. ``refine=False``.

    Returns
    -------
    result : Bunch
        ``calibrator`` (fitted), ``points`` (centre points), ``raw`` (raw
        points: the tip and edge shots with ``d`` and ``amplitude``).
    """
    scan = as_scan(scan)
    check_same_rate(scan, ranging, "ranging pipeline")
    shots, waveforms = select(scan, ("tip", "edge"), "A calibration")
    kinds = set(shots["kind"])
    if kinds != {"tip", "edge"}:
        lacking = ({"tip", "edge"} - kinds).pop()
        raise ValueError(
            f"A calibration needs tip and edge frames; the scan has no {lacking} "
            "frames. Record the whole protocol with pdm2 scan --plan calibration."
        )
    raw = raw_points(shots, waveforms, ranging, float(scan.fs))
    points = center_points(raw, threshold=threshold)
    for kind, least in (("tip", 2), ("edge", 2)):
        found = points.loc[points["kind"] == kind, "frame"].nunique()
        if found < least:
            raise ValueError(
                f"Only {found} {kind} frame(s) gave a centre point (the sensor saw "
                f"the filament in too few shots); check the {kind} positions of "
                "the plan against a preview scan, or widen its rasters."
            )
    fitted = choose("calibrators", calibrator, **params).fit(points)
    return Bunch(calibrator=fitted, points=points, raw=raw)

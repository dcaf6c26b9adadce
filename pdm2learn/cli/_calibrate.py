"""``pdm2 calibrate``: beam direction, turntable axis and centre from a
calibration scan (or, with ``--virtual``, from a simulated rig run)."""

from pdm2learn.cli._args import (
    UsageError,
    assignment,
    output_file,
    plugin,
    positive,
)
from pdm2learn.cli._progress import step

__all__ = ["add_parsers", "calibrated_rig"]


def calibrated_rig(args):
    """Fit the ranging pipeline, then calibrate the virtual rig with it.

    Parameters
    ----------
    args : argparse.Namespace
        With ``fs`` (sampling rate in Hz), ``seed`` (of the ranging draw; the
        rig run uses ``seed + 1``) and ``quiet``.

    Returns
    -------
    ranging : fitted ranging pipeline
    run : Bunch
        With ``calibrator`` and the hidden ``truth``.
    """
    from pdm2learn.experiments._calibration import calibrate_rig, fit_ranging

    with step(args, "fitting the ranging on a simulated sweep"):
        ranging = fit_ranging(args.fs, random_state=args.seed)
    with step(args, "scanning and calibrating the virtual rig"):
        run = calibrate_rig(ranging, fs=args.fs, random_state=args.seed + 1)
    return ranging, run


def _report(calibrator, truth):
    from pdm2learn.experiments import calibration_table, format_calibration_table
    from pdm2learn.experiments._calibration import calibration_errors

    if calibrator.covariance_ is not None:
        print(format_calibration_table(calibration_table(calibrator), truth=truth))
    else:  # refine=False: the linear solution, without standard deviations
        for name, value in (("v", calibrator.v_), ("n", calibrator.n_),
                            ("X_R (mm)", calibrator.center_)):  # fmt: skip
            print(f"  {name:8s} [{'; '.join(f'{x:.4f}' for x in value)}] (no σ "
                  "without the refinement)")  # fmt: skip
    if calibrator.ambiguous_:
        alt = calibrator.alternative_
        print("note: the edge frames are half a turn apart, which also fits a "
              f"second axis (n = {alt['n'].round(4).tolist()}, recorded in the "
              "file); the one nearest the vertical was kept. Edge frames at a "
              "third angle (pdm2 scan --plan calibration --angles 0,90,180) "
              "decide it from the data.")  # fmt: skip
    if truth is not None:
        from pdm2learn.workflow._job import center_errors

        v, n, _ = calibration_errors(calibrator.v_, calibrator.n_,
                                     calibrator.center_, truth)  # fmt: skip
        across, along = center_errors(calibrator, truth)
        print(f"error against the scene's truth: v {v:.3f}°, n {n:.3f}°, centre "
              f"{across:.3f} mm across the beam and {along:+.3f} mm along it (the "
              "ranging's zero, which cancels in reconstructions)")  # fmt: skip


def _report_beam(calibrator, truth):
    """A beam-only calibration (the manipulator case): ``v`` and the tip."""
    import numpy as np

    std = (np.sqrt(np.clip(np.diag(calibrator.covariance_), 0, None))
           if calibrator.covariance_ is not None else np.full(3, np.nan))  # fmt: skip
    cells = "; ".join(f"{x:.4f} ± {s:.4f}" for x, s in zip(calibrator.v_, std,
                                                              strict=True))  # fmt: skip
    tip = "; ".join(f"{x:.3f}" for x in calibrator.tip_)
    print(f"  v        [{cells}]\n  tip (mm) [{tip}]")
    if truth is not None:
        error = np.degrees(np.arccos(np.clip(abs(calibrator.v_ @ truth["v"]), 0, 1)))
        print(f"error against the scene's truth: v {error:.3f}°")


def _calibrate(args):
    if args.virtual:
        if args.calibrator != "turntable" or args.set:
            raise UsageError("--virtual runs the paper's turntable calibration; "
                             "drop --calibrator and --set")  # fmt: skip
        _, run = calibrated_rig(args)
        print("Calibration of the virtual rig (estimate ± 1σ / hidden truth)")
        _report(run.calibrator, run.truth)
        return 0
    if args.scan is None or args.ranging is None:
        raise UsageError(
            "give the calibration scan, --ranging MODEL and -o rig.json "
            "(or --virtual to calibrate the simulated rig)"
        )
    import numpy as np

    from pdm2learn.calibration import TurntableCalibrator, save_calibration
    from pdm2learn.datasets import load_scan
    from pdm2learn.plugins import load
    from pdm2learn.workflow import calibrate, load_model

    turntable = issubclass(load("calibrators", args.calibrator), TurntableCalibrator)
    if turntable and args.output is None:
        raise UsageError("give -o rig.json, the calibration file pdm2 reconstruct "
                         "reads")  # fmt: skip
    if not turntable and args.output is not None:
        raise UsageError(
            f"rig.json holds a turntable calibration; --calibrator "
            f"{args.calibrator} gives only the beam direction (printed): drop -o, "
            "or use --calibrator turntable"
        )
    ranging = load_model(args.ranging, "ranging")
    scan = load_scan(args.scan)
    try:
        with step(args, f"ranging {len(scan.shots)} shots and fitting the "
                  f"{args.calibrator} calibration"):  # fmt: skip
            result = calibrate(scan, ranging, threshold=args.threshold,
                               calibrator=args.calibrator, **dict(args.set or []))
        # The truth a simulated scan carries: a scene's, or make_calibration's.
        scene = scan.attrs.get("scene")
        known = (scene.get("truth") if isinstance(scene, dict)
                 else scan.attrs.get("truth"))  # fmt: skip
    finally:
        scan.file.close()
    counts = result.points["kind"].value_counts()
    print(f"{counts.get('tip', 0)} tip and {counts.get('edge', 0)} edge centre "
          f"points from {len(result.raw)} shots of {args.scan}")  # fmt: skip
    truth = None
    if isinstance(known, dict) and {"v", "n", "center"} <= set(known):
        truth = {k: np.asarray(known[k], dtype=float) for k in ("v", "n", "center")}
    if not turntable:
        print(f"Beam direction ({args.calibrator}, estimate ± 1σ)")
        _report_beam(result.calibrator, truth)
        return 0
    _report(result.calibrator, truth)
    path = save_calibration(result.calibrator, args.output, scan=str(args.scan),
                            ranging=str(args.ranging))  # fmt: skip
    print(f"calibration: {path}\nnext: pdm2 reconstruct OBJECT.h5 --ranging "
          f"{args.ranging} --calibration {path} -o object.ply")  # fmt: skip
    return 0


def add_parsers(commands, parents):
    """Add ``calibrate`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "calibrate", parents=parents,
        help="calibrate beam and turntable from a calibration scan "
        "(pdm2 scan --plan calibration)",
    )  # fmt: skip
    parser.add_argument("scan", nargs="?", help="the calibration scan file (.h5)")
    parser.add_argument("--ranging", metavar="MODEL.joblib",
                        help="ranging model file (pdm2 fit)")  # fmt: skip
    parser.add_argument("-o", "--output", type=output_file(".json"),
                        help="calibration file to write (rig.json)")  # fmt: skip
    parser.add_argument("--calibrator", type=plugin("calibrators"),
                        default="turntable", metavar="NAME",
                        help="calibrator plugin: turntable (v, n, X_R: a rig.json) "
                        "or beam (v only, printed); pdm2 plugins lists them")
    parser.add_argument("--set", type=assignment, action="append",
                        metavar="KEY=VALUE", help="a parameter of the calibrator, "
                        "e.g. refine=false (repeatable)")  # fmt: skip
    parser.add_argument("--threshold", type=float, default=0.5,
                        help="fraction of a group's peak OA amplitude a shot "
                        "needs to count")  # fmt: skip
    virtual = parser.add_argument_group("virtual rig")
    virtual.add_argument("--virtual", action="store_true",
                         help="calibrate the simulated rig")  # fmt: skip
    virtual.add_argument("--fs", type=positive("Hz"), default=10e6,
                         help="sampling rate in Hz")  # fmt: skip
    virtual.add_argument("--seed", type=int, default=0,
                         help="seed of the ranging draw (the rig run: seed + 1)")
    parser.set_defaults(run=_calibrate)

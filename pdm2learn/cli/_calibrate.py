"""``pdm2 calibrate``: beam direction, turntable axis and centre from a
calibration scan (or, with ``--virtual``, from a simulated rig run)."""

from pdm2learn.cli._args import UsageError

__all__ = ["add_parsers", "calibrated_rig"]


def calibrated_rig(fs, seed):
    """Fit the ranging pipeline, then calibrate the virtual rig with it.

    Parameters
    ----------
    fs : float
        Sampling rate in Hz.
    seed : int
        Seed of the ranging draw; the rig run uses ``seed + 1``.

    Returns
    -------
    ranging : fitted ranging pipeline
    run : Bunch
        With ``calibrator`` and the hidden ``truth``.
    """
    from pdm2learn.experiments._calibration import calibrate_rig, fit_ranging

    ranging = fit_ranging(fs, random_state=seed)
    return ranging, calibrate_rig(ranging, fs=fs, random_state=seed + 1)


def _report(calibrator, truth):
    from pdm2learn.experiments import calibration_table, format_calibration_table
    from pdm2learn.experiments._calibration import calibration_errors

    print(format_calibration_table(calibration_table(calibrator), truth=truth))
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


def _calibrate(args):
    if args.virtual:
        _, run = calibrated_rig(args.fs, args.seed)
        print("Calibration of the virtual rig (estimate ± 1σ / hidden truth)")
        _report(run.calibrator, run.truth)
        return 0
    if args.scan is None or args.ranging is None or args.output is None:
        raise UsageError(
            "give the calibration scan, --ranging MODEL and -o rig.json "
            "(or --virtual to calibrate the simulated rig)"
        )
    import numpy as np

    from pdm2learn.calibration import save_calibration
    from pdm2learn.datasets import load_scan
    from pdm2learn.workflow import calibrate, load_model

    ranging = load_model(args.ranging, "ranging")
    scan = load_scan(args.scan)
    try:
        result = calibrate(scan, ranging, threshold=args.threshold)
        scene = scan.attrs.get("scene")
    finally:
        scan.file.close()
    counts = result.points["kind"].value_counts()
    print(f"{counts.get('tip', 0)} tip and {counts.get('edge', 0)} edge centre "
          f"points from {len(result.raw)} shots of {args.scan}")  # fmt: skip
    truth = None
    if isinstance(scene, dict) and "truth" in scene:
        truth = {k: np.asarray(scene["truth"][k], dtype=float)
                 for k in ("v", "n", "center")}  # fmt: skip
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
    parser.add_argument("--ranging", help="ranging model file (pdm2 fit)")
    parser.add_argument("-o", "--output", help="calibration file to write (rig.json)")
    parser.add_argument("--threshold", type=float, default=0.5,
                        help="fraction of a group's peak OA amplitude a shot "
                        "needs to count (default 0.5)")  # fmt: skip
    virtual = parser.add_argument_group("virtual rig")
    virtual.add_argument("--virtual", action="store_true",
                         help="calibrate the simulated rig")  # fmt: skip
    virtual.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    virtual.add_argument("--seed", type=int, default=0, help="random seed")
    parser.set_defaults(run=_calibrate)

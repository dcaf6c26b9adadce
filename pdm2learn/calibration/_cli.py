"""``pdm2 calibrate`` and ``pdm2 reconstruct`` on the virtual rig and scanner."""

__all__ = ["add_calibrate_parser", "add_reconstruct_parser"]


def _calibrate_run(fs, seed):
    from pdm2learn.experiments._calibration import calibrate_rig, fit_ranging

    ranging = fit_ranging(fs, random_state=seed)
    return ranging, calibrate_rig(ranging, fs=fs, random_state=seed + 1)


def _calibrate(args):
    from pdm2learn.experiments import calibration_table, format_calibration_table

    _, run = _calibrate_run(args.fs, args.seed)
    print("Calibration of the virtual rig (estimate ± 1σ / hidden truth)")
    table = calibration_table(run.calibrator)
    print(format_calibration_table(table, truth=run.truth))
    return 0


def _reconstruct(args):
    from pdm2learn.experiments import reconstruct_object
    from pdm2learn.reconstruction import Reconstructor

    ranging, run = _calibrate_run(args.fs, args.seed)
    result = reconstruct_object(
        args.object, ranging, run.calibrator, fs=args.fs, random_state=args.seed + 2
    )
    for m, row in result.errors.iterrows():
        print(f"  {m.upper()}: {int(row['n_points'])} points, error "
              f"{row['mean']:.3f} ± {row['std']:.3f} mm")  # fmt: skip
    print(f"  calibrated axis at the scan height: ± {result.axis_std:.3f} mm (1σ)")
    if args.output:
        path = Reconstructor(run.calibrator).export(result.points, args.output)
        print(f"points: {path}")
    return 0


def add_calibrate_parser(subparsers):
    """Add ``calibrate``: calibrate v, n, X_R from a simulated rig run."""
    parser = subparsers.add_parser(
        "calibrate", help="calibrate beam and turntable on the virtual rig"
    )
    parser.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.set_defaults(run=_calibrate)
    return parser


def add_reconstruct_parser(subparsers):
    """Add ``reconstruct``: calibrate, scan an object, reconstruct its contour."""
    from pdm2learn.datasets._objects import OBJECTS

    parser = subparsers.add_parser(
        "reconstruct", help="reconstruct an object's contour on the virtual scanner"
    )
    parser.add_argument("--object", default="aluminium_block", choices=list(OBJECTS))
    parser.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--output", default=None, help="write points (.ply or .csv)")
    parser.set_defaults(run=_reconstruct)
    return parser

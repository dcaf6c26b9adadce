"""``pdm2 calibrate``: beam direction, turntable axis and centre from a
simulated rig run."""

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


def _calibrate(args):
    from pdm2learn.experiments import calibration_table, format_calibration_table

    _, run = calibrated_rig(args.fs, args.seed)
    print("Calibration of the virtual rig (estimate ± 1σ / hidden truth)")
    table = calibration_table(run.calibrator)
    print(format_calibration_table(table, truth=run.truth))
    return 0


def add_parsers(commands, parents):
    """Add ``calibrate`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "calibrate",
        parents=parents,
        help="calibrate beam and turntable on the virtual rig",
    )
    parser.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.set_defaults(run=_calibrate)

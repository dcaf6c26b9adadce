"""``pdm2 reconstruct``: calibrate the virtual rig, scan an object and
reconstruct its contour."""

from pdm2learn.cli._calibrate import calibrated_rig
from pdm2learn.cli._names import OBJECT_NAMES

__all__ = ["add_parsers"]


def _reconstruct(args):
    from pdm2learn.experiments import reconstruct_object
    from pdm2learn.reconstruction import Reconstructor

    ranging, run = calibrated_rig(args.fs, args.seed)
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


def add_parsers(commands, parents):
    """Add ``reconstruct`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "reconstruct",
        parents=parents,
        help="reconstruct an object's contour on the virtual scanner",
    )
    parser.add_argument("--object", default="aluminium_block", choices=OBJECT_NAMES)
    parser.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--output", default=None, help="write points (.ply or .csv)")
    parser.set_defaults(run=_reconstruct)

"""``pdm2 reconstruct``: object contours from an object scan (or, with
``--virtual``, from a simulated scan of a calibrated virtual rig)."""

from pathlib import Path

from pdm2learn.cli._args import (
    FIGURE_SUFFIXES,
    UsageError,
    assignment,
    output_file,
    plugin,
    positive,
)
from pdm2learn.cli._calibrate import calibrated_rig
from pdm2learn.cli._names import OBJECT_NAMES
from pdm2learn.cli._progress import progress_bar, step

__all__ = ["add_parsers"]


def _print_errors(result):
    for m, row in result.errors.iterrows():
        print(f"  {m.upper()}: {int(row['n_points'])} points, error {row['mean']:.3f} "
              f"± {row['std']:.3f} mm against the true contour")  # fmt: skip
    if result.axis_std is not None:
        print(f"  calibrated axis at the scan height: ± {result.axis_std:.3f} mm (1σ, "
              "the calibration's share of the error)")  # fmt: skip


def _virtual(args):
    from pdm2learn.experiments import reconstruct_object
    from pdm2learn.reconstruction import Reconstructor

    if args.reconstructor != "default" or args.set:
        raise UsageError("--virtual runs the paper's reconstruction; drop "
                         "--reconstructor and --set")  # fmt: skip
    ranging, run = calibrated_rig(args)
    with step(args, f"scanning and reconstructing the {args.object}"):
        result = reconstruct_object(args.object, ranging, run.calibrator,
                                    fs=args.fs, random_state=args.seed + 2)  # fmt: skip
    _print_errors(result)
    if args.output:
        path = Reconstructor(run.calibrator).export(result.points, args.output)
        print(f"points: {path}")
    return 0


def _reconstruct(args):
    if args.virtual:
        return _virtual(args)
    if None in (args.scan, args.ranging, args.calibration, args.output):
        raise UsageError(
            "give the object scan, --ranging MODEL, --calibration rig.json and "
            "-o POINTS (.ply or .csv) (or --virtual --object NAME)"
        )
    output = Path(args.output)
    from pdm2learn.calibration import load_calibration
    from pdm2learn.datasets import load_scan
    from pdm2learn.workflow import load_model, reconstruct
    from pdm2learn.workflow._report import plot_contour

    ranging = load_model(args.ranging, "ranging")
    calibrator = load_calibration(args.calibration)
    scan = load_scan(args.scan)
    try:
        result = reconstruct(
            scan, ranging, calibrator, reconstructor=args.reconstructor,
            progress=progress_bar(args, "ranging", "shots"), **dict(args.set or []),
        )  # fmt: skip
    finally:
        scan.file.close()
    counts = result.points["modality"].value_counts()
    print(f"{len(result.shots)} object shots of {args.scan}: "
          + ", ".join(f"{m.upper()} {counts.get(m, 0)} points" for m in ("oa", "us")))
    _print_errors(result)
    path = result.reconstructor.export(result.points, output)
    figure = Path(args.figure) if args.figure else output.with_suffix(".png")
    fig = plot_contour(result, title=Path(args.scan).stem)
    fig.savefig(figure, dpi=120)
    print(f"points: {path}\nfigure: {figure}")
    return 0


def add_parsers(commands, parents):
    """Add ``reconstruct`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "reconstruct", parents=parents,
        help="reconstruct an object's contours from an object scan "
        "(pdm2 scan --plan object)",
    )  # fmt: skip
    parser.add_argument("scan", nargs="?", help="the object scan file (.h5)")
    parser.add_argument("--ranging", metavar="MODEL.joblib",
                        help="ranging model file (pdm2 fit)")  # fmt: skip
    parser.add_argument("--calibration", metavar="rig.json",
                        help="calibration file (pdm2 calibrate)")  # fmt: skip
    parser.add_argument("-o", "--output", type=output_file(".ply", ".csv"),
                        help="points to write (.ply or .csv)")  # fmt: skip
    parser.add_argument("--figure", type=output_file(*FIGURE_SUFFIXES),
                        help="image of the contours (default: beside -o, .png)")
    parser.add_argument("--reconstructor", type=plugin("reconstructors"),
                        default="default", metavar="NAME",
                        help="reconstructor plugin (pdm2 plugins lists them)")
    parser.add_argument("--set", type=assignment, action="append",
                        metavar="KEY=VALUE", help="a parameter of the "
                        'reconstructor, e.g. modalities=[\"us\"] (repeatable)')
    virtual = parser.add_argument_group("virtual scanner")
    virtual.add_argument("--virtual", action="store_true",
                         help="calibrate and scan the simulated rig")  # fmt: skip
    virtual.add_argument("--object", default="aluminium_block", metavar="NAME",
                         choices=OBJECT_NAMES, help="the object scanned: "
                         f"{', '.join(OBJECT_NAMES)}")  # fmt: skip
    virtual.add_argument("--fs", type=positive("Hz"), default=10e6,
                         help="sampling rate in Hz")  # fmt: skip
    virtual.add_argument("--seed", type=int, default=0,
                         help="seed of the ranging draw (rig run: seed + 1, "
                         "object scan: seed + 2)")  # fmt: skip
    parser.set_defaults(run=_reconstruct)

"""``pdm2 fit``: the ranging pipeline fitted on a labelled ranging scan."""

from pdm2learn.cli._args import assignment, output_file, plugin
from pdm2learn.cli._progress import step

__all__ = ["add_parsers"]


def _fit(args):
    import numpy as np

    from pdm2learn.datasets import load_scan
    from pdm2learn.workflow import fit_ranging, save_model
    from pdm2learn.workflow._scans import select

    scan = load_scan(args.scan)
    try:
        shots, waveforms = select(scan, ("ranging",), "A ranging fit")
        with step(args, f"fitting {args.tof} + {args.rectifier} on {len(shots)} "
                  "ranging shots"):  # fmt: skip
            ranging = fit_ranging(scan, tof=args.tof, rectifier=args.rectifier,
                                  **dict(args.set or []))  # fmt: skip
    finally:
        scan.file.close()
    distance = shots["distance"].to_numpy()
    with step(args, "ranging the training shots again"):
        deviation = ranging.transform(waveforms)[:, :2] - distance[:, None]
    grid = np.unique(distance[np.isfinite(distance)])
    print(f"ranging fitted on {len(shots)} shots at {grid.size} distances "
          f"({grid.min():g}–{grid.max():g} mm) of {args.scan}")  # fmt: skip
    for j, m in enumerate(("oa", "us")):
        dev = np.abs(deviation[:, j])
        found = np.isfinite(dev)
        worst = (f"max |deviation| {dev[found].max():.3f} mm" if found.any()
                 else "no echo")  # fmt: skip
        print(f"  {m.upper()}: {found.sum()}/{dev.size} shots ranged, {worst} "
              "(on its training shots)")  # fmt: skip
    path = save_model(ranging, args.output, "ranging", scan=str(args.scan),
                      tof=args.tof, rectifier=args.rectifier)  # fmt: skip
    print(f"ranging: {path}\nnext: pdm2 calibrate CAL.h5 --ranging {path} -o rig.json")
    return 0


def add_parsers(commands, parents):
    """Add ``fit`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "fit", parents=parents,
        help="fit the ranging pipeline on a ranging scan (pdm2 scan --plan ranging)",
    )  # fmt: skip
    parser.add_argument("scan", help="the ranging scan file (.h5)")
    parser.add_argument("-o", "--output", required=True,
                        type=output_file(".joblib"),
                        help="model file to write (.joblib)")  # fmt: skip
    parser.add_argument("--tof", type=plugin("tof"), default="cross-correlation",
                        metavar="NAME",
                        help="ToF estimator plugin (pdm2 plugins lists them)")
    parser.add_argument("--rectifier", type=plugin("rectifiers"),
                        default="polynomial", metavar="NAME",
                        help="rectifier plugin (pdm2 plugins lists them)")  # fmt: skip
    parser.add_argument("--set", type=assignment, action="append",
                        metavar="KEY=VALUE", help="a step parameter, e.g. "
                        "tof__false_alarm=1e-5 (repeatable)")  # fmt: skip
    parser.set_defaults(run=_fit)

"""``pdm2 export``: a scan file as a ROS 2 bag (rosbag2, MCAP storage)."""

import sys

__all__ = ["add_model_options", "add_parsers"]


def add_model_options(p):
    """The models whose results join the shots' messages (export and live)."""
    p.add_argument("--ranging", metavar="MODEL",
                   help="ranging model (pdm2 fit): adds /pdm2/range/oa, /us")
    p.add_argument("--calibration", metavar="RIG_JSON",
                   help="calibration (pdm2 calibrate): adds /pdm2/points and "
                   "the turntable frame")  # fmt: skip
    p.add_argument("--classifier", metavar="MODEL",
                   help="material classifier (pdm2 classify): adds /pdm2/material")


def _export(args):
    from pdm2learn.interop import export_rosbag

    try:
        summary = export_rosbag(args.scan, args.output, ranging=args.ranging,
                                calibration=args.calibration,
                                classifier=args.classifier)  # fmt: skip
    except ImportError as exc:  # the ros extra is not installed: say so, no trace
        print(f"{args.command_parser.prog}: error: {exc}", file=sys.stderr)
        return 1
    topics = ", ".join(f"{topic} {n}" for topic, n in summary.counts.items())
    print(f"{summary.n_shots} shots -> {summary.path} ({topics})")
    return 0


def add_parsers(commands, parents):
    """Add ``export`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    p = commands.add_parser(
        "export", parents=parents,
        help="write a scan file as a ROS 2 bag (MCAP) for ROS tools and Foxglove",
        description="Topics, frames and units: docs/interop.md. Needs the ros "
        "extra: pip install 'pdm2learn[ros]'.",
    )  # fmt: skip
    p.add_argument("scan", help="scan file (.h5)")
    p.add_argument("-o", "--output", required=True,
                   help="the bag folder to create")  # fmt: skip
    add_model_options(p)
    p.set_defaults(run=_export)

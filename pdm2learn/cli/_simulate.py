"""``pdm2 simulate``: virtual-sensor datasets written to files."""

from pathlib import Path

from pdm2learn.cli._args import UsageError
from pdm2learn.cli._names import MATERIAL_SET_NAMES, OBJECT_NAMES

__all__ = ["add_parsers"]

KINDS = ("ranging", "materials", "object")


def _simulate(args):
    path = Path(args.output)
    if args.dataset == "materials" and path.suffix != ".ts":
        raise UsageError(f"the materials dataset writes a .ts file; got {path.name!r}: "
                         "name the output e.g. daily.ts.")  # fmt: skip
    from pdm2learn.datasets import (
        make_materials,
        make_object_scan,
        make_ranging,
        save_scan,
        save_ts,
    )

    rate = {} if args.fs is None else {"fs": args.fs}
    if args.dataset == "materials":
        data = make_materials(args.kind, n_per_class=args.n_per_class,
                              random_state=args.seed, **rate)  # fmt: skip
        save_ts(path, data.waveforms, data.target, problem_name=f"pdm2_{args.kind}")
    elif args.dataset == "ranging":
        data = make_ranging(random_state=args.seed, **rate)
        save_scan(path, data)
    else:
        data = make_object_scan(args.object, random_state=args.seed, **rate)
        save_scan(path, data)
    print(f"{data.DESCR}\nwrote {path} ({len(data.waveforms)} waveforms)")
    return 0


def add_parsers(commands, parents):
    """Add ``simulate`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "simulate",
        parents=parents,
        help="write a virtual-sensor dataset to a file",
        description="ranging and object scans are written as HDF5 scan files "
        "(read them with pdm2learn.datasets.load_scan), material sets as .ts "
        "files (the UCR/UEA format; pdm2learn.datasets.load_ts, sktime, aeon).",
    )
    parser.add_argument("dataset", choices=KINDS)
    parser.add_argument("-o", "--output", required=True, help="file to write")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--fs", type=float, default=None,
                        help="sampling rate in Hz (default: per dataset)")  # fmt: skip
    parser.add_argument("--kind", choices=MATERIAL_SET_NAMES, default="daily",
                        help="material set (materials)")  # fmt: skip
    parser.add_argument("--n-per-class", type=int, default=40,
                        help="records per target (materials)")  # fmt: skip
    parser.add_argument("--object", default="aluminium_block", choices=OBJECT_NAMES,
                        help="object scanned (object)")  # fmt: skip
    parser.set_defaults(run=_simulate)

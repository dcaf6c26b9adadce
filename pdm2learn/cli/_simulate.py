"""``pdm2 simulate``: virtual-sensor datasets written to files."""

from pathlib import Path

from pdm2learn.cli._args import UsageError, at_least, positive
from pdm2learn.cli._names import MATERIAL_SET_NAMES, OBJECT_NAMES
from pdm2learn.cli._progress import step

__all__ = ["add_parsers"]

KINDS = ("ranging", "materials", "object")

# The file each dataset is written as, and the extensions that name it.
_SCAN = ("an HDF5 scan file (.h5 or .hdf5)", (".h5", ".hdf5"), "{}.h5")
_FORMATS = {"ranging": _SCAN, "object": _SCAN,
            "materials": ("a .ts file", (".ts",), "daily.ts")}  # fmt: skip


def _simulate(args):
    path = Path(args.output)
    what, suffixes, example = _FORMATS[args.dataset]
    if path.suffix.lower() not in suffixes:
        raise UsageError(f"the {args.dataset} dataset writes {what}; got "
                         f"{path.name!r}: name the output e.g. "
                         f"{example.format(args.dataset)}.")  # fmt: skip
    if not path.parent.is_dir():
        raise UsageError(f"the folder {str(path.parent)!r} of -o does not exist; "
                         "create it or write elsewhere.")  # fmt: skip
    from pdm2learn.datasets import save_scan, save_ts

    rate = {} if args.fs is None else {"fs": args.fs}
    with step(args, f"simulating the {args.dataset} dataset"):
        data = _make(args, rate)
    if args.dataset == "materials":
        save_ts(path, data.waveforms, data.target, problem_name=f"pdm2_{args.kind}")
    else:
        save_scan(path, data)
    print(f"{data.DESCR}\nwrote {path} ({len(data.waveforms)} waveforms)")
    return 0


def _make(args, rate):
    from pdm2learn.datasets import make_materials, make_object_scan, make_ranging

    if args.dataset == "materials":
        return make_materials(args.kind, n_per_class=args.n_per_class,
                              random_state=args.seed, **rate)  # fmt: skip
    if args.dataset == "ranging":
        return make_ranging(random_state=args.seed, **rate)
    return make_object_scan(args.object, random_state=args.seed, **rate)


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
    parser.add_argument("dataset", choices=KINDS, help="what to simulate")
    parser.add_argument("-o", "--output", required=True,
                        help="file to write: .h5 for ranging and object, .ts for "
                        "materials")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--fs", type=positive("Hz"), default=None,
                        help="sampling rate in Hz (default: the dataset's)")
    parser.add_argument("--kind", choices=MATERIAL_SET_NAMES, default="daily",
                        help="material set (materials)")  # fmt: skip
    parser.add_argument("--n-per-class", type=at_least(1), default=40,
                        help="records per target (materials)")  # fmt: skip
    parser.add_argument("--object", default="aluminium_block", choices=OBJECT_NAMES,
                        metavar="NAME", help="object scanned (object): "
                        f"{', '.join(OBJECT_NAMES)}")  # fmt: skip
    parser.set_defaults(run=_simulate)

"""``pdm2 classify``: the paper's material experiment (§V-C)."""

from pathlib import Path

from pdm2learn.cli._names import MATERIAL_SET_NAMES

__all__ = ["add_parsers"]


def _classify(args):
    import numpy as np

    from pdm2learn.datasets import make_materials
    from pdm2learn.experiments import material_experiment, plot_material_confusion

    data = make_materials(args.kind, n_per_class=args.n_per_class,
                          random_state=args.seed)  # fmt: skip
    result = material_experiment(
        data.waveforms, data.target, n_trials=args.trials, n_jobs=args.n_jobs,
        random_state=args.seed,
    )  # fmt: skip
    print(data.DESCR)
    print(f"accuracy {result.accuracy:.3f} ± {result.accuracy_std:.3f} over "
          f"{args.trials} trials (paper: ≥ 0.97 daily, 1.00 thickness, "
          "1.00 challenging)")  # fmt: skip
    width = max(len(label) for label in result.labels)
    for label, row in zip(result.labels, result.confusion, strict=True):
        print(f"{label:>{width}}  " + " ".join(f"{v:4.2f}" for v in row))
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        display = plot_material_confusion(result)
        path = Path(args.output)
        display.figure_.savefig(path, dpi=120, bbox_inches="tight")
        print(f"wrote {path}")
    return 0 if np.isfinite(result.accuracy) else 1


def add_parsers(commands, parents):
    """Add ``classify`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "classify",
        parents=parents,
        help="classify simulated materials with the BOSS ensemble (paper §V-C)",
    )
    parser.add_argument("--kind", choices=MATERIAL_SET_NAMES, default="daily")
    parser.add_argument("--n-per-class", type=int, default=40)
    parser.add_argument("--trials", type=int, default=50, help="random 3:1 splits")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=None)
    parser.add_argument(
        "--output", default=None, help="PNG of the averaged confusion matrix"
    )
    parser.set_defaults(run=_classify)

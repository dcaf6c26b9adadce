"""``pdm2 classify``: train a material classifier on a labelled material scan,
or predict the materials of a scan with a saved one (``--virtual``: the
paper's experiment on the virtual sensor, §V-C)."""

from pathlib import Path

from pdm2learn.cli._args import UsageError, count, number_list
from pdm2learn.cli._names import MATERIAL_SET_NAMES

__all__ = ["add_parsers"]


def _virtual(args):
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
    _print_confusion(result.labels, result.confusion)
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        display = plot_material_confusion(result)
        display.figure_.savefig(Path(args.figure), dpi=120, bbox_inches="tight")
        print(f"figure: {args.figure}")
    return 0 if np.isfinite(result.accuracy) else 1


def _print_confusion(labels, confusion):
    width = max(len(label) for label in labels)
    for label, row in zip(labels, confusion, strict=True):
        print(f"{label:>{width}}  " + " ".join(f"{v:4.2f}" for v in row))


def _window(args):
    if args.window is None:
        return None
    if args.window.size != 2 or not args.window[0] < args.window[1]:
        raise UsageError(f"--window must be START,STOP in µs, got {args.window}")
    return tuple(args.window * 1e-6)


def _train(args):
    from pdm2learn.datasets import load_scan
    from pdm2learn.workflow import save_model, train_classifier
    from pdm2learn.workflow._report import plot_confusion

    scan = load_scan(args.scan)
    try:
        result = train_classifier(
            scan, classifier=args.classifier, window=_window(args), cv=args.cv,
            n_jobs=args.n_jobs, random_state=args.seed,
        )  # fmt: skip
    finally:
        scan.file.close()
    print(f"{args.classifier} on {len(result.shots)} records of "
          f"{len(result.labels)} targets in {args.scan}: {args.cv}-fold "
          f"cross-validated accuracy {result.accuracy:.3f}")  # fmt: skip
    _print_confusion(result.labels, result.confusion)
    path = save_model(
        result.model, args.output, "classifier", scan=str(args.scan),
        labels=result.labels.tolist(), accuracy=result.accuracy,
    )  # fmt: skip
    if args.figure:
        plot_confusion(result).savefig(args.figure, dpi=120)
        print(f"figure: {args.figure}")
    print(f"classifier: {path}\nnext: pdm2 classify NEW.h5 --model {path}")
    return 0


def _predict(args):
    import numpy as np

    from pdm2learn.datasets import load_scan
    from pdm2learn.workflow import load_model, predict_materials

    model = load_model(args.model, "classifier")
    scan = load_scan(args.scan)
    try:
        shots = predict_materials(scan, model)
    finally:
        scan.file.close()
    names, counts = np.unique(shots["predicted"], return_counts=True)
    print(f"{len(shots)} records of {args.scan}:")
    for name, n in sorted(zip(names, counts, strict=True), key=lambda p: -p[1]):
        print(f"  {name}: {n} ({n / len(shots):.0%})")
    labelled = shots["label"].astype(str) != ""
    if labelled.any():
        right = (shots["predicted"] == shots["label"])[labelled].mean()
        print(f"  agrees with the scan's labels on {right:.1%} of the labelled records")
    if args.output:
        shots[["shot", "label", "predicted"]].to_csv(args.output, index=False)
        print(f"predictions: {args.output}")
    return 0


def _classify(args):
    if args.virtual:
        return _virtual(args)
    if args.scan is None:
        raise UsageError("give a material scan (or --virtual --kind daily)")
    if args.model is not None:
        return _predict(args)
    if args.output is None:
        raise UsageError(
            "give -o MODEL.joblib to train on the scan, or --model MODEL.joblib "
            "to predict its materials"
        )
    return _train(args)


def add_parsers(commands, parents):
    """Add ``classify`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "classify", parents=parents,
        help="train a material classifier on a material scan (pdm2 scan --plan "
        "materials), or predict with one",
    )  # fmt: skip
    parser.add_argument("scan", nargs="?", help="the material scan file (.h5)")
    parser.add_argument("-o", "--output",
                        help="training: the model file (.joblib); prediction: a "
                        "CSV of the predictions")  # fmt: skip
    parser.add_argument("--model", help="predict with this classifier file")
    parser.add_argument("--classifier", default="boss-ensemble",
                        help="classifier plugin name (pdm2 plugins)")  # fmt: skip
    parser.add_argument("--window", type=number_list, default="50,180",
                        help="part of each record read, START,STOP in µs from "
                        "the trigger (default 50,180)")  # fmt: skip
    parser.add_argument("--cv", type=count, default=5, help="cross-validation folds")
    parser.add_argument("--figure", help="PNG of the confusion matrix")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=None)
    virtual = parser.add_argument_group("virtual sensor (the paper's experiment)")
    virtual.add_argument("--virtual", action="store_true",
                         help="simulate the records")  # fmt: skip
    virtual.add_argument("--kind", choices=MATERIAL_SET_NAMES, default="daily")
    virtual.add_argument("--n-per-class", type=int, default=40)
    virtual.add_argument("--trials", type=int, default=50, help="random 3:1 splits")
    parser.set_defaults(run=_classify)

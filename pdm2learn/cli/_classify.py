"""``pdm2 classify``: train a material classifier on a labelled material scan,
or predict the materials of a scan with a saved one (``--virtual``: the
paper's experiment on the virtual sensor, §V-C)."""

from pathlib import Path

from pdm2learn.cli._args import (
    FIGURE_SUFFIXES,
    UsageError,
    assignment,
    at_least,
    count,
    n_jobs,
    number_list,
    output_file,
    plugin,
)
from pdm2learn.cli._names import MATERIAL_SET_NAMES
from pdm2learn.cli._progress import progress_bar, step
from pdm2learn.cli._signals import workers_ignore_ctrl_c

__all__ = ["add_parsers"]


def _virtual(args):
    import numpy as np

    from pdm2learn.datasets import make_materials
    from pdm2learn.experiments import material_experiment, plot_material_confusion
    from pdm2learn.workflow._choose import choose

    classifier = choose("classifiers", args.classifier, random_state=args.seed,
                        **dict(args.set or []))  # fmt: skip
    with step(args, f"simulating {args.n_per_class} records per {args.kind} target"):
        data = make_materials(args.kind, n_per_class=args.n_per_class,
                              random_state=args.seed)  # fmt: skip
    result = material_experiment(
        data.waveforms, data.target, n_trials=args.trials, classifier=classifier,
        n_jobs=args.n_jobs, random_state=args.seed,
        progress=progress_bar(args, f"{args.classifier} trials", "trials"),
    )  # fmt: skip
    print(data.DESCR)
    print(f"{args.classifier}: accuracy {result.accuracy:.3f} ± "
          f"{result.accuracy_std:.3f} over "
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
            progress=progress_bar(args, f"{args.classifier} {args.cv}-fold CV + fit",
                                  "folds"),
            **dict(args.set or []),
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
        with step(args, f"classifying the records of {args.scan}"):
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


def _mode(args):
    """The step the options ask for (train, predict, virtual), checked."""
    if args.virtual:
        if args.scan or args.output or args.model:
            raise UsageError("--virtual simulates its records and writes no model "
                             "or predictions: drop the scan, -o and --model "
                             "(--figure saves the confusion matrix)")  # fmt: skip
        return _virtual
    if args.scan is None:
        raise UsageError("give a material scan (or --virtual --kind daily)")
    if args.model is not None:
        if args.output and not args.output.lower().endswith(".csv"):
            raise UsageError(f"with --model, -o is the predictions' CSV file "
                             f"(.csv), got {args.output!r}")  # fmt: skip
        return _predict
    if args.output is None:
        raise UsageError(
            "give -o MODEL.joblib to train on the scan, or --model MODEL.joblib "
            "to predict its materials"
        )
    if not args.output.lower().endswith(".joblib"):
        raise UsageError(f"training writes the model to a .joblib file; got -o "
                         f"{args.output!r} (a .csv is for predictions, with "
                         "--model)")  # fmt: skip
    return _train


def _classify(args):
    run = _mode(args)
    if args.n_jobs in (None, 1):
        return run(args)
    with workers_ignore_ctrl_c():  # a Ctrl-C stops the command, not each worker
        return run(args)


def add_parsers(commands, parents):
    """Add ``classify`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    parser = commands.add_parser(
        "classify", parents=parents,
        help="train a material classifier on a material scan (pdm2 scan --plan "
        "materials), or predict with one",
    )  # fmt: skip
    parser.add_argument("scan", nargs="?",
                        help="the material scan file (.h5)")  # fmt: skip
    parser.add_argument("-o", "--output", type=output_file(".joblib", ".csv"),
                        help="training: the model file to write (.joblib); "
                        "prediction (--model): a CSV of the predictions")  # fmt: skip
    parser.add_argument("--model", metavar="MODEL.joblib",
                        help="predict with this classifier file (from pdm2 "
                        "classify SCAN -o MODEL.joblib)")  # fmt: skip
    parser.add_argument("--classifier", type=plugin("classifiers"),
                        default="boss-ensemble", metavar="NAME",
                        help="classifier plugin, trained on the scan or in each "
                        "--virtual trial (pdm2 plugins lists them)")  # fmt: skip
    parser.add_argument("--set", type=assignment, action="append",
                        metavar="KEY=VALUE", help="a parameter of the classifier, "
                        "e.g. window_size=12 (repeatable)")  # fmt: skip
    parser.add_argument("--window", type=number_list, default="50,180",
                        metavar="START,STOP",
                        help="part of each record read, in µs from the trigger")
    parser.add_argument("--cv", type=at_least(2), default=5,
                        help="cross-validation folds")  # fmt: skip
    parser.add_argument("--figure", type=output_file(*FIGURE_SUFFIXES),
                        help="image of the confusion matrix (.png, .pdf, .svg)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seeds the folds or trials and the classifier")
    parser.add_argument("--n-jobs", type=n_jobs, default=None,
                        help="folds or trials run in parallel (joblib; -1: "
                        "every core; default: one)")  # fmt: skip
    virtual = parser.add_argument_group("virtual sensor (the paper's experiment)")
    virtual.add_argument("--virtual", action="store_true",
                         help="simulate the records instead of reading a scan")
    virtual.add_argument("--kind", choices=MATERIAL_SET_NAMES, default="daily",
                         help="the material set")  # fmt: skip
    virtual.add_argument("--n-per-class", type=at_least(4), default=40,
                         help="records per target")  # fmt: skip
    virtual.add_argument("--trials", type=count, default=50,
                         help="random stratified 3:1 train/test splits")  # fmt: skip
    parser.set_defaults(run=_classify)

"""Every installed material classifier side by side: accuracy, time, memory.

Classifiers: every entry point of the ``pdm2learn.classifiers`` group
(pdm2learn's ``boss`` and ``boss-ensemble``, and the plugins' when installed,
e.g. ``minirocket``, ``weasel2`` and ``cboss`` from
plugins/pdm2learn-aeon-classifiers), each with its default parameters,
``random_state=0`` and ``n_jobs=1`` where it has them.

Datasets:

* the simulated material sets of the paper (§V-C; ``daily``, ``thickness``,
  ``challenging``), by its protocol: ``make_materials(kind, n_per_class)``
  (40 records per target in the paper) and repeated stratified 3:1
  train/test splits (``material_experiment``'s splits, seed 0);
* UCR sets shipped inside the installed sktime and aeon packages (read
  locally, nothing downloaded): GunPoint, ArrowHead, ItalyPowerDemand,
  OSULeaf, ACSF1 (1460-sample series) and PickupGestureWiimoteZ (its
  equal-length version). Resample 0 is the official split, resample k ≥ 1 a
  stratified redraw of train + test (``bench_boss.resample``).

Every (classifier, dataset) pair runs in a fresh Python process (imports done
before the clock starts), on the same resamples. Measured: accuracy on each
resample; the first fit and predict (resample 0: a numba-compiled classifier
pays whatever compilation its on-disk cache does not hold yet); the median fit
and predict over the later resamples; the median latency of ``predict`` on
one record (20 calls); and the peak resident memory of the process above its
level before the first fit. The table gives times as ratios to
``boss-ensemble`` (the default classifier) in the same run, because the
machine is shared.

Run::

    .venv/bin/python benchmarks/bench_classifiers.py --quick   # 3 sets, 2 resamples
    .venv/bin/python benchmarks/bench_classifiers.py           # 9 sets, 5 resamples
    .venv/bin/python benchmarks/bench_classifiers.py --datasets daily GunPoint \
        --classifiers boss-ensemble minirocket --resamples 10
"""

import argparse
import inspect
import json
import pathlib
import resource
import sys
import time

import numpy as np
from bench_boss import resample, run_worker

MATERIAL_SETS = ("daily", "thickness", "challenging")
# Name shown -> file stem in the package's data folder.
UCR_SETS = {
    "GunPoint": "GunPoint",
    "ArrowHead": "ArrowHead",
    "ItalyPowerDemand": "ItalyPowerDemand",
    "OSULeaf": "OSULeaf",
    "ACSF1": "ACSF1",
    "PickupGestureWiimoteZ": "PickupGestureWiimoteZ_eq",
}
DATASETS = (*MATERIAL_SETS, *UCR_SETS)
QUICK_DATASETS = ("daily", "challenging", "ItalyPowerDemand")
REFERENCE = "boss-ensemble"
LATENCY_CALLS = 20


def _ucr_file(stem, split):
    """``<stem>_<split>.ts`` from sktime's or aeon's bundled data, if installed."""
    import importlib.util

    for package in ("sktime", "aeon"):
        spec = importlib.util.find_spec(package)
        if spec is None:
            continue
        root = pathlib.Path(spec.origin).parent / "datasets" / "data"
        path = root / stem.removesuffix("_eq") / f"{stem}_{split}.ts"
        if path.exists():
            return path
    raise FileNotFoundError(
        f"{stem}_{split}.ts ships with neither sktime nor aeon here; install "
        "the bench extra (pip install -e .[bench])."
    )


def splits(name, n_per_class, n_resamples):
    """The ``(X_train, y_train, X_test, y_test)`` of each resample."""
    if name in MATERIAL_SETS:
        from sklearn.model_selection import StratifiedShuffleSplit

        from pdm2learn.datasets import make_materials

        data = make_materials(name, n_per_class=n_per_class, random_state=0)
        X, y = data.waveforms, data.target
        folds = StratifiedShuffleSplit(n_resamples, test_size=0.25, random_state=0)
        for train, test in folds.split(X, y):
            yield X[train], y[train], X[test], y[test]
        return
    from pdm2learn.datasets import load_ts

    stem = UCR_SETS[name]
    official = (*load_ts(_ucr_file(stem, "TRAIN")), *load_ts(_ucr_file(stem, "TEST")))
    for seed in range(n_resamples):
        yield resample(*official, seed)


def make_classifier(name):
    """The registered classifier with defaults, seeded and single-threaded."""
    from pdm2learn.plugins import load

    chosen = load("classifiers", name)
    parameters = inspect.signature(chosen).parameters
    fixed = {"random_state": 0, "n_jobs": 1}
    return chosen(**{k: v for k, v in fixed.items() if k in parameters})


def _rss_mb():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _timed(method, *args):
    start = time.perf_counter()
    out = method(*args)
    return out, time.perf_counter() - start


def worker(classifier, dataset, n_per_class, n_resamples):
    """Measure one (classifier, dataset) pair here; print a JSON line."""
    resamples = list(splits(dataset, n_per_class, n_resamples))
    make_classifier(classifier)  # imports its modules before the clock
    before = _rss_mb()
    accuracies, fits, predicts = [], [], []
    for X_train, y_train, X_test, y_test in resamples:
        estimator = make_classifier(classifier)
        _, fit_time = _timed(estimator.fit, X_train, y_train)
        predicted, predict_time = _timed(estimator.predict, X_test)
        accuracies.append(float(np.mean(np.asarray(predicted) == y_test)))
        fits.append(fit_time)
        predicts.append(predict_time)
    latency = [_timed(estimator.predict, X_test[i % len(X_test)][None])[1]
               for i in range(LATENCY_CALLS)]  # fmt: skip
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    later = slice(1, None) if len(fits) > 1 else slice(None)
    print(json.dumps({
        "accuracies": accuracies,
        "first_fit": fits[0],
        "first_predict": predicts[0],
        "fit": float(np.median(fits[later])),
        "predict": float(np.median(predicts[later])),
        "latency_ms": 1e3 * float(np.median(latency)),
        "peak_mb": peak - before,
        "shape": [len(resamples[0][0]), len(resamples[0][2]), resamples[0][0].shape[1]],
    }))  # fmt: skip


def _run(classifier, dataset, args):
    command = [sys.executable, __file__, "--worker", classifier, dataset,
               "--n-per-class", str(args.n_per_class),
               "--resamples", str(args.resamples)]  # fmt: skip
    return run_worker(command, args.timeout)


HEADER = (
    f"{'dataset':<22}{'classifier':<15}{'acc':>6}{'±':>6}{'1st fit s':>10}"
    f"{'fit s':>8}{'pred s':>8}{'1 rec ms':>9}{'peak MB':>8}{'fit ×':>7}"
    f"{'pred ×':>7}{'1 rec ×':>8}"
)


def _row(dataset, classifier, r, reference):
    if "error" in r:
        return f"{dataset:<22}{classifier:<15}  failed: {r['error']}"
    a = np.array(r["accuracies"])
    std = a.std(ddof=1) if a.size > 1 else float("nan")

    def ratio(key):
        return r[key] / reference[key] if reference else float("nan")

    return (
        f"{dataset:<22}{classifier:<15}{a.mean():>6.3f}{std:>6.3f}"
        f"{r['first_fit']:>10.2f}{r['fit']:>8.2f}{r['predict']:>8.2f}"
        f"{r['latency_ms']:>9.1f}{r['peak_mb']:>8.0f}{ratio('fit'):>7.2f}"
        f"{ratio('predict'):>7.2f}{ratio('latency_ms'):>8.2f}"
    )


def _summary(results, classifiers):
    """Per classifier: mean accuracy, wins, geometric-mean time ratios."""
    print("\nover the datasets every classifier finished (geometric means of ratios):")
    print(f"{'classifier':<15}{'mean acc':>9}{'best on':>8}{'fit ×':>8}{'pred ×':>8}"
          f"{'1 rec ×':>8}")  # fmt: skip
    complete = [d for d, rs in results.items()
                if all("error" not in r for r in rs.values())]  # fmt: skip
    if not complete:
        return
    means = {d: {c: np.mean(results[d][c]["accuracies"]) for c in classifiers}
             for d in complete}  # fmt: skip
    for c in classifiers:
        acc = np.mean([means[d][c] for d in complete])
        best = sum(means[d][c] >= max(means[d].values()) - 1e-12 for d in complete)
        ratios = [np.nan] * 3
        if REFERENCE in classifiers:
            ratios = [
                np.exp(np.mean([np.log(results[d][c][key] / results[d][REFERENCE][key])
                                for d in complete]))
                for key in ("fit", "predict", "latency_ms")
            ]  # fmt: skip
        print(f"{c:<15}{acc:>9.3f}{best:>5}/{len(complete):<2}{ratios[0]:>8.2f}"
              f"{ratios[1]:>8.2f}{ratios[2]:>8.2f}")  # fmt: skip


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", nargs=2, metavar=("CLASSIFIER", "DATASET"))
    parser.add_argument("--quick", action="store_true",
                        help=f"{', '.join(QUICK_DATASETS)}; 20 records per target, "
                        "2 resamples")  # fmt: skip
    parser.add_argument("--datasets", nargs="+", choices=DATASETS)
    parser.add_argument("--classifiers", nargs="+",
                        help="entry-point names (default: every installed one)")
    parser.add_argument("--resamples", type=int, help="default 5 (--quick: 2)")
    parser.add_argument("--n-per-class", type=int,
                        help="records per simulated target (default 40, --quick 20)")
    parser.add_argument("--timeout", type=float,
                        help="seconds per (classifier, dataset) process; 1800 "
                        "(--quick: 300); a slower pair reports a timeout")  # fmt: skip
    args = parser.parse_args()
    args.resamples = args.resamples or (2 if args.quick else 5)
    args.n_per_class = args.n_per_class or (20 if args.quick else 40)
    args.timeout = args.timeout or (300.0 if args.quick else 1800.0)
    if args.worker:
        worker(*args.worker, args.n_per_class, args.resamples)
        return
    from pdm2learn.plugins import describe

    registered = {name: dist for name, _, dist in describe("classifiers")}
    classifiers = args.classifiers or list(registered)
    unknown = sorted(set(classifiers) - set(registered))
    if unknown:
        parser.error(f"not registered: {', '.join(unknown)} (installed: "
                     f"{', '.join(registered)})")  # fmt: skip
    datasets = args.datasets or (QUICK_DATASETS if args.quick else DATASETS)
    print("classifiers: " + ", ".join(f"{c} ({registered[c]})" for c in classifiers),
          flush=True)  # fmt: skip
    print(f"{args.resamples} resamples; simulated sets with {args.n_per_class} "
          "records per target, 3:1 splits\n")  # fmt: skip
    print(HEADER)
    print("-" * len(HEADER))
    # The reference first, so each row prints with its ratios as it finishes.
    order = sorted(classifiers, key=lambda c: c != REFERENCE)
    results = {}
    for dataset in datasets:
        results[dataset] = {}
        for c in order:
            results[dataset][c] = r = _run(c, dataset, args)
            reference = results[dataset].get(REFERENCE, {"error": "not run"})
            reference = None if "error" in reference else reference
            print(_row(dataset, c, r, reference), flush=True)
    print(
        f"\nacc ± = mean ± std over resamples; fit s, pred s = medians over "
        "resamples 1…; 1st fit s = resample 0 (compilation included); 1 rec ms = "
        f"median predict on one record; × = ratio to {REFERENCE} in this run; "
        "peak MB above the RSS before the first fit."
    )
    _summary(results, classifiers)


if __name__ == "__main__":
    main()

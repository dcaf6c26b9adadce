"""pdm2learn's BOSSEnsemble against aeon's and sktime's, side by side.

Every (implementation, dataset) pair runs in a fresh Python process, so the
first fit pays what a user's first call pays (imports are done before the
clock starts; numba JIT compilation and loading compiled code from numba's
on-disk cache are not). Two readings (``--numba-cache both``, the default):
``fresh``, each run with an empty numba cache (``NUMBA_CACHE_DIR``), so that
the first call compiles every kernel it uses, as right after installing the
package; and ``shared``, numba's usual on-disk cache, warmed first by one fit
on ItalyPowerDemand in a process of its own, so that the first call only
loads the machine code. Measured per run: the first fit, a second fit
(warm), predict, accuracy on the official test split, and the peak resident
memory of the process above its level just before the first fit; the
"1st−warm" column is (first fit + first predict) − (warm fit + warm
predict), the one-time cost of the first call (compilation with a fresh
cache); "1st CPU" is the CPU time of the first fit and predict (all
threads), less sensitive than the wall clock to other load on the machine.
Datasets: the UCR sets shipped inside the sktime package (GunPoint,
ArrowHead, ItalyPowerDemand; read locally, nothing downloaded) and a
synthetic 200 × 427 six-class set. All with
``n_jobs=1`` unless the row says otherwise (pdm2learn-n_jobs=2: threads over
window lengths, side by side with n_jobs=1).

With ``--resamples N`` it measures accuracy only, as the bake-off did (the
published BOSS figures are means over resamples, not official-split scores):
resample 0 is the official split, resample k ≥ 1 redraws the training set
from train + test at random with the official training set's class counts
(seed k) and tests on the rest; every implementation gets the same resamples.

Run::

    .venv/bin/python benchmarks/bench_boss.py           # everything (minutes)
    .venv/bin/python benchmarks/bench_boss.py --resamples 30 --datasets ArrowHead \
        --implementations pdm2learn aeon                # accuracy over resamples
    .venv/bin/python benchmarks/bench_boss.py --quick   # ours + aeon, two sets
    .venv/bin/python benchmarks/bench_boss.py --datasets ArrowHead \
        --implementations pdm2learn aeon                # a selection
"""

import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

DATASETS = ("GunPoint", "ArrowHead", "ItalyPowerDemand", "Synthetic6")
IMPLEMENTATIONS = ("pdm2learn", "pdm2learn-n_jobs=2", "aeon", "sktime")


def _synthetic(seed=0, n_train=200, n_test=200, n=427, n_classes=6):
    """Six classes of noisy bumps and tones, at random shifts."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)

    def draw(count):
        y = rng.integers(0, n_classes, count)
        X = 0.4 * rng.normal(size=(count, n))
        for i, label in enumerate(y):
            centre = rng.uniform(0.2, 0.8) * n
            width = 10 + 6 * (label % 3)
            envelope = np.exp(-0.5 * ((t - centre) / width) ** 2)
            frequency = 0.03 if label < 3 else 0.08
            X[i] += 2 * envelope * np.cos(2 * np.pi * frequency * (t - centre))
        return X, y.astype(str)

    X_train, y_train = draw(n_train)
    X_test, y_test = draw(n_test)
    return X_train, y_train, X_test, y_test


def _load(name):
    if name == "Synthetic6":
        return _synthetic()
    import sktime

    from pdm2learn.datasets import load_ts

    root = pathlib.Path(sktime.__file__).parent / "datasets" / "data" / name
    X_train, y_train = load_ts(root / f"{name}_TRAIN.ts")
    X_test, y_test = load_ts(root / f"{name}_TEST.ts")
    return X_train, y_train, X_test, y_test


def resample(X_train, y_train, X_test, y_test, seed):
    """Official split for seed 0, else a stratified redraw of train + test."""
    if seed == 0:
        return X_train, y_train, X_test, y_test
    X, y = np.concatenate([X_train, X_test]), np.concatenate([y_train, y_test])
    rng = np.random.default_rng(seed)
    labels, counts = np.unique(y_train, return_counts=True)
    train = np.concatenate([
        rng.choice(np.flatnonzero(y == label), count, replace=False)
        for label, count in zip(labels, counts, strict=True)
    ])  # fmt: skip
    test = np.setdiff1d(np.arange(y.size), train)
    return X[train], y[train], X[test], y[test]


def _estimator(implementation):
    if implementation.startswith("pdm2learn"):
        from pdm2learn.classification import BOSSEnsemble

        n_jobs = 2 if implementation.endswith("=2") else None
        return BOSSEnsemble(random_state=0, n_jobs=n_jobs), False
    if implementation == "aeon":
        from aeon.classification.dictionary_based import BOSSEnsemble

        return BOSSEnsemble(random_state=0, n_jobs=1), True
    from sktime.classification.dictionary_based import BOSSEnsemble

    return BOSSEnsemble(random_state=0, n_jobs=1), True


def _rss_mb():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def accuracy_worker(implementation, name, n_resamples):
    """Accuracy on resamples 0 … n_resamples − 1; print a JSON line."""
    data = _load(name)
    accuracies = []
    for seed in range(n_resamples):
        X_train, y_train, X_test, y_test = resample(*data, seed)
        estimator, three_d = _estimator(implementation)
        if three_d:
            X_train, X_test = X_train[:, None, :], X_test[:, None, :]
        predicted = estimator.fit(X_train, y_train).predict(X_test)
        accuracies.append(float(np.mean(np.asarray(predicted) == y_test)))
    print(json.dumps({"accuracies": accuracies}))


def worker(implementation, name):
    """Measure one pair in this process and print a JSON line."""
    X_train, y_train, X_test, y_test = _load(name)
    estimator, three_d = _estimator(implementation)
    if three_d:
        X_train, X_test = X_train[:, None, :], X_test[:, None, :]
    before = _rss_mb()
    cpu = time.process_time()
    start = time.perf_counter()
    estimator.fit(X_train, y_train)
    first_fit = time.perf_counter() - start
    start = time.perf_counter()
    predicted = estimator.predict(X_test)
    first_predict = time.perf_counter() - start
    first_cpu = time.process_time() - cpu
    start = time.perf_counter()
    estimator.fit(X_train, y_train)
    warm_fit = time.perf_counter() - start
    start = time.perf_counter()
    estimator.predict(X_test)
    warm_predict = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        json.dumps(
            {
                "first_fit": first_fit,
                "first_predict": first_predict,
                "first_cpu": first_cpu,
                "warm_fit": warm_fit,
                "warm_predict": warm_predict,
                "accuracy": float(np.mean(np.asarray(predicted) == y_test)),
                "peak_mb": peak - before,
            }
        )
    )


def _run(implementation, name, timeout, numba_cache, resamples=0):
    command = [sys.executable, __file__, "--worker", implementation, name]
    if resamples:
        command += ["--resamples", str(resamples)]
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if numba_cache == "fresh":
            # An empty on-disk numba cache: the first call compiles, as right
            # after installing aeon/sktime (numba's cache=True otherwise keeps
            # the machine code of earlier runs in the package's __pycache__).
            env["NUMBA_CACHE_DIR"] = cache
        return run_worker(command, timeout, env)


def run_worker(command, timeout, env=None):
    """Run a worker process; its last JSON line, or ``{"error": ...}``."""
    try:
        done = subprocess.run(command, capture_output=True, text=True,
                              timeout=timeout, check=False, env=env)  # fmt: skip
    except subprocess.TimeoutExpired:
        return {"error": f"timeout > {timeout:.0f} s"}
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return {"error": last[:70]}
    return json.loads(lines[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", nargs=2, metavar=("IMPL", "DATASET"))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument("--datasets", nargs="+", choices=DATASETS)
    parser.add_argument(
        "--implementations", nargs="+", choices=IMPLEMENTATIONS,
        help="pdm2learn (the speed-up reference) is always run",
    )  # fmt: skip
    parser.add_argument(
        "--numba-cache", choices=("both", "fresh", "shared"), default="both",
        help="fresh: an empty NUMBA_CACHE_DIR per run (first call compiles); "
        "shared: numba's usual on-disk cache, warmed first; both: one table "
        "each",
    )  # fmt: skip
    parser.add_argument(
        "--resamples", type=int, default=0,
        help="accuracy over this many resamples (0 = official split) instead "
        "of timing",
    )  # fmt: skip
    args = parser.parse_args()
    if args.worker:
        if args.resamples:
            accuracy_worker(*args.worker, args.resamples)
        else:
            worker(*args.worker)
        return
    datasets = DATASETS[::2] if args.quick else DATASETS
    implementations = IMPLEMENTATIONS[:3] if args.quick else IMPLEMENTATIONS
    if args.datasets:
        datasets = tuple(args.datasets)
    if args.implementations:
        others = [i for i in args.implementations if i != "pdm2learn"]
        implementations = ("pdm2learn", *others)
    if args.resamples:
        _report_resamples(datasets, implementations, args)
        return
    caches = ("fresh", "shared") if args.numba_cache == "both" else (args.numba_cache,)
    for cache in caches:
        _report_times(datasets, implementations, args, cache)


def _report_times(datasets, implementations, args, cache):
    if cache == "shared":
        for impl in implementations:  # compile into the on-disk cache
            _run(impl, "ItalyPowerDemand", args.timeout, cache)
    print(f"\nnumba cache: {cache}")
    header = (
        f"{'dataset':<17}{'implementation':<20}{'1st fit s':>10}{'1st pred':>10}"
        f"{'warm fit':>10}{'warm pred':>10}{'1st−warm':>10}{'1st CPU':>9}{'acc':>7}"
        f"{'peak MB':>8}{'speed-up':>9}"
    )
    for name, results in _results(datasets, implementations, args, header, cache):
        ours = results["pdm2learn"]
        for impl, r in results.items():
            if "error" in r:
                print(f"{name:<17}{impl:<20}  failed: {r['error']}")
                continue
            total = r["first_fit"] + r["first_predict"]
            ratio = (
                total / (ours["first_fit"] + ours["first_predict"])
                if "error" not in ours
                else float("nan")
            )
            once = total - r["warm_fit"] - r["warm_predict"]
            print(
                f"{name:<17}{impl:<20}{r['first_fit']:>10.2f}"
                f"{r['first_predict']:>10.2f}{r['warm_fit']:>10.2f}"
                f"{r['warm_predict']:>10.2f}{once:>10.2f}{r['first_cpu']:>9.2f}"
                f"{r['accuracy']:>7.3f}{r['peak_mb']:>8.0f}{ratio:>8.1f}x"
            )
    print(
        "\nspeed-up = (first fit + first predict) of the row / that of pdm2learn "
        "(n_jobs=1), wall clock; 1st CPU = CPU seconds of the process (all "
        "threads) in the first fit + predict; peak MB = peak RSS above the RSS "
        "before the first fit."
    )


def _results(datasets, implementations, args, header, cache="fresh"):
    """Print a table's header; yield each dataset's ``{implementation: result}``."""
    print(header)
    print("-" * len(header))
    for name in datasets:
        yield (
            name,
            {
                impl: _run(impl, name, args.timeout, cache, args.resamples)
                for impl in implementations
            },
        )


def _report_resamples(datasets, implementations, args):
    print(f"accuracy over {args.resamples} resamples (resample 0 = official split)")
    header = (
        f"{'dataset':<17}{'implementation':<20}{'mean':>7}{'std':>7}{'min':>7}"
        f"{'max':>7}{'official':>9}{'ours better/same/worse':>24}"
    )
    for name, results in _results(datasets, implementations, args, header):
        ours = np.array(results["pdm2learn"].get("accuracies", []))
        for impl, r in results.items():
            if "error" in r:
                print(f"{name:<17}{impl:<20}  failed: {r['error']}")
                continue
            a = np.array(r["accuracies"])
            duel = ""
            if impl != "pdm2learn" and ours.size == a.size:
                duel = (f"{np.sum(ours > a)}/{np.sum(ours == a)}/"
                        f"{np.sum(ours < a)}")  # fmt: skip
            print(
                f"{name:<17}{impl:<20}{a.mean():>7.3f}{a.std(ddof=1):>7.3f}"
                f"{a.min():>7.3f}{a.max():>7.3f}{a[0]:>9.3f}{duel:>24}"
            )


if __name__ == "__main__":
    main()

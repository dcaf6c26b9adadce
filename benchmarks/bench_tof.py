"""Throughput and latency of the cross-correlation time-of-flight estimator.

Measures, in one run on this machine (so every ratio compares figures taken
side by side, never against absolute times from elsewhere):

1. batch throughput of ``CrossCorrelationToF`` (``n_jobs=2`` and ``n_jobs=1``)
   on simulated, band-passed waveforms, both modalities;
2. the same job done by the paper's eq. 1–2 written literally (a Python loop
   over lags, one dot product ``c(j) = s_r^T s(i)`` per lag, then argmax) and by
   a per-row ``np.correlate(window, template, "valid")`` + argmax loop, over the
   estimator's own windows and templates, and the speed-ups over them;
3. the median single-shot latency of a fitted ``make_ranging_pipeline`` from one
   raw waveform to the fused distance, with a per-step breakdown.

It ends with a table of each figure, its target and PASS/MISS. Run::

    .venv/bin/python benchmarks/bench_tof.py            # full size (about 1 min)
    .venv/bin/python benchmarks/bench_tof.py --quick    # smoke run (seconds)
"""

import argparse
import math
import os
import platform
import time

import numpy as np
import scipy
import sklearn

from pdm2learn._validation import validate_for_transform
from pdm2learn.datasets import make_ranging
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.tof import CrossCorrelationToF

FS = 10e6
NOISE_STD = 0.05  # VirtualSensor's default electronic noise, added fresh per copy
ROUND_TRIPS = {"oa": 1, "us": 2}
TARGETS = {
    "throughput": 50_000.0,  # waveforms/s, n_jobs=2
    "vs_literal": 50.0,
    "vs_correlate": 1.5,
    "latency": 1e-3,  # s
}


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-waveforms", type=int, default=20_000)
    parser.add_argument("--n-samples", type=int, default=4096)
    parser.add_argument(
        "--n-simulated",
        type=int,
        default=2020,
        help="waveforms actually simulated; the rest are copies with fresh noise",
    )
    parser.add_argument("--repeats", type=int, default=5, help="timed batch runs")
    parser.add_argument(
        "--baseline-seconds",
        type=float,
        default=3.0,
        help="wall time each baseline loop is sized to take",
    )
    parser.add_argument("--latency-calls", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="tiny smoke run")
    args = parser.parse_args(argv)
    if args.quick:
        args.n_waveforms = min(args.n_waveforms, 600)
        args.n_simulated = min(args.n_simulated, 202)
        args.repeats = 1
        args.baseline_seconds = 0.2
        args.latency_calls = 30
    args.n_simulated = min(args.n_simulated, args.n_waveforms)
    return args


# --------------------------------------------------------------------------- data


def simulate(args):
    """Band-passed waveforms, their distances and one raw block for the pipeline.

    ``n_simulated`` noise-free waveforms are simulated over 6.5–16.5 mm, then
    tiled to ``n_waveforms`` with independent white noise of the simulator's
    default level added to every copy (the first included), so each waveform
    has exactly the simulator's noise statistics. Band-passing happens here,
    block by block, outside any timing.
    """
    n_dist = 101
    n_repeats = math.ceil(args.n_simulated / n_dist)
    data = make_ranging(
        distances=np.linspace(6.5, 16.5, n_dist),
        n_repeats=n_repeats,
        fs=FS,
        duration=args.n_samples / FS,
        noise_std=0.0,
        random_state=args.seed,
    )
    clean = data.waveforms[: args.n_simulated]
    distance = data.distance[: args.n_simulated]
    rng = np.random.default_rng(args.seed + 1)
    bandpass = BandPassFilter(fs=FS).fit(clean[:1])
    X = np.empty((args.n_waveforms, args.n_samples))
    y = np.empty(args.n_waveforms)
    raw_block = None
    for start in range(0, args.n_waveforms, clean.shape[0]):
        stop = min(start + clean.shape[0], args.n_waveforms)
        raw = clean[: stop - start] + NOISE_STD * rng.standard_normal(
            (stop - start, args.n_samples)
        )
        if raw_block is None:
            raw_block = raw
        X[start:stop] = bandpass.transform(raw)
        y[start:stop] = distance[: stop - start]
    return X, y, raw_block, distance[: raw_block.shape[0]], data


# ---------------------------------------------------------------------- baselines


def _window_samples(estimator, modality):
    start, stop = estimator.windows_[modality]
    fs = float(estimator.fs)
    return round(start * fs), min(round(stop * fs), estimator.n_features_in_)


def baseline_setup(estimator):
    """The fitted estimator's windows (in samples), templates and reference points."""
    return [
        (
            k,
            *_window_samples(estimator, modality),
            estimator.templates_[modality],
            estimator.reference_points_[modality],
        )
        for modality, k in ROUND_TRIPS.items()
        if estimator.templates_[modality] is not None
    ]


def literal_tof(X, rows, setup, fs):
    """Paper eq. 1–2 as written: one dot product per lag, then the argmax."""
    out = np.empty((len(rows), 2))
    for r, i in enumerate(rows):
        o = X[i]
        for c, (k, start, stop, template, ref) in enumerate(setup):
            n = template.size
            corr = [template @ o[j : j + n] for j in range(start, stop - n + 1)]
            out[r, c] = (start + int(np.argmax(corr)) + ref) / fs / k
    return out


def correlate_tof(X, rows, setup, fs):
    """Per-row ``np.correlate(window, template, "valid")`` and argmax."""
    out = np.empty((len(rows), 2))
    for r, i in enumerate(rows):
        o = X[i]
        for c, (k, start, stop, template, ref) in enumerate(setup):
            corr = np.correlate(o[start:stop], template, mode="valid")
            out[r, c] = (start + int(np.argmax(corr)) + ref) / fs / k
    return out


def time_baseline(func, X, setup, fs, seconds):
    """Waveforms/s of a per-row loop, on a subset sized to take ``seconds``."""
    n_total = X.shape[0]
    pilot = np.arange(min(20, n_total))
    t0 = time.perf_counter()
    func(X, pilot, setup, fs)
    rate = pilot.size / (time.perf_counter() - t0)
    n = max(pilot.size, round(seconds * rate))
    rows = np.arange(n) % n_total  # cycles over the data when it is fast
    t0 = time.perf_counter()
    out = func(X, rows, setup, fs)
    elapsed = time.perf_counter() - t0
    return n / elapsed, n, elapsed, out, rows


# ------------------------------------------------------------------------ latency


def measure_latency(raw, distance, n_calls):
    """Median seconds of ``predict`` on one raw waveform, total and per step."""
    pipe = make_ranging_pipeline(FS).fit(raw[::4], distance[::4])
    steps = pipe.named_steps
    rows = np.arange(n_calls) % raw.shape[0]
    total, parts = [], {name: [] for name in ("bandpass", "tof", "rectify", "fusion")}
    for warm in (True, False):
        for i in rows[:20] if warm else rows:
            x = raw[i : i + 1]
            t0 = time.perf_counter()
            pipe.predict(x)
            t1 = time.perf_counter()
            xb = steps["bandpass"].transform(x)
            t2 = time.perf_counter()
            tof = steps["tof"].transform(xb)
            t3 = time.perf_counter()
            d = steps["rectify"].transform(tof)
            t4 = time.perf_counter()
            steps["fusion"].predict(d)
            t5 = time.perf_counter()
            if not warm:
                total.append(t1 - t0)
                steps_dt = (t2 - t1, t3 - t2, t4 - t3, t5 - t4)
                for name, dt in zip(parts, steps_dt, strict=True):
                    parts[name].append(dt)
    # What the steps' input validation alone costs (each step validates once).
    wide, narrow = raw[:1], np.zeros((1, 2))
    validation = []
    for _ in range(n_calls):
        t0 = time.perf_counter()
        validate_for_transform(steps["bandpass"], wide)
        validate_for_transform(steps["tof"], wide)
        validate_for_transform(steps["rectify"], narrow, allow_nan=True)
        validate_for_transform(steps["fusion"], narrow, allow_nan=True)
        validation.append(time.perf_counter() - t0)
    medians = {k: float(np.median(v)) for k, v in parts.items()}
    return float(np.median(total)), medians, float(np.median(validation))


# --------------------------------------------------------------------------- main


def fmt_rate(r):
    return f"{r:,.0f} wf/s"


def main(argv=None):
    args = parse_args(argv)
    print("bench_tof: CrossCorrelationToF throughput and latency")
    print(
        f"  python {platform.python_version()}, numpy {np.__version__}, "
        f"scipy {scipy.__version__}, scikit-learn {sklearn.__version__}; "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}"
    )
    quick = "  [--quick: figures not meaningful]" if args.quick else ""
    print(
        f"  {args.n_waveforms} waveforms x {args.n_samples} samples at "
        f"{FS / 1e6:g} MHz ({args.n_simulated} simulated, the rest tiled with "
        f"fresh noise){quick}"
    )

    t0 = time.perf_counter()
    X, y, raw, raw_distance, _ = simulate(args)
    elapsed = time.perf_counter() - t0
    print(f"  data ready in {elapsed:.1f} s (simulate + band-pass, untimed)")

    n_fit = min(404, args.n_simulated)
    fit_rows = np.linspace(0, args.n_simulated - 1, n_fit).astype(int)
    estimator = CrossCorrelationToF(fs=FS).fit(X[fit_rows], y[fit_rows])
    windows = {
        m: "absent" if w is None else f"{w[0] * 1e6:.1f}-{w[1] * 1e6:.1f} us"
        for m, w in estimator.windows_.items()
    }
    print(f"  fitted on {n_fit} labelled waveforms: windows {windows}")

    # 1. Batch throughput, n_jobs=2 and 1 interleaved, best of `repeats`.
    print(
        f"\n[1] batch throughput: transform() on all {X.shape[0]} waveforms "
        f"(best of {args.repeats}, runs interleaved)"
    )
    estimator.set_params(n_jobs=2).transform(X[: min(4096, X.shape[0])])  # warm-up
    times = {2: [], 1: []}
    for _ in range(args.repeats):
        for n_jobs in times:
            estimator.set_params(n_jobs=n_jobs)
            t0 = time.perf_counter()
            ours = estimator.transform(X)
            times[n_jobs].append(time.perf_counter() - t0)
    rate = {j: X.shape[0] / min(t) for j, t in times.items()}
    for j, runs in times.items():
        listed = ", ".join(f"{t:.2f}" for t in runs)
        print(f"  n_jobs={j}: {fmt_rate(rate[j]):>14}   (runs: {listed} s)")
    print(f"  thread speed-up n_jobs=2 / n_jobs=1: {rate[2] / rate[1]:.2f}x")
    detected = np.isfinite(ours).mean(axis=0)
    print(f"  detected: OA {detected[0]:.1%}, US {detected[1]:.1%}")

    # 2. The same job by the paper's literal loop and by np.correlate.
    print(
        "\n[2] baselines over the same windows and templates "
        f"(~{args.baseline_seconds:g} s each, single-threaded)"
    )
    setup = baseline_setup(estimator)
    baselines = {}
    loops = {"literal eq. 1 loop": literal_tof, "np.correlate loop": correlate_tof}
    for name, func in loops.items():
        b_rate, n, seconds, out, rows = time_baseline(
            func, X, setup, FS, args.baseline_seconds
        )
        baselines[name] = b_rate, out, rows
        print(f"  {name:<19}: {fmt_rate(b_rate):>14}   ({n} in {seconds:.2f} s)")
    ratios = {}
    for name, (b_rate, _, _) in baselines.items():
        ratios[name] = {j: rate[j] / b_rate for j in rate}
        print(
            f"  ours/{name:<19}: {ratios[name][2]:7.2f}x (n_jobs=2), "
            f"{ratios[name][1]:7.2f}x (n_jobs=1)"
        )
    # Same job: each baseline's integer argmax falls on the carrier cycle that
    # our refined peak chose (they differ by the sub-sample refinement only).
    half_period = 0.5 / 532e3
    for name, (_, out, rows) in baselines.items():
        diff = np.abs(out - ours[rows])
        same = np.where(np.isfinite(diff), diff < half_period, np.nan)
        share = np.nanmean(same, axis=0)
        print(
            f"  {name} on the same carrier cycle as ours: "
            f"OA {share[0]:.1%}, US {share[1]:.1%}"
        )

    # 3. Single-shot latency.
    print(
        f"\n[3] single-shot latency: pipeline.predict on (1, {args.n_samples}) "
        f"(median of {args.latency_calls})"
    )
    latency, parts, validation = measure_latency(raw, raw_distance, args.latency_calls)
    print(f"  pipeline.predict   : {latency * 1e3:7.3f} ms")
    for name, dt in parts.items():
        print(f"    {name:<16} : {dt * 1e3:7.3f} ms   ({dt / latency:5.1%})")
    overhead = latency - sum(parts.values())
    print(f"    {'Pipeline glue':<16} : {overhead * 1e3:7.3f} ms   (total - steps)")
    print(
        f"  of which scikit-learn input validation ~ {validation * 1e3:.3f} ms "
        f"({validation / latency:.0%}; one validate_for_transform per step)"
    )

    # Summary.
    lit, cor = ratios["literal eq. 1 loop"][2], ratios["np.correlate loop"][2]
    summary = [
        ("throughput, n_jobs=2", fmt_rate(rate[2]),
         f">= {TARGETS['throughput']:,.0f} wf/s", rate[2] >= TARGETS["throughput"]),
        ("throughput, n_jobs=1", fmt_rate(rate[1]), "(info)", None),
        ("ours/literal eq. 1 loop", f"{lit:.1f}x",
         f">= {TARGETS['vs_literal']:g}x", lit >= TARGETS["vs_literal"]),
        ("ours/np.correlate loop", f"{cor:.2f}x",
         f">= {TARGETS['vs_correlate']:g}x", cor >= TARGETS["vs_correlate"]),
        ("single-shot latency (median)", f"{latency * 1e3:.3f} ms",
         f"< {TARGETS['latency'] * 1e3:g} ms", latency < TARGETS["latency"]),
    ]  # fmt: skip
    print("\nSummary (ratios: ours with n_jobs=2 over the single-threaded loops)")
    print(f"  {'figure':<30} {'measured':>16} {'target':>18}  result")
    for name, value, target, ok in summary:
        verdict = "-" if ok is None else ("PASS" if ok else "MISS")
        print(f"  {name:<30} {value:>16} {target:>18}  {verdict}")


if __name__ == "__main__":
    main()

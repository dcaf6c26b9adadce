"""Which sub-sample refinement of the correlation peak: bias and RMSE vs the CRLB.

An isolated 532 kHz Gaussian pulse (fractional −6 dB bandwidth 0.6) is placed
at random sub-sample delays in white Gaussian noise and located by
``CrossCorrelationToF`` with the clean pulse as explicit template and an
explicit ±4 µs search (as in the paper), for each ``subsample`` method. The
bias and RMSE of the time of flight are set beside the Cramér–Rao bound of the
same records in its discrete form (reference/physics.md §10)::

    var(τ̂) >= σ² / Σ_n (∂s[n]/∂τ)²,    2E/N0 = Σ_n s²[n] / σ²

with the derivative taken numerically (central difference). Every method sees
the same noisy records. ``max |bias|`` is the worst error over a grid of
fractional delays without noise; ``slips`` counts errors beyond half a carrier
period (the wrong cycle). Run::

    .venv/bin/python benchmarks/bench_subsample.py            # ~500 trials each
    .venv/bin/python benchmarks/bench_subsample.py --quick    # smoke run
"""

import argparse
import time

import numpy as np

from pdm2learn.tof import CrossCorrelationToF
from pdm2learn.tof._peak import SUBSAMPLE_METHODS

F0 = 532e3  # Hz, carrier of the pulse
FRACTIONAL_BANDWIDTH = 0.6  # −6 dB, as the simulator's bands
SIGMA_F = FRACTIONAL_BANDWIDTH * F0 / (2 * np.sqrt(2 * np.log(2)))  # Hz
SIGMA_T = 1 / (2 * np.pi * SIGMA_F)  # s, of the Gaussian envelope
BETA = np.sqrt(F0**2 + SIGMA_F**2 / 2)  # RMS bandwidth about 0 Hz (≈ 541 kHz)
HALF_TEMPLATE = 6e-6  # s each side of the pulse centre (envelope < 3e-6)
SEARCH = 4e-6  # s, ± search around the nominal delay
SAMPLE_RATES = (3.6e6, 10e6)
SNRS_DB = (20.0, 30.0, 40.0)  # 2E/N0
METHODS = ("none", "cosine", "parabolic")


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-trials", type=int, default=500)
    parser.add_argument("--n-grid", type=int, default=101, help="noise-free delays")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="tiny smoke run")
    args = parser.parse_args(argv)
    if args.quick:
        args.n_trials, args.n_grid = 50, 11
    return args


def pulse(t):
    """The Gaussian pulse, peak 1, centred at ``t = 0``."""
    return np.exp(-0.5 * (t / SIGMA_T) ** 2) * np.cos(2 * np.pi * F0 * t)


def geometry(fs):
    """Template (clean pulse, odd length, centred) and the record layout."""
    half = round(HALF_TEMPLATE * fs)
    template = pulse((np.arange(2 * half + 1) - half) / fs)
    search = round(SEARCH * fs)
    n_lags = 2 * search + 1
    n_record = template.size + n_lags - 1
    # A pulse centred here has its template-aligned lag in the middle of the search.
    nominal = (search + half) / fs
    return template, n_record, nominal


def records(fs, delays, sigma, rng):
    """Pulses centred at ``delays`` (s) in white noise of std ``sigma``."""
    _, n_record, _ = geometry(fs)
    t = np.arange(n_record) / fs
    clean = pulse(t[None, :] - delays[:, None])
    return clean + sigma * rng.standard_normal(clean.shape)


def fisher_information(fs, delays):
    """Σ_n (∂s[n]/∂τ)² per record (noise-free, unit noise variance)."""
    _, n_record, _ = geometry(fs)
    t = np.arange(n_record) / fs
    h = 1e-3 / fs
    shifted = t[None, :] - delays[:, None]
    ds = (pulse(shifted - h) - pulse(shifted + h)) / (2 * h)
    return np.sum(ds**2, axis=1)


def estimators(fs):
    template, n_record, _ = geometry(fs)
    window = (0.0, n_record / fs)
    out = {}
    for method in METHODS:
        assert method in SUBSAMPLE_METHODS
        # The US step is fed the same window and template only because both
        # must be given to skip window discovery; its output is ignored.
        est = CrossCorrelationToF(
            fs=fs,
            oa_window=window,
            us_window=window,
            oa_template=template,
            us_template=template,
            subsample=method,
            false_alarm=1.0,  # every shot reported: no detection threshold
        )
        out[method] = est.fit(np.zeros((1, n_record)))
    return out


def tof_oa(estimator, X):
    return estimator.estimate(X)["tof_oa"].to_numpy()


def random_delays(fs, n, rng):
    """Nominal delay + a whole number of samples in ±5 + a uniform fraction."""
    _, _, nominal = geometry(fs)
    whole = rng.integers(-5, 6, n)
    fraction = rng.uniform(-0.5, 0.5, n)
    return nominal + (whole + fraction) / fs


def main(argv=None):
    args = parse_args(argv)
    rng = np.random.default_rng(args.seed)
    t_start = time.perf_counter()
    print("bench_subsample: sub-sample refinement of the correlation peak vs the CRLB")
    print(
        f"  {F0 / 1e3:g} kHz Gaussian pulse, fractional BW {FRACTIONAL_BANDWIDTH}, "
        f"beta = {BETA / 1e3:.0f} kHz; template = clean pulse "
        f"(±{HALF_TEMPLATE * 1e6:g} us), search ±{SEARCH * 1e6:g} us"
    )
    print(
        f"  {args.n_trials} trials per cell, the same records for every method; "
        f"sampling error of RMSE/CRLB ~ ±{1 / np.sqrt(2 * args.n_trials):.0%} (1 sigma)"
    )
    print(
        "  continuous CRLB 1/(2 pi beta sqrt(2E/N0)): "
        + ", ".join(
            f"{snr:g} dB {1e9 / (2 * np.pi * BETA * 10 ** (snr / 20)):.2f} ns"
            for snr in SNRS_DB
        )
    )
    header = (
        f"  {'fs':>7} {'2E/N0':>6} {'method':<10} {'bias':>8} {'RMSE':>8} "
        f"{'CRLB':>7} {'RMSE/CRLB':>9} {'max|bias|':>9} {'slips':>5}"
    )
    units = (
        f"  {'MHz':>7} {'dB':>6} {'':<10} {'ns':>8} {'ns':>8} {'ns':>7} {'':>9} "
        f"{'ns (clean)':>9} {'':>5}"
    )
    print("\n" + header + "\n" + units)
    ratios = {m: [] for m in METHODS}
    for fs in SAMPLE_RATES:
        template, _, nominal = geometry(fs)
        energy = np.sum(template**2)
        models = estimators(fs)
        # Noise-free bias over a grid of fractional delays.
        grid = nominal + np.linspace(-0.5, 0.5, args.n_grid) / fs
        clean = records(fs, grid, 0.0, rng)
        max_bias = {
            m: np.max(np.abs(tof_oa(e, clean) - grid)) for m, e in models.items()
        }
        for snr in SNRS_DB:
            sigma = np.sqrt(energy / 10 ** (snr / 10))
            delays = random_delays(fs, args.n_trials, rng)
            X = records(fs, delays, sigma, rng)
            crlb = np.sqrt(np.mean(sigma**2 / fisher_information(fs, delays)))
            for method, est in models.items():
                error = tof_oa(est, X) - delays
                bias = np.mean(error)
                rmse = np.sqrt(np.mean(error**2))
                slips = int(np.sum(np.abs(error) > 0.5 / F0))
                ratios[method].append(rmse / crlb)
                print(
                    f"  {fs / 1e6:>7.1f} {snr:>6.0f} {method:<10} {bias * 1e9:>8.2f} "
                    f"{rmse * 1e9:>8.2f} {crlb * 1e9:>7.2f} {rmse / crlb:>9.2f} "
                    f"{max_bias[method] * 1e9:>9.2f} {slips:>5}"
                )
        print()
    print("  mean RMSE/CRLB over all cells:")
    for method in sorted(METHODS, key=lambda m: np.mean(ratios[m])):
        worst = np.max(ratios[method])
        print(f"    {method:<10} {np.mean(ratios[method]):6.2f}   (worst {worst:.2f})")
    best = min(METHODS, key=lambda m: np.mean(ratios[m]))
    print(f"  closest to the bound: {best!r}")
    print(f"  total runtime {time.perf_counter() - t_start:.1f} s")


if __name__ == "__main__":
    main()

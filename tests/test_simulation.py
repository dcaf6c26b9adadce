"""Physics tests of the virtual PDM² sensor.

The simulator is treated as a test partner: every test measures the generated
waveforms the way a lab would (band-pass, Hilbert envelope peaks, cross-
correlation, noise statistics of a pulse-free stretch) and compares the result
with the paper or with published tables, never with the simulator's own
formulas.
"""

import numpy as np
import pytest
from scipy import signal

from pdm2learn.simulation import (
    US_BEAM,
    FocusedBeam,
    VirtualSensor,
    air_absorption,
    sound_speed,
)

BAND = (300e3, 1.2e6)  # the 532 + 728 kHz bands, without the slow 80 kHz band
MAIN_BAND = (420e3, 650e3)  # the 532 kHz band alone
REVERB_END = 40e-6  # the transmitter reverberation is over by then


# ---------------------------------------------------------------- lab tools


def _bandpass(waveforms, fs, band=BAND):
    sos = signal.butter(4, band, btype="bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, waveforms, axis=-1)


def _envelope(waveforms, fs, band=BAND):
    return np.abs(signal.hilbert(_bandpass(waveforms, fs, band), axis=-1))


def _refine(curve, i):
    """Sub-sample peak position: parabola through the log of three samples."""
    a, b, c = np.log(curve[i - 1 : i + 2])
    return i + 0.5 * (a - c) / (a - 2 * b + c)


def _pulses(waveform, fs, band=BAND):
    """Times (s) and amplitudes of the envelope peaks after the reverberation.

    A peak counts if it is 5× the median envelope (the median of a noise
    envelope is ≈1.2 σ, so ≈6 σ: no false alarms) and 20 µs from the next.
    """
    env = _envelope(waveform, fs, band)
    start = int(REVERB_END * fs)
    peaks, _ = signal.find_peaks(
        env[start:], height=5 * np.median(env[start:]), distance=int(20e-6 * fs)
    )
    peaks += start
    times = np.array([_refine(env, i) / fs for i in peaks])
    return times, env[peaks]


def _peak_in(env, t, lo, hi):
    """Envelope maximum in the window [lo, hi) s."""
    return env[(t >= lo) & (t < hi)].max()


def _delay(a, b, fs):
    """Delay of b relative to a (s) from the peak of their cross-correlation."""
    xc = signal.correlate(b, a, mode="full")
    lags = signal.correlation_lags(b.size, a.size, mode="full")
    i = np.argmax(xc)
    # parabolic interpolation of the (signed, oscillating) correlation peak
    y0, y1, y2 = xc[i - 1 : i + 2]
    return (lags[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) / fs


def _us_segment(waveform, fs, lo=115e-6, hi=200e-6, half=15e-6):
    """The US pulse cut ±half around its envelope peak in [lo, hi): (start s, cut)."""
    env = _envelope(waveform, fs)
    i0, i1 = int(lo * fs), int(hi * fs)
    centre = i0 + int(np.argmax(env[i0:i1]))
    k = int(half * fs)
    band_passed = _bandpass(waveform, fs)
    return (centre - k) / fs, band_passed[centre - k : centre + k]


# ------------------------------------------------------------ air: tables


@pytest.mark.parametrize(
    ("temperature", "humidity", "expected"),
    [
        # physics.md §2, Cramer (1993) columns, m/s
        (15, 0, 340.42), (15, 50, 340.88), (15, 100, 341.33),
        (20, 0, 343.36), (20, 50, 343.99), (20, 100, 344.61),
        (25, 0, 346.27), (25, 50, 347.13), (25, 100, 347.98),
        (30, 0, 349.15), (30, 50, 350.31), (30, 100, 351.47),
    ],
)  # fmt: skip
def test_sound_speed_matches_cramer_table(temperature, humidity, expected):
    # The table has two decimals: agreement to its rounding.
    assert sound_speed(temperature, humidity) == pytest.approx(expected, abs=0.006)


def test_sound_speed_sensitivities_match_physics_reference():
    # physics.md §2: dc/dT = 0.628 m/s/K near 20 °C; RH 0 → 100 % at 22 °C adds
    # 1.42 m/s. These pin the temperature and water-vapour terms separately.
    dc_dt = (sound_speed(20.5, 50) - sound_speed(19.5, 50)) / 1.0
    assert dc_dt == pytest.approx(0.628, abs=0.005)
    assert sound_speed(22, 100) - sound_speed(22, 0) == pytest.approx(1.42, abs=0.01)


@pytest.mark.parametrize(
    ("frequency", "temperature", "humidity", "expected"),
    [
        # physics.md §3, ISO 9613-1, dB/m
        (80e3, 20, 50, 2.61), (80e3, 20, 20, 1.58), (80e3, 25, 80, 3.35),
        (500e3, 20, 50, 41.8), (500e3, 20, 20, 40.5), (500e3, 25, 80, 45.3),
        (532e3, 20, 50, 47.1), (532e3, 20, 20, 45.8), (532e3, 25, 80, 50.6),
        (728e3, 20, 50, 86.6), (728e3, 20, 20, 85.3), (728e3, 25, 80, 90.5),
        (1e6, 20, 50, 161.7), (1e6, 20, 20, 160.4), (1e6, 25, 80, 166.3),
    ],
)  # fmt: skip
def test_air_absorption_matches_iso_9613_table(
    frequency, temperature, humidity, expected
):
    # Table entries have three or four significant digits.
    alpha = air_absorption(frequency, temperature, humidity)
    assert alpha == pytest.approx(expected, rel=2e-3, abs=0.006)


# ------------------------------------------------------------ timing


def test_arrivals_follow_the_papers_1_2_3_geometry():
    # Paper §II-A: first OA ≈ 77 µs, US ≈ 154 µs, second OA ≈ 231 µs for an
    # aluminium block (near focus, d ≈ 10 mm).
    sensor = VirtualSensor()
    waveform = sensor.acquire([10.0], "aluminium_block", random_state=0)[0]
    times = _pulses(waveform, sensor.fs)[0]
    assert times.size >= 3  # OA₁, US, OA₂ (and the US multiple at 4t₁)
    oa1, us, oa2 = times[:3]
    assert oa1 * 1e6 == pytest.approx(77, abs=1.5)
    assert us * 1e6 == pytest.approx(154, abs=1.5)
    assert oa2 * 1e6 == pytest.approx(231, abs=1.5)
    # US goes out and back over the OA's one-way path; OA₂ adds a round trip.
    assert us / oa1 == pytest.approx(2, rel=0.01)
    assert oa2 / oa1 == pytest.approx(3, rel=0.01)


def test_us_arrival_moves_with_distance_at_the_speed_of_sound():
    # Moving the target by Δd lengthens the US round trip by 2Δd/c. With an
    # ideal beam (no defocus delay bias) this must hold to the timing precision.
    ideal_beam = FocusedBeam(
        focus=US_BEAM.focus, rayleigh_range=US_BEAM.rayleigh_range, passes=2,
        bias_linear=0.0, bias_quadratic=0.0, bias_gouy=0.0,
    )  # fmt: skip
    d_near, d_far = 9.0, 11.0
    # tolerance in mm: 0.3 % of the 2 mm step (ideal), the bias change (default)
    for beam, tolerance in [(ideal_beam, 0.006), (US_BEAM, 0.15)]:
        sensor = VirtualSensor(us_beam=beam)
        near, far = sensor.acquire([d_near, d_far], random_state=1)
        start_near, cut_near = _us_segment(near, sensor.fs)
        start_far, cut_far = _us_segment(far, sensor.fs)
        shift = start_far - start_near + _delay(cut_near, cut_far, sensor.fs)
        assert shift == pytest.approx(
            2 * (d_far - d_near) * 1e-3 / sensor.sound_speed, rel=0.05
        )
        # Apparent step in mm: exact for the ideal beam; the default beam's
        # defocus bias keeps it within the paper's raw deviations (< 0.6 mm).
        apparent = shift * sensor.sound_speed / 2 * 1e3
        assert apparent == pytest.approx(d_far - d_near, abs=tolerance)


def test_temperature_scales_arrivals_by_the_sound_speed_ratio():
    # Same geometry, warmer air: every time of flight shrinks by c(10)/c(30).
    # The Cramer formula itself is checked against its table above.
    times = {}
    for temperature in (10.0, 30.0):
        sensor = VirtualSensor(temperature=temperature, n_average=4)
        waveform = sensor.acquire([10.0], random_state=2)[0]
        times[temperature] = _pulses(waveform, sensor.fs)[0][:3]
    expected = sound_speed(30.0, 50.0) / sound_speed(10.0, 50.0)  # ≈ 1.0371
    ratio = times[10.0] / times[30.0]
    # A 20 K change is a 3.7 % effect; the measurement is good to ~0.05 %.
    np.testing.assert_allclose(ratio, expected, rtol=5e-4)
    assert np.all(ratio > 1.03)


# ------------------------------------------------------------ noise


def test_averaging_n_shots_lowers_the_noise_by_sqrt_n():
    # Noise is measured in a pulse-free stretch between the US echo and the
    # second OA, from the difference of repeated acquisitions (the deterministic
    # signal, including slow 80 kHz tails, cancels; independent noise adds √2).
    stds = {}
    for n_average in (1, 4, 16):
        sensor = VirtualSensor(n_average=n_average)
        waveforms = sensor.acquire(np.full(40, 10.0), random_state=3)
        quiet = (sensor.time > 175e-6) & (sensor.time < 210e-6)
        diff = (waveforms[0::2] - waveforms[1::2])[:, quiet]
        stds[n_average] = diff.std() / np.sqrt(2)
    assert stds[1] / stds[4] == pytest.approx(2, rel=0.1)
    assert stds[1] / stds[16] == pytest.approx(4, rel=0.1)


# ------------------------------------------------------------ focus


def _crossings(d, amplitude, level):
    """Distances where a single-peaked curve crosses ``level`` (interpolated)."""
    above = np.flatnonzero(amplitude >= level)
    lo, hi = above[0], above[-1]
    d_lo = np.interp(level, amplitude[lo - 1 : lo + 1], d[lo - 1 : lo + 1])
    d_hi = np.interp(level, amplitude[hi + 1 : hi - 1 : -1], d[hi + 1 : hi - 1 : -1])
    return d_lo, d_hi


def test_amplitude_peaks_at_focus_and_depth_of_focus_matches_paper():
    # Stage scan 5–19 mm; OA and US amplitudes = envelope peaks of the 532 kHz
    # band in windows around the arrivals the geometry predicts for each stage
    # position (the lab knows d, c and the internal path).
    sensor = VirtualSensor(n_average=16)
    d = np.arange(5.0, 19.01, 0.25)
    env = _envelope(sensor.acquire(d, random_state=4), sensor.fs, MAIN_BAND)
    t = sensor.time
    t1 = (d + sensor.internal_path) * 1e-3 / sensor.sound_speed
    oa = np.array(
        [_peak_in(e, t, s - 8e-6, s + 8e-6) for e, s in zip(env, t1, strict=True)]
    )
    us = np.array(
        [
            _peak_in(e, t, 2 * s - 8e-6, 2 * s + 8e-6)
            for e, s in zip(env, t1, strict=True)
        ]
    )
    # Paper §V-B depth of focus: OA 8–12 mm, US 8–12.5 mm.
    for amplitude, (lo_paper, hi_paper) in [(oa, (8.0, 12.0)), (us, (8.0, 12.5))]:
        relative = amplitude / amplitude.max()
        assert 9.5 <= d[np.argmax(relative)] <= 10.5
        # well below focus at the ends of the paper's 6–18 mm ranging span
        assert relative[d == 6.0][0] < 0.5
        assert relative[d == 18.0][0] < 0.5
        lo, hi = _crossings(d, relative, 10 ** (-3 / 20))
        assert lo == pytest.approx(lo_paper, abs=0.5)
        assert hi == pytest.approx(hi_paper, abs=0.5)


# ------------------------------------------------------------ materials


def _pulse_amplitudes(material, distance=10.0):
    """Envelope peaks (OA, US, pulse-free reference) of an averaged waveform."""
    sensor = VirtualSensor(n_average=64)
    waveform = sensor.acquire([distance], material, random_state=5)[0]
    env = _envelope(waveform, sensor.fs)
    t = sensor.time
    t1 = (distance + sensor.internal_path) * 1e-3 / sensor.sound_speed
    oa = _peak_in(env, t, t1 - 8e-6, t1 + 8e-6)
    us = _peak_in(env, t, 2 * t1 - 8e-6, 2 * t1 + 8e-6)
    noise = _peak_in(env, t, REVERB_END, REVERB_END + 16e-6)  # same length
    return oa, us, noise


def test_materials_show_the_expected_oa_and_us_contrast():
    al_oa, al_us, al_noise = _pulse_amplitudes("aluminium_block")
    glass_oa, glass_us, glass_noise = _pulse_amplitudes("glass_slide")
    foam_oa, foam_us, foam_noise = _pulse_amplitudes("black_foam")
    # Aluminium: both modalities far above noise.
    assert al_oa > 50 * al_noise
    assert al_us > 50 * al_noise
    # Clear glass absorbs almost no 532 nm light: no OA pulse above the noise,
    # but it reflects airborne sound like any non-porous solid (|R| ≈ 1).
    assert glass_oa < 2 * glass_noise
    assert glass_us > 50 * glass_noise
    assert glass_us == pytest.approx(al_us, rel=0.05)
    # Open black foam: strong OA (it is black), but an impedance close to air's
    # (R ≈ (√α∞ − φ)/(√α∞ + φ) ≈ 0.03), so only a trace of US echo.
    assert foam_oa > 50 * foam_noise
    assert 0.015 < foam_us / al_us < 0.05


def test_arrival_time_labels_agree_with_the_waveform():
    # arrival_times() is the "ground-truth label"; it must sit on the pulses
    # that are actually in the waveform, and be NaN where there is no pulse.
    sensor = VirtualSensor(n_average=16)
    waveform = sensor.acquire([12.0], random_state=6)[0]
    measured = _pulses(waveform, sensor.fs)[0]
    tof_oa, tof_us = sensor.arrival_times(12.0)
    assert measured[0] == pytest.approx(tof_oa[0], abs=0.05e-6)
    assert measured[1] == pytest.approx(2 * tof_us[0], abs=0.05e-6)
    # Clear glass has no OA pulse to label, however much one averages.
    assert np.isnan(sensor.arrival_times([10.0], "glass_slide")[0][0])
    # The foam's faint US echo (R ≈ 0.03) is below one shot's noise: no label;
    # averaging 64 shots lifts it above the noise, and the label then sits on
    # the pulse the waveform shows.
    assert np.isnan(VirtualSensor().arrival_times([10.0], "black_foam")[1][0])
    averaged = VirtualSensor(n_average=64)
    tof_us = averaged.arrival_times([10.0], "black_foam")[1][0]
    env = _envelope(averaged.acquire([10.0], "black_foam", random_state=6)[0], 10e6)
    window = (averaged.time > 140e-6) & (averaged.time < 170e-6)
    peak = averaged.time[window][np.argmax(env[window])]
    # (at SNR ≈ 10 an envelope peak scatters by a few tenths of a µs)
    assert peak == pytest.approx(2 * tof_us, abs=0.8e-6)


# ------------------------------------------------------------ reverberation


def test_reverberation_near_t0_does_not_depend_on_the_target():
    # The transmitter/ring reverberation is internal to the sensor. Changing
    # target and distance must change the first 30 µs no more than repeating
    # the measurement does. Jitter is off and 100 shots are averaged, so the
    # comparison is at a noise level of σ/10: a target-dependent change of
    # ~0.5 % of the reverb's peak would show.
    sensor = VirtualSensor(trigger_jitter=0.0, energy_jitter=0.0, n_average=100)
    window = sensor.time < 30e-6
    al = sensor.acquire(np.full(10, 10.0), "aluminium_block", random_state=7)
    glass = sensor.acquire(np.full(10, 16.0), "glass_slide", random_state=8)
    al, glass = al[:, window], glass[:, window]
    noise = sensor.noise_std / np.sqrt(sensor.n_average)
    assert np.abs(al).max() > 500 * noise  # there is a reverb to compare
    between_targets = np.std(al - glass)
    repeated = np.std(al[:5] - al[5:])
    assert between_targets == pytest.approx(repeated, rel=0.1)
    assert between_targets == pytest.approx(np.sqrt(2) * noise, rel=0.1)


def test_far_target_leaves_no_phantom_pulse_before_its_arrival():
    # Regression: at d ≈ 45–60 mm the late arrivals (3t₁, 4t₁) used to wrap
    # around the FFT period and appear as phantom pulses early in the record.
    sensor = VirtualSensor(noise_std=0.0, trigger_jitter=0.0, energy_jitter=0.0)
    for distance in (45.0, 50.0, 60.0):
        waveform = sensor.acquire([distance])[0]
        t1 = (distance + sensor.internal_path) * 1e-3 / sensor.sound_speed
        before = (sensor.time > 60e-6) & (sensor.time < t1 - 40e-6)
        assert np.abs(waveform[before]).max() < 1e-3


# ------------------------------------------------------------ API behaviour


def test_random_state_makes_acquire_reproducible():
    sensor = VirtualSensor()
    a = sensor.acquire([8.0, 12.0], random_state=42)
    b = sensor.acquire([8.0, 12.0], random_state=42)
    c = sensor.acquire([8.0, 12.0], random_state=43)
    np.testing.assert_array_equal(a, b)
    # Different seeds differ by about the noise level, not by a little.
    assert np.std(a - c) == pytest.approx(np.sqrt(2) * sensor.noise_std, rel=0.2)
    rng = np.random.RandomState(42)
    np.testing.assert_array_equal(sensor.acquire([8.0, 12.0], random_state=rng), a)


def test_stm32_sampling_rate_keeps_pulses_at_their_times():
    # 3.6 MS/s (STM32H743 ADC): 1152 samples over the default 320 µs record,
    # ≈ 6.8 samples per 532 kHz cycle, still enough to find every pulse.
    # 16 shots averaged so the (weaker) second OA is timed to < 0.1 µs as well.
    slow = VirtualSensor(fs=3.6e6, n_average=16)
    fast = VirtualSensor(fs=10e6, n_average=16)
    waveform = slow.acquire([10.0], random_state=9)
    assert waveform.shape == (1, 1152)
    assert slow.n_samples == 1152
    t_slow = _pulses(waveform[0], slow.fs)[0][:3]
    t_fast = _pulses(fast.acquire([10.0], random_state=9)[0], fast.fs)[0][:3]
    assert t_slow.size == 3
    np.testing.assert_allclose(t_slow, t_fast, atol=0.1e-6)
    tof_oa, tof_us = slow.arrival_times([10.0])
    assert t_slow[0] == pytest.approx(tof_oa[0], abs=0.1e-6)
    assert t_slow[1] == pytest.approx(2 * tof_us[0], abs=0.1e-6)


@pytest.mark.parametrize(
    ("params", "distance", "material", "match"),
    [
        ({"fs": 0.0}, [10.0], "aluminium_block", r"fs must be > 0 Hz"),
        ({"fs": -1e6}, [10.0], "aluminium_block", r"fs must be > 0 Hz"),
        ({"fs": 1e6}, [10.0], "aluminium_block", r"does not sample the 728000 Hz"),
        ({"n_average": 0}, [10.0], "aluminium_block", r"n_average must be an integer"),
        ({"n_average": 2.5}, [10.0], "aluminium_block", r"n_average must be an int"),
        ({}, [-1.0], "aluminium_block", r"positive distances in mm"),
        ({}, [10.0, 0.0], "aluminium_block", r"positive distances in mm"),
        ({}, [np.nan], "aluminium_block", r"positive distances in mm"),
        ({}, [10.0], "unobtainium", r"Unknown material 'unobtainium'"),
    ],
)
@pytest.mark.parametrize("method", ["acquire", "arrival_times"])
def test_bad_parameters_raise_a_clear_value_error(
    params, distance, material, match, method
):
    sensor = VirtualSensor(**params)
    with pytest.raises(ValueError, match=match):
        getattr(sensor, method)(distance, material)

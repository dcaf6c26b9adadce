"""The virtual PDM² sensor: a frequency-domain forward model of one acquisition."""

import numpy as np
from scipy import fft
from sklearn.utils import check_random_state

from pdm2learn.simulation._air import air_absorption, sound_speed
from pdm2learn.simulation._beam import OA_BEAM, US_BEAM
from pdm2learn.simulation._materials import get_material

__all__ = ["VirtualSensor"]

_CHUNK = 256  # shots synthesised at once; bounds memory to a few tens of MB
_REFERENCE_TARGET = "aluminium_block"  # OA amplitude 1 means "as bright as Al"


class VirtualSensor:
    """Physics-based simulator of the PDM² fingertip sensor.

    One laser pulse produces, on the single ring transducer, (i) a fixed
    reverberation of the optoacoustic transmitter near ``t = 0``, (ii) the
    optoacoustic (OA) wave born at the target, one way, at ``t₁ = (d + L)/c``,
    (iii) the ultrasound (US) pulse-echo from the target at ``2t₁``, (iv) the OA
    wave reflected by the sensor face and the target at ``3t₁`` and (v) the second
    US echo at ``4t₁`` (reference/physics.md §1). Each arrival is built in the
    frequency domain as

        sensor response × source strength × target reflection × air absorption ×
        focused-beam amplitude × delay,

    then the shots are jittered (trigger time and laser energy), summed with white
    electronic noise, averaged over ``n_average`` shots and sampled at ``fs``.
    The formulas and their sources are listed in ``docs/physics.md``.

    Parameters
    ----------
    fs : float, default=10e6
        Sampling rate in Hz (3.6e6 models the STM32H743 ADC).
    duration : float, default=320e-6
        Record length in s, starting at the laser trigger.
    temperature : float, default=20.0
        Air temperature in °C.
    humidity : float, default=50.0
        Relative humidity in percent.
    pressure : float, default=101.325
        Static pressure in kPa.
    internal_path : float, default=16.6
        Acoustic path inside the sensor (ring/transmitter ↔ parabolic mirror) in
        mm; the paper's 77/154/231 µs arrivals at d ≈ 10 mm imply ≈ 16.6 mm.
    band_frequencies : tuple of float, default=(80e3, 532e3, 728e3)
        Centre frequencies in Hz of the transmitter/transducer response bands.
    band_amplitudes : tuple of float, default=(0.6, 1.0, 0.7)
        Peak time-domain amplitude of each band's pulse, relative.
    band_widths : tuple of float, default=(0.5, 0.6, 0.5)
        Fractional −6 dB bandwidth of each band.
    oa_beam, us_beam : FocusedBeam
        Focused-beam models of the OA (receive) and US (pulse-echo) paths.
    oa_gain : float, default=1.0
        OA amplitude of an in-focus aluminium block; other materials scale with
        their thermal-piston strength.
    us_gain : float, default=1.0
        US amplitude of an in-focus perfect reflector.
    face_reflection : float, default=0.4
        Pressure reflection at the sensor face (gives the 3t₁ and 4t₁ arrivals).
    reverb_amplitude : float, default=4.0
        Amplitude of the first internal reverberation pulse.
    reverb_delay : float, default=2e-6
        Time of the first reverberation pulse in s.
    reverb_period : float, default=5.3e-6
        Round-trip time in s between the transmitter and the ring transducer.
    reverb_decay : float, default=0.45
        Amplitude ratio of successive reverberation pulses.
    reverb_echoes : int, default=6
        Number of reverberation pulses.
    noise_std : float, default=0.05
        Standard deviation of the white electronic noise of one shot sampled at
        10 MHz, in the same units as the amplitudes. The noise has a flat power
        spectral density up to ``fs / 2``, so at another rate the per-sample
        standard deviation is ``noise_std * sqrt(fs / 10e6)`` and the in-band
        noise is the same.
    trigger_jitter : float, default=10e-9
        Standard deviation in s of the laser-to-sample-clock timing of a shot.
    energy_jitter : float, default=0.03
        Relative standard deviation of the laser pulse energy.
    n_average : int, default=1
        Shots averaged by the digitiser for each returned waveform.
    gain : float, default=1.0
        Amplifier gain before the digitiser (what a lab sets per experiment so
        that its targets fill the ADC range).
    adc_full_scale : float or None, default=None
        Full-scale amplitude of the digitiser, in the waveform's units after
        ``gain``: the averaged record is clipped to ±full scale and quantised
        to ``adc_bits``. ``None`` is an ideal digitiser (no clipping, no
        quantisation).
    adc_bits : int, default=12
        ADC resolution (the STM32H743's ADC is 12–16 bit).
    """

    def __init__(
        self,
        fs=10e6,
        duration=320e-6,
        temperature=20.0,
        humidity=50.0,
        pressure=101.325,
        internal_path=16.6,
        band_frequencies=(80e3, 532e3, 728e3),
        band_amplitudes=(0.6, 1.0, 0.7),
        band_widths=(0.5, 0.6, 0.5),
        oa_beam=OA_BEAM,
        us_beam=US_BEAM,
        oa_gain=1.0,
        us_gain=1.0,
        face_reflection=0.4,
        reverb_amplitude=4.0,
        reverb_delay=2e-6,
        reverb_period=5.3e-6,
        reverb_decay=0.45,
        reverb_echoes=6,
        noise_std=0.05,
        trigger_jitter=10e-9,
        energy_jitter=0.03,
        n_average=1,
        gain=1.0,
        adc_full_scale=None,
        adc_bits=12,
    ):
        self.fs = fs
        self.duration = duration
        self.temperature = temperature
        self.humidity = humidity
        self.pressure = pressure
        self.internal_path = internal_path
        self.band_frequencies = band_frequencies
        self.band_amplitudes = band_amplitudes
        self.band_widths = band_widths
        self.oa_beam = oa_beam
        self.us_beam = us_beam
        self.oa_gain = oa_gain
        self.us_gain = us_gain
        self.face_reflection = face_reflection
        self.reverb_amplitude = reverb_amplitude
        self.reverb_delay = reverb_delay
        self.reverb_period = reverb_period
        self.reverb_decay = reverb_decay
        self.reverb_echoes = reverb_echoes
        self.noise_std = noise_std
        self.trigger_jitter = trigger_jitter
        self.energy_jitter = energy_jitter
        self.n_average = n_average
        self.gain = gain
        self.adc_full_scale = adc_full_scale
        self.adc_bits = adc_bits

    def __repr__(self):
        return f"{type(self).__name__}(fs={self.fs:g}, temperature={self.temperature})"

    @property
    def n_samples(self):
        """Samples per waveform."""
        return round(self.duration * self.fs)

    @property
    def time(self):
        """Sample times in s, shape ``(n_samples,)``."""
        return np.arange(self.n_samples) / self.fs

    @property
    def _sample_noise_std(self):
        """Per-sample noise at ``fs`` for the documented in-band noise level."""
        return self.noise_std * np.sqrt(self.fs / 10e6)

    @property
    def sound_speed(self):
        """Speed of sound in m/s at the sensor's temperature and humidity."""
        return sound_speed(self.temperature, self.humidity, self.pressure)

    def _check(self):
        if not self.fs > 0:
            raise ValueError(f"fs must be > 0 Hz, got {self.fs!r}.")
        if not self.duration * self.fs >= 16:
            raise ValueError(
                f"duration={self.duration!r} s at fs={self.fs!r} Hz gives fewer than "
                "16 samples; lengthen the record."
            )
        if int(self.n_average) != self.n_average or self.n_average < 1:
            raise ValueError(
                f"n_average must be an integer >= 1, got {self.n_average!r}."
            )
        if max(self.band_frequencies) * (1 + max(self.band_widths)) >= self.fs / 2:
            raise ValueError(
                f"fs={self.fs!r} Hz does not sample the "
                f"{max(self.band_frequencies):g} Hz band: raise fs above twice its "
                "upper band edge."
            )

    def _pulse_tail(self):
        """Time in s beyond which every band's Gaussian pulse envelope is < e^-50."""
        bands = zip(self.band_frequencies, self.band_widths, strict=True)
        sigma_f = min(bw * fc for fc, bw in bands) / (2 * np.sqrt(2 * np.log(2)))
        return 10.0 / (2 * np.pi * sigma_f)

    @staticmethod
    def _check_distance(distance):
        d = np.atleast_1d(np.asarray(distance, dtype=float))
        if d.ndim != 1 or not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise ValueError(
                "distance must be a 1-D array of positive distances in mm."
            )
        return d

    def _response(self, f):
        """Transmitter × transducer response: zero-phase Gaussian bands."""
        h = np.zeros_like(f)
        for fc, amp, bw in zip(
            self.band_frequencies, self.band_amplitudes, self.band_widths, strict=True
        ):
            sigma = bw * fc / (2 * np.sqrt(2 * np.log(2)))
            # Scaled so that the band's pulse has peak amplitude ``amp`` in time.
            h += (
                amp
                / (2 * sigma * np.sqrt(2 * np.pi))
                * np.exp(-0.5 * ((f - fc) / sigma) ** 2)
            )
        return h

    def _amplitudes(self, distance, material):
        """Source strength of the OA and US arrivals (before beam and air)."""
        reference = get_material(_REFERENCE_TARGET).optoacoustic_strength()
        oa = self.oa_gain * material.optoacoustic_strength() / reference
        return oa, self.us_gain

    def arrival_times(self, distance, material=_REFERENCE_TARGET):
        """One-way arrival times of the OA and US pulses, as a lab would label them.

        These are the times at which the pulses are present in the waveform,
        including the beam's delay bias (what the paper's manually labelled
        ground truth measures), and ``NaN`` where the modality's echo is below the
        electronic noise after averaging, so there is nothing to label.

        Parameters
        ----------
        distance : array-like of shape (n,)
            Target distance from the parabolic mirror in mm.
        material : str or Material, default="aluminium_block"

        Returns
        -------
        tof_oa, tof_us : ndarray of shape (n,)
            One-way times of flight in s (the US round trip is halved).
        """
        self._check()
        d = self._check_distance(distance)
        material = get_material(material)
        c = self.sound_speed
        path = d + self.internal_path
        tof_oa = (path + self.oa_beam.delay_bias(d)) * 1e-3 / c
        tof_us = (path + self.us_beam.delay_bias(d)) * 1e-3 / c
        oa, us = self._amplitudes(d, material)
        f0 = np.array([self.band_frequencies[np.argmax(self.band_amplitudes)]])
        floor = self._sample_noise_std / np.sqrt(self.n_average)
        oa_peak = oa * self.oa_beam.amplitude(d, f0)[:, 0]
        us_peak = (
            us
            * np.abs(material.reflection_coefficient(f0))
            * self.us_beam.amplitude(d, f0)[:, 0]
        )
        tof_oa[oa_peak < floor] = np.nan
        tof_us[us_peak < floor] = np.nan
        return tof_oa, tof_us

    def acquire(self, distance, material=_REFERENCE_TARGET, random_state=None):
        """Simulate one averaged waveform per target distance.

        Parameters
        ----------
        distance : array-like of shape (n,)
            Target distance from the parabolic mirror in mm.
        material : str or Material, default="aluminium_block"
            The target (see ``pdm2learn.simulation.MATERIALS``).
        random_state : int, RandomState instance or None, default=None
            Seeds the noise and jitter; an int makes the result reproducible.

        Returns
        -------
        waveforms : ndarray of shape (n, n_samples)
            Transducer voltage in arbitrary units, sampled at ``fs`` from the
            laser trigger.
        """
        self._check()
        d = self._check_distance(distance)
        material = get_material(material)
        rng = check_random_state(random_state)
        n = self.n_samples
        # Padding keeps pulses from wrapping: arrivals later than the record plus
        # one pulse tail are dropped (_target_spectrum), so a period of at least
        # n + 2 tails leaves no circular alias inside the record.
        tail = round(self._pulse_tail() * self.fs)
        n_fft = fft.next_fast_len(max(2 * n, n + 2 * tail), real=True)
        f = fft.rfftfreq(n_fft, 1.0 / self.fs)
        f[0] = f[1] * 1e-6  # the beam model needs f > 0; the response is ~0 there
        response = self._response(f)
        reflection = material.reflection_coefficient(f)
        reverb = sum(
            self.reverb_amplitude * self.reverb_decay**k
            * np.exp(-2j * np.pi * f * (self.reverb_delay + k * self.reverb_period))
            for k in range(self.reverb_echoes)
        )  # fmt: skip
        alpha = air_absorption(f, self.temperature, self.humidity, self.pressure)
        waveforms = np.empty((d.size, n))
        for start in range(0, d.size, _CHUNK):
            chunk = d[start : start + _CHUNK]
            spectrum = self._target_spectrum(chunk, material, f, reflection, alpha)
            spectrum += reverb
            spectrum *= response * self._shot_average(chunk.size, f, rng)
            waveforms[start : start + chunk.size] = self.fs * fft.irfft(
                spectrum, n_fft, axis=1
            )[:, :n] + self._noise(chunk.size, n, rng)
        return self._digitise(waveforms)

    def _digitise(self, waveforms):
        """Amplifier gain, then clipping and quantisation by the ADC."""
        waveforms = waveforms * self.gain if self.gain != 1.0 else waveforms
        if self.adc_full_scale is None:
            return waveforms
        lsb = 2.0 * self.adc_full_scale / 2 ** int(self.adc_bits)
        clipped = np.clip(waveforms, -self.adc_full_scale, self.adc_full_scale - lsb)
        return np.round(clipped / lsb) * lsb

    def _target_spectrum(self, d, material, f, reflection, alpha):
        """Sum of the OA, US, OA₂ and US₂ arrivals, shape ``(len(d), len(f))``."""
        c = self.sound_speed
        path = (d + self.internal_path)[:, None] * 1e-3  # one-way, m
        b_oa = self.oa_beam.delay_bias(d)[:, None] * 1e-3
        b_us = self.us_beam.delay_bias(d)[:, None] * 1e-3
        g_oa = self.oa_beam.amplitude(d, f)
        g_us = self.us_beam.amplitude(d, f)
        oa, us = self._amplitudes(d, material)
        echo = self.face_reflection * reflection * g_us  # out to the target and back

        latest = self.duration + self._pulse_tail()

        def arrival(amplitude, one_way_paths, delay_path):
            air = 10.0 ** (-alpha * one_way_paths * path / 20.0)
            # An arrival after the record (far targets' echoes) would alias into
            # it through the circular FFT; it leaves no trace in the record.
            visible = delay_path / c <= latest
            return visible * amplitude * air * np.exp(-2j * np.pi * f * delay_path / c)

        oa = oa * material.optoacoustic_shape(f)  # 1 for a thick metal
        oa1 = arrival(oa * g_oa, 1, path + b_oa)
        us1 = arrival(us * reflection * g_us, 2, 2 * (path + b_us))
        oa2 = arrival(oa * g_oa * echo, 3, 3 * path + b_oa + 2 * b_us)
        us2 = arrival(us * reflection * g_us * echo, 4, 4 * (path + b_us))
        return oa1 + us1 + oa2 + us2

    def _shot_average(self, n_points, f, rng):
        """Mean over ``n_average`` shots of energy × trigger-delay factor."""
        shape = (n_points, int(self.n_average))
        energy = 1.0 + self.energy_jitter * rng.standard_normal(shape)
        delay = self.trigger_jitter * rng.standard_normal(shape)
        factor = np.zeros((n_points, f.size), dtype=complex)
        for k in range(shape[1]):
            factor += energy[:, k, None] * np.exp(-2j * np.pi * f * delay[:, k, None])
        return factor / shape[1]

    def _noise(self, n_points, n, rng):
        """Electronic noise of ``n_average`` independent shots, averaged."""
        noise = np.zeros((n_points, n))
        for _ in range(int(self.n_average)):
            noise += rng.standard_normal((n_points, n))
        return noise * (self._sample_noise_std / self.n_average)

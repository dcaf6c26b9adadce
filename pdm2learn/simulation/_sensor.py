"""The virtual PDM² sensor: a frequency-domain forward model of one acquisition."""

import numpy as np
from scipy import fft
from sklearn.utils import check_random_state

from pdm2learn.simulation._air import air_absorption, sound_speed
from pdm2learn.simulation._aperture import FocusedAperture
from pdm2learn.simulation._beam import OA_BEAM, US_BEAM
from pdm2learn.simulation._geometry import shot_targets
from pdm2learn.simulation._labels import envelope_peak_time
from pdm2learn.simulation._materials import get_material
from pdm2learn.simulation._modes import TransducerModes
from pdm2learn.simulation._targets import Target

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
    US echo at ``4t₁`` (docs/physics.md). Each arrival is built in the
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
    aperture : FocusedAperture or None, default=None
        Beam model. ``None`` uses the formula beams ``oa_beam`` and ``us_beam``
        (on-axis, flat, untilted targets only). A :class:`FocusedAperture`
        computes every OA and US arrival from the geometry of the focused
        caps, the laser spot and the target surface (element sums, see
        ``docs/physics.md``); it ignores ``oa_beam`` and ``us_beam`` and allows
        tilted, offset and wire targets in :meth:`acquire`.
    modes : TransducerModes or None, default=None
        Transducer response. ``None`` uses the zero-phase Gaussian bands
        ``band_frequencies``, ``band_amplitudes``, ``band_widths`` for every
        arrival. A :class:`TransducerModes` is a causal sum of damped modes
        with separate OA and US mode weights; it ignores the band parameters.
    pink_noise_corner : float, default=0.0
        Corner frequency in Hz of 1/f (pink) electronic noise: the noise power
        spectral density is ``S_white · (1 + pink_noise_corner / f)``, so the
        1/f part equals the white part at the corner. 0 is white noise only.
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
        aperture=None,
        modes=None,
        pink_noise_corner=0.0,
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
        self.aperture = aperture
        self.modes = modes
        self.pink_noise_corner = pink_noise_corner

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
        if self.modes is None:
            highest = max(self.band_frequencies) * (1 + max(self.band_widths))
            top, kind = max(self.band_frequencies), "band"
        elif isinstance(self.modes, TransducerModes):
            self.modes.check()
            highest = self.modes.highest_frequency
            top, kind = max(self.modes.frequencies), "mode"
        else:
            raise ValueError(
                f"modes must be None or a TransducerModes, got {self.modes!r}."
            )
        if highest >= self.fs / 2:
            raise ValueError(
                f"fs={self.fs!r} Hz does not sample the {top:g} Hz {kind}: raise fs "
                f"above twice its upper {kind} edge."
            )
        if self.aperture is not None:
            if not isinstance(self.aperture, FocusedAperture):
                raise ValueError(
                    "aperture must be None (formula beams) or a FocusedAperture, "
                    f"got {self.aperture!r}."
                )
            self.aperture.check()
        if not (np.isfinite(self.pink_noise_corner) and self.pink_noise_corner >= 0):
            raise ValueError(
                "pink_noise_corner must be a frequency >= 0 Hz (0: white noise "
                f"only), got {self.pink_noise_corner!r}."
            )

    def _pulse_tail(self):
        """Time in s beyond which every pulse of the response has died out.

        Gaussian bands: the envelope is < e^-50 beyond 10 σ_t either side.
        Modes: the causal ring-down is < e^-30 (:meth:`TransducerModes.tail`).
        """
        if self.modes is not None:
            return self.modes.tail()
        bands = zip(self.band_frequencies, self.band_widths, strict=True)
        sigma_f = min(bw * fc for fc, bw in bands) / (2 * np.sqrt(2 * np.log(2)))
        return 10.0 / (2 * np.pi * sigma_f)

    @property
    def _reference_frequency(self):
        """Frequency in Hz of the strongest band (or US mode)."""
        if self.modes is None:
            return self.band_frequencies[int(np.argmax(self.band_amplitudes))]
        return self.modes.frequencies[int(np.argmax(self.modes.us_amplitudes))]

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

    def _responses(self, f):
        """Responses ``(oa, us)`` that shape the OA and the US arrivals."""
        if self.modes is None:
            response = self._response(f)
            return response, response
        return self.modes.response(f, "oa"), self.modes.response(f, "us")

    def _amplitudes(self, distance, material):
        """Source strength of the OA and US arrivals (before beam and air)."""
        reference = get_material(_REFERENCE_TARGET).optoacoustic_strength()
        oa = self.oa_gain * material.optoacoustic_strength() / reference
        return oa, self.us_gain

    def arrival_times(
        self,
        distance,
        material=_REFERENCE_TARGET,
        *,
        tilt_x=0.0,
        tilt_y=0.0,
        offset_x=0.0,
        offset_y=0.0,
        wire_radius=None,
        wire_angle=0.0,
    ) -> np.ndarray:
        """One-way arrival times of the OA and US pulses, as a lab would label them.

        These are the times at which the pulses are present in the waveform,
        including the beam's delay bias (what the paper's manually labelled
        ground truth measures), and ``NaN`` where the modality's echo is below the
        electronic noise after averaging, so there is nothing to label.

        With the formula beams the label is ``(d + L_int + b(d))/c`` and an echo
        is missing when its amplitude at the strongest band is below the noise.
        With an ``aperture`` the label is measured on the noise-free pulse, the
        way a person marks it: the peak of its envelope in the 300 kHz–1.2 MHz
        analysis band, less the envelope-peak time of the transducer response's
        own pulse (so a zero-phase response adds nothing and a causal one does
        not shift the label); the US round trip is halved. An echo is missing
        when that envelope peak is below the noise.

        Parameters
        ----------
        distance : array-like of shape (n,)
            Target distance from the parabolic mirror in mm.
        material : str or Material, default="aluminium_block"
        tilt_x, tilt_y, offset_x, offset_y, wire_radius, wire_angle
            Target geometry, as in :meth:`acquire`.

        Returns
        -------
        tof_oa, tof_us : ndarray of shape (n,)
            One-way times of flight in s (the US round trip is halved).
        """
        self._check()
        d = self._check_distance(distance)
        material = get_material(material)
        geometry = shot_targets(
            d, self.aperture, tilt_x=tilt_x, tilt_y=tilt_y, offset_x=offset_x,
            offset_y=offset_y, wire_radius=wire_radius, wire_angle=wire_angle,
        )  # fmt: skip
        if geometry is not None:
            targets, inverse = geometry
            tof_oa, tof_us = self._aperture_labels(targets, material)
            return tof_oa[inverse], tof_us[inverse]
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

    def acquire(
        self,
        distance,
        material=_REFERENCE_TARGET,
        random_state=None,
        *,
        tilt_x=0.0,
        tilt_y=0.0,
        offset_x=0.0,
        offset_y=0.0,
        wire_radius=None,
        wire_angle=0.0,
    ) -> np.ndarray:
        """Simulate one averaged waveform per target distance.

        The target geometry arguments need ``aperture`` (a
        :class:`FocusedAperture`); the formula beams model only a flat target
        square to the beam axis, and raise ValueError for anything else. Each
        is a scalar or an array of shape (n,), one value per shot.

        Parameters
        ----------
        distance : array-like of shape (n,)
            Target distance from the parabolic mirror in mm: where the beam
            axis meets a plane, or the near surface of a wire.
        material : str or Material, default="aluminium_block"
            The target (see ``pdm2learn.simulation.MATERIALS``).
        random_state : int, RandomState instance or None, default=None
            Seeds the noise and jitter; an int makes the result reproducible.
        tilt_x, tilt_y : float or array-like of shape (n,), default=0.0
            Rotation of the target about the x and the y axis in rad (the
            surface normal is the beam axis turned by ``tilt_y`` about y, then
            by ``tilt_x`` about x). Must be within ±π/2.
        offset_x, offset_y : float or array-like of shape (n,), default=0.0
            Lateral position of the target in mm: a plane passes through
            ``(offset_x, offset_y, distance)``; a wire's axis passes over that
            point. Untilted planes do not depend on it.
        wire_radius : float, array-like of shape (n,) or None, default=None
            ``None``: the target is a plane. Otherwise it is a wire (a long
            circular cylinder) of this radius in mm.
        wire_angle : float or array-like of shape (n,), default=0.0
            Direction of the wire's axis in the lateral plane, in rad from the
            x axis (0: a scan along ``offset_y`` crosses it).

        Returns
        -------
        waveforms : ndarray of shape (n, n_samples)
            Transducer voltage in arbitrary units, sampled at ``fs`` from the
            laser trigger.
        """
        self._check()
        d = self._check_distance(distance)
        material = get_material(material)
        geometry = shot_targets(
            d, self.aperture, tilt_x=tilt_x, tilt_y=tilt_y, offset_x=offset_x,
            offset_y=offset_y, wire_radius=wire_radius, wire_angle=wire_angle,
        )  # fmt: skip
        rng = check_random_state(random_state)
        n = self.n_samples
        n_fft, grid, f = self._frequencies(None if geometry is None else geometry[0])
        oa_response, us_response, reverb, alpha = self._fixed_spectra(n_fft, f)
        reflection = material.reflection_coefficient(f)
        waveforms = np.empty((d.size, n))
        for start in range(0, d.size, _CHUNK):
            chunk = d[start : start + _CHUNK]
            if geometry is None:
                arrivals = self._target_spectrum(chunk, material, f, reflection, alpha)
            else:
                # transfer functions of the chunk's distinct geometries only
                targets, rows = np.unique(
                    geometry[1][start : start + _CHUNK], return_inverse=True
                )
                h_oa, h_us = self._aperture_transfer(
                    [geometry[0][k] for k in targets], grid
                )
                arrivals = self._aperture_arrivals(
                    chunk, h_oa[rows], h_us[rows], material, f, reflection, alpha
                )
            oa1, us1, oa2, us2 = arrivals
            if self.modes is None:
                spectrum = oa1 + us1 + oa2 + us2
                spectrum += reverb
                spectrum *= oa_response * self._shot_average(chunk.size, f, rng)
            else:
                spectrum = (oa1 + oa2) * oa_response
                spectrum += (us1 + us2 + reverb) * us_response
                spectrum *= self._shot_average(chunk.size, f, rng)
            waveforms[start : start + chunk.size] = self.fs * fft.irfft(
                spectrum, n_fft, axis=1
            )[:, :n] + self._noise(chunk.size, n, rng)
        return self._digitise(waveforms)

    def _fixed_spectra(self, n_fft, f):
        """Responses, reverberation and air absorption on the frequency grid.

        They depend on the settings only, so the last ones computed are kept,
        keyed on every setting they use: an emulated scan renders thousands of
        single shots with one sensor, and these took a third of each.
        """
        try:
            key = (
                n_fft, self.fs, self.band_frequencies, self.band_amplitudes,
                self.band_widths, self.modes, self.reverb_amplitude,
                self.reverb_decay, self.reverb_delay, self.reverb_period,
                self.reverb_echoes, self.temperature, self.humidity, self.pressure,
            )  # fmt: skip
            hash(key)
        except TypeError:  # e.g. band parameters given as lists: not cached
            key = None
        cached = getattr(self, "_spectra_cache", None)
        if key is not None and cached is not None and cached[0] == key:
            return cached[1]
        oa_response, us_response = self._responses(f)
        reverb = sum(
            self.reverb_amplitude * self.reverb_decay**k
            * np.exp(-2j * np.pi * f * (self.reverb_delay + k * self.reverb_period))
            for k in range(self.reverb_echoes)
        )  # fmt: skip
        alpha = air_absorption(f, self.temperature, self.humidity, self.pressure)
        spectra = (oa_response, us_response, reverb, alpha)
        if key is not None:
            self._spectra_cache = (key, spectra)
        return spectra

    def _digitise(self, waveforms):
        """Amplifier gain, then clipping and quantisation by the ADC."""
        waveforms = waveforms * self.gain if self.gain != 1.0 else waveforms
        if self.adc_full_scale is None:
            return waveforms
        lsb = 2.0 * self.adc_full_scale / 2 ** int(self.adc_bits)
        clipped = np.clip(waveforms, -self.adc_full_scale, self.adc_full_scale - lsb)
        return np.round(clipped / lsb) * lsb

    def _target_spectrum(self, d, material, f, reflection, alpha):
        """Formula-beam OA, US, OA₂ and US₂ arrivals, each ``(len(d), len(f))``."""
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
        return oa1, us1, oa2, us2

    def _frequencies(self, targets):
        """FFT length, its exact frequency grid, and the grid with f[0] > 0.

        Padding keeps pulses from wrapping: arrivals later than the record plus
        one pulse tail are dropped, so a period of at least n + 2 tails (plus
        the spread of an aperture's paths) leaves no circular alias inside the
        record. The formula beam needs f > 0; the response is ~0 there.
        """
        n = self.n_samples
        tail = round(self._pulse_tail() * self.fs)
        spread = 0 if targets is None else self._path_spread(targets)
        n_fft = fft.next_fast_len(max(2 * n, n + 2 * tail + spread), real=True)
        grid = fft.rfftfreq(n_fft, 1.0 / self.fs)
        f = grid.copy()
        f[0] = f[1] * 1e-6
        return n_fft, grid, f

    def _path_spread(self, targets):
        """Samples by which the aperture's paths outlast the nominal US₂ arrival."""
        ends = [self.aperture.us_paths(t).end - 2 * t.distance for t in targets]
        spread_mm = 2 * max(0.0, *ends)  # US₂ travels the pulse-echo path twice
        return int(np.ceil(spread_mm * 1e-3 / self.sound_speed * self.fs))

    def _aperture_norms(self):
        """Aperture responses of the references at the strongest band, ``(oa, us)``.

        OA: a point source of unit energy at the focus (an in-focus, small laser
        spot on aluminium gives OA amplitude ``oa_gain``); US: a plane reflector
        at the focus (amplitude ``us_gain``).
        """
        aperture, c = self.aperture, self.sound_speed
        f0 = np.array([self._reference_frequency])
        focus = aperture.focal_length
        oa = aperture.point_paths([0.0, 0.0, focus]).spectrum(f0, c)
        us = aperture.us_paths(Target(focus)).spectrum(f0, c)
        return np.abs(oa[0]), np.abs(us[0])

    def _aperture_transfer(self, targets, grid):
        """Normalised OA and US transfer functions, ``(n_targets, len(grid))`` each.

        They include the delay of the path in front of the mirror, not
        ``internal_path``.
        """
        c = self.sound_speed
        norm_oa, norm_us = self._aperture_norms()
        h_oa = np.empty((len(targets), grid.size), dtype=complex)
        h_us = np.empty_like(h_oa)
        for k, target in enumerate(targets):
            h_oa[k] = self.aperture.oa_paths(target).spectrum(grid, c) / norm_oa
            h_us[k] = self.aperture.us_paths(target).spectrum(grid, c) / norm_us
        return h_oa, h_us

    def _aperture_arrivals(self, d, h_oa, h_us, material, f, reflection, alpha):
        """Aperture-model OA, US, OA₂ and US₂ arrivals, each ``(len(d), len(f))``.

        The first arrivals are the computed transfer functions behind the
        internal path; the second ones add one more pulse-echo path (the wave
        reflected by the sensor face goes out to the target and back). Air
        absorption acts over the nominal paths ``n·(d + L_int)``.
        """
        c = self.sound_speed
        path = (d + self.internal_path)[:, None] * 1e-3  # one-way, m
        behind = np.exp(-2j * np.pi * f * self.internal_path * 1e-3 / c)
        air = 10.0 ** (-alpha * path / 20.0)  # one nominal one-way path
        latest = self.duration + self._pulse_tail()
        oa, us = self._amplitudes(d, material)
        oa1 = oa * material.optoacoustic_shape(f) * h_oa * behind * air
        round_trip = h_us * behind**2 * air**2
        us1 = us * reflection * round_trip
        echo = self.face_reflection * reflection * round_trip
        # An arrival after the record would alias into it through the circular
        # FFT; it leaves no trace in the record.
        return tuple(
            (n * path / c <= latest) * a
            for n, a in ((1, oa1), (2, us1), (3, oa1 * echo), (4, us1 * echo))
        )

    def _aperture_labels(self, targets, material):
        """Envelope-peak labels of the noise-free OA and US arrivals, per target."""
        n_fft, grid, f = self._frequencies(targets)
        responses = self._responses(f)
        reflection = material.reflection_coefficient(f)
        alpha = air_absorption(f, self.temperature, self.humidity, self.pressure)
        floor = self._sample_noise_std / np.sqrt(self.n_average)
        # The response's own pulse, delayed by one tail so that a zero-phase
        # pulse does not straddle t = 0, is the lab's reference zero.
        shift = self._pulse_tail()
        zeros = [
            envelope_peak_time(r * np.exp(-2j * np.pi * f * shift), self.fs, n_fft)[0]
            - shift
            for r in responses
        ]
        tof = np.full((2, len(targets)), np.nan)
        for k, target in enumerate(targets):
            h_oa, h_us = self._aperture_transfer([target], grid)
            oa1, us1, _, _ = self._aperture_arrivals(
                np.array([target.distance]), h_oa, h_us, material, f, reflection,
                alpha,
            )  # fmt: skip
            for m, arrival in enumerate((oa1[0], us1[0])):
                time, peak = envelope_peak_time(arrival * responses[m], self.fs, n_fft)
                if peak > floor:
                    tof[m, k] = (time - zeros[m]) / (m + 1)  # US: round trip
        return tof[0], tof[1]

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
        noise *= self._sample_noise_std / self.n_average
        if self.pink_noise_corner > 0:
            # Shaping is linear, so shaping the average is averaging shaped shots.
            # The DC bin takes the 1/f level of the lowest resolved frequency.
            f = fft.rfftfreq(n, 1.0 / self.fs)
            f[0] = f[1]
            gain = np.sqrt(1.0 + self.pink_noise_corner / f)
            noise = fft.irfft(fft.rfft(noise, axis=1) * gain, n, axis=1)
        return noise

"""The transducer as a sum of damped resonant modes (a causal response)."""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import fft

__all__ = ["TransducerModes"]


@dataclass(frozen=True)
class TransducerModes:
    """Transmitter × ring transducer response as a sum of damped modes.

    A piezoelectric transducer near its resonances behaves as a set of
    mechanical modes, each a damped oscillator (the branches of the
    Butterworth–Van Dyke / Mason equivalent circuit). Mode ``m`` is a band-pass
    resonator of centre ``f_m`` and quality factor ``Q_m``, cascaded
    ``sections`` times:

        B_m(f) = [ (i f/(Q_m f_m)) / (1 − (f/f_m)² + i f/(Q_m f_m)) ]^sections

    Its poles lie in the left half-plane, so its impulse response is causal
    (nothing before the arrival) and rings on with the decay rate
    ``π f_m / Q_m``: unlike zero-phase Gaussian bands, the pulse onset is sharp
    and its envelope peak lags the arrival. Two sections (the default) give a
    smooth onset, as a transmitter mode followed by a receiver mode would.

    The optoacoustic wave is born at the target and passes only the ring
    transducer, whereas the ultrasound also passes the transmitter (whose
    flexural mode makes the 80 kHz band), so each modality has its own mode
    weights.

    Parameters
    ----------
    frequencies : tuple of float, default=(80e3, 532e3, 728e3)
        Mode frequencies f_m in Hz (the paper's spectrum peaks).
    quality_factors : tuple of float, default=(2.0, 1.7, 2.0)
        Q_m of each resonator; with two sections the fractional −6 dB
        bandwidth of a mode is 1/Q_m (0.5 / 0.6 / 0.5, as the default bands).
    oa_amplitudes : tuple of float, default=(0.3, 1.0, 0.8)
        Peak envelope amplitude of each mode's impulse response in the OA
        arrivals, relative.
    us_amplitudes : tuple of float, default=(0.6, 1.0, 0.7)
        The same for the US arrivals and the internal reverberation.
    sections : int, default=2
        Resonators cascaded per mode (1: a jump at the onset).
    """

    frequencies: tuple = (80e3, 532e3, 728e3)
    quality_factors: tuple = (2.0, 1.7, 2.0)
    oa_amplitudes: tuple = (0.3, 1.0, 0.8)
    us_amplitudes: tuple = (0.6, 1.0, 0.7)
    sections: int = 2

    def check(self) -> None:
        """Raise ValueError unless the modes are well defined."""
        n = len(self.frequencies)
        lengths = {len(self.quality_factors), len(self.oa_amplitudes),
                   len(self.us_amplitudes)}  # fmt: skip
        if n == 0 or lengths != {n}:
            raise ValueError(
                "TransducerModes needs one quality factor, OA amplitude and US "
                f"amplitude per mode frequency; got {n} frequencies and "
                f"{len(self.quality_factors)}, {len(self.oa_amplitudes)}, "
                f"{len(self.us_amplitudes)}."
            )
        if min(self.frequencies) <= 0 or min(self.quality_factors) <= 0.5:
            raise ValueError(
                "TransducerModes frequencies must be > 0 Hz and quality factors "
                "> 0.5 (an oscillating mode)."
            )
        if int(self.sections) != self.sections or self.sections < 1:
            raise ValueError(
                f"TransducerModes.sections must be an integer >= 1, got "
                f"{self.sections!r}."
            )

    @property
    def highest_frequency(self):
        """Upper −6 dB edge in Hz of the highest mode."""
        return max(
            fm * (1 + 0.5 / q)
            for fm, q in zip(self.frequencies, self.quality_factors, strict=True)
        )

    def tail(self) -> float:
        """Time in s after which every mode's envelope is below e^-30 of its peak."""
        return max(
            (30.0 + 5.0 * (self.sections - 1)) * q / (np.pi * fm)
            for fm, q in zip(self.frequencies, self.quality_factors, strict=True)
        )

    def response(self, frequency, modality) -> np.ndarray:
        """Complex response at ``frequency`` (Hz) for ``"oa"`` or ``"us"``."""
        if modality not in ("oa", "us"):
            raise ValueError(f"modality must be 'oa' or 'us', got {modality!r}.")
        amplitudes = self.oa_amplitudes if modality == "oa" else self.us_amplitudes
        f = np.asarray(frequency, dtype=float)
        h = np.zeros(f.shape, dtype=complex)
        for fm, q, amp in zip(
            self.frequencies, self.quality_factors, amplitudes, strict=True
        ):
            scale = amp / _envelope_peak(float(fm), float(q), int(self.sections))
            h += scale * _mode(f, fm, q, int(self.sections))
        return h


def _mode(f, fm, q, sections):
    x = f / fm
    return ((1j * x / q) / (1.0 - x * x + 1j * x / q)) ** sections


@lru_cache(maxsize=64)
def _envelope_peak(fm, q, sections):
    """Peak of the envelope of one mode's impulse response (per Hz of band)."""
    # 64 periods of the mode at 64 samples a period: the response has decayed
    # by far more than e^-30 and the spectrum beyond 32 f_m is < 1e-3 of peak.
    n = 4096
    dt = 1.0 / (64 * fm)
    f = fft.fftfreq(n, dt)
    analytic = np.where(f > 0, 2.0 * _mode(np.abs(f), fm, q, sections), 0.0)
    return float(np.abs(fft.ifft(analytic)).max() / dt)

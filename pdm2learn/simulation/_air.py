"""Acoustic properties of air: absorption (ISO 9613-1), and the sound speed."""

import numpy as np

# The sound speed is shared with the ranging stages; the simulator uses it from
# the neutral module so that both see the same physics.
from pdm2learn.acoustics import sound_speed

__all__ = ["air_absorption", "sound_speed"]

_REFERENCE_PRESSURE_KPA = 101.325  # ISO 9613-1 reference pressure p_r
_T0 = 293.15  # ISO 9613-1 reference temperature, K
_TRIPLE_POINT = 273.16  # K


def air_absorption(
    frequency, temperature=20.0, humidity=50.0, pressure=_REFERENCE_PRESSURE_KPA
) -> np.ndarray:
    """Atmospheric absorption coefficient of sound.

    Parameters
    ----------
    frequency : float or array-like
        Frequency in Hz.
    temperature : float, default=20.0
        Air temperature in °C.
    humidity : float, default=50.0
        Relative humidity in percent.
    pressure : float, default=101.325
        Static pressure in kPa.

    Returns
    -------
    alpha : ndarray
        Absorption in dB/m (pressure amplitude falls by ``alpha * L`` dB over a
        path of ``L`` metres).

    References
    ----------
    ISO 9613-1:1993, "Acoustics — Attenuation of sound during propagation
    outdoors — Part 1", Eqs. 3–5 (docs/physics.md).
    """
    f = np.asarray(frequency, dtype=float)
    t_k = temperature + 273.15
    p_ratio = pressure / _REFERENCE_PRESSURE_KPA  # p_a / p_r
    exponent = -6.8346 * (_TRIPLE_POINT / t_k) ** 1.261 + 4.6151
    h = humidity * 10.0**exponent / p_ratio
    t_ratio = t_k / _T0
    f_ro = p_ratio * (24.0 + 4.04e4 * h * (0.02 + h) / (0.391 + h))
    f_rn = (
        p_ratio
        * t_ratio**-0.5
        * (9.0 + 280.0 * h * np.exp(-4.170 * (t_ratio ** (-1.0 / 3.0) - 1.0)))
    )
    classical = 1.84e-11 / p_ratio * t_ratio**0.5
    oxygen = 0.01275 * np.exp(-2239.1 / t_k) / (f_ro + f**2 / f_ro)
    nitrogen = 0.1068 * np.exp(-3352.0 / t_k) / (f_rn + f**2 / f_rn)
    return 8.686 * f**2 * (classical + t_ratio**-2.5 * (oxygen + nitrogen))

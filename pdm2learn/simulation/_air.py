"""Acoustic properties of air: sound speed (Cramer 1993) and absorption (ISO 9613-1)."""

import numpy as np

__all__ = ["air_absorption", "sound_speed"]

# Cramer, J. Acoust. Soc. Am. 93, 2510 (1993), Eq. 15 with the coefficients of
# Table III, as tabulated in reference/physics.md §2.
_CRAMER = (
    331.5024, 0.603055, -0.000528, 51.471935, 0.1495874, -0.000782, -1.82e-7,
    3.73e-8, -2.93e-10, -85.20931, -0.228525, 5.91e-5, -2.835149, -2.15e-13,
    29.179762, 0.000486,
)  # fmt: skip
_CO2_MOLE_FRACTION = 4e-4
_REFERENCE_PRESSURE_KPA = 101.325
_T0 = 293.15  # ISO 9613-1 reference temperature, K
_TRIPLE_POINT = 273.16  # K


def _water_mole_fraction(temperature, humidity, pressure_pa):
    """Water-vapour mole fraction from relative humidity (Davis 1992)."""
    t_k = temperature + 273.15
    saturation = np.exp(
        1.2378847e-5 * t_k**2 - 1.9121316e-2 * t_k + 33.93711047 - 6.3431645e3 / t_k
    )
    enhancement = 1.00062 + 3.14e-8 * pressure_pa + 5.6e-7 * temperature**2
    return humidity / 100.0 * enhancement * saturation / pressure_pa


def sound_speed(temperature=20.0, humidity=50.0, pressure=_REFERENCE_PRESSURE_KPA):
    """Speed of sound in humid air.

    Parameters
    ----------
    temperature : float or array-like, default=20.0
        Air temperature in °C (the formula is valid over 0–30 °C).
    humidity : float or array-like, default=50.0
        Relative humidity in percent.
    pressure : float or array-like, default=101.325
        Static pressure in kPa (valid over 75–102 kPa).

    Returns
    -------
    c : float or ndarray
        Sound speed in m/s.

    References
    ----------
    O. Cramer, "The variation of the specific heat ratio and the speed of sound
    in air with temperature, pressure, humidity, and CO2 concentration",
    J. Acoust. Soc. Am. 93(5), 2510–2516, 1993, Eq. 15.
    """
    a = _CRAMER
    t = np.asarray(temperature, dtype=float)
    p = np.asarray(pressure, dtype=float) * 1e3
    xw = _water_mole_fraction(t, np.asarray(humidity, dtype=float), p)
    xc = _CO2_MOLE_FRACTION
    c = (
        a[0] + a[1] * t + a[2] * t**2
        + (a[3] + a[4] * t + a[5] * t**2) * xw
        + (a[6] + a[7] * t + a[8] * t**2) * p
        + (a[9] + a[10] * t + a[11] * t**2) * xc
        + a[12] * xw**2 + a[13] * p**2 + a[14] * xc**2 + a[15] * xw * p * xc
    )  # fmt: skip
    return c if c.ndim else float(c)


def air_absorption(
    frequency, temperature=20.0, humidity=50.0, pressure=_REFERENCE_PRESSURE_KPA
):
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
    outdoors — Part 1", Eqs. 3–5 (reference/physics.md §3).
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

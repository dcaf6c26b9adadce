"""Acoustics of the air path shared by the simulator and the ranging stages.

Every pulse the sensor times travels through air, inside the sensor and out to
the target, so the speed of sound is physics that both the virtual sensor (to
make the waveforms) and the rectifiers (to compensate the air temperature)
need. It lives here rather than in either of them.
"""

import numpy as np

__all__ = ["sound_speed"]

# Cramer, J. Acoust. Soc. Am. 93, 2510 (1993), Eq. 15: the coefficients a₀…a₁₅
# of its Table III.
_CRAMER = (
    331.5024, 0.603055, -0.000528, 51.471935, 0.1495874, -0.000782, -1.82e-7,
    3.73e-8, -2.93e-10, -85.20931, -0.228525, 5.91e-5, -2.835149, -2.15e-13,
    29.179762, 0.000486,
)  # fmt: skip
_CO2_MOLE_FRACTION = 4e-4  # Cramer's reference air
_STANDARD_PRESSURE_KPA = 101.325


def _water_mole_fraction(temperature, humidity, pressure_pa):
    """Water-vapour mole fraction from relative humidity (Davis 1992)."""
    t_k = temperature + 273.15
    saturation = np.exp(
        1.2378847e-5 * t_k**2 - 1.9121316e-2 * t_k + 33.93711047 - 6.3431645e3 / t_k
    )
    enhancement = 1.00062 + 3.14e-8 * pressure_pa + 5.6e-7 * temperature**2
    return humidity / 100.0 * enhancement * saturation / pressure_pa


def sound_speed(
    temperature=20.0, humidity=50.0, pressure=_STANDARD_PRESSURE_KPA
) -> float | np.ndarray:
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
    J. Acoust. Soc. Am. 93(5), 2510–2516, 1993, Eq. 15. The water-vapour mole
    fraction follows R. S. Davis, "Equation for the determination of the
    density of moist air (1981/91)", Metrologia 29, 67–70, 1992.

    Examples
    --------
    >>> from pdm2learn.acoustics import sound_speed
    >>> round(sound_speed(20.0, 50.0), 2)
    343.99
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

"""The focused acoustic beam: amplitude roll-off and delay bias away from focus."""

from dataclasses import dataclass

import numpy as np

__all__ = ["FocusedBeam"]


@dataclass(frozen=True)
class FocusedBeam:
    """On-axis response of one modality's focused acoustic path.

    The beam is modelled as a Gaussian beam: at a target distance ``d`` the
    relative on-axis amplitude of a focused pass is ``(1 + (Δz/z_R)²)^(-1/2)``
    with ``Δz = d - focus``. For a fixed aperture and focal length the Rayleigh
    range grows with wavelength (depth of focus ≈ 7 λ F#², docs/physics.md
    §7), so ``z_R(f) = rayleigh_range * reference_frequency / f``: the 80 kHz band
    is barely focused while 728 kHz rolls off fastest, which distorts the pulse
    away from focus.

    The apparent distance of the target differs from the true one by a delay
    bias ``b(Δz) = a1 Δz + a2 Δz² + g λ/(2π) arctan(Δz/z_R)`` (obliquity / path
    averaging plus the Gouy phase, docs/physics.md). The default
    coefficients of the OA and US beams are the least-squares fit of this form to
    the Rayleigh-integral bias table of physics.md §7 (residual < 0.02 mm).

    Parameters
    ----------
    focus : float
        Target distance of best focus in mm.
    rayleigh_range : float
        Rayleigh range z_R at ``reference_frequency`` in mm.
    passes : int
        Number of focused passes: 1 for OA (receive only), 2 for pulse-echo US.
    bias_linear, bias_quadratic, bias_gouy : float
        Coefficients a1 (mm/mm), a2 (1/mm) and g (dimensionless) of the bias.
    reference_frequency : float, default=532e3
        Frequency in Hz at which ``rayleigh_range`` is given.
    reference_wavelength : float, default=0.649
        Acoustic wavelength in mm at the reference frequency (in the bias term).
    """

    focus: float
    rayleigh_range: float
    passes: int
    bias_linear: float
    bias_quadratic: float
    bias_gouy: float
    reference_frequency: float = 532e3
    reference_wavelength: float = 0.649

    def amplitude(self, distance, frequency) -> np.ndarray:
        """Relative on-axis amplitude, shape ``(n_distances, n_frequencies)``.

        Parameters
        ----------
        distance : array-like of shape (n_distances,)
            Target distance in mm.
        frequency : array-like of shape (n_frequencies,)
            Frequency in Hz (must be > 0).
        """
        dz = np.asarray(distance, dtype=float)[:, None] - self.focus
        z_r = self.rayleigh_range * self.reference_frequency / np.asarray(frequency)
        return (1.0 + (dz / z_r) ** 2) ** (-0.5 * self.passes)

    def delay_bias(self, distance) -> np.ndarray:
        """Apparent minus true one-way distance in mm."""
        dz = np.asarray(distance, dtype=float) - self.focus
        gouy = (
            self.reference_wavelength
            / (2 * np.pi)
            * np.arctan(dz / self.rayleigh_range)
        )
        return (
            self.bias_linear * dz + self.bias_quadratic * dz**2 + self.bias_gouy * gouy
        )


# Paper: OA depth of focus ≈ 8–12 mm, US ≈ 8–12.5 mm (§V-B).
OA_BEAM = FocusedBeam(
    focus=10.0,
    rayleigh_range=2.0,
    passes=1,
    bias_linear=-0.0754,
    bias_quadratic=0.00475,
    bias_gouy=0.539,
)
US_BEAM = FocusedBeam(
    focus=10.25,
    rayleigh_range=3.5,
    passes=2,
    bias_linear=-0.0335,
    bias_quadratic=0.00087,
    bias_gouy=-0.246,
)

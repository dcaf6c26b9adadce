"""Target materials and the physics that turns them into OA and US signal strength.

Every per-material number is a physical property (density, sound speed,
optical and thermal constants, porosity); how strongly a target responds in each
modality follows from these through the formulas below, never from a lookup of
"signal strength per class".
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["MATERIALS", "Material", "get_material"]

_AIR_DENSITY = 1.204  # kg/m³ at 20 °C
_AIR_SOUND_SPEED = 343.2  # m/s at 20 °C
AIR_IMPEDANCE = _AIR_DENSITY * _AIR_SOUND_SPEED  # Rayl
# Half-angle of the parabolic mirror's aperture seen from the focus (4.5 mm
# radius at F = 10 mm): the spread of incidence angles of the focused beam.
_APERTURE_HALF_ANGLE = np.arctan(4.5 / 10.0)


@dataclass(frozen=True)
class Material:
    """Physical properties of a target that the virtual sensor needs.

    Parameters
    ----------
    name : str
        Identifier used by the dataset generators.
    density : float
        Mass density in kg/m³.
    sound_speed : float
        Longitudinal sound speed in m/s.
    optical_reflectance : float
        Fraction of the 532 nm laser pulse reflected at the surface.
    optical_absorption : float
        Optical absorption coefficient μ_a at 532 nm in 1/m.
    thermal_conductivity : float
        In W/(m·K).
    heat_capacity : float
        Specific heat c_p in J/(kg·K).
    thickness : float or None, default=None
        Plate thickness in mm; ``None`` is a half-space (a block).
    porosity : float, default=0.0
        Open porosity φ (0 for a solid).
    tortuosity : float, default=1.0
        High-frequency tortuosity α∞ of the pore network.
    acoustic_loss : float, default=0.0
        Longitudinal attenuation in Np/(m·MHz), assumed proportional to frequency.
    youngs_modulus : float or None, default=None
        Young's modulus E in Pa of a plate. When given (with ``thickness``), the
        plate's bending stiffness enters its reflection (flexural coincidence,
        a hypothesis, see :meth:`reflection_coefficient`); ``None`` keeps the
        normal-incidence layer model alone.
    poisson_ratio : float, default=0.3
        Poisson's ratio ν of a plate.
    loss_factor : float, default=0.01
        Damping loss factor η of the plate's bending waves.
    """

    name: str
    density: float
    sound_speed: float
    optical_reflectance: float
    optical_absorption: float
    thermal_conductivity: float
    heat_capacity: float
    thickness: float | None = None
    porosity: float = 0.0
    tortuosity: float = 1.0
    acoustic_loss: float = 0.0
    youngs_modulus: float | None = None
    poisson_ratio: float = 0.3
    loss_factor: float = 0.01

    @property
    def impedance(self):
        """Characteristic acoustic impedance ρ·c in Rayl."""
        return self.density * self.sound_speed

    @property
    def thermal_effusivity(self):
        """√(k ρ c_p) in W·s^½/(m²·K): how strongly the surface resists heating."""
        return np.sqrt(self.thermal_conductivity * self.density * self.heat_capacity)

    def optoacoustic_strength(self, frequency=532e3) -> float:
        """Thermal-piston source strength of the surface, relative units.

        The laser pulse heats the layer within one thermal diffusion length
        ``l = sqrt(D / (π f))`` of the surface, and that layer heats the
        adjacent air, which expands: the composite-piston model of McDonald &
        Wetsel (docs/physics.md). The surface temperature rise, and so
        the OA pressure, scales with the energy absorbed in that layer divided by
        the thermal effusivity. A clear solid absorbs almost nothing within a
        micrometre of its surface, so its OA is negligible. A sheet thinner than
        the diffusion length heats up more (see :meth:`optoacoustic_shape`).
        """
        absorbed = np.abs(self._thermal_source(np.asarray(frequency, dtype=float)))
        return (1.0 - self.optical_reflectance) * absorbed / self.thermal_effusivity

    def optoacoustic_shape(self, frequency) -> np.ndarray:
        """Spectral shape of the thermal-piston source, 1 at 532 kHz.

        Two frequency dependences of the composite-piston source
        (docs/physics.md), both from the thermal diffusion length
        ``l(f) = √(D / (π f))`` of the target:

        * a weak absorber (μ_a l ≪ 1) heats only ``μ_a l`` of its surface
          layer, so its source falls as ``f^(−1/2)``; a metal (μ_a l ≫ 1) is
          flat;
        * a sheet thinner than ``l`` cannot pass the heat on into a bulk: the
          surface temperature of a slab with an insulated back is that of a
          half-space times ``coth(√(iω/D) h)``, which grows as 1/(ω h) for a
          thermally thin sheet (2–13 µm aluminium) and is 1 for a thick one.

        Parameters
        ----------
        frequency : array-like
            Frequency in Hz (> 0).

        Returns
        -------
        shape : ndarray of complex
            ``S(f) / S(532 kHz)``; exactly 1 for a thick, strongly absorbing
            target such as the aluminium block.
        """
        f = np.asarray(frequency, dtype=float)
        return self._thermal_source(f) / self._thermal_source(np.array(532e3))

    def _thermal_source(self, f):
        diffusivity = self.thermal_conductivity / (self.density * self.heat_capacity)
        layer = np.sqrt(diffusivity / (np.pi * f))
        absorbed = -np.expm1(-self.optical_absorption * layer)
        if self.thickness is None or self.porosity > 0:
            return absorbed.astype(complex)
        kh = np.sqrt(2j * np.pi * f / diffusivity) * self.thickness * 1e-3
        # coth(kh), evaluated stably for large |kh| (thermally thick: → 1).
        decay = np.exp(-2.0 * np.minimum(kh.real, 350.0)) * np.exp(-2j * kh.imag)
        return absorbed * (1 + decay) / (1 - decay)

    def reflection_coefficient(self, frequency) -> np.ndarray:
        """Pressure reflection coefficient at normal incidence from air.

        Solids use the transmission-line (layer) model: a plate of the given
        thickness between air half-spaces, or a half-space when ``thickness`` is
        ``None``. Porous open-cell targets use the rigid-frame high-frequency
        limit of the Johnson–Champoux–Allard model, ``Z_c = Z_air √α∞ / φ``
        (docs/physics.md).

        Parameters
        ----------
        frequency : array-like
            Frequency in Hz.

        Returns
        -------
        r : ndarray of complex
        """
        f = np.asarray(frequency, dtype=float)
        if self.porosity > 0 and self.thickness is not None:
            # A porous sheet with air behind: a layer of the rigid-frame fluid,
            # Z_c = Z_air √α∞ / φ, k_c = (ω/c_air) √α∞ − i·loss·f.
            z = AIR_IMPEDANCE * np.sqrt(self.tortuosity) / self.porosity
            k = (2 * np.pi * f / _AIR_SOUND_SPEED * np.sqrt(self.tortuosity)
                 - 1j * self.acoustic_loss * f / 1e6)  # fmt: skip
            tan_kt = np.tan(k * self.thickness * 1e-3)
            z_in = (
                z
                * (AIR_IMPEDANCE + 1j * z * tan_kt)
                / (z + 1j * AIR_IMPEDANCE * tan_kt)
            )
        elif self.porosity > 0:
            z_in = np.full(f.shape, AIR_IMPEDANCE * np.sqrt(self.tortuosity))
            z_in = z_in / self.porosity
        elif self.thickness is None:
            z_in = np.full(f.shape, self.impedance, dtype=complex)
        else:
            k = 2 * np.pi * f / self.sound_speed - 1j * self.acoustic_loss * f / 1e6
            tan_kt = np.tan(k * self.thickness * 1e-3)
            z = self.impedance
            z_in = (
                z
                * (AIR_IMPEDANCE + 1j * z * tan_kt)
                / (z + 1j * AIR_IMPEDANCE * tan_kt)
            )
            if self.youngs_modulus is not None:
                return self._flexural_reflection(f, z_in - AIR_IMPEDANCE)
        return (z_in - AIR_IMPEDANCE) / (z_in + AIR_IMPEDANCE)

    @property
    def coincidence_frequency(self):
        """Flexural coincidence f_c = c_air²/(2π) √(ρh/D) of a plate in Hz."""
        h = self.thickness * 1e-3
        bending = self.youngs_modulus * h**3 / (12 * (1 - self.poisson_ratio**2))
        return _AIR_SOUND_SPEED**2 / (2 * np.pi) * np.sqrt(self.density * h / bending)

    def _flexural_reflection(self, f, plate_impedance):
        """Reflection of a bending plate, averaged over the focused beam's angles.

        Hypothesis [G] (docs/physics.md): the plate impedance of the
        layer model at normal incidence, ``Z_p = Z_in − Z_air``, loses the
        bending term ``iωm (f/f_c)² sin⁴θ (1 + iη)`` at incidence angle θ; the
        plate reflects ``R = Z_p cosθ / (Z_p cosθ + 2 Z_air)``. Where the trace
        wavelength of the beam matches the bending wave (``f sin²θ = f_c``) the
        plate turns transparent, so a thin sheet's reflection has
        thickness-dependent dips inside the band. The average is over the
        aperture of the parabolic mirror (half-angle atan(4.5/10)), weighted by
        the ring area sinθ cosθ dθ. At θ = 0 this is the layer model exactly.
        """
        theta = np.linspace(0.0, _APERTURE_HALF_ANGLE, 48)
        weight = np.sin(theta) * np.cos(theta)
        weight[0] = weight[1] / 4  # the axis carries a sliver of area
        weight /= weight.sum()
        mass = self.density * self.thickness * 1e-3
        ratio = (f / self.coincidence_frequency)[..., None] ** 2
        bending = 2j * np.pi * f[..., None] * mass * ratio * np.sin(theta) ** 4
        z_p = plate_impedance[..., None] - bending * (1 + 1j * self.loss_factor)
        z_p = z_p * np.cos(theta)
        return (z_p / (z_p + 2 * AIR_IMPEDANCE)) @ weight


def _catalogue():
    # Sources: docs/physics.md (density, sound speed) and standard
    # handbook thermal constants; optical constants for 532 nm.
    entries = [
        Material("aluminium_block", 2700, 6420, 0.92, 1.2e8, 237.0, 900.0,
                 acoustic_loss=0.5),
        Material("steel", 7850, 5960, 0.60, 7.0e7, 50.0, 470.0, acoustic_loss=0.5),
        Material("glass_slide", 2320, 5640, 0.04, 1.0, 1.1, 750.0, thickness=1.0,
                 acoustic_loss=0.5),
        Material("acrylic", 1180, 2680, 0.04, 0.5, 0.19, 1470.0, thickness=1.6,
                 acoustic_loss=58.0),
        Material("black_acrylic", 1180, 2680, 0.05, 1.0e5, 0.19, 1470.0,
                 thickness=1.6, acoustic_loss=58.0),
        Material("black_rubber", 1070, 1830, 0.05, 1.0e6, 0.16, 1900.0,
                 acoustic_loss=200.0),
        Material("black_foam", 30, 300, 0.03, 1.0e6, 0.035, 1400.0, porosity=0.97,
                 tortuosity=1.05),
        # Calibration rig and household objects (paper §IV, §V-E). Pencil lead is a
        # graphite–clay composite; white paperboard and apple flesh scatter
        # 532 nm light but absorb little of it; the bottle and box are clear.
        Material("graphite", 1900, 2600, 0.20, 1.0e7, 10.0, 710.0,
                 acoustic_loss=20.0),
        Material("glass_bottle", 2500, 5600, 0.04, 1.0, 1.0, 840.0, thickness=3.0,
                 acoustic_loss=0.5),
        Material("polypropylene", 905, 2500, 0.05, 5.0, 0.22, 1900.0,
                 thickness=1.0, acoustic_loss=50.0),
        Material("paperboard", 700, 2000, 0.75, 200.0, 0.05, 1400.0, thickness=0.5,
                 acoustic_loss=100.0),
        Material("apple", 840, 1500, 0.30, 300.0, 0.51, 3600.0, acoustic_loss=30.0),
        # Wires of the paper's lateral scans (§V-B: ≈0.7 mm copper for US,
        # ≈0.4 mm tungsten for OA); pass the radius to acquire(wire_radius=…).
        # c_L: CRC Handbook, "Speed of sound in various media" (annealed Cu
        # 4760 m/s, W 5220 m/s); 532 nm reflectance and μ_a = 4πκ/λ from the
        # metals' optical constants (Cu κ ≈ 2.6, W κ ≈ 2.7).
        Material("copper", 8960, 4760, 0.60, 6.1e7, 401.0, 385.0,
                 acoustic_loss=0.5),
        Material("tungsten", 19300, 5220, 0.50, 6.4e7, 173.0, 132.0,
                 acoustic_loss=0.5),
    ]  # fmt: skip
    entries += _classification_targets()
    return {m.name: m for m in entries}


def _classification_targets():
    """Targets of the paper's material/structure experiments (§V-C).

    Densities and sound speeds from docs/physics.md; elastic constants
    (E, ν) handbook values; optical constants at 532 nm estimates [G]: black
    ink μ_a ≈ 1e5 1/m in a ~10 µm coat, window tint film absorbing ≈5 % in
    60 µm. Porous sheets use the rigid-frame parameters (φ, α∞) of
    docs/physics.md with a viscous loss.
    """
    al = {"acoustic_loss": 0.5, "youngs_modulus": 69e9, "poisson_ratio": 0.33,
          "loss_factor": 0.002}  # fmt: skip
    sheets = [
        Material(f"aluminium_{um}um", 2700, 6420, 0.92, 1.2e8, 237.0, 900.0,
                 thickness=um * 1e-3, **al)
        for um in (2, 13, 27, 82, 157, 635)
    ]  # fmt: skip
    return [
        *sheets,
        Material("black_paper", 700, 2000, 0.05, 1.0e5, 0.05, 1400.0,
                 thickness=0.5, acoustic_loss=100.0, youngs_modulus=4e9,
                 poisson_ratio=0.3, loss_factor=0.05),
        Material("glass", 2320, 5640, 0.04, 1.0, 1.1, 750.0, thickness=1.0,
                 acoustic_loss=0.5, youngs_modulus=63e9, poisson_ratio=0.2,
                 loss_factor=0.001),
        Material("clear_acrylic", 1180, 2680, 0.04, 0.5, 0.19, 1470.0,
                 thickness=1.6, acoustic_loss=58.0, youngs_modulus=3.2e9,
                 poisson_ratio=0.37, loss_factor=0.03),
        Material("pet", 1390, 2470, 0.05, 2.0, 0.15, 1200.0, thickness=0.11,
                 acoustic_loss=60.0, youngs_modulus=4e9, poisson_ratio=0.4,
                 loss_factor=0.02),
        Material("pdms", 1030, 1050, 0.04, 1.0, 0.15, 1460.0, thickness=1.5,
                 acoustic_loss=300.0, youngs_modulus=1.5e6, poisson_ratio=0.49,
                 loss_factor=0.1),
        Material("fabric", 300, 340, 0.05, 1.0e6, 0.05, 1300.0, thickness=2.0,
                 porosity=0.9, tortuosity=1.3, acoustic_loss=60.0),
        Material("thin_paper", 700, 2000, 0.05, 1.0e5, 0.05, 1400.0,
                 thickness=0.1, porosity=0.5, tortuosity=1.5, acoustic_loss=200.0),
        Material("tint_film", 1390, 2470, 0.05, 850.0, 0.15, 1200.0,
                 thickness=0.06, acoustic_loss=60.0, youngs_modulus=4e9,
                 poisson_ratio=0.4, loss_factor=0.02),
    ]  # fmt: skip


MATERIALS = _catalogue()


def get_material(material) -> Material:
    """Return a :class:`Material` given one or its catalogue name."""
    if isinstance(material, Material):
        return material
    try:
        return MATERIALS[material]
    except KeyError:
        known = ", ".join(sorted(MATERIALS))
        raise ValueError(
            f"Unknown material {material!r}. Use one of: {known}, "
            "or pass a pdm2learn.simulation.Material."
        ) from None

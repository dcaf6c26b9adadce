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

    @property
    def impedance(self):
        """Characteristic acoustic impedance ρ·c in Rayl."""
        return self.density * self.sound_speed

    @property
    def thermal_effusivity(self):
        """√(k ρ c_p) in W·s^½/(m²·K): how strongly the surface resists heating."""
        return np.sqrt(self.thermal_conductivity * self.density * self.heat_capacity)

    def optoacoustic_strength(self, frequency=532e3):
        """Thermal-piston source strength of the surface, relative units.

        The laser pulse heats the layer within one thermal diffusion length
        ``l = sqrt(D / (π f))`` of the surface, and that layer heats the
        adjacent air, which expands: the composite-piston model of McDonald &
        Wetsel (reference/physics.md §6). The surface temperature rise, and so
        the OA pressure, scales with the energy absorbed in that layer divided by
        the thermal effusivity. A clear solid absorbs almost nothing within a
        micrometre of its surface, so its OA is negligible.
        """
        diffusivity = self.thermal_conductivity / (self.density * self.heat_capacity)
        layer = np.sqrt(diffusivity / (np.pi * frequency))
        absorbed = (1.0 - self.optical_reflectance) * -np.expm1(
            -self.optical_absorption * layer
        )
        return absorbed / self.thermal_effusivity

    def reflection_coefficient(self, frequency):
        """Pressure reflection coefficient at normal incidence from air.

        Solids use the transmission-line (layer) model: a plate of the given
        thickness between air half-spaces, or a half-space when ``thickness`` is
        ``None``. Porous open-cell targets use the rigid-frame high-frequency
        limit of the Johnson–Champoux–Allard model, ``Z_c = Z_air √α∞ / φ``
        (reference/physics.md §5).

        Parameters
        ----------
        frequency : array-like
            Frequency in Hz.

        Returns
        -------
        r : ndarray of complex
        """
        f = np.asarray(frequency, dtype=float)
        if self.porosity > 0:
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
        return (z_in - AIR_IMPEDANCE) / (z_in + AIR_IMPEDANCE)


def _catalogue():
    # Sources: reference/physics.md §4 (density, sound speed) and standard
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
        # Calibration rig and household objects (issue #4). Pencil lead is a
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
    ]  # fmt: skip
    return {m.name: m for m in entries}


MATERIALS = _catalogue()


def get_material(material):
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

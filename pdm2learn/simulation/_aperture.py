"""A spherically focused annular aperture: the beam computed from the geometry.

The 90° parabolic mirror folds and focuses the ring transducer's (and the
transmitter's) collimated beam; its equivalent is a spherical cap of radius of
curvature ``focal_length`` centred on the focus, every patch of which is one
focal length from the focus (O'Neil 1949). The cap is cut into patches of
about ``element_size``; each radiates or receives as a point source
``exp(-ikR)/(2πR)`` times its area, the discretised Rayleigh integral, so the
transfer function of a path is a sum over patch pairs (Stepanishen 1971;
Jensen & Svendsen 1992, Field II). Everything that a formula beam must be told
— amplitude roll-off off focus, its frequency dependence, the lateral profile,
the delay bias of the pulse, near-field dips — follows from these sums.

Three propagation geometries (``docs/physics.md`` gives the equations):

* **OA**: laser-heated patches of the target (a Gaussian spot on the actual
  surface) radiate to every receive patch: one-way, one ``ik``.
* **US from a plane**: image method. Every transmit patch is mirrored in the
  plane; the echo is the image aperture's field integrated over the receive
  cap, path ``|receive − image(transmit)|``: one ``ik``.
* **US from a wire**: Kirchhoff (physical-optics) integral over the wire's half
  facing the sensor: the incident field of the transmit cap, re-radiated by
  every surface patch with the obliquity of its normal, received on the cap:
  two ``ik``.
"""

from dataclasses import dataclass
from functools import lru_cache, wraps

import numpy as np
from threadpoolctl import ThreadpoolController

from pdm2learn.simulation._paths import (
    PathResponse,
    convolve_rows,
    deposit,
    deposit_rows,
)
from pdm2learn.simulation._targets import (
    Target,
    laser_sources,
    reflect,
    signed_height,
    wire_patches,
)

__all__ = ["FocusedAperture"]

_CACHE_SIZE = 4096  # distinct geometries kept (a wire scan's positions)
_WIRE_MARGIN = 2.0  # mm of wire beyond the beam's geometric footprint


@dataclass(frozen=True)
class FocusedAperture:
    """Spherically focused annular transmit and receive apertures.

    Pass one to :class:`VirtualSensor` (``aperture=FocusedAperture()``) to
    compute every OA and US arrival from the geometry instead of the formula
    beams. Lengths are in mm; distances along the beam axis are measured from
    the apex of the equivalent cap (the parabolic mirror).

    Parameters
    ----------
    focal_length : float, default=10.0
        Radius of curvature of the equivalent cap, i.e. the focal distance.
    receive_outer_radius, receive_inner_radius : float, default=4.5, 0.75
        Radii of the ring transducer's aperture as seen through the mirror.
    transmit_outer_radius, transmit_inner_radius : float, default=4.5, 0.75
        Radii of the optoacoustic transmitter's aperture (the paper's 9 mm
        disc with its 1.5 mm laser hole).
    laser_spot_radius : float, default=0.1
        1/e² radius of the laser fluence on the target at the focus.
    laser_beam_radius : float, default=0.75
        Radius of the laser beam at the mirror (it passes the transmitter's
        hole); the mirror focuses it too, so the spot grows away from focus
        as ``w(d) = √(w₀² + (r_L (d − F)/F)²)``.
    element_size : float, default=0.25
        Patch size of the caps.
    surface_step : float, default=0.1
        Patch size on a wire's surface (and the largest laser-ray pitch).
    path_step : float, default=0.004
        Bin width of the path-length histograms (11.6 ns at 344 m/s).

    Notes
    -----
    :meth:`oa_paths` and :meth:`us_paths` take a target as the tuple
    ``(distance, tilt_x, tilt_y, offset_x, offset_y, wire_radius, wire_angle)``
    (``wire_radius`` 0 for a plane), the per-shot geometry of
    :meth:`VirtualSensor.acquire`; their results are cached per geometry.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.simulation import FocusedAperture, VirtualSensor
    >>> sensor = VirtualSensor(aperture=FocusedAperture())
    >>> offsets = [0.0, 0.3, 1.5]  # a 0.7 mm wire at 10 mm, across the beam
    >>> tof_oa, tof_us = sensor.arrival_times(
    ...     [10.0] * 3, "copper", wire_radius=0.35, offset_y=offsets
    ... )
    >>> np.round(tof_us * 1e6, 2)  # one-way, µs; no echo 1.5 mm off the beam
    array([77.3 , 77.38,   nan])
    """

    focal_length: float = 10.0
    receive_outer_radius: float = 4.5
    receive_inner_radius: float = 0.75
    transmit_outer_radius: float = 4.5
    transmit_inner_radius: float = 0.75
    laser_spot_radius: float = 0.1
    laser_beam_radius: float = 0.75
    element_size: float = 0.25
    surface_step: float = 0.1
    path_step: float = 0.004

    def check(self) -> None:
        """Raise ValueError unless the geometry is a valid focused aperture."""
        sizes = {
            "focal_length": self.focal_length,
            "element_size": self.element_size,
            "surface_step": self.surface_step,
            "path_step": self.path_step,
            "laser_spot_radius": self.laser_spot_radius,
        }
        for name, value in sizes.items():
            if not (np.isfinite(value) and value > 0):
                raise ValueError(
                    f"FocusedAperture.{name} must be > 0 mm, got {value!r}."
                )
        if not self.laser_beam_radius >= 0:
            raise ValueError(
                "FocusedAperture.laser_beam_radius must be >= 0 mm, got "
                f"{self.laser_beam_radius!r}."
            )
        for side in ("receive", "transmit"):
            inner = getattr(self, f"{side}_inner_radius")
            outer = getattr(self, f"{side}_outer_radius")
            if not 0 <= inner < outer < self.focal_length:
                raise ValueError(
                    f"FocusedAperture needs 0 <= {side}_inner_radius < "
                    f"{side}_outer_radius < focal_length, got {inner!r}, {outer!r}, "
                    f"{self.focal_length!r} mm."
                )

    @property
    def depth(self):
        """Axial depth (sag) of the larger cap's rim in mm: targets must be beyond."""
        r = max(self.receive_outer_radius, self.transmit_outer_radius)
        return self.focal_length - np.sqrt(self.focal_length**2 - r**2)

    def spot_radius(self, distance) -> np.ndarray:
        """1/e² radius of the laser spot in mm at a distance in mm."""
        defocus = self.laser_beam_radius * (distance - self.focal_length)
        return np.hypot(self.laser_spot_radius, defocus / self.focal_length)

    def receive_elements(self) -> tuple:
        """Receive patches: positions (n, 3) in mm and areas (n,) in mm²."""
        return _cap(
            self.focal_length,
            self.receive_inner_radius,
            self.receive_outer_radius,
            self.element_size,
        )

    def transmit_elements(self) -> tuple:
        """Transmit patches: positions (n, 3) in mm and areas (n,) in mm²."""
        return _cap(
            self.focal_length,
            self.transmit_inner_radius,
            self.transmit_outer_radius,
            self.element_size,
        )

    def oa_paths(self, target) -> PathResponse:
        """Path histogram of the optoacoustic arrival from ``target`` to the ring.

        Weights are absorbed-energy fraction × receive area / path; the
        internal path behind the mirror is not included.
        """
        return _oa_paths(self, Target(*target))

    def us_paths(self, target) -> PathResponse:
        """Path histogram of the pulse-echo from ``target`` (transmit → receive)."""
        return _us_paths(self, Target(*target))

    def point_paths(self, point) -> PathResponse:
        """Path histogram of a point source of unit strength at ``point`` (mm)."""
        x_r, w_r = self.receive_elements()
        r = np.linalg.norm(x_r - np.asarray(point, dtype=float), axis=1)
        return deposit(r, w_r / r, self.path_step, derivatives=1)


@lru_cache(maxsize=1)
def _threads():
    return ThreadpoolController()


def _single_threaded(function):
    """Run ``function`` with one BLAS thread.

    Its products are thin (rank 4–5): splitting them over threads costs more
    in start-up than it saves, and on a busy machine several times more.
    """

    @wraps(function)
    def wrapper(*args):
        with _threads().limit(limits=1, user_api="blas"):
            return function(*args)

    return wrapper


@lru_cache(maxsize=16)
def _cap(focal_length, inner, outer, size):
    """Patches of a spherical cap of radius ``focal_length`` centred on the focus.

    Rings of equal radial width; each ring is cut into near-square patches,
    rotated by an irrational fraction of a patch from ring to ring so that no
    two rings line up (regular grids radiate spurious grating lobes).
    """
    n_rings = max(1, int(np.ceil((outer - inner) / size)))
    edges = np.linspace(inner, outer, n_rings + 1)
    points, areas = [], []
    for k in range(n_rings):
        rho = 0.5 * (edges[k] + edges[k + 1])
        n_phi = max(6, int(np.ceil(2 * np.pi * rho / size)))
        phi = 2 * np.pi * (np.arange(n_phi) + 0.618 * k) / n_phi
        sag = focal_length - np.sqrt(focal_length**2 - rho**2)
        points.append(
            np.column_stack(
                [rho * np.cos(phi), rho * np.sin(phi), np.full(n_phi, sag)]
            )
        )
        # ring area on the sphere: the flat annulus times sec(slope)
        ring = np.pi * (edges[k + 1] ** 2 - edges[k] ** 2)
        slope = focal_length / np.sqrt(focal_length**2 - rho**2)
        areas.append(np.full(n_phi, ring * slope / n_phi))
    return np.concatenate(points), np.concatenate(areas)


def _distances(a, b):
    """Distances (n_a, n_b) in mm between point sets, by one matrix product.

    ``|a − b|² = |a|² + |b|² − 2 a·b`` as a single product of augmented
    matrices; in float64 the cancellation costs < 1e-12 mm at these sizes.
    """
    left = np.column_stack([a, (a * a).sum(1), np.ones(len(a))])
    right = np.column_stack([-2.0 * b, np.ones(len(b)), (b * b).sum(1)])
    r = left @ right.T
    np.maximum(r, 0.0, out=r)
    return np.sqrt(r, out=r)


def _facing(points, normals, elements):
    """``n_s · (x_e − x_s)`` (n_s, n_e) in mm, by one matrix product."""
    left = np.column_stack([normals, -(normals * points).sum(1)])
    return left @ np.column_stack([elements, np.ones(len(elements))]).T


def _check_clear(aperture, target, points):
    """A plane target must lie wholly beyond the caps."""
    if np.any(signed_height(target, points) >= 0):
        raise ValueError(
            f"The target at distance={target.distance!r} mm (tilt_x="
            f"{target.tilt_x!r}, tilt_y={target.tilt_y!r} rad) cuts into the "
            f"aperture, whose rim lies {aperture.depth:.2f} mm deep: move it "
            "further away or tilt it less."
        )


@lru_cache(maxsize=_CACHE_SIZE)
@_single_threaded
def _oa_paths(aperture, target):
    spot = aperture.spot_radius(target.axis_hit())
    step = min(spot / 2.5, aperture.surface_step)
    sources, normals, energy = laser_sources(target, spot, step)
    x_r, w_r = aperture.receive_elements()
    if not target.is_wire:
        _check_clear(aperture, target, x_r)
    if sources.shape[0] == 0:  # the spot misses the wire: no optoacoustic source
        return PathResponse(target.distance, aperture.path_step, np.zeros(1), 1)
    r = _distances(sources, x_r)
    # a patch of a curved surface radiates only to the side it faces
    facing = _facing(sources, normals, x_r) > 0
    return deposit(r, energy[:, None] * w_r / r * facing, aperture.path_step, 1)


@lru_cache(maxsize=_CACHE_SIZE)
@_single_threaded
def _us_paths(aperture, target):
    x_t, w_t = aperture.transmit_elements()
    x_r, w_r = aperture.receive_elements()
    if target.is_wire:
        return _wire_echo(aperture, target, (x_t, w_t), (x_r, w_r))
    _check_clear(aperture, target, x_t)
    _check_clear(aperture, target, x_r)
    images = reflect(target, x_t)
    r = _distances(images, x_r)
    return deposit(r, w_t[:, None] * w_r / r, aperture.path_step, 1)


def _one_way_rows(patches, normals, elements, step):
    """Per-patch histograms of paths to the cap, weighted by √(obliquity)/R.

    The Kirchhoff obliquity cos θ of a pulse-echo pair is split as
    √(cos θ_in · cos θ_out), which keeps the model reciprocal and lets the
    transmit and receive sums factorise per patch; it equals the usual
    backscatter obliquity where the two angles coincide (the specular point).
    """
    x_e, w_e = elements
    r = _distances(patches, x_e)
    weight = _facing(patches, normals, x_e)  # then, in place, w_e √max(cos θ, 0)/R
    weight /= r
    np.maximum(weight, 0.0, out=weight)
    np.sqrt(weight, out=weight)
    weight *= w_e
    weight /= r
    return deposit_rows(r, weight, step)


def _wire_echo(aperture, target, transmit, receive):
    f = aperture.focal_length
    rim = max(aperture.transmit_outer_radius, aperture.receive_outer_radius)
    footprint = rim * abs(target.distance - f) / f
    patches, normals, areas = wire_patches(
        target, footprint + _WIRE_MARGIN, aperture.surface_step
    )
    rows_t = _one_way_rows(patches, normals, transmit, aperture.path_step)
    same = (
        aperture.transmit_inner_radius == aperture.receive_inner_radius
        and aperture.transmit_outer_radius == aperture.receive_outer_radius
    )
    rows_r = rows_t if same else _one_way_rows(
        patches, normals, receive, aperture.path_step
    )
    # Kirchhoff: p_s = (1/2π) ∫ p_i · ik cos θ e^{-ikR}/R dS for a rigid surface.
    return convolve_rows(
        rows_t, rows_r, areas / (2 * np.pi), aperture.path_step, derivatives=2
    )

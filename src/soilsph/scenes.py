"""What each scene needs beyond its parameters: its particles, its exact solution, and
the region over which its error is reported.  The numbers themselves live in the
scenario; this module only knows how the paper's two scenes are posed.
"""

from __future__ import annotations

import numpy as np

from . import exact
from .engine import geometry
from .engine.kernels import KERNELS
from .scenario import Cylinder, Rod

#: The rod's error is reported within one source width of its centre (|x| <= 2a: the
#: paper's |x| <= 1 m); the cylinder's within two source diameters (r <= 4R: 2 m).
ROD_ERROR_HALF_WIDTHS = 2.0
CYLINDER_ERROR_RADII = 4.0


def far_depth(scenario: Rod | Cylinder) -> float:
    """Depth of the held layer: one full kernel support, m."""
    p = scenario.particles
    return KERNELS[p.kernel].support * p.smoothing_ratio * p.spacing


def build_particles(scenario: Rod | Cylinder) -> geometry.Particles:
    p, src = scenario.particles, scenario.source
    depth = far_depth(scenario)
    if isinstance(scenario, Rod):
        return geometry.line(p.spacing, scenario.domain.half_length, depth, src.half_width, src.rule)
    build = geometry.PLANE_ARRANGEMENTS[p.arrangement]
    return build(p.spacing, scenario.domain.radius, depth, src.radius, src.rule)


def boundary_radius(scenario: Cylinder, particles: geometry.Particles) -> float:
    """Where the held layer imposes the initial state: its first particles sit about half
    a spacing outside the domain radius (exactly so on the annular arrangement)."""
    return scenario.domain.radius + 0.5 * particles.spacing


def exact_solution(scenario: Rod | Cylinder, where: np.ndarray, t: float, boundary: float | None = None):
    """Exact theta (K) and w (or None) at time t, at positions ``where`` (x on the rod, m;
    r on the cylinder, m, in the disk held at its initial state at ``boundary``, m)."""
    m, src = scenario.material, scenario.source
    if isinstance(scenario, Rod):
        return exact.rod_temperature_rise(where, t, diffusivity=m.thermal_diffusivity, half_width=src.half_width,
                                          strength=src.strength), None
    theta = exact.finite_cylinder_temperature_rise(where, t, diffusivity=m.thermal_diffusivity, radius=src.radius,
                                                   strength=src.strength, boundary_radius=boundary)
    w = exact.finite_cylinder_moisture_change(
        where, t, thermal_diffusivity=m.thermal_diffusivity, moisture_diffusivity=m.moisture_diffusivity,
        thermal_moisture_diffusivity=m.thermal_moisture_diffusivity, radius=src.radius, strength=src.strength,
        boundary_radius=boundary)
    return theta, w


def exact_fields(scenario: Rod | Cylinder, particles: geometry.Particles, t: float):
    """Exact theta (K) and w (or None) at the domain particles at time t.

    The rod: the paper's unbounded-line integral.  The cylinder: the disk held at its
    initial state at ``boundary_radius`` (Fourier-Bessel), which is the problem the
    particles pose; it equals the unbounded-plane solution until heat reaches the edge.
    """
    n = particles.n_inner
    if isinstance(scenario, Rod):
        return exact_solution(scenario, particles.position[:n, 0], t)
    return exact_solution(scenario, particles.radius[:n], t, boundary_radius(scenario, particles))


def error_region(scenario: Rod | Cylinder, particles: geometry.Particles) -> np.ndarray:
    r = particles.radius[: particles.n_inner]
    if isinstance(scenario, Rod):
        return r <= ROD_ERROR_HALF_WIDTHS * scenario.source.half_width * (1 + 1e-12)
    return r <= CYLINDER_ERROR_RADII * scenario.source.radius * (1 + 1e-12)


def relative_errors(numeric: np.ndarray, reference: np.ndarray, volume: np.ndarray) -> tuple[float, float]:
    """(relative L2, relative max) error; the L2 norm is weighted by particle volume."""
    diff = numeric - reference
    ref_l2 = np.sqrt(np.sum(volume * reference**2))
    ref_max = np.max(np.abs(reference), initial=0.0)
    l2 = np.sqrt(np.sum(volume * diff**2)) / ref_l2 if ref_l2 > 0 else np.sqrt(np.sum(volume * diff**2))
    mx = np.max(np.abs(diff), initial=0.0) / ref_max if ref_max > 0 else np.max(np.abs(diff), initial=0.0)
    return float(l2), float(mx)

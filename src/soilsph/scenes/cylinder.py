"""The cylinder (paper section 4): a cylindrical heat source in unsaturated soil, heat
and moisture, in a disk held at its initial state."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from ..engine import geometry
from ..series import bessel_mode_count
from ..materials import CylinderRegion, Initial, Material, MaterialName
from ..parameters import DomainBlock, Length, PlaneParticles, SourceBlock
from .base import MATERIALS_DOC, REGIONS_DOC, ExactWork, OneSource, Scene

#: The error is reported within two source diameters of the centre (r <= 4R: the paper's 2 m).
ERROR_RADII = 4.0
#: The first zero of J0: the slowest mode of a disk held at its edge.
_J0_FIRST_ZERO = 2.404825557695773
#: Particles per distinct radius, which the exact solution is evaluated at: a lattice's
#: symmetries repeat each about this often (docs/estimates.md); the annular rings hold
#: one radius each.
_PER_RADIUS = {"rectangular": 9.0, "staggered": 6.0}


class CylinderSource(SourceBlock):
    radius: Length = Field(description="R, m")

    @staticmethod
    def area_of(size):
        return math.pi * size * size

    size, symbol, extent = "radius", "R", "diameter 2 * radius"


class CylinderDomain(DomainBlock):
    radius: Length = Field(description="m; beyond it the soil stays at its initial state")

    size, words = "radius", "the disk"


class Cylinder(OneSource, Scene):
    """Paper section 4: a cylindrical heat source in unsaturated soil, heat and moisture."""

    material: Material
    materials: dict[MaterialName, Material] = Field(default_factory=dict, description=MATERIALS_DOC)
    regions: list[CylinderRegion] = Field(default_factory=list, description=REGIONS_DOC)
    initial: Initial
    source: CylinderSource
    domain: CylinderDomain
    particles: PlaneParticles
    scene: Literal["cylinder"]

    def domain_particles(self) -> float:
        return math.pi * (self.domain.radius / self.particles.spacing) ** 2

    def build_particles(self) -> geometry.Particles:
        p, src = self.particles, self.source
        build = geometry.PLANE_ARRANGEMENTS[p.arrangement]
        return build(p.spacing, self.domain.radius, self.far_depth(), src.radius, src.rule)

    def boundary_radius(self, spacing: float) -> float:
        """Where the held layer imposes the initial state, m: its first particles sit about
        half a spacing outside the domain radius (exactly so on the annular arrangement)."""
        return self.domain.radius + 0.5 * spacing

    def exact_solution(self, r: np.ndarray, t: float, boundary_radius: float):
        """Exact theta (K) and w (None for heat alone) at radii ``r`` (m) at time t, in the
        disk held at its initial state at ``boundary_radius`` (Fourier-Bessel); it equals
        the unbounded-plane solution until heat reaches the edge."""
        from .. import exact  # here, not above: it loads scipy, which validating a scenario does not need

        m, src = self.material.as_numbers(), self.source
        theta = exact.finite_cylinder_temperature_rise(r, t, diffusivity=m.thermal_diffusivity, radius=src.radius,
                                                       strength=src.strength, boundary_radius=boundary_radius)
        if not self.has_moisture:
            return theta, None
        w = exact.finite_cylinder_moisture_change(
            r, t, thermal_diffusivity=m.thermal_diffusivity, moisture_diffusivity=m.moisture_diffusivity,
            thermal_moisture_diffusivity=m.thermal_moisture_diffusivity, radius=src.radius, strength=src.strength,
            boundary_radius=boundary_radius)
        return theta, w

    def exact_fields(self, particles, times, progress=None):
        r, boundary = particles.radius[: particles.n_inner], self.boundary_radius(particles.spacing)
        if progress is not None:
            progress.total = (progress.total or 0) + len(times) * r.size
        fields = []
        for t in times:
            fields.append(self.steady_solution(r, boundary) if np.isinf(t) else self.exact_solution(r, t, boundary))
            if progress is not None:
                progress.update(r.size)
        theta = np.array([f[0] for f in fields]).reshape(len(times), r.size)
        w = None if not self.has_moisture else np.array([f[1] for f in fields]).reshape(len(times), r.size)
        return theta, w

    def has_exact(self) -> bool:
        """Uniform ground at any time; concentric rings of materials at steady state, where
        no ring's edge cuts the source; none where the properties depend on the state."""
        if not self.is_linear:
            return False
        if not self.regions:
            return True
        steady = np.isinf(self.time.span)
        return steady and min(self._ring_radii(np.inf)) >= self.source.radius

    def _ring_radii(self, boundary: float) -> list[float]:
        """Every radius at which the material may change, below ``boundary``: the regions'
        edges (all centred on the source)."""
        edges = []
        for region in self.regions:
            shape = region.shape
            edges += [shape.radius] if hasattr(shape, "radius") else [shape.inner, shape.outer]
        return sorted(r for r in set(edges) if 0.0 < r < boundary) or [boundary]

    def steady_solution(self, r: np.ndarray, boundary_radius: float):
        """theta (K) and w (None for heat alone) as t -> infinity at radii ``r`` (m), the disk
        held from ``boundary_radius`` on, in the rings of materials the regions make
        (``exact.composite_cylinder_steady_rise``; uniform ground is one ring)."""
        from .. import exact  # here, not above: it loads scipy

        src = self.source
        edges = [e for e in self._ring_radii(boundary_radius) if e > src.radius and e < boundary_radius]
        radii = np.array([src.radius, *edges, boundary_radius])
        middle = np.concatenate([[0.5 * src.radius], 0.5 * (radii[:-1] + radii[1:])])
        materials = [self.material_list()[k].as_numbers() for k in self.material_index(middle, np.zeros_like(middle))]
        capacity = materials[0].heat_capacity if materials[0].has_capacity else 1.0
        power = src.strength * capacity * math.pi * src.radius**2
        k = [m.conductivity if m.has_capacity else m.thermal_diffusivity for m in materials]
        theta = exact.composite_cylinder_steady_rise(r, power=power, radii=radii, conductivities=k)
        if not self.has_moisture:
            return theta, None
        w = exact.composite_cylinder_steady_moisture_change(
            r, power=power, radii=radii, conductivities=k,
            moisture_diffusivities=[m.moisture_diffusivity for m in materials],
            thermal_moisture_diffusivities=[m.thermal_moisture_diffusivity for m in materials])
        return theta, w

    def error_region(self, particles):
        r = particles.radius[: particles.n_inner]
        return r <= ERROR_RADII * self.source.radius * (1 + 1e-12)

    def error_region_label(self) -> str:
        return "r <= %g m" % (ERROR_RADII * self.source.radius)

    def result_attrs(self, particles):
        return {"exact_boundary_radius": float(self.boundary_radius(particles.spacing))}

    def particle_counts(self, depth):
        spacing, outer = self.particles.spacing, depth + 1.0
        if self.particles.arrangement == "annular":  # geometry.annular rounds the spacing, then adds whole rings
            rings = self.source.radius / spacing
            spacing = self.source.radius / max(1, round(rings)) if rings < 1e15 else spacing
            outer = math.ceil(depth) + 1.0
        r = self.domain.radius / spacing
        return math.pi * r * r, math.pi * outer * (2.0 * r + outer), spacing

    def patch(self, spacing, radius, depth):
        return geometry.PLANE_ARRANGEMENTS[self.particles.arrangement](spacing, radius, depth, spacing, "centre")

    def held_slowest_rate(self, spacing):
        return (_J0_FIRST_ZERO / (self.domain.radius + 0.5 * spacing)) ** 2

    def exact_work(self):
        """The Fourier-Bessel series of soilsph.exact: at each output, three (theta, and
        theta at lambda and D_w for w), each finding the distinct radii among the particles'
        (a radius sorted each) and summing over them the modes it keeps (``bessel_mode_count``),
        once its modules are loaded; held, the fields and their copies and one block of mode
        values."""
        n, _, spacing = self.particle_counts(0.0)
        p, m = self.particles, self.material.as_numbers()
        if not np.isfinite(self.time.span):  # the steady state: piecewise logarithms
            return ExactWork({"modules": 1.0, "closed_form": 2.0 * n}, held=4.0 * n)
        radii = self.domain.radius / spacing if p.arrangement == "annular" else n / _PER_RADIUS[p.arrangement]
        b = self.boundary_radius(spacing)
        each = (m.thermal_diffusivity, m.thermal_diffusivity, m.moisture_diffusivity) if self.has_moisture else \
            (m.thermal_diffusivity,)
        terms = sum(radii * bessel_mode_count(b, k, t) for t in self.time.outputs for k in each)
        outputs = len(self.time.outputs)
        return ExactWork({"modules": 1.0, "bessel_term": terms, "radius_sorted": 3.0 * outputs * n},
                         held=4.0 * n * outputs + 2.0 * min(terms / outputs / 3, 1 << 22))

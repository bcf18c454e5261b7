"""The rod (paper section 3.3): a heated stretch of an unbounded line, temperature only."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from ..engine import geometry
from ..materials import MaterialName, RodRegion
from ..parameters import DomainBlock, Length, LineParticles, SourceBlock, ThermalInitial, ThermalMaterial
from .base import MATERIALS_DOC, REGIONS_DOC, ExactWork, OneSource, Scene

#: The error is reported within one source width of the centre (|x| <= 2a: the paper's |x| <= 1 m).
ERROR_HALF_WIDTHS = 2.0
#: Figure 5 shows the line out to three source half widths each side (the paper's 1.5 m).
FIGURE_HALF_WIDTHS = 3.0


class RodSource(SourceBlock):
    half_width: Length = Field(description="a, m: the source fills -a < x < a")

    size, symbol, extent = "half_width", "a", "width 2 * half_width"

    @staticmethod
    def area_of(size):
        return 2.0 * size  # m: a line's source is a length


class RodDomain(DomainBlock):
    half_length: Length = Field(description="m; beyond +-half_length the line stays at T0")

    size, words = "half_length", "the line"


class Rod(OneSource, Scene):
    """Paper section 3.3: a heated stretch of an unbounded line, temperature only."""

    scene: Literal["rod"]
    material: ThermalMaterial
    materials: dict[MaterialName, ThermalMaterial] = Field(default_factory=dict, description=MATERIALS_DOC)
    regions: list[RodRegion] = Field(default_factory=list, description=REGIONS_DOC)
    initial: ThermalInitial
    source: RodSource
    domain: RodDomain
    particles: LineParticles

    def domain_particles(self) -> float:
        return 2 * self.domain.half_length / self.particles.spacing

    @property
    def figure_half_width(self) -> float:
        """How far each side of the centre figure 5 shows the line, m."""
        return FIGURE_HALF_WIDTHS * self.source.half_width

    def build_particles(self) -> geometry.Particles:
        p, src = self.particles, self.source
        return geometry.line(p.spacing, self.domain.half_length, self.far_depth(), src.half_width, src.rule)

    def exact_solution(self, x: np.ndarray, t: float, boundary: float | None = None) -> np.ndarray:
        """Exact temperature rise, K, at positions ``x`` (m) at time t: the paper's
        unbounded-line integral; at t = infinity, the steady state of the line held from
        ``boundary`` (m) on."""
        from .. import exact  # here, not above: it loads scipy, which validating a scenario does not need

        m, src = self.material.as_numbers(), self.source
        if np.isinf(t):
            return exact.rod_steady_temperature_rise(x, diffusivity=m.thermal_diffusivity, half_width=src.half_width,
                                                     strength=src.strength, boundary=boundary)
        return exact.rod_temperature_rise(x, t, diffusivity=m.thermal_diffusivity, half_width=src.half_width,
                                          strength=src.strength)

    @staticmethod
    def boundary(particles: geometry.Particles) -> float:
        """Where the held ends hold the initial state, m: half a spacing beyond the last
        particle of the line, between it and the first held one."""
        return float(np.max(np.abs(particles.position[: particles.n_inner, 0]))) + 0.5 * particles.spacing

    def exact_fields(self, particles, times, progress=None):
        x, b = particles.position[: particles.n_inner, 0], self.boundary(particles)
        return np.array([self.exact_solution(x, t, b) for t in times]).reshape(len(times), x.size), None

    def error_region(self, particles):
        r = particles.radius[: particles.n_inner]
        return r <= ERROR_HALF_WIDTHS * self.source.half_width * (1 + 1e-12)

    def error_region_label(self) -> str:
        return "|x| <= %g m" % (ERROR_HALF_WIDTHS * self.source.half_width)

    def particle_counts(self, depth):
        return 2.0 * self.domain.half_length / self.particles.spacing + 1.0, 2.0 * (depth + 1.0), self.particles.spacing

    def patch(self, spacing, radius, depth):
        return geometry.line(spacing, radius, depth, spacing, "centre")

    def held_slowest_rate(self, spacing):
        return (math.pi / (2.0 * self.domain.half_length + spacing)) ** 2

    def exact_work(self):
        """The closed form at each particle and output, once its module is loaded; the
        field and its copy held."""
        values = self.particle_counts(0.0)[0] * len(self.time.times)
        return ExactWork({"modules": 1.0, "closed_form": values}, held=2.0 * values)

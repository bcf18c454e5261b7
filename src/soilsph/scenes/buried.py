"""Buried sources: several disk sources at depth below a ground surface, each
with a load that may change in time, heat and moisture, in a rectangle of soil whose
edges are held at the initial state or insulated.

The edges are mirrors (``engine.geometry.mirrored_rectangle``): each lies exactly on its
declared line, and the exact solution is the image sum of ``soilsph.images`` over the
same mirrors, with Duhamel's sum over each load's steps.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import BeforeValidator, Field, PrivateAttr, model_validator

from ..engine import geometry
from ..parameters import EDGE_DOC, POWER_DOC, EdgeKind, FieldProblem, \
    Length, Load, LoadSchedule, Model, ParticleBlock, Position, PowerLoad, WithAlternatives, disk_area, load_schedule, \
    shown
from ..materials import BuriedRegion, Initial, Material, MaterialName
from ..methods import INTEGRATORS
from ..rectangle import DISK_RULE, EDGE_SIGN, REACH, Rectangle
from .base import MATERIALS_DOC, REGIONS_DOC, ExactWork, Scene, check_count, check_resolved, powers_as_strengths

#: The steady state's cost at a point for one source, in the closed form's units
#: (``budget.EXACT_SECONDS``): the strip's Green's function and its images across it.
STEADY_TERMS = 10.0

#: Schedules may repeat; beyond this many load changes before time.end a run lands on
#: more change points (and a Krylov run superposes more shifted responses) than a
#: scenario means.
MAX_CHANGES = 1_000_000


class BuriedSource(WithAlternatives):
    forms = (("strength",), ("power",))

    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="the source's label in results (letters, digits, _ . -)")
    x: Position = Field(description="m, across the soil; 0 is the middle")
    depth: Position = Field(description="m, of the centre below the surface")
    radius: Length = Field(description="R, m")
    strength: Load = Field(description="phi, K/s: a number, or {schedule: [[t_start, phi], ...], period: s}; "
                                        "or give power")
    power: PowerLoad | None = Field(None, description=f"{POWER_DOC}; a number or a schedule, as strength")

    @property
    def y(self) -> float:
        return -self.depth

    @property
    def schedule(self):
        """The strength as a ``soilsph.schedule.Schedule``."""
        return load_schedule(self.strength)


class BuriedDomain(Model):
    half_width: Length = Field(description="m: the soil is -half_width <= x <= half_width")
    depth: Length = Field(description="m: the soil is -depth <= y <= 0, the surface at y = 0")


def _rectangular_only(value: object) -> object:
    if isinstance(value, str) and value != "rectangular":
        raise ValueError(f"{value} is not available in a buried scene: the rectangle's mirror edges need a square "
                         "lattice of whole cells, and the staggered rows put particles on the side edges "
                         "(the annular rings fit no rectangle); use rectangular")
    return value


class BuriedParticles(ParticleBlock):
    arrangement: Annotated[Literal["rectangular"], BeforeValidator(_rectangular_only)] = Field(
        "rectangular", description="rectangular: a square lattice of whole cells filling the rectangle")
    dimension: ClassVar[int] = 2


def _common_measure(a: float, b: float) -> float:
    """The largest length that a and b are both whole multiples of (to 1e-9), m."""
    fa, fb = (Fraction(v).limit_denominator(10**9) for v in (a, b))
    return float(Fraction(math.gcd(fa.numerator * fb.denominator, fb.numerator * fa.denominator),
                          fa.denominator * fb.denominator))


def _whole(count: float) -> bool:
    return round(count) >= 1 and abs(count - round(count)) <= 1e-9 * count


def _nearest_spacings(measure: float, spacing: float) -> list[float]:
    """The spacings measure / k nearest ``spacing``, one finer and one coarser, among those
    a message can print exactly (four significant digits)."""
    def printable(s):
        return abs(float(shown(s)) / s - 1.0) < 1e-12

    k0 = measure / spacing
    finer = (measure / k for k in range(math.ceil(k0), math.ceil(k0) + 100000) if printable(measure / k))
    coarser = (measure / k for k in range(math.floor(k0), max(0, math.floor(k0) - 100000), -1)
               if printable(measure / k))
    return [s for s in (next(coarser, None), next(finer, None)) if s is not None]


class Buried(Scene):
    """Several disk sources below a ground surface, with loads that change in time."""

    scene: Literal["buried"]
    _transform: object = PrivateAttr(default=None)  # kirchhoff.Transform, once asked for
    material: Material
    materials: dict[MaterialName, Material] = Field(default_factory=dict, description=MATERIALS_DOC)
    regions: list[BuriedRegion] = Field(default_factory=list, description=REGIONS_DOC)
    initial: Initial
    surface: EdgeKind = Field(description=f"the edge y = 0. {EDGE_DOC}")
    domain: BuriedDomain
    sides: EdgeKind = Field(description=f"the edges x = -+half_width and y = -depth. {EDGE_DOC}")
    sources: list[BuriedSource] = Field(min_length=1, max_length=100)
    particles: BuriedParticles

    # -- checks ----------------------------------------------------------------------------

    @model_validator(mode="before")
    @classmethod
    def _powers(cls, data):
        def centre(given):
            x, depth = given.get("x"), given.get("depth")
            numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, depth))
            return (x, -depth) if numbers else None

        return powers_as_strengths(data, "sources", lambda given: disk_area(given.get("radius")), BuriedRegion, centre)

    @model_validator(mode="after")
    def _sources_fit(self):
        d = self.domain
        for k, s in enumerate(self.sources):
            where = f"sources.{k}"
            if s.depth <= 0:
                raise FieldProblem(f"{where}.depth", f"{shown(s.depth)} m puts {s.name} at or above the surface: "
                                                     "depth is measured down from it and must be positive")
            if s.depth < s.radius:
                raise FieldProblem(f"{where}.depth", f"{s.name} (radius {shown(s.radius)} m) crosses the surface: "
                                                     f"its depth must be at least {shown(s.radius, 'up')} m")
            if s.depth + s.radius > d.depth:
                raise FieldProblem(f"{where}.depth", f"{s.name} reaches below domain.depth = {shown(d.depth)} m: "
                                                     f"its depth must be at most {shown(d.depth - s.radius, 'down')} m")
            if abs(s.x) + s.radius > d.half_width:
                raise FieldProblem(f"{where}.x", f"{s.name} (radius {shown(s.radius)} m) crosses a side edge: "
                                                 f"|x| must be at most {shown(d.half_width - s.radius, 'down')} m")
            for j, other in enumerate(self.sources[:k]):
                if s.name == other.name:
                    raise FieldProblem(f"{where}.name", f"{s.name} is already the name of sources.{j}")
                gap = math.hypot(s.x - other.x, s.depth - other.depth)
                if gap < (s.radius + other.radius) * (1 - 1e-12):
                    raise FieldProblem(where, f"{s.name} overlaps sources.{j} ({other.name}): their centres are "
                                              f"{shown(gap)} m apart, less than the sum of their radii "
                                              f"{shown(s.radius + other.radius)} m")
            if isinstance(s.strength, LoadSchedule) and not INTEGRATORS[self.time.integrator].has_outputs:
                raise FieldProblem(f"{where}.strength", f"{self.time.integrator} solves for t -> infinity, which a load "
                                                        "that changes in time never reaches: give a constant strength "
                                                        "or power")
            if isinstance(s.strength, LoadSchedule) and s.strength.period is not None:
                changes = len(s.strength.schedule) * self.time.end / s.strength.period
                if changes > MAX_CHANGES:
                    raise FieldProblem(f"{where}.strength.period", f"the load changes about {shown(changes)} times "
                                       f"before time.end, more than {MAX_CHANGES:.0e}")
        return self

    @model_validator(mode="after")
    def _steady_has_a_held_edge(self):
        if not INTEGRATORS[self.time.integrator].has_outputs and self.surface == self.sides == "insulated":
            raise FieldProblem("sides", f"with every edge insulated the ground keeps all the heat it is given: there "
                                        f"is no steady state for {self.time.integrator} to solve for; hold the "
                                        "surface or the sides")
        return self

    @model_validator(mode="after")
    def _particles_fit(self):
        p, d = self.particles, self.domain
        width, spacing = 2.0 * d.half_width, p.spacing
        if not (_whole(width / spacing) and _whole(d.depth / spacing)):
            measure = _common_measure(width, d.depth)
            nearest = " or ".join(shown(s) for s in _nearest_spacings(measure, spacing))
            raise FieldProblem("particles.spacing", (
                f"{shown(spacing)} m does not fill the soil (2 * half_width = {shown(width)} m by depth = "
                f"{shown(d.depth)} m) with whole cells ({shown(width / spacing)} by {shown(d.depth / spacing)}): "
                f"the spacing must be {shown(measure)} m / k for a whole number k" + (f", e.g. {nearest} m" if nearest
                                                                                        else "")))
        smallest = min(self.sources, key=lambda s: s.radius)
        k = self.sources.index(smallest)
        check_resolved(f"sources.{k} ({smallest.name}, diameter {shown(2.0 * smallest.radius)} m)",
                       2.0 * smallest.radius, spacing)
        reach = self.far_depth()
        for name, size in (("domain.half_width", width), ("domain.depth", d.depth)):
            if size < reach:  # images of images would be needed
                raise FieldProblem(name, f"the soil is {shown(size)} m across, less than the kernel's reach "
                                         f"{shown(reach)} m")
        check_count(width * d.depth / spacing / spacing, "the rectangle", spacing)
        return self

    # -- what the rest asks ----------------------------------------------------------------

    @property
    def source_width(self) -> float:
        """The length the sources are resolved against: the smallest radius, m."""
        return min(s.radius for s in self.sources)

    source_symbol: ClassVar[str] = "R"

    def edge_signs(self) -> dict[str, float]:
        side = EDGE_SIGN[self.sides]
        return {"top": EDGE_SIGN[self.surface], "bottom": side, "left": side, "right": side}

    def build_particles(self) -> geometry.Particles:
        d = self.domain
        return geometry.mirrored_rectangle(self.particles.spacing, d.half_width, d.depth, self.far_depth(),
                                           self.edge_signs(), [(s.x, s.y, s.radius) for s in self.sources],
                                           "volume_fraction")

    def _loads(self, particles) -> tuple[list, list]:
        """(patterns, schedules): the sources grouped by schedule, so that the Krylov
        integrator builds one basis per distinct load, not per source; a constant
        strength goes into its pattern, with the unit schedule."""
        from ..schedule import Schedule

        groups: dict = {}
        for s, fraction in zip(self.sources, particles.source_fraction):
            fraction = fraction * self.capacity_ratio(particles, s.x, s.y)
            schedule = s.schedule
            if schedule.is_constant:
                fraction, schedule = schedule.strengths[0] * fraction, Schedule.constant(1.0)
            groups[schedule] = groups.get(schedule, 0.0) + fraction
        return list(groups.values()), list(groups)

    def forcing(self, particles):
        patterns, schedules = self._loads(particles)
        if len(schedules) == 1 and schedules[0].is_constant:
            return None
        from ..engine.physics import Forcing

        return Forcing(np.array(patterns), tuple(schedules))

    def source_term(self, particles):
        forcing = self.forcing(particles)
        if forcing is None:
            return self._loads(particles)[0][0]
        return forcing.rate(0.0, np.zeros(particles.n_inner))

    def source_spread(self) -> float:
        """The source as the operator sees it, so that a disk's sharp edge adds no error of
        its own at second order (the Collatz "Mehrstellen" right-hand side).

        On the lattice L = (m2 / 2) Delta (1 + a Delta) + O(h^4), a = m4 / (12 m2)
        (``engine.stencil.moments``): L differentiates the field smoothed as by a Gaussian
        of variance 2a per axis.  The exact solution's residual in the discrete equations
        is then a Delta theta_t, smooth for t > 0, plus f_h - (1 + a Delta) f for the
        pattern f_h, which lives on the disk's edge, where f jumps (and the moisture
        equation's is a Delta w_t, with no edge term).  A cell's share of the disk is f
        smoothed by the cell, (1 + spacing^2 / 24 Delta) f, so the rest, (a - spacing^2 /
        24) Delta, is added with L itself: c = (a - spacing^2 / 24) / (m2 / 2).  The
        disk's share (``source_fraction``, and the source means) stays the cell's.
        """
        from ..engine import stencil  # here, not above: it loads numba

        p = self.particles
        m2, m4 = stencil.moments(p.kernel, p.smoothing_ratio, p.spacing, p.operator == "corrected")
        return (m4 / (12.0 * m2) - p.spacing**2 / 24.0) / (0.5 * m2)

    def independent_loads(self) -> int:
        from ..schedule import Schedule

        return len({Schedule.constant(1.0) if s.schedule.is_constant else s.schedule for s in self.sources})

    def change_points(self) -> np.ndarray:
        if not INTEGRATORS[self.time.integrator].has_outputs:
            return np.empty(0)
        return np.unique(np.concatenate([s.schedule.change_points(0.0, self.time.end) for s in self.sources]))

    def load_jumps(self) -> list[np.ndarray]:
        from ..schedule import Schedule

        loads = {Schedule.constant(1.0) if s.schedule.is_constant else s.schedule for s in self.sources}
        return [load.jumps(self.time.outputs[-1])[0] for load in loads]

    # -- the exact solution ----------------------------------------------------------------

    def _exact(self):
        from .. import images  # here, not above: it loads scipy and numba

        d = self.domain
        rectangle = images.Rectangle(d.half_width, d.depth, self.surface, self.sides)
        sources = [images.Source(s.x, s.y, s.radius, s.schedule) for s in self.sources]
        return images, rectangle, sources

    def exact_solution(self, x, y, times, progress=None):
        """Exact theta (K) and w (None for heat alone) at (x, y), m, at each of ``times``, s,
        (time, *shape) each: the image sums of every source, one pass over each source's
        images for them all; at t = infinity the steady state (``steady_images``), where
        w = -(D_T / D_w) theta."""
        if not self.is_linear:
            theta, w = self._nonlinear_steady(x, y)
            return theta[None], None if w is None else w[None]
        images, rectangle, sources = self._exact()
        m = self.material.as_numbers()
        times = np.asarray(times, dtype=float)
        shape = np.broadcast(np.asarray(x), np.asarray(y)).shape
        theta = np.empty((times.size, *shape))
        w = np.empty_like(theta) if self.has_moisture else None
        finite = np.isfinite(times)
        if finite.any() and self.has_moisture:
            theta[finite], w[finite] = images.rises_and_moisture_changes(
                x, y, times[finite], sources=sources, rectangle=rectangle, thermal_diffusivity=m.thermal_diffusivity,
                moisture_diffusivity=m.moisture_diffusivity,
                thermal_moisture_diffusivity=m.thermal_moisture_diffusivity, progress=progress)
        elif finite.any():
            theta[finite] = images.temperature_rises_at(x, y, times[finite], sources=sources, rectangle=rectangle,
                                                        diffusivities=[m.thermal_diffusivity], progress=progress)[:, 0]
        if not finite.all():
            from .. import steady_images

            capacity = m.heat_capacity if m.has_capacity else 1.0  # a diffusivity alone: C = 1, k = lambda
            steady = [steady_images.SteadySource(s.x, s.y, s.radius, s.schedule.strengths[0] * capacity * math.pi *
                                                 s.radius**2) for s in sources]
            theta[~finite] = steady_images.steady_temperature_rise(
                x, y, sources=steady, rectangle=rectangle,
                conductivity=m.conductivity if m.has_capacity else m.thermal_diffusivity)
            if w is not None:
                w[~finite] = -m.thermal_moisture_diffusivity / m.moisture_diffusivity * theta[~finite]
        return theta, w

    def has_exact(self) -> bool:
        """Uniform linear ground at any time; one material whose properties depend on its
        state at steady state (the Kirchhoff transform, ``kirchhoff``)."""
        if self.is_linear or self.regions:
            return super().has_exact()
        return bool(np.isinf(self.time.span))

    def _nonlinear_steady(self, x, y):
        """The exact steady theta and w (None for heat alone) of nonlinear ground at (x, y):
        Phi, the linear steady state of conductivity 1, through the Kirchhoff transform."""
        from .. import kirchhoff, steady_images

        _, rectangle, sources = self._exact()
        m, w0 = self.material, getattr(self.initial, "moisture", None)
        capacity = m.value_at("heat_capacity", w0)
        steady = [steady_images.SteadySource(s.x, s.y, s.radius, s.schedule.strengths[0] * capacity * math.pi *
                                             s.radius**2) for s in sources]
        phi = steady_images.steady_temperature_rise(x, y, sources=steady, rectangle=rectangle, conductivity=1.0)
        if self._transform is None or self._transform.phi[-1] < np.max(phi, initial=0.0):
            largest = float(steady_images.steady_temperature_rise(
                np.array([s.x for s in sources]), np.array([s.y for s in sources]), sources=steady,
                rectangle=rectangle, conductivity=1.0).max())
            self._transform = kirchhoff.transform(m, w0, 1.5 * max(largest, float(np.max(phi, initial=0.0))))
        theta = self._transform.rise(phi)
        water = self._transform.water_content(theta)
        return theta, None if water is None else water - w0

    def exact_fields(self, particles, times, progress=None):
        pos = particles.position[: particles.n_inner]
        return self.exact_solution(pos[:, 0], pos[:, 1], times, progress)

    def exact_source_means(self, times, progress=None) -> np.ndarray:
        """The exact theta (K, column 0) and, with moisture, w (column 1) averaged over each
        source's disk at each of ``times``, (time, fields, sources)."""
        images, _, sources = self._exact()

        def fields(x, y):
            theta, w = self.exact_solution(x, y, times, progress)
            return np.array([theta] if w is None else [theta, w])

        return images.disk_means(fields, sources).transpose(1, 0, 2)  # from (field, time, source)

    def exact_summaries(self, particles, times, progress=None) -> dict:
        means = self.exact_source_means(times, progress)
        out = {"source_temperature": means[:, 0]}
        if self.has_moisture:
            out["source_moisture"] = means[:, 1]
        return out

    def error_region(self, particles):
        return np.ones(particles.n_inner, dtype=bool)

    def error_region_label(self) -> str:
        d = self.domain
        return f"the whole soil, |x| <= {d.half_width:g} m and -{d.depth:g} m <= y <= 0"

    # -- the Dataset's extras --------------------------------------------------------------

    def result_attrs(self, particles) -> dict:
        return {"source_spread": float(self.source_spread())}

    def result_coords(self, particles) -> dict:
        from ..variables import attrs

        return {"source": ("source", [s.name for s in self.sources], attrs("source"))}

    def source_means(self, particles, fields: np.ndarray) -> np.ndarray:
        """Each field of ``fields`` (time x domain particle) averaged over each source's
        disk, (time, source): a bicubic spline through the lattice's values, continued
        beyond each edge by its mirror images, integrated by the exact means' rule
        (``images.disk_mean``).

        A sum of the particles weighted by their share of the disk errs at second order,
        as large as the field's own error at the disk: each cut cell's centre is not the
        centre of its part inside the disk.  The spline errs at third, from the strip
        along the edge where the field's curvature jumps.
        """
        from scipy.interpolate import RectBivariateSpline

        from .. import images  # here, not above: it loads scipy and numba

        carrier, sign = particles.carriers()
        spacing, pos = particles.spacing, particles.position
        column, row = (np.rint((pos[:, a] - pos[:, a].min()) / spacing).astype(np.int64) for a in (0, 1))
        shape = (column.max() + 1, row.max() + 1)
        if len(pos) != shape[0] * shape[1] or np.unique(column * shape[1] + row).size != len(pos):
            raise AssertionError("the particles and their images do not fill a rectangle of the lattice")
        xs = pos[:, 0].min() + spacing * np.arange(shape[0])
        ys = pos[:, 1].min() + spacing * np.arange(shape[1])
        disks = [images.Source(s.x, s.y, s.radius, s.schedule) for s in self.sources]
        out = np.empty((len(fields), len(disks)))
        grid = np.empty(shape)
        for k, field in enumerate(fields):
            grid[column, row] = np.concatenate([field, sign * field[carrier]])
            spline = RectBivariateSpline(xs, ys, grid, kx=3, ky=3)
            out[k] = [images.disk_mean(spline.ev, d) for d in disks]
        return out

    def result_variables(self, particles, theta, w, exact=None) -> dict:
        """Each source's mean temperature (and water content) over its disk, numerical
        (``source_means``) and, given ``exact`` (``exact_summaries``), exact, with the
        relative error of the mean temperature rise."""
        from ..variables import attrs, dims

        t0 = self.initial.temperature
        theta_mean = self.source_means(particles, theta)
        out = {"source_temperature": t0 + theta_mean}
        if exact is not None:
            theta_exact = exact["source_temperature"]
            out["source_temperature_exact"] = t0 + theta_exact
            out["source_temperature_error"] = (np.abs(theta_mean - theta_exact)
                                               / np.where(theta_exact != 0, np.abs(theta_exact), 1.0))
        if w is not None:
            out["source_moisture"] = self.initial.moisture + self.source_means(particles, w)
            if exact is not None:
                out["source_moisture_exact"] = self.initial.moisture + exact["source_moisture"]
        return {name: (dims(name), values, attrs(name)) for name, values in out.items()}

    # -- the cost estimate -----------------------------------------------------------------

    def particle_counts(self, depth):
        d, spacing = self.domain, self.particles.spacing
        nx, ny = round(2.0 * d.half_width / spacing), round(d.depth / spacing)
        rows = min(max(0, math.ceil(depth - 0.5)), nx, ny)  # cell centres within the reach of an edge
        return float(nx * ny), float(2 * rows * (nx + ny) + 4 * rows * rows), spacing

    def patch(self, spacing, radius, depth):
        return geometry.rectangular(spacing, radius, depth, spacing, "centre")

    def held_slowest_rate(self, spacing):
        """(pi / width)^2 + (pi / depth)^2, whatever the edges (see the Scene's)."""
        d = self.domain
        return (math.pi / (2.0 * d.half_width)) ** 2 + (math.pi / d.depth) ** 2

    def exact_work(self):
        """The image sums of soilsph.images, for every source: at the particles and at each
        source's disk points, every image in square shells out to the farthest profile's
        reach (a pair: shells up to that reach over the shorter side's period, four images
        a shell cell), each in that reach (a distance: root, logarithm, piece), each in a
        profile's reach (a profile term: one per output and diffusivity, the reach that of
        its age, no more than the switch age); Duhamel's weights (a jump per profile); past
        the switch age each mode at each point and profile; and its modules, loaded once.
        Held: the totals of a source and of all (two values per profile and particle), then
        w and the fields' copies (three per output and particle), and every source's
        profiles (four spline coefficients on each of the 1,300 pieces)."""
        from ..coupling import EQUAL_DIFFUSIVITIES

        d, m, outputs = self.domain, self.material.as_numbers(), self.time.times
        area = 2.0 * d.half_width * d.depth
        particles = area / self.particles.spacing ** 2
        points = particles + len(self.sources) * DISK_RULE[0] * DISK_RULE[1]
        if not np.isfinite(self.time.span):  # the steady state: the strip's closed form, images across it
            return ExactWork({"modules": 1.0, "closed_form": STEADY_TERMS * points * len(self.sources)},
                             held=3.0 * particles)
        diffusivities = [m.thermal_diffusivity] + ([m.moisture_diffusivity] if self.has_moisture else [])
        if self.has_moisture and abs(m.thermal_diffusivity - m.moisture_diffusivity) <= \
                EQUAL_DIFFUSIVITIES * m.thermal_diffusivity:
            diffusivities *= 2  # the identity's limit asks for two more (coupling.moisture_from_temperature)
        profiles = len(outputs) * len(diffusivities)
        soil = Rectangle(d.half_width, d.depth, self.surface, self.sides)
        work = dict.fromkeys(("pair", "distance", "profile_term", "mode_term", "jump"), 0.0) | {"modules": 1.0}
        for s in self.sources:
            switch = soil.switch_area(s.radius)
            diffused = np.minimum(np.multiply.outer(outputs, diffusivities), switch)  # k t, m^2
            reach = s.radius + np.sqrt(REACH * diffused)
            work["profile_term"] += points * np.maximum(1.0, math.pi * reach**2 / area).sum()
            farthest = float(reach.max())
            work["distance"] += points * max(1.0, math.pi * farthest**2 / area)
            shells = math.ceil(farthest / (2.0 * min(2.0 * d.half_width, d.depth))) + 1
            work["pair"] += points * 4.0 * (2 * shells - 1) ** 2
            work["jump"] += profiles * s.schedule.jumps(outputs[-1])[0].size
            if np.any(np.multiply.outer(outputs, diffusivities) > switch):
                work["mode_term"] += points * profiles * soil.modes(switch)
        held = 2.0 * profiles * particles + 3.0 * len(outputs) * particles + len(self.sources) * profiles * 4 * 1300
        return ExactWork(work, held=held)

    def load_symmetric(self):
        """Whether each load's sources map onto sources of the same load (position, radius
        and, for a constant one, strength) when mirrored across x = 0 and across the middle
        depth; with the surface unlike the sides the soil has no middle-depth mirror, and a
        load symmetric about one axis alone is not counted (its basis is little shorter)."""
        if self.surface != self.sides:
            return False
        groups: dict = {}
        for s in self.sources:
            constant = s.schedule.is_constant  # the constant ones share one pattern, weighted by strength
            key, weight = (None, s.schedule.strengths[0]) if constant else (s.schedule, 1.0)
            groups.setdefault(key, set()).add((round(s.x, 9), round(s.depth, 9), s.radius, weight))
        bottom = self.domain.depth
        for members in groups.values():
            across = {(round(-x, 9), d, r, q) for x, d, r, q in members}
            down = {(x, round(bottom - d, 9), r, q) for x, d, r, q in members}
            if across != members or down != members:
                return False
        return True

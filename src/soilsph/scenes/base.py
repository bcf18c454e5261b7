"""What every scene is asked for: the one interface between a scene and the rest.

The engine's driver (``soilsph.run``), the Dataset (``soilsph.results``), the cost
estimate (``soilsph.budget``), the sweeps and the figures ask a scene these questions and
never which scene it is.  A scene is its validated pydantic model: the parameters and
what follows from them live in one class.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import model_validator

from ..engine import geometry
from ..engine.kernels import reach
from ..materials import Ground
from ..methods import INTEGRATORS
from ..parameters import MAX_PARTICLES, MIN_SPACINGS_PER_SOURCE, FieldProblem, Model, Time, power_and_strength, \
    shown


MATERIALS_DOC = ("further named materials, each in the form of `material`, that `regions` fill; name: "
                 "letters, digits and _")
REGIONS_DOC = ("shapes, each filled with one of `materials`; later entries win; what no region covers is "
               "`material`; a particle takes the material at its centre")


def powers_as_strengths(data: object, key: str, area_of, region, centre_of) -> object:
    """A scene as given, each source block under ``key`` (one, or a list) with its
    strength from its power or its power from its strength (``power_and_strength``), with
    the heat capacity of the material at its centre; ``area_of(block)`` is the block's area
    and ``centre_of(block)`` its centre (x, y), each None where not a number; ``region`` is
    the scene's region model."""
    if not isinstance(data, dict) or key not in data:
        return data
    many = isinstance(data[key], list)
    blocks = []
    for k, block in enumerate(data[key] if many else [data[key]]):
        given = isinstance(block, dict)
        try:
            material = _at_start(_material_at(data, region, centre_of(block) if given else None), data)
            blocks.append(power_and_strength(block, material, area_of(block) if given else None))
        except FieldProblem as problem:
            raise FieldProblem(f"{key}.{k}.{problem.field}" if many else f"{key}.{problem.field}", str(problem)) from None
    return {**data, key: blocks if many else blocks[0]}


def _material_at(data: dict, region, centre) -> object:
    """The material block (as given) at ``centre`` (x, y): the last region that holds it,
    else ``material``; None where the regions or the materials are not yet valid (their
    own fields then say what is wrong)."""
    regions, named = data.get("regions") or [], data.get("materials") or {}
    if not regions:
        return data.get("material")
    if centre is None or not isinstance(regions, list) or not isinstance(named, dict):
        return None
    chosen = data.get("material")
    for raw in regions:
        try:
            parsed = region.model_validate(raw)
        except ValueError:
            return None
        if parsed.shape.contains(np.float64(centre[0]), np.float64(centre[1])):
            chosen = named.get(parsed.material)
    return chosen


def _at_start(material: object, data: dict) -> object:
    """A material block (as given) whose heat capacity is a law, with the law's value at the
    initial water content in its place: a source's power and strength convert at the start.
    None where the block is no valid material (``power_and_strength`` then leaves the source
    as given)."""
    if not isinstance(material, dict) or not isinstance(material.get("heat_capacity"), dict):
        return material
    from ..materials import Material

    try:
        parsed = Material.model_validate(material)
        w0 = (data.get("initial") or {}).get("moisture")
        return {**material, "heat_capacity": parsed.value_at("heat_capacity", w0 if isinstance(w0, float) else None)}
    except (ValueError, TypeError):
        return None  # not yet a material: its own fields say what is wrong, not the source's power


@dataclass(frozen=True)
class ExactWork:
    """What a scene's exact solution costs at every output: its operations counted by kind
    (priced by ``soilsph.budget.EXACT_SECONDS``), and the float64 values it holds at once
    beyond the run's own outputs."""

    operations: dict[str, float] = field(default_factory=dict)
    held: float = 0.0


class Scene(Ground, Model):
    time: Time

    #: Absent ground keys are left out of the stored scenario (a uniform ground's file reads
    #: as it did before there were regions).
    omitted = frozenset({"materials", "regions"})

    def to_json(self) -> str:
        return self.model_dump_json()

    @model_validator(mode="after")
    def _ground(self):
        self.ground_problems()
        if not self.is_linear and not INTEGRATORS[self.time.integrator].nonlinear:
            able = ", ".join(name for name, spec in INTEGRATORS.items() if spec.nonlinear)
            raise FieldProblem("time.integrator", (
                f"{self.time.integrator} integrates linear ground only, and this ground's properties depend on its "
                f"state: use one of {able}"))
        return self

    @property
    def dimension(self) -> int:
        """1 on a line, 2 in a plane."""
        return self.particles.dimension

    # -- asked by the engine's driver --------------------------------------------------

    def far_depth(self) -> float:
        """Depth of the layer beyond the domain: one full kernel support, m."""
        p = self.particles
        return reach(p.kernel, p.smoothing_ratio, p.spacing)

    def build_particles(self) -> geometry.Particles:
        raise NotImplementedError

    def particle_materials(self, particles: geometry.Particles) -> np.ndarray:
        """Which material (``material_index``) holds each particle, beyond ones included: a
        particle by its centre, an image by its carrier's."""
        pos = particles.position
        index = self.material_index(pos[:, 0], pos[:, 1] if pos.shape[1] > 1 else np.zeros(len(pos)))
        carrier, _ = particles.carriers()
        images = np.flatnonzero(carrier >= 0)
        index[particles.n_inner + images] = index[carrier[images]]
        return index

    def properties(self, particles: geometry.Particles):
        """Each particle's material properties (``engine.physics.Properties``), beyond ones included.
        Where a material gives a thermal diffusivity alone, its conductivity stands for it
        and its heat capacity is 1 (in uniform ground only: regions need both)."""
        from ..engine.physics import Properties

        index = self.particle_materials(particles)
        table = self.material_list()
        w0 = getattr(self.initial, "moisture", None)

        def each(value_of):
            return np.array([float(value_of(m)) for m in table])[index]

        def at_start(key):  # each property at the initial state (rise 0, water content w0)
            return lambda m: m.value_at(key, w0)

        def diffusivity(m):  # as stated, or of a law's k and C at the start
            if m.thermal_diffusivity is not None:
                return m.thermal_diffusivity
            return m.value_at("conductivity", w0) / m.value_at("heat_capacity", w0)

        return Properties(
            conductivity=each(lambda m: m.value_at("conductivity", w0) if m.has_capacity else m.thermal_diffusivity),
            heat_capacity=each(lambda m: m.value_at("heat_capacity", w0) if m.has_capacity else 1.0),
            thermal_diffusivity=each(diffusivity),
            moisture_diffusivity=each(at_start("moisture_diffusivity")) if self.has_moisture else None,
            thermal_moisture_diffusivity=each(at_start("thermal_moisture_diffusivity")) if self.has_moisture else None)

    @property
    def is_linear(self) -> bool:
        """Whether every material's properties are numbers (no law that moves with the state)."""
        return all(getattr(m, "is_linear", True) for m in self.material_list())

    def capacity_ratio(self, particles: geometry.Particles, x: float, y: float) -> np.ndarray:
        """C at (x, y) over each domain particle's C: a source heats its region at power /
        area, so a particle of another heat capacity rises by that much more or less (1.0
        everywhere in uniform ground, which leaves a pattern's bits as they are)."""
        if not self.regions:
            return np.ones(particles.n_inner)
        capacity = self.properties(particles).heat_capacity[: particles.n_inner]
        at = self.material_list()[int(self.material_index(np.float64(x), np.float64(y)))]
        return at.value_at("heat_capacity", getattr(self.initial, "moisture", None)) / capacity

    def source_term(self, particles: geometry.Particles) -> np.ndarray:
        """The source term at each domain particle, K/s (with a forcing: at t = 0)."""
        return self.source.strength * particles.source_fraction * self.capacity_ratio(particles, 0.0, 0.0)

    def forcing(self, particles: geometry.Particles):
        """The source term as an ``engine.physics.Forcing`` when it changes in time; None
        when ``source_term`` holds for all time."""
        return None

    def source_spread(self) -> float:
        """c, m^2: the engine drives the operator L with pattern + c L pattern instead of
        the source pattern itself (``engine.physics.spread``); 0: the pattern as it is."""
        return 0.0

    # -- asked by the Dataset ----------------------------------------------------------

    def has_exact(self) -> bool:
        """Whether ``exact_fields`` knows this scenario's solution: in uniform ground, always;
        a scene that knows some ground of several materials, or whose properties depend on
        its state, says so."""
        return not self.regions and self.is_linear

    def exact_fields(self, particles: geometry.Particles, times, progress=None) -> tuple[np.ndarray, np.ndarray | None]:
        """Exact theta (K) and w (None without moisture) at the domain particles at each of
        ``times``, s: (time, particle) each.  ``progress``: None, or an object with
        ``total`` and ``update(n)`` (a tqdm bar) that the work is reported to."""
        raise NotImplementedError

    def exact_summaries(self, particles: geometry.Particles, times, progress=None) -> dict:
        """The exact counterparts of the summaries ``result_variables`` takes from the
        fields, by name, at each of ``times``; none by default."""
        return {}

    def error_region(self, particles: geometry.Particles) -> np.ndarray:
        """Which domain particles the error norms are taken over."""
        raise NotImplementedError

    def error_region_label(self) -> str:
        """The error region in words, for the error variables' attributes."""
        raise NotImplementedError

    def result_attrs(self, particles: geometry.Particles) -> dict:
        """Global attributes the scene's results carry beyond every run's."""
        return {}

    def result_coords(self, particles: geometry.Particles) -> dict:
        """Coordinates beyond x and y, as (dims, values, attrs): by default r, each
        particle's distance from the source centre."""
        from ..variables import attrs

        return {"r": ("particle", particles.radius[: particles.n_inner], attrs("r"))}

    def result_variables(self, particles: geometry.Particles, theta: np.ndarray, w: np.ndarray | None,
                         exact: dict | None = None) -> dict:
        """Variables beyond every run's, as (dims, values, attrs), from the rises theta
        (K) and w at the output times (time x particle), with their exact counterparts and
        errors from ``exact`` (``exact_summaries``; None: the run asked for no exact
        solution)."""
        return {}

    # -- asked by the cost estimate, before any particle exists --------------------------

    def particle_counts(self, depth: float) -> tuple[float, float, float]:
        """(domain particles, held particles, spacing used, m), with a far layer ``depth``
        spacings deep, from the domain's size alone."""
        raise NotImplementedError

    def patch(self, spacing: float, radius: float, depth: float) -> geometry.Particles:
        """A patch of this scene's arrangement (``radius`` and ``depth`` in units of
        ``spacing``), for the cost estimate's spectral radius per spacing^-2."""
        raise NotImplementedError

    def held_slowest_rate(self, spacing: float) -> float:
        """The lowest eigenvalue of -Laplacian on the domain with every edge held, 1/m^2.

        Held, whatever the edges are: an insulated edge adds a few slower modes, which the
        Krylov basis resolves in its first vectors; the rest of its length is set by the
        spectrum above them, whose low end is the held domain's (docs/estimates.md)."""
        raise NotImplementedError

    def load_symmetric(self) -> bool:
        """Whether every load's pattern is centred: unchanged by mirroring across each of
        the domain's axes, which are then all symmetries of the domain too; its Krylov
        basis then holds only the symmetric modes, and is shorter."""
        return False

    def independent_loads(self) -> int:
        """Source patterns whose loads change apart in time: the Krylov integrator builds
        one basis for each."""
        return 1

    def change_points(self) -> np.ndarray:
        """The times before time.end at which a load changes, s: the stepping
        integrators land on each."""
        return np.empty(0)

    def load_jumps(self) -> list[np.ndarray]:
        """For each independent load (a Krylov basis each), the times its strength jumps,
        from 0 to the last output, s: the Krylov integrator shifts its response to each."""
        return [np.zeros(1)]

    def exact_work(self) -> ExactWork:
        """The exact solution's cost at every output time, from the scenario alone."""
        raise NotImplementedError


class OneSource:
    """The checks of a scene with one ``source`` inside one ``domain`` that holds about
    ``domain_particles()`` particles."""

    @property
    def source_width(self) -> float:
        """The length a source is resolved against, m (its half width or radius)."""
        return self.source.width

    @property
    def source_symbol(self) -> str:
        return self.source.symbol

    def domain_particles(self) -> float:
        raise NotImplementedError

    def load_symmetric(self) -> bool:
        return True  # the one source sits at the domain's centre

    @model_validator(mode="before")
    @classmethod
    def _power(cls, data):
        block = cls.model_fields["source"].annotation
        region = cls.model_fields["regions"].annotation.__args__[0]
        return powers_as_strengths(data, "source", lambda given: block.area(given.get(block.size)), region,
                                   lambda given: (0.0, 0.0))

    @model_validator(mode="after")
    def _source_fits(self):
        src, domain = self.source, self.domain
        if src.width >= getattr(domain, domain.size):
            raise FieldProblem(f"source.{src.size}", f"must be smaller than domain.{domain.size}")
        extent, spacing = src.extent_sizes * src.width, self.particles.spacing
        check_resolved(f"the source ({src.extent} = {shown(extent)} m)", extent, spacing)
        check_count(self.domain_particles(), domain.words, spacing)
        return self


def check_resolved(what: str, width: float, spacing: float) -> None:
    """Refuse a source ``width`` m across (``what``, in words) that the spacing does not resolve."""
    if width < MIN_SPACINGS_PER_SOURCE * spacing:
        raise FieldProblem("particles.spacing", f"{what} is not resolved by particles.spacing = {shown(spacing)} m: "
                                                f"the spacing must be at most "
                                                f"{shown(width / MIN_SPACINGS_PER_SOURCE, 'down')} m")


def check_count(count: float, domain: str, spacing: float) -> None:
    """Refuse a domain (``domain``, in words) holding more particles than the operator can index."""
    if count > MAX_PARTICLES:
        raise FieldProblem("particles.spacing", f"particles.spacing = {shown(spacing)} m fills {domain} with about "
                                                f"{shown(count)} particles, more than the operator can index "
                                                f"({MAX_PARTICLES:.3g})")

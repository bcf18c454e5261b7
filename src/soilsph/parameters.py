"""The parameter types every scene shares: physical ranges, the particle and time blocks.

A scene's own blocks (material, source, domain) live in its module under
``soilsph.scenes``; these are the pieces they are built from, so that each range and
each option has one home.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Discriminator, Field, Tag, model_serializer, \
    model_validator

from .engine.kernels import KERNELS
from .labels import shown
from .methods import INTEGRATORS, OPERATORS, WEIGHT_PRECISIONS
from .schedule import Schedule

# The names come from their registries, so a new kernel or integrator is a valid choice the
# moment it is registered.
KernelName = Literal[tuple(KERNELS)]  # type: ignore[valid-type]
IntegratorName = Literal[tuple(INTEGRATORS)]  # type: ignore[valid-type]
OperatorName = Literal[OPERATORS]  # type: ignore[valid-type]
PrecisionName = Literal[WEIGHT_PRECISIONS]  # type: ignore[valid-type]

#: A source narrower than this many spacings is not resolved by the particles.
MIN_SPACINGS_PER_SOURCE = 2.0

# Physical ranges in SI units, wide enough for any soil, any laboratory column and the
# paper's dimensionless rod.  Beyond them a number is a slip of units or of typing, and
# within them every quantity the engine derives (h^2, lambda / h^2, phi t, end / step)
# stays a normal float, far from overflow and from subnormals.
LENGTH = (1e-6, 1e6)  # m
DIFFUSIVITY = (1e-15, 1e3)  # m^2/s
THERMAL_MOISTURE_DIFFUSIVITY = (1e-20, 1e3)  # m^2/(s K); zero is allowed too
STRENGTH = (1e-15, 1e6)  # K/s; zero is allowed too
DURATION = (1e-9, 1e12)  # s: a nanosecond to 30,000 years
TEMPERATURE = (-273.15, 1e4)  # degC: above absolute zero, far above any soil mineral's melting point
CONDUCTIVITY = (1e-6, 1e6)  # W/(m K): aerogel is 1e-2, copper 4e2
HEAT_CAPACITY = (1e-3, 1e10)  # J/(m^3 K), volumetric: soils are about 1e6 to 4e6
POWER = (1e-15, 1e12)  # W/m of a source's length (W/m^2 of the rod's cross-section); zero is allowed too

#: The operator stores each neighbour's column as uint32.
MAX_PARTICLES = 2**32
#: A billion explicit steps of the smallest scene are hours; more is a slip in time.step
#: or time.end, not a run anyone waits for.
MAX_STEPS = 1e9


class FieldProblem(ValueError):
    """A cross-field check's failure, reported at ``field`` (dotted, below the model that
    raises it) rather than at the model."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def _within_or_zero(low: float):
    def check(x: float) -> float:
        if 0.0 < x < low:
            raise ValueError(f"a nonzero value must be at least {low:g} (got {shown(x)})")
        return x

    return AfterValidator(check)


def quantity(bounds: tuple[float, float], zero: bool = False, open_low: bool = False):
    """A float (int accepted, bool and text refused) within ``bounds``, the lower one
    excluded with ``open_low``; with ``zero``, 0 is allowed too."""
    low, high = bounds
    if zero:
        return Annotated[float, Field(strict=True, ge=0.0, le=high), _within_or_zero(low)]
    return Annotated[float, Field(strict=True, le=high, **({"gt": low} if open_low else {"ge": low}))]


Length = quantity(LENGTH)
Diffusivity = quantity(DIFFUSIVITY)
ThermalMoistureDiffusivity = quantity(THERMAL_MOISTURE_DIFFUSIVITY, zero=True)
Strength = quantity(STRENGTH, zero=True)
Duration = quantity(DURATION)
Temperature = quantity(TEMPERATURE, open_low=True)
Fraction = quantity((0.0, 1.0))
Conductivity = quantity(CONDUCTIVITY)
HeatCapacity = quantity(HEAT_CAPACITY)
Power = quantity(POWER, zero=True)
SmoothingRatio = quantity((0.5, 4.0))
#: A coordinate, m: either side of zero, as far as a length reaches.
Position = quantity((-LENGTH[1], LENGTH[1]))
#: A moment from the start, s: zero or a duration.
Instant = quantity(DURATION, zero=True)


def branch(name: str) -> str:
    """The tag of one branch of a union.  Pydantic puts it in an error's location, where
    the user wrote no such key; ``is_branch`` tells ``scenario`` to leave it out."""
    return f"({name})"


def is_branch(part: object) -> bool:
    return isinstance(part, str) and part.startswith("(") and part.endswith(")")


class Model(BaseModel):
    """Every block of a scenario: unknown keys refused, values frozen, no inf or NaN."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    #: Fields left out of the stored scenario while absent (None, or empty): a file written
    #: before they existed reads the same, and a heat-only scene stores no moisture key.
    omitted: ClassVar[frozenset[str]] = frozenset()

    @model_serializer(mode="wrap")
    def _present(self, handler):
        data = handler(self)
        if not self.omitted:
            return data
        return {k: v for k, v in data.items() if k not in self.omitted or v not in (None, {}, [])}


SourceRule = Literal["volume_fraction", "centre"]
RULE_DOC = (
    "volume_fraction: each particle gets phi times the share of its volume inside the source "
    "(exact total heat input); centre: in or out by the particle's centre (the paper's rule)"
)


def _is_number(value: object) -> bool:
    """A positive finite number as given (a huge int is not: its own field refuses it)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value)) and value > 0
    except OverflowError:
        return False


def _agree(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)


#: The alternatives a block records only where they are known.
_ALTERNATIVES = frozenset({"conductivity", "heat_capacity", "power"})


def _any_form_schema(schema: dict, cls) -> None:
    """In the JSON Schema, any one of a block's forms is enough: its validator derives the
    others, so none of them is required alone."""
    named = {name for form in cls.forms for name in form}
    required = [name for name in schema.get("required", []) if name not in named]
    if required:
        schema["required"] = required
    else:
        schema.pop("required", None)
    schema["anyOf"] = [{"required": list(form)} for form in cls.forms]


class WithAlternatives(Model):
    """A block with alternative forms of one quantity: an alternative that is not known
    (None) is left out of the stored scenario, so a file written before they existed
    reads the same."""

    model_config = ConfigDict(json_schema_extra=_any_form_schema)

    #: The sets of fields each of which states the quantity (the first is the stored form).
    forms: ClassVar[tuple[tuple[str, ...], ...]]
    omitted = _ALTERNATIVES


class ThermalMaterial(WithAlternatives):
    forms = (("thermal_diffusivity",), ("conductivity", "heat_capacity"))

    #: Whether it carries moisture keys (a heat-only material does not).
    has_moisture: ClassVar[bool] = False

    @property
    def has_capacity(self) -> bool:
        """Whether it gives conductivity and heat capacity, not a thermal diffusivity alone."""
        return self.heat_capacity is not None

    def as_numbers(self):
        """Itself: every property of a heat-only material given as numbers is one."""
        return self

    def value_at(self, key: str, water_content: float | None = None, rise: float = 0.0) -> float:
        """The property ``key`` at a state: a number here, whatever the state (a material
        whose properties are laws evaluates them, ``materials.Material``)."""
        return float(getattr(self, key))

    thermal_diffusivity: Diffusivity = Field(
        description="lambda, m^2/s; or give conductivity and heat_capacity, and lambda is their ratio")
    conductivity: Conductivity | None = Field(None, description="k, W/(m K): with heat_capacity, instead of "
                                                                "thermal_diffusivity")
    heat_capacity: HeatCapacity | None = Field(None, description="C, volumetric, J/(m^3 K): with conductivity; it "
                                                                 "also turns a source's power into its strength")

    @model_validator(mode="before")
    @classmethod
    def _one_form(cls, data):
        """thermal_diffusivity alone, or conductivity with heat_capacity (lambda = k / C);
        all three only where they agree, as a stored scenario records them."""
        if not isinstance(data, dict) or (data.get("conductivity") is None and data.get("heat_capacity") is None):
            return data
        k, c, lam = (data.get(name) for name in ("conductivity", "heat_capacity", "thermal_diffusivity"))
        if k is None or c is None:
            raise FieldProblem("heat_capacity" if c is None else "conductivity",
                               "conductivity and heat_capacity come together (thermal_diffusivity = conductivity / "
                               "heat_capacity): give both, or thermal_diffusivity alone")
        if not (_is_number(k) and _is_number(c)):
            return data  # the fields say what is wrong with them
        ratio = k / c
        if lam is None:
            if not DIFFUSIVITY[0] <= ratio <= DIFFUSIVITY[1]:
                raise FieldProblem("conductivity", f"conductivity / heat_capacity = {shown(ratio)} m^2/s is no "
                                                   f"thermal diffusivity ({DIFFUSIVITY[0]:g} to {DIFFUSIVITY[1]:g} "
                                                   "m^2/s)")
            return {**data, "thermal_diffusivity": ratio}
        if _is_number(lam) and not _agree(lam, ratio):
            raise FieldProblem("thermal_diffusivity", f"give thermal_diffusivity or conductivity with heat_capacity, "
                                                      f"not both: {shown(lam)} m^2/s differs from conductivity / "
                                                      f"heat_capacity = {shown(ratio)} m^2/s")
        return data


def scaled_load(load: object, factor: float) -> object | None:
    """A strength or power (a number, or {schedule, period}) times ``factor``; None when
    it is not one (its own field then says why)."""
    if _is_number(load) or load == 0:
        return load * factor
    if isinstance(load, dict) and isinstance(load.get("schedule"), list):
        pieces = load["schedule"]
        if all(isinstance(p, (list, tuple)) and len(p) == 2 and (_is_number(p[1]) or p[1] == 0) for p in pieces):
            return {**load, "schedule": [[t, q * factor] for t, q in pieces]}
    return None


def _same_load(a: object, b: object) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.get("period") == b.get("period") and len(a["schedule"]) == len(b["schedule"]) and all(
            p[0] == q[0] and _agree(p[1], q[1]) for p, q in zip(a["schedule"], b["schedule"]))
    return not isinstance(a, dict) and not isinstance(b, dict) and _agree(a, b)


def _largest(load: object) -> float:
    return max(q for _, q in load["schedule"]) if isinstance(load, dict) else load


def power_and_strength(source: object, material: object, area: float | None) -> object:
    """A source block (as given) with its strength from its power, or its power from its
    strength, where the heat capacity of the ``material`` it lies in (as given) and the
    source's ``area`` (m^2 per metre of length; m on a line) are known: strength = power /
    (heat_capacity * area).  Both given must agree.  A value that is not a number is left
    to its own field."""
    if not isinstance(source, dict) or not isinstance(material, dict) or area is None:
        return source
    power, strength = source.get("power"), source.get("strength")
    capacity = material.get("heat_capacity")
    if not _is_number(capacity):
        if power is not None:
            raise FieldProblem("power", "a power needs the heat capacity of the material the source lies in "
                                        "(heat_capacity, with conductivity) to be a strength: give the soil that way, "
                                        "or give strength in K/s")
        return source
    per_strength = capacity * area  # W/m per K/s
    if power is None:
        derived = None if strength is None else scaled_load(strength, per_strength)
        if derived is None or _largest(derived) > POWER[1]:  # a power it cannot record
            return source
        return {**source, "power": derived}
    derived, given = scaled_load(power, 1.0 / per_strength), scaled_load(strength, 1.0)
    if derived is None or (strength is not None and given is None):
        return source
    if _largest(derived) > STRENGTH[1]:
        raise FieldProblem("power", f"power / (heat_capacity x area) = {shown(_largest(derived))} K/s, more than "
                                    f"{STRENGTH[1]:g} K/s")
    if strength is None:
        return {**source, "strength": derived}
    if not _same_load(given, derived):
        raise FieldProblem("power", "give strength or power, not both: power / (heat_capacity x area) differs from "
                                    "strength")
    return source


class ThermalInitial(Model):
    temperature: Temperature = Field(description="T0, degC")


POWER_DOC = ("W per metre of the source's length (per m^2 of the rod's cross-section), instead of strength: "
             "strength = power / (material.heat_capacity x the source's area)")


class SourceBlock(WithAlternatives):
    """A source's strength and how particles share it; each scene adds its size, the one
    field named by ``size``, which a sweep's ``spacing_ratio`` divides."""

    forms = (("strength",), ("power",))

    strength: Strength = Field(description="phi, K/s; or give power")
    power: Power | None = Field(None, description=POWER_DOC)
    rule: SourceRule = Field("volume_fraction", description=RULE_DOC)

    #: The size field's name, and its symbol in labels (R/10: the spacing is a tenth of R).
    size: ClassVar[str]
    symbol: ClassVar[str]
    #: The source's full extent in words, for the message that it is not resolved.
    extent: ClassVar[str]
    #: How many sizes make the source's full extent (a half width, a radius: 2).
    extent_sizes: ClassVar[float] = 2.0

    @property
    def width(self) -> float:
        """The size, m."""
        return getattr(self, self.size)

    @classmethod
    def area(cls, size: object) -> float | None:
        """The source's area for a size as given (m^2; a length, m, on a line), None
        when the size is not a number."""
        return cls.area_of(size) if _is_number(size) else None

    @staticmethod
    def area_of(size: float) -> float:
        raise NotImplementedError


def disk_area(radius: object) -> float | None:
    """pi R^2, m^2, for a radius as given; None when it is not a number."""
    return math.pi * radius * radius if _is_number(radius) else None


class LoadSchedule(Model):
    """A strength that steps at given times: ``[[t_start, strength], ...]``, the first
    start 0 and the starts increasing, repeated every ``period`` when one is given."""

    schedule: list[tuple[Instant, Strength]] = Field(
        min_length=1, description="[[t_start (s), strength (K/s)], ...] from t_start = 0, starts increasing")
    period: Duration | None = Field(None, description="s; the schedule repeats with this period (longer than its "
                                                      "last start); absent: the last strength holds")

    @model_validator(mode="after")
    def _starts(self) -> "LoadSchedule":
        starts = [start for start, _ in self.schedule]
        if starts[0] != 0.0:
            raise FieldProblem("schedule.0", f"the first piece must start at 0 s (got {shown(starts[0])} s)")
        for k in range(1, len(starts)):
            if starts[k] <= starts[k - 1]:
                raise FieldProblem(f"schedule.{k}", f"starts must increase: {shown(starts[k])} s follows "
                                                    f"{shown(starts[k - 1])} s")
        if self.period is not None and self.period <= starts[-1]:
            raise FieldProblem("period", f"{shown(self.period)} s is not longer than the schedule, whose last "
                                         f"piece starts at {shown(starts[-1])} s")
        return self

    def as_schedule(self) -> Schedule:
        return Schedule(tuple(t for t, _ in self.schedule), tuple(q for _, q in self.schedule), self.period)


class PowerSchedule(LoadSchedule):
    """A power that steps at given times, as ``LoadSchedule``."""

    schedule: list[tuple[Instant, Power]] = Field(
        min_length=1, description="[[t_start (s), power (W/m)], ...] from t_start = 0, starts increasing")


def _load_kind(value: object) -> str:
    return branch("schedule" if isinstance(value, (dict, LoadSchedule)) else "number")


#: A strength, K/s: one number for all time, or a schedule of them.
Load = Annotated[Union[Annotated[Strength, Tag(branch("number"))], Annotated[LoadSchedule, Tag(branch("schedule"))]],
                 Discriminator(_load_kind)]
#: A power, W/m, as a Load.
PowerLoad = Annotated[Union[Annotated[Power, Tag(branch("number"))],
                            Annotated[PowerSchedule, Tag(branch("schedule"))]], Discriminator(_load_kind)]


def load_schedule(load: float | LoadSchedule) -> Schedule:
    """A ``Load`` as the engine's and the exact solutions' ``Schedule``."""
    return load.as_schedule() if isinstance(load, LoadSchedule) else Schedule.constant(load)


class DomainBlock(Model):
    """A scene's domain; each scene adds its size, the one field named by ``size``."""

    size: ClassVar[str]
    #: The domain in words, for the message that it holds too many particles.
    words: ClassVar[str]


class ParticleBlock(Model):
    spacing: Length = Field(description="particle spacing, m")
    kernel: KernelName = "gaussian"
    smoothing_ratio: SmoothingRatio = Field(1.0, description="h / spacing")
    operator: OperatorName = Field(
        "brookshaw",
        description="brookshaw: the paper's equation (6); corrected: (6) renormalised per pair "
        "so that it is exact for quadratic fields",
    )
    weight_precision: PrecisionName = Field(
        "float64",
        description="storage of the pair weights (computed in float64 either way): float32 "
        "streams fewer bytes per step and moves results at the 1e-8 relative level",
    )


class LineParticles(ParticleBlock):
    arrangement: Literal["line"] = "line"
    dimension: ClassVar[int] = 1


EdgeKind = Literal["held", "insulated"]
EDGE_DOC = "held: the soil at the edge stays at its initial state; insulated: no flux through it"


class PlaneParticles(ParticleBlock):
    arrangement: Literal["rectangular", "staggered", "annular"] = "annular"
    dimension: ClassVar[int] = 2


class Time(Model):
    end: Duration | None = Field(None, description="s; the steady state has none")
    outputs: list[Duration] | None = Field(None, min_length=1, description="output times, s, increasing; the "
                                                                           "steady state has none")
    step: Duration | None = Field(
        None, description="s; absent: the engine picks a stable one from the operator (krylov and steady take none)"
    )
    integrator: IntegratorName = Field("euler", description="; ".join(f"{s.name}: {s.summary}"
                                                                     for s in INTEGRATORS.values()))

    omitted = frozenset({"end", "outputs"})

    @property
    def times(self) -> list[float]:
        """The output times, s: the scenario's, or t = infinity alone for the steady state."""
        return self.outputs if INTEGRATORS[self.integrator].has_outputs else [math.inf]

    @property
    def span(self) -> float:
        """The last time the run reaches, s (infinity for the steady state)."""
        return self.end if INTEGRATORS[self.integrator].has_outputs else math.inf

    @model_validator(mode="before")
    @classmethod
    def _null_is_no_number(cls, data):
        """end or outputs written as null where the integrator needs them: refused as the
        value it is, as any other field's null."""
        if isinstance(data, dict) and INTEGRATORS.get(data.get("integrator", "euler")) is not None \
                and INTEGRATORS[data.get("integrator", "euler")].has_outputs:
            for name, kind in (("end", "number"), ("outputs", "list of output times")):
                if name in data and data[name] is None:
                    raise FieldProblem(name, f"Input should be a valid {kind} (got null)")
        return data

    @model_validator(mode="after")
    def _outputs_in_order(self) -> "Time":
        spec = INTEGRATORS[self.integrator]
        if not spec.has_outputs:
            given = [name for name in ("end", "outputs", "step") if getattr(self, name) is not None]
            if given:
                raise FieldProblem(given[0], f"{self.integrator} solves for t -> infinity and takes no end, outputs or "
                                             f"step: remove time.{given[0]}")
            return self
        for name in ("end", "outputs"):
            if getattr(self, name) is None:
                raise FieldProblem(name, f"Field required ({self.integrator} runs to time.end through time.outputs; "
                                         "time.integrator: steady takes neither)")
        outs = self.outputs
        if any(b <= a for a, b in zip(outs, outs[1:])):
            raise FieldProblem("outputs", "output times must be strictly increasing")
        if outs[-1] > self.end:
            raise FieldProblem("outputs", f"output time {shown(outs[-1])} s lies after time.end = {shown(self.end)} s")
        if self.step is None:
            return self
        # A step that has no effect is refused like an unknown key: it would be recorded
        # in the result as if it had been used.
        if not spec.takes_step:
            raise FieldProblem("step", f"{self.integrator} is exact in time and takes no step: remove time.step, "
                                       f"or choose {', '.join(s.name for s in INTEGRATORS.values() if s.takes_step)}")
        if self.end / self.step > MAX_STEPS:
            raise FieldProblem("step", f"time.end / time.step = {shown(self.end / self.step)} steps, more than "
                                       f"{MAX_STEPS:.0e}: the step must be at least "
                                       f"{shown(self.end / MAX_STEPS, 'up')} s")
        return self

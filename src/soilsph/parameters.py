"""The parameter types every scene shares: physical ranges, the particle and time blocks.

A scene's own blocks (material, source, domain) live in its module under
``soilsph.scenes``; these are the pieces they are built from, so that each range and
each option has one home.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from .labels import shown
from .schedule import Schedule

KernelName = Literal["gaussian", "wendland_c2", "cubic_spline"]
IntegratorName = Literal["euler", "trbdf2", "rkl2", "krylov"]
OperatorName = Literal["brookshaw", "corrected"]
PrecisionName = Literal["float64", "float32"]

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


SourceRule = Literal["volume_fraction", "centre"]
RULE_DOC = (
    "volume_fraction: each particle gets phi times the share of its volume inside the source "
    "(exact total heat input); centre: in or out by the particle's centre (the paper's rule)"
)


class ThermalMaterial(Model):
    thermal_diffusivity: Diffusivity = Field(description="lambda, m^2/s")


class CoupledMaterial(ThermalMaterial):
    moisture_diffusivity: Diffusivity = Field(description="D_w, m^2/s")
    thermal_moisture_diffusivity: ThermalMoistureDiffusivity = Field(description="D_T, m^2/(s K)")


class ThermalInitial(Model):
    temperature: Temperature = Field(description="T0, degC")


class CoupledInitial(ThermalInitial):
    moisture: Fraction = Field(description="initial volumetric water content")


class SourceBlock(Model):
    """A source's strength and how particles share it; each scene adds its size, the one
    field named by ``size``, which a sweep's ``spacing_ratio`` divides."""

    strength: Strength = Field(description="phi, K/s")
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


def _load_kind(value: object) -> str:
    return branch("schedule" if isinstance(value, (dict, LoadSchedule)) else "number")


#: A strength, K/s: one number for all time, or a schedule of them.
Load = Annotated[Union[Annotated[Strength, Tag(branch("number"))], Annotated[LoadSchedule, Tag(branch("schedule"))]],
                 Discriminator(_load_kind)]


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
    end: Duration = Field(description="s")
    outputs: list[Duration] = Field(min_length=1, description="output times, s, increasing")
    step: Duration | None = Field(
        None, description="s; absent: the engine picks a stable one from the operator (krylov takes none)"
    )
    integrator: IntegratorName = "euler"

    @model_validator(mode="after")
    def _outputs_in_order(self) -> "Time":
        outs = self.outputs
        if any(b <= a for a, b in zip(outs, outs[1:])):
            raise FieldProblem("outputs", "output times must be strictly increasing")
        if outs[-1] > self.end:
            raise FieldProblem("outputs", f"output time {shown(outs[-1])} s lies after time.end = {shown(self.end)} s")
        if self.step is None:
            return self
        # A step that has no effect is refused like an unknown key: it would be recorded
        # in the result as if it had been used.
        if self.integrator == "krylov":
            raise FieldProblem("step", "krylov is exact in time and takes no step: remove time.step, "
                                       "or choose euler, trbdf2 or rkl2")
        if self.end / self.step > MAX_STEPS:
            raise FieldProblem("step", f"time.end / time.step = {shown(self.end / self.step)} steps, more than "
                                       f"{MAX_STEPS:.0e}: the step must be at least "
                                       f"{shown(self.end / MAX_STEPS, 'up')} s")
        return self

"""Scenario files: the validated, frozen description of one simulation.

These models are the single home of every physical and numerical parameter.
Their keys are the public interface of the YAML files under ``config/``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, ClassVar, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

PositiveFloat = Annotated[float, Field(gt=0.0)]
NonNegativeFloat = Annotated[float, Field(ge=0.0)]

KernelName = Literal["gaussian", "wendland_c2", "cubic_spline"]
IntegratorName = Literal["euler", "trbdf2", "rkl2", "krylov"]
OperatorName = Literal["brookshaw", "corrected"]
PrecisionName = Literal["float64", "float32"]

#: A source narrower than this many spacings is not resolved by the particles.
MIN_SPACINGS_PER_SOURCE = 2.0


class ScenarioError(ValueError):
    """A scenario that cannot be run: bad file, bad YAML or an invalid field."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class RodMaterial(_Model):
    thermal_diffusivity: PositiveFloat = Field(description="lambda, m^2/s")


class CylinderMaterial(_Model):
    thermal_diffusivity: PositiveFloat = Field(description="lambda, m^2/s")
    moisture_diffusivity: PositiveFloat = Field(description="D_w, m^2/s")
    thermal_moisture_diffusivity: NonNegativeFloat = Field(description="D_T, m^2/(s K)")


class RodInitial(_Model):
    temperature: float = Field(gt=-273.15, description="T0, degC")


class CylinderInitial(RodInitial):
    moisture: float = Field(ge=0.0, le=1.0, description="initial volumetric water content")


SourceRule = Literal["volume_fraction", "centre"]
_RULE_DOC = (
    "volume_fraction: each particle gets phi times the share of its volume inside the source "
    "(exact total heat input); centre: in or out by the particle's centre (the paper's rule)"
)


class RodSource(_Model):
    half_width: PositiveFloat = Field(description="a, m: the source fills -a < x < a")
    strength: NonNegativeFloat = Field(description="phi, K/s")
    rule: SourceRule = Field("volume_fraction", description=_RULE_DOC)


class CylinderSource(_Model):
    radius: PositiveFloat = Field(description="R, m")
    strength: NonNegativeFloat = Field(description="phi, K/s")
    rule: SourceRule = Field("volume_fraction", description=_RULE_DOC)


class RodDomain(_Model):
    half_length: PositiveFloat = Field(description="m; beyond +-half_length the line stays at T0")


class CylinderDomain(_Model):
    radius: PositiveFloat = Field(description="m; beyond it the soil stays at its initial state")


class _Particles(_Model):
    spacing: PositiveFloat = Field(description="particle spacing, m")
    kernel: KernelName = "gaussian"
    smoothing_ratio: float = Field(1.0, ge=0.5, le=4.0, description="h / spacing")
    operator: OperatorName = Field(
        "brookshaw",
        description="brookshaw: the paper's equation (6); corrected: (6) renormalised per pair "
        "so that it is exact for quadratic fields",
    )
    weight_precision: PrecisionName = Field(
        "float64",
        description="storage of the pair weights (computed in float64 either way): float32 "
        "streams 28 % fewer bytes per step and moves results by a few 1e-8 relative",
    )


class LineParticles(_Particles):
    arrangement: Literal["line"] = "line"


class PlaneParticles(_Particles):
    arrangement: Literal["rectangular", "staggered", "annular"] = "annular"


class Time(_Model):
    end: PositiveFloat = Field(description="s")
    outputs: list[PositiveFloat] = Field(min_length=1, description="output times, s, increasing")
    step: PositiveFloat | None = Field(
        None, description="s; absent: the engine picks a stable one from the operator"
    )
    integrator: IntegratorName = "euler"

    @model_validator(mode="after")
    def _outputs_in_order(self) -> "Time":
        outs = self.outputs
        if any(b <= a for a, b in zip(outs, outs[1:])):
            raise ValueError("outputs must be strictly increasing")
        if outs[-1] > self.end:
            raise ValueError(f"output time {outs[-1]} s lies after time.end = {self.end} s")
        return self


class _Scene(_Model):
    time: Time

    def to_json(self) -> str:
        return self.model_dump_json()

    dimension: ClassVar[int]
    has_moisture: ClassVar[bool]

    def _check_resolved(self, width: float, what: str) -> None:
        spacing = self.particles.spacing
        if width < MIN_SPACINGS_PER_SOURCE * spacing:
            raise ValueError(
                f"the source ({what} = {width} m) is not resolved by particles.spacing = "
                f"{spacing} m: the spacing must be at most {width / MIN_SPACINGS_PER_SOURCE} m"
            )


class Rod(_Scene):
    """Paper section 3.3: a heated stretch of an unbounded line, temperature only."""

    scene: Literal["rod"]
    material: RodMaterial
    initial: RodInitial
    source: RodSource
    domain: RodDomain
    particles: LineParticles

    dimension: ClassVar[int] = 1
    has_moisture: ClassVar[bool] = False

    @model_validator(mode="after")
    def _cross_checks(self) -> "Rod":
        if self.source.half_width >= self.domain.half_length:
            raise ValueError("source.half_width must be smaller than domain.half_length")
        self._check_resolved(2 * self.source.half_width, "width 2 * half_width")
        return self


class Cylinder(_Scene):
    """Paper section 4: a cylindrical heat source in unsaturated soil, heat and moisture."""

    scene: Literal["cylinder"]
    material: CylinderMaterial
    initial: CylinderInitial
    source: CylinderSource
    domain: CylinderDomain
    particles: PlaneParticles

    dimension: ClassVar[int] = 2
    has_moisture: ClassVar[bool] = True

    @model_validator(mode="after")
    def _cross_checks(self) -> "Cylinder":
        if self.source.radius >= self.domain.radius:
            raise ValueError("source.radius must be smaller than domain.radius")
        self._check_resolved(2 * self.source.radius, "diameter 2 * radius")
        return self


Scenario = Annotated[Union[Rod, Cylinder], Field(discriminator="scene")]
_ADAPTER: TypeAdapter = TypeAdapter(Scenario)


def _one_line(err: ValidationError) -> str:
    # A key that does not belong (a typo, or a moisture key on a heat-only scene) says
    # more than the missing fields it usually comes with, so it is reported first, and a
    # bad value before a missing one.
    errors = sorted(err.errors(), key=lambda e: (e["type"] != "extra_forbidden", e["type"] == "missing"))
    first = errors[0]
    loc = [str(p) for p in first["loc"]]
    scene = None
    if loc and loc[0] in ("rod", "cylinder"):
        scene = loc.pop(0)  # the discriminator tag is not a field the user wrote
    where = ".".join(loc) or "scenario"
    if first["type"] == "extra_forbidden":
        msg = f"unknown key{f' for a {scene} scene' if scene else ''} (extra inputs are not permitted)"
    else:
        msg = first["msg"].removeprefix("Value error, ")
    more = len(errors) - 1
    return f"{where}: {msg}" + (f" (and {more} more problem{'s' * (more > 1)})" if more else "")


def parse_scenario(data: object) -> Rod | Cylinder:
    """Validate a mapping (e.g. parsed YAML) into a scenario; ScenarioError on failure."""
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as err:
        raise ScenarioError(_one_line(err)) from None


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``section.key=value`` overrides (value parsed as YAML) to a scenario mapping."""
    out = json.loads(json.dumps(data))
    for item in overrides:
        path, sep, raw = item.partition("=")
        if not sep or not path:
            raise ScenarioError(f"override {item!r}: expected section.key=value")
        keys = path.split(".")
        node = out
        for key in keys[:-1]:
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"override {item!r}: {key} is not a section")
        node[keys[-1]] = yaml.safe_load(raw)
    return out


def load_scenario(path: str | Path, overrides: list[str] | None = None) -> Rod | Cylinder:
    """Read and validate one scenario YAML file, with optional ``section.key=value`` overrides."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read the file ({err.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        # At an unexpected end of file PyYAML marks the line after the last one.
        where = f" at line {min(mark.line + 1, max(1, len(text.splitlines())))}" if mark else ""
        raise ScenarioError(f"{path}: not valid YAML{where}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario is a mapping with a 'scene' key")
    if overrides:
        data = apply_overrides(data, overrides)
    try:
        return parse_scenario(data)
    except ScenarioError as err:
        raise ScenarioError(f"{path}: {err}") from None


def scenario_from_json(text: str) -> Rod | Cylinder:
    """Rebuild a scenario from the JSON stored in a result file's attributes."""
    return parse_scenario(json.loads(text))


def json_schema() -> dict:
    return _ADAPTER.json_schema()

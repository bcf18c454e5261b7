"""Scenario files: the validated, frozen description of one simulation.

These models are the single home of every physical and numerical parameter.
Their keys are the public interface of the YAML files under ``config/``.
"""

from __future__ import annotations

import codecs
import copy
import json
import math
import re
from pathlib import Path
from typing import Annotated, ClassVar, Literal, Union

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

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


from .labels import shown  # noqa: E402  (messages print numbers the one way)


class ScenarioError(ValueError):
    """A scenario that cannot be run: bad file, bad YAML or an invalid field."""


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


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class RodMaterial(_Model):
    thermal_diffusivity: Diffusivity = Field(description="lambda, m^2/s")


class CylinderMaterial(_Model):
    thermal_diffusivity: Diffusivity = Field(description="lambda, m^2/s")
    moisture_diffusivity: Diffusivity = Field(description="D_w, m^2/s")
    thermal_moisture_diffusivity: ThermalMoistureDiffusivity = Field(description="D_T, m^2/(s K)")


class RodInitial(_Model):
    temperature: Temperature = Field(description="T0, degC")


class CylinderInitial(RodInitial):
    moisture: Fraction = Field(description="initial volumetric water content")


SourceRule = Literal["volume_fraction", "centre"]
_RULE_DOC = (
    "volume_fraction: each particle gets phi times the share of its volume inside the source "
    "(exact total heat input); centre: in or out by the particle's centre (the paper's rule)"
)


class RodSource(_Model):
    half_width: Length = Field(description="a, m: the source fills -a < x < a")
    strength: Strength = Field(description="phi, K/s")
    rule: SourceRule = Field("volume_fraction", description=_RULE_DOC)


class CylinderSource(_Model):
    radius: Length = Field(description="R, m")
    strength: Strength = Field(description="phi, K/s")
    rule: SourceRule = Field("volume_fraction", description=_RULE_DOC)


class RodDomain(_Model):
    half_length: Length = Field(description="m; beyond +-half_length the line stays at T0")


class CylinderDomain(_Model):
    radius: Length = Field(description="m; beyond it the soil stays at its initial state")


class _Particles(_Model):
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
        "streams 28 % fewer bytes per step and moves results by a few 1e-8 relative",
    )


class LineParticles(_Particles):
    arrangement: Literal["line"] = "line"


class PlaneParticles(_Particles):
    arrangement: Literal["rectangular", "staggered", "annular"] = "annular"


class Time(_Model):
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


class _Scene(_Model):
    time: Time

    def to_json(self) -> str:
        return self.model_dump_json()

    dimension: ClassVar[int]
    has_moisture: ClassVar[bool]

    def _check_resolved(self, width: float, what: str) -> None:
        spacing = self.particles.spacing
        if width < MIN_SPACINGS_PER_SOURCE * spacing:
            raise FieldProblem(
                "particles.spacing",
                f"the source ({what} = {shown(width)} m) is not resolved by particles.spacing = "
                f"{shown(spacing)} m: the spacing must be at most {shown(width / MIN_SPACINGS_PER_SOURCE, 'down')} m",
            )

    def _check_particle_count(self, count: float, domain: str) -> None:
        if count > MAX_PARTICLES:
            raise FieldProblem(
                "particles.spacing",
                f"particles.spacing = {shown(self.particles.spacing)} m fills {domain} with about "
                f"{shown(count)} particles, more than the operator can index ({MAX_PARTICLES:.3g})",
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
            raise FieldProblem("source.half_width", "must be smaller than domain.half_length")
        self._check_resolved(2 * self.source.half_width, "width 2 * half_width")
        self._check_particle_count(2 * self.domain.half_length / self.particles.spacing, "the line")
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
            raise FieldProblem("source.radius", "must be smaller than domain.radius")
        self._check_resolved(2 * self.source.radius, "diameter 2 * radius")
        self._check_particle_count(math.pi * (self.domain.radius / self.particles.spacing) ** 2, "the disk")
        return self


Scenario = Annotated[Union[Rod, Cylinder], Field(discriminator="scene")]
_ADAPTER: TypeAdapter = TypeAdapter(Scenario)


def _got(value: object) -> str:
    """The offending value, short, for a type or range error."""
    if isinstance(value, bool):
        return f" (got {str(value).lower()})"
    if isinstance(value, (int, float)):
        try:
            return f" (got {shown(float(value))})"
        except OverflowError:
            return " (got a number beyond the float range)"
    if isinstance(value, str) and yaml12_number(value) is not value:
        # PyYAML's safe_load follows YAML 1.1 and leaves 2.592e7 (no point or sign in the
        # exponent) as text, so a mapping read that way and dumped again arrives quoted.
        return (f" (got the text {value!r}: a number is written without quotes; yaml.safe_load reads "
                "1e-6 or 2.592e7 as text, soilsph.load_scenario as numbers)")
    if isinstance(value, str):
        return f" (got the text {value[:40]!r}{'...' if len(value) > 40 else ''})"
    return " (got null)" if value is None else f" (got a {type(value).__name__})"


_BOUNDS = {"greater_than": ("gt", "more than"), "greater_than_equal": ("ge", "at least"),
           "less_than": ("lt", "less than"), "less_than_equal": ("le", "at most")}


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
    problem = first.get("ctx", {}).get("error")
    if isinstance(problem, FieldProblem):
        loc += problem.field.split(".")
    where = ".".join(loc) or "scenario"
    if first["type"] == "extra_forbidden":
        msg = f"unknown key{f' for a {scene} scene' if scene else ''} (extra inputs are not permitted)"
    elif first["type"] in _BOUNDS:
        bound, words = _BOUNDS[first["type"]]
        msg = f"must be {words} {first['ctx'][bound]:g}" + _got(first["input"])
    else:
        msg = first["msg"].removeprefix("Value error, ")
        if first["type"] not in ("missing", "value_error") and not isinstance(first["input"], (dict, list)):
            msg += _got(first["input"])
    more = len(errors) - 1
    return f"{where}: {msg}" + (f" (and {more} more problem{'s' * (more > 1)})" if more else "")


def parse_scenario(data: object) -> Rod | Cylinder:
    """Validate a mapping (e.g. parsed YAML) into a scenario; ScenarioError on failure."""
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as err:
        raise ScenarioError(_one_line(err)) from None


# -- Reading YAML ------------------------------------------------------------------------

#: A scenario is a short text file; a larger file is not one, and would be read whole.
MAX_FILE_BYTES = 1 << 20
#: Nodes a document may hold with every alias written out: thousands of output times
#: fit; an alias bomb (each alias naming several copies of the last) does not.
MAX_NODES = 100_000

_YAML12_INT = re.compile(r"[-+]?[0-9]+$")
_YAML12_FINITE = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")
_YAML12_FLOAT = re.compile(_YAML12_FINITE.pattern + r"|[-+]?\.(inf|Inf|INF)$|\.(nan|NaN|NAN)$")


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader held to the YAML 1.2 core schema and to plain data.

    PyYAML follows YAML 1.1, where ``1e-6`` is text, ``yes`` and ``off`` are booleans,
    ``010`` is octal and ``1_000`` or ``1:30`` are numbers; YAML 1.2 reads each the other
    way, and with strict numeric fields the 1.1 reading would refuse ``1e-6``.  Only
    JSON's types are built: no dates, sets, binary or merge keys.
    """

    yaml_implicit_resolvers: dict = {}
    yaml_constructors: dict = {}

    def _number(self, node, kind):
        try:
            return kind(self.construct_scalar(node))
        except ValueError:
            raise yaml.constructor.ConstructorError(
                None, None, f"{node.value[:40]!r} is not a number", node.start_mark) from None

    def construct_int(self, node):
        return self._number(node, int)  # base 10: YAML 1.2 has no implicit octal

    def construct_float(self, node):
        if node.value.lstrip("+-").lower() in (".inf", ".nan"):
            return self.construct_yaml_float(node)
        return self._number(node, float)


for _tag, _pattern, _first in [
    ("null", r"~$|null$|Null$|NULL$|$", [*"~nN", ""]),  # "" : an empty value is null
    ("bool", r"true$|True$|TRUE$|false$|False$|FALSE$", list("tTfF")),
    ("int", _YAML12_INT.pattern, list("-+0123456789")),
    ("float", _YAML12_FLOAT.pattern, list("-+0123456789.")),
]:
    _Loader.add_implicit_resolver(f"tag:yaml.org,2002:{_tag}", re.compile(_pattern), _first)
for _tag, _build in [("null", _Loader.construct_yaml_null), ("bool", _Loader.construct_yaml_bool),
                     ("int", _Loader.construct_int), ("float", _Loader.construct_float),
                     ("str", _Loader.construct_yaml_str), ("seq", _Loader.construct_yaml_seq),
                     ("map", _Loader.construct_yaml_map)]:
    _Loader.add_constructor(f"tag:yaml.org,2002:{_tag}", _build)
_Loader.add_constructor(None, _Loader.construct_undefined)


def yaml12_number(value: object) -> object:
    """Text that YAML 1.2 reads as a finite number (``"1e-4"``), as that number; any other
    value unchanged.  For data a YAML 1.1 loader (Snakemake's) has read."""
    if isinstance(value, str) and _YAML12_INT.fullmatch(value):
        return int(value)
    if isinstance(value, str) and _YAML12_FINITE.fullmatch(value):
        return float(value)
    return value


class _TreeProblem(Exception):
    def __init__(self, where: str, problem: str):
        super().__init__(f"{where or 'document'}: {problem}")


def _check_tree(root: yaml.Node) -> None:
    """Refuse, before anything is built, what PyYAML would accept silently: a key given
    twice (it keeps the last), a key that is not a name, aliases that expand beyond
    MAX_NODES or that contain themselves.  Iterative, so its own depth sets no limit."""
    sizes: dict[int, int] = {}
    children: dict[int, list] = {}
    stack = [(root, "", False)]
    while stack:
        node, where, closing = stack.pop()
        key = id(node)
        if closing:
            sizes[key] = 1 + sum(sizes[id(c)] for c, _ in children.pop(key))
            if sizes[key] > MAX_NODES:
                raise _TreeProblem(where, f"with its aliases written out, the value at line {node.start_mark.line + 1} "
                                          f"holds more than {MAX_NODES:,} values")
            continue
        if key in sizes:
            continue
        if key in children:
            raise _TreeProblem(where, f"the alias at line {node.start_mark.line + 1} names a value that contains it")
        kids = []
        if isinstance(node, yaml.SequenceNode):
            kids = [(c, f"{where}[{i}]") for i, c in enumerate(node.value)]
        elif isinstance(node, yaml.MappingNode):
            first_line: dict[str, int] = {}
            for k, v in node.value:
                if not isinstance(k, yaml.ScalarNode) or k.tag != "tag:yaml.org,2002:str":
                    raise _TreeProblem(where, f"the key at line {k.start_mark.line + 1} is not a name")
                path = f"{where}.{k.value}" if where else k.value
                if k.value in first_line:
                    raise _TreeProblem(path, f"duplicate key at line {k.start_mark.line + 1} "
                                             f"(first at line {first_line[k.value]})")
                first_line[k.value] = k.start_mark.line + 1
                kids.append((v, path))
        children[key] = kids
        stack.append((node, where, True))
        stack.extend((c, path, False) for c, path in kids)


def _load_yaml(text: str, source: str) -> object:
    """One YAML document under the rules of ``_Loader`` and ``_check_tree``; ScenarioError
    naming ``source`` (a file, or an override) otherwise."""
    loader = None
    try:
        loader = _Loader(text)  # its reader refuses non-printable characters at once
        node = loader.get_single_node()
        if node is None:
            return None
        _check_tree(node)
        return loader.construct_document(node)
    except _TreeProblem as err:
        raise ScenarioError(f"{source}: {err}") from None
    except yaml.reader.ReaderError as err:
        line = text[: err.position].count("\n") + 1
        raise ScenarioError(f"{source}: character U+{err.character:04X} at line {line} is not allowed") from None
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        # At an unexpected end of file PyYAML marks the line after the last one.
        where = f" at line {min(mark.line + 1, max(1, len(text.splitlines())))}" if mark else ""
        problem = " ".join(", ".join(filter(None, (err.context, err.problem))).split())
        raise ScenarioError(f"{source}: not valid YAML{where}: {problem}".rstrip(": ")) from None
    except yaml.YAMLError as err:
        raise ScenarioError(f"{source}: not valid YAML: {' '.join(str(err).split())}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: not valid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def read_yaml(path: str | Path) -> dict:
    """The mapping in one YAML file (UTF-8, at most MAX_FILE_BYTES); ScenarioError naming
    the file for anything else."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read the file ({err.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"{path}: larger than {MAX_FILE_BYTES >> 20} MiB, so not a scenario or config file")
    if raw.startswith((codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE, codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise ScenarioError(f"{path}: UTF-16 or UTF-32 text (it starts with a byte-order mark); save it as UTF-8")
    if b"\0" in raw:
        raise ScenarioError(f"{path}: not text (it holds NUL bytes: binary, or UTF-16 without a byte-order "
                            "mark); save it as UTF-8")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ScenarioError(f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at line {line}); "
                            "save it as UTF-8") from None
    data = _load_yaml(text, str(path))
    if data is None:
        raise ScenarioError(f"{path}: the file is empty")
    if not isinstance(data, dict):
        kind = {str: "text", list: "a list"}.get(type(data), "a single value")
        raise ScenarioError(f"{path}: the file holds {kind}, not a mapping of keys")
    return data


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``section.key=value`` overrides (value parsed as YAML) to a scenario mapping."""
    out = copy.deepcopy(data)
    for item in overrides:
        path, sep, raw = item.partition("=")
        keys = path.strip().split(".")
        if not sep or not all(keys):
            raise ScenarioError(f"override {item!r}: expected section.key=value")
        node = out
        for key in keys[:-1]:
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"override {item!r}: {key} is not a section")
        node[keys[-1]] = _load_yaml(raw, f"override {item!r}")
    return out


def load_scenario(path: str | Path, overrides: list[str] | None = None) -> Rod | Cylinder:
    """Read and validate one scenario YAML file, with optional ``section.key=value`` overrides."""
    data = read_yaml(path)
    if overrides:
        try:
            data = apply_overrides(data, overrides)
        except ScenarioError as err:
            raise ScenarioError(f"{path}: {err}") from None
    try:
        return parse_scenario(data)
    except ScenarioError as err:
        raise ScenarioError(f"{path}: {err}") from None


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    out = dict(pairs)
    if len(out) < len(pairs):
        seen = set()
        raise ValueError(f"duplicate key {next(k for k, _ in pairs if k in seen or seen.add(k))!r}")
    return out


def scenario_from_json(text: str) -> Rod | Cylinder:
    """Rebuild a scenario from the JSON stored in a result file's attributes."""
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys)
    except (TypeError, ValueError, RecursionError) as err:
        raise ScenarioError(f"stored scenario: not valid JSON ({' '.join(str(err).split())})") from None
    try:
        return parse_scenario(data)
    except ScenarioError as err:
        raise ScenarioError(f"stored scenario: {err}") from None


def json_schema() -> dict:
    return _ADAPTER.json_schema()

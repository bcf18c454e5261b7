"""Parameter sweeps: one run per point, gathered into one labelled dataset and a table.

A sweep names a base scene, fixed overrides, and lists of values per swept parameter;
its points are the product of those lists.  A point is a typed value, ``SweepPoint``: its
values by parameter and the complete scenario it runs, made once from the validated
config and carried to its run in one JSON point file.  The parameter names are short
aliases (they become Snakemake wildcards) for scenario fields:
"""

from __future__ import annotations

import copy
import itertools
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

import numpy as np
from pydantic import (BaseModel, BeforeValidator, ConfigDict, Field, StrictFloat, StrictInt, StrictStr,
                      ValidationError, field_validator)

from ..labels import format_count, format_time
from ..parameters import scaled_load
from ..scenario import Scenario, ScenarioError, load_scenario, parse_scenario, read_yaml, scenario_from_json, \
    yaml12_number
from ..variables import ATTRIBUTES, ERRORS, global_attrs
from ..variables import attrs as variable_attrs

if TYPE_CHECKING:
    import xarray as xr

#: Sweep parameter -> scenario field it overrides.
PARAMETERS = {
    "arrangement": "particles.arrangement",
    "spacing_ratio": "particles.spacing",  # given as R / spacing (or a / spacing for the rod)
    "rule": "source.rule",
    "kernel": "particles.kernel",
    "smoothing": "particles.smoothing_ratio",
    "operator": "particles.operator",
    "integrator": "time.integrator",
    "step": "time.step",
    "load": None,  # no one field: a factor on every source's strength and power, schedules kept (_scale_sources)
}
#: A scenario field by its dotted path, list entries by number: ``materials.backfill.conductivity``,
#: ``sources.0.depth``.
_FIELD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)+$")


def _parameter(name: object) -> object:
    if isinstance(name, str) and (name in PARAMETERS or _FIELD.fullmatch(name)):
        return name
    raise ValueError(f"{name!r} is neither a sweep parameter ({', '.join(PARAMETERS)}) nor a scenario field's dotted "
                     "path (section.key, e.g. materials.backfill.conductivity)")


#: What a sweep varies: a short alias (``PARAMETERS``), or any scenario field by its path.
SweepParameter = Annotated[str, BeforeValidator(_parameter)]


def _number_or_text(value: object) -> object:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"a swept value is a number or text (got {json.dumps(value)})")
    return value


#: A swept value keeps its type from the config to the point file: 5 and 5.0 name two paths.
SweepValue = Annotated[Union[StrictInt, StrictFloat, StrictStr], BeforeValidator(_number_or_text)]

#: The run attributes each point contributes to the gathered dataset (declared, with
#: their units, in soilsph.variables.ATTRIBUTES).
RUN_METRICS = ("solve_wall_time", "setup_wall_time", "particles", "steps", "operator_applications")
#: What each point's run says of its sources at every output time, where it has sources:
#: the gathered variable, and the run's variable it is the largest over the sources of.
SOURCE_SUMMARIES = {"hottest_source_temperature": "source_temperature",
                    "source_temperature_error_max": "source_temperature_error"}
COUNTS = ("particles", "steps", "operator_applications")


class Sweep(BaseModel):
    """One sweep of the pipeline config: a base scene, fixed values, and the values to vary."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    base: str = Field(description="scene file under config/scenes/, without .yaml")
    fixed: dict[str, Any] = Field(default_factory=dict, description="section.key: value, for every point")
    vary: dict[SweepParameter, list[SweepValue]] = Field(description="parameter: values; the points are their product")
    figures: list[Literal["work_precision", "convergence", "response"]] = Field(
        default_factory=lambda: ["work_precision", "convergence"],
        description="the atlas figures drawn of it: error against wall time and against spacing (which need an "
                    "exact solution and spacing_ratio), or the hottest source against the first swept value")
    label: str | None = Field(None, description="the first swept value in words, with its units, for its figures")

    @field_validator("vary")
    @classmethod
    def _values(cls, vary):
        for name, values in vary.items():
            if not values:
                raise ValueError(f"{name}: give at least one value")
        # Snakemake reads the config as YAML 1.1 (1e-4 is text there) and the package as
        # YAML 1.2: one reading, so that both name the points alike.
        vary = {name: [yaml12_number(v) for v in values] for name, values in vary.items()}
        for name in ("spacing_ratio", "load"):
            given = vary.get(name, [])
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in given):
                raise ValueError(f"{name}: each value must be a positive number (got {given})")
        for name, values in vary.items():
            if len(set(values)) < len(values):  # 10 and 10.0 too: one place in the gathered grid
                raise ValueError(f"{name}: give each value once (got {values})")
        return vary


class SweepPoint(BaseModel):
    """One point of a sweep: its values by parameter and the complete scenario it runs."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sweep: StrictStr = Field(min_length=1, description="the sweep's name in the pipeline config")
    values: dict[SweepParameter, SweepValue] = Field(min_length=1, description="parameter: value, in the sweep's order")
    scenario: Scenario = Field(description="the base scene with the sweep's fixed values and this point's")

    @property
    def name(self) -> str:
        return point_name(self.values)

    def to_json(self) -> str:
        return self.model_dump_json(indent=2) + "\n"


def points(sweep: Sweep) -> list[dict]:
    """Every point of ``sweep`` (its 'vary' lists' product), as {parameter: value}."""
    vary = sweep.vary
    names = list(vary)
    return [dict(zip(names, combo)) for combo in itertools.product(*(vary[n] for n in names))]


def point_name(values: dict) -> str:
    """The point as a path, ``name~value/name~value``: Snakemake's Paramspace pattern."""
    return "/".join(f"{k}~{v}" for k, v in values.items())


def sweep_points(name: str, sweep: Sweep, scene_path) -> list[SweepPoint]:
    """Every point of the sweep ``name`` whose base scene is ``scene_path``, each with its scenario."""
    return [make_point(name, sweep, scene_path, values) for values in points(sweep)]


def find_point(name: str, sweep: Sweep, scene_path, point: str) -> SweepPoint:
    """The point of the sweep ``name`` that ``point`` (a path from ``point_name``) names."""
    by_name = {point_name(values): values for values in points(sweep)}
    if point.strip("/") not in by_name:
        raise ScenarioError(f"sweep point {point!r} is not one of the sweep's points, e.g. {next(iter(by_name))!r}")
    return make_point(name, sweep, scene_path, by_name[point.strip("/")])


def make_point(name: str, sweep: Sweep, scene_path, values: dict) -> SweepPoint:
    """The point ``values`` of a sweep: the base scene, then the fixed values, then the
    point's own (spacing_ratio as a spacing, step 'auto' as no step), validated once."""
    base = load_scenario(scene_path)
    data = copy.deepcopy(read_yaml(scene_path))
    settings = list(sweep.fixed.items())
    load = 1.0
    for parameter, value in values.items():
        if parameter == "load":
            load = value
            continue
        if parameter == "spacing_ratio":
            value = base.source_width / float(value)
        if parameter == "step" and value == "auto":
            value = None
        settings.append((PARAMETERS.get(parameter, parameter), value))
    try:
        for field, value in settings:
            _set(data, field, value)
        if load != 1.0:
            _scale_sources(data, load)
        scenario = parse_scenario(data)
    except ScenarioError as err:
        raise ScenarioError(f"{scene_path} at {point_name(values)}: {err}") from None
    return SweepPoint(sweep=name, values=values, scenario=scenario)


def _scale_sources(data: dict, factor) -> None:
    """Every source's strength and power (as given: numbers or schedules) times ``factor``
    (positive: ``Sweep._values``)."""
    blocks = data.get("sources") if isinstance(data.get("sources"), list) else [data.get("source")]
    for block in blocks:
        for key in ("strength", "power"):
            if isinstance(block, dict) and block.get(key) is not None:
                scaled = scaled_load(block[key], float(factor))
                if scaled is not None:  # one that is not a load: its own field says why, on parsing
                    block[key] = scaled


def _set(data: dict, field: str, value) -> None:
    """Set ``section.key`` of a scenario mapping, making a section where it is missing; a
    list's entries by number (``sources.1.depth``)."""
    *sections, key = field.split(".")
    for section in sections:
        if isinstance(data, list):
            data = data[_index(data, section, field)]
        else:
            data = data.setdefault(section, {})
        if not isinstance(data, (dict, list)):
            raise ScenarioError(f"{field}: {section} is not a section")
    if isinstance(data, list):
        data[_index(data, key, field)] = copy.deepcopy(value)
    else:
        data[key] = copy.deepcopy(value)


def _index(entries: list, key: str, field: str) -> int:
    if not (key.isdigit() and int(key) < len(entries)):
        raise ScenarioError(f"{field}: {key} is not an entry of the list (0 to {len(entries) - 1})")
    return int(key)


def write_point(point: SweepPoint, path) -> Path:
    from ..files import write_text

    return write_text(path, point.to_json())


def read_point(path) -> SweepPoint:
    """A point file, validated; ScenarioError with one line naming the file if it is not one.

    The file is JSON, which YAML 1.2 reads as it is: so it is read under the scenario
    files' rules (UTF-8, no duplicate keys, bounded size), and its scenario checked by
    the scenario's own messages.
    """
    data = read_yaml(path)
    if "scenario" not in data:
        raise ScenarioError(f"{path}: scenario: missing (a point file holds sweep, values and scenario)")
    try:
        scenario = parse_scenario(data["scenario"])
    except ScenarioError as err:
        where = "" if str(err).startswith("scenario: ") else "scenario."  # the field inside, or the whole
        raise ScenarioError(f"{path}: {where}{err}") from None
    try:
        return SweepPoint.model_validate({**data, "scenario": scenario})
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(map(str, first["loc"]))
        raise ScenarioError(f"{path}: {where}: {first['msg'].removeprefix('Value error, ')}") from None


def run_point(point: SweepPoint, output, threads: int | None = None, exact: bool = True) -> None:
    """Run one sweep point and write its full result (all particles) to ``output``;
    ``exact``: False leaves out the exact solution and the errors."""
    from ..io import write
    from ..run import simulate

    ds = simulate(point.scenario, threads_requested=threads, exact=exact)
    ds.attrs["sweep_point"] = point.name
    write(ds, output)


def _grid(name: str, sweep: Sweep, points: list[SweepPoint], results) -> list[tuple[int, ...]]:
    """Where each point sits in the sweep's grid; ScenarioError if a point is not the sweep's."""
    if len(points) != len(results):
        raise ScenarioError(f"sweep {name!r}: {len(points)} point files for {len(results)} result files")
    names = list(sweep.vary)
    at = []
    for point in points:
        if point.sweep != name:
            raise ScenarioError(f"sweep {name!r}: point {point.name!r} belongs to the sweep {point.sweep!r}")
        if list(point.values) != names or any(point.values[n] not in sweep.vary[n] for n in names):
            raise ScenarioError(f"sweep {name!r}: point {point.name!r} is not one of the sweep's points")
        at.append(tuple(sweep.vary[n].index(point.values[n]) for n in names))
        if at[-1] in at[:-1]:
            raise ScenarioError(f"sweep {name!r}: point {point.name!r} is given twice")
    return at


def gather(name: str, sweep: Sweep, points: list[SweepPoint], results) -> xr.Dataset:
    """One dataset, one dimension per swept parameter (plus time); NaN where a point is absent.

    ``results[k]`` is the run of ``points[k]``: each point's values say where its run
    goes, and a result whose scenario is not its point's is refused.
    """
    at = _grid(name, sweep, points, results)
    import xarray as xr

    from ..io import read

    vary = sweep.vary
    names = list(vary)
    shape = [len(vary[n]) for n in names]
    coords = {n: (n, [str(v) if isinstance(v, str) else v for v in vary[n]]) for n in names}
    first = read(results[0])
    times = first.time.values
    errors = [e for e in ERRORS if e in first]  # a heat-only scene has no moisture errors
    summaries = {name: of for name, of in SOURCE_SUMMARIES.items() if of in first}
    per_time = errors + list(summaries)
    data = {}
    for var in per_time:
        data[var] = np.full(shape + [len(times)], np.nan)
    for var in RUN_METRICS:
        data[var] = np.full(shape, np.nan)
    for point, path, where in zip(points, results, at):
        ds = read(path)
        # By the fields: a run keeps its exact solution's cache on its scenario (a private attribute).
        if "scenario" not in ds.attrs or scenario_from_json(ds.attrs["scenario"]).model_dump() != \
                point.scenario.model_dump():
            raise ScenarioError(f"{path}: not the run of the point {point.name!r} (its scenario differs)")
        for var in errors:
            data[var][where] = ds[var].values
        for var, of in summaries.items():
            data[var][where] = ds[of].values.max(axis=1)
        for var in RUN_METRICS:
            data[var][where] = float(ds.attrs[var])
    out = xr.Dataset(coords={**coords, "time": ("time", times, first.time.attrs)})
    for var in errors:
        out[var] = (names + ["time"], data[var], first[var].attrs)
    for var in summaries:
        out[var] = (names + ["time"], data[var], variable_attrs(var))
    for var in RUN_METRICS:
        out[var] = (names, data[var], {"units": ATTRIBUTES[var].units, "long_name": ATTRIBUTES[var].meaning})
    out.attrs = global_attrs(Conventions="CF-1.8", title=f"soilsph sweep {name}",
                             software_version=first.attrs["software_version"], base_scenario=first.attrs["scenario"],
                             error_region=first.attrs["error_region"],
                             sweep=json.dumps({**sweep.model_dump(), "name": name}))
    return out


def table(ds: xr.Dataset) -> tuple[str, str]:
    """The gathered sweep as (CSV, Markdown), one row per point, errors at the last time.

    The CSV is for programs (plain integers); the Markdown for people (counts with
    thousands separators, the time in a unit that suits it).  A column with no value at
    any point is left out of both.
    """
    names = [d for d in ds.dims if d != "time"]
    last = ds.isel(time=-1)
    errors = [e for e in (*ERRORS, *SOURCE_SUMMARIES) if e in ds and np.isfinite(last[e]).any()]
    cols = names + errors + list(RUN_METRICS)
    csv_rows, md_rows = [], []
    for combo in itertools.product(*(range(ds.sizes[n]) for n in names)):
        sel = last.isel(dict(zip(names, combo)))
        if np.isnan(float(sel["solve_wall_time"])):
            continue
        # Errors in three significant digits of their exponent form, a temperature as read.
        common = [str(sel[n].values) for n in names] + [
            f"{float(sel[e]):.4g}" if ds[e].attrs.get("units") == "degC" else f"{float(sel[e]):.3e}" for e in errors]
        csv_rows.append(common + _run_cells(sel, lambda n: str(int(n))))
        md_rows.append(common + _run_cells(sel, format_count))
    csv = "\n".join([",".join(cols)] + [",".join(r) for r in csv_rows]) + "\n"
    t_last = float(ds.time[-1])
    md = [f"Errors at t = {format_time(t_last)} ({ds.attrs['error_region']}); wall times (s) on this machine.", "",
          "| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    md += ["| " + " | ".join(r) + " |" for r in md_rows]
    return csv, "\n".join(md) + "\n"


def _run_cells(sel: xr.Dataset, count) -> list[str]:
    """One point's run figures: counts through ``count``, wall times to three digits."""
    return [count(sel[f]) if f in COUNTS else f"{float(sel[f]):.3g}" for f in RUN_METRICS]


def write_gathered(name: str, sweep: Sweep, points, results, out_nc, out_csv, out_md) -> None:
    from ..files import write_text
    from ..io import write

    ds = gather(name, sweep, list(points), list(results))
    write(ds, out_nc)
    csv, md = table(ds)
    write_text(out_csv, csv)
    write_text(out_md, md)


def observed_order(spacings, errors) -> float:
    """Least-squares slope of log(error) against log(spacing)."""
    spacings, errors = np.asarray(spacings, float), np.asarray(errors, float)
    ok = np.isfinite(errors) & (errors > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(spacings[ok]), np.log(errors[ok]), 1)[0])

"""Parameter sweeps: one run per point, gathered into one labelled dataset and a table.

A sweep names a base scene, fixed overrides, and lists of values per swept parameter;
its points are the product of those lists.  The parameter names are short aliases (they
become Snakemake wildcards) for scenario fields:
"""

from __future__ import annotations

import itertools
import json
from typing import TYPE_CHECKING

import numpy as np

from ..labels import format_count, format_time
from ..scenario import ScenarioError, load_scenario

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
}

#: What each run contributes to the gathered dataset: (attribute, units, meaning).
RUN_FIGURES = {
    "solve_wall_time": ("s", "wall time of the time stepping, numba compilation excluded"),
    "setup_wall_time": ("s", "wall time of arrangement, neighbour search, operator and spectral bound"),
    "particles": ("1", "number of domain particles"),
    "steps": ("1", "time steps (Krylov: basis vectors)"),
    "operator_applications": ("1", "applications of the SPH operator to one field"),
}
COUNTS = ("particles", "steps", "operator_applications")
ERRORS = ["temperature_error_l2", "temperature_error_max", "moisture_error_l2", "moisture_error_max"]


def points(sweep: dict) -> list[dict]:
    """Every point of ``sweep`` (its 'vary' lists' product), as {parameter: value}."""
    vary = sweep["vary"]
    names = list(vary)
    return [dict(zip(names, combo)) for combo in itertools.product(*(vary[n] for n in names))]


def point_name(point: dict) -> str:
    """The point as a path, ``name~value/name~value``: Snakemake's Paramspace pattern."""
    return "/".join(f"{k}~{v}" for k, v in point.items())


def parse_point(sweep: dict, name: str) -> dict:
    """Inverse of point_name, with each value taken (typed) from the sweep's lists."""
    for point in points(sweep):
        if point_name(point) == name.strip("/"):
            return point
    raise ScenarioError(f"sweep point {name!r} is not one of the sweep's points, e.g. {point_name(points(sweep)[0])!r}")


def overrides(scene_path, sweep: dict, point: dict) -> list[str]:
    """The ``section.key=value`` overrides that turn the base scene into this point."""
    base = load_scenario(scene_path)
    width = base.source_width
    # JSON is YAML: numbers, lists, strings and null all survive the round trip.
    sets = [f"{k}={json.dumps(v)}" for k, v in sweep.get("fixed", {}).items()]
    for name, value in point.items():
        if name == "spacing_ratio":
            value = width / float(value)
        if name == "step" and value == "auto":
            value = None
        sets.append(f"{PARAMETERS[name]}={json.dumps(value)}")
    return sets


def point_scenario(scene_path, sweep: dict, point: dict):
    """The scenario of one sweep point: the base scene with the point's overrides."""
    return load_scenario(scene_path, overrides(scene_path, sweep, point))


def run_point(scene_path, sweep: dict, point: dict, output, threads: int | None = None) -> None:
    """Run one sweep point and write its full result (all particles) to ``output``."""
    from ..io import write
    from ..run import simulate

    ds = simulate(point_scenario(scene_path, sweep, point), threads_requested=threads)
    ds.attrs["sweep_point"] = point_name(point)
    write(ds, output)


def gather(files, sweep: dict) -> xr.Dataset:
    """One dataset, one dimension per swept parameter (plus time); NaN where a point is absent."""
    import xarray as xr

    from ..io import read

    vary = sweep["vary"]
    names = list(vary)
    shape = [len(vary[n]) for n in names]
    coords = {n: (n, [str(v) if isinstance(v, str) else v for v in vary[n]]) for n in names}
    index = {point_name(p): tuple(vary[n].index(p[n]) for n in names) for p in points(sweep)}
    first = read(files[0])
    times = first.time.values
    errors = [e for e in ERRORS if e in first]  # a heat-only scene has no moisture errors
    data = {}
    for name in errors:
        data[name] = np.full(shape + [len(times)], np.nan)
    for name in RUN_FIGURES:
        data[name] = np.full(shape, np.nan)
    for path in files:
        ds = read(path)
        at = index[ds.attrs["sweep_point"]]
        for name in errors:
            data[name][at] = ds[name].values
        for name in RUN_FIGURES:
            data[name][at] = float(ds.attrs[name])
    out = xr.Dataset(coords={**coords, "time": ("time", times, first.time.attrs)})
    for name in errors:
        out[name] = (names + ["time"], data[name], first[name].attrs)
    for name, (units, meaning) in RUN_FIGURES.items():
        out[name] = (names, data[name], {"units": units, "long_name": meaning})
    out.attrs = {"Conventions": "CF-1.8", "title": f"soilsph sweep {sweep.get('name', '')}",
                 "software_version": first.attrs["software_version"], "base_scenario": first.attrs["scenario"],
                 "error_region": first.attrs["error_region"], "sweep": json.dumps(sweep)}
    return out


def table(ds: xr.Dataset) -> tuple[str, str]:
    """The gathered sweep as (CSV, Markdown), one row per point, errors at the last time.

    The CSV is for programs (plain integers); the Markdown for people (counts with
    thousands separators, the time in a unit that suits it).  A column with no value at
    any point is left out of both.
    """
    names = [d for d in ds.dims if d != "time"]
    last = ds.isel(time=-1)
    errors = [e for e in ERRORS if e in ds and np.isfinite(last[e]).any()]
    cols = names + errors + list(RUN_FIGURES)
    csv_rows, md_rows = [], []
    for combo in itertools.product(*(range(ds.sizes[n]) for n in names)):
        sel = last.isel(dict(zip(names, combo)))
        if np.isnan(float(sel["solve_wall_time"])):
            continue
        common = [str(sel[n].values) for n in names] + [f"{float(sel[e]):.3e}" for e in errors]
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
    return [count(sel[f]) if f in COUNTS else f"{float(sel[f]):.3g}" for f in RUN_FIGURES]


def write_gathered(files, sweep: dict, out_nc, out_csv, out_md) -> None:
    from ..files import write_text
    from ..io import write

    ds = gather(list(files), sweep)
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

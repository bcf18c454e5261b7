"""Command line: ``soilsph run | validate | schema``.

Bad input ends with exit status 2 and one line on stderr naming the field and the
reason; no traceback, and no output file.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from .scenario import ScenarioError, json_schema, load_scenario
from .system import StabilityError

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3


def _run(args) -> int:
    from .io import write
    from .simulate import simulate

    scenario = load_scenario(args.scenario)
    out = Path(args.output) if args.output else Path("results/runs") / (Path(args.scenario).stem + ".nc")
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = lambda msg, cat, *a, **k: print(f"soilsph: warning: {msg}", file=sys.stderr)
        ds = simulate(scenario, progress=not args.quiet)
    write(ds, out)
    if not args.quiet:
        errs = ", ".join(f"{v.split('_')[0]} {ds[v].values.max():.3g}" for v in ds.data_vars if v.endswith("_error_l2"))
        print(f"{out}: {ds.attrs['particles']} particles, {ds.attrs['steps']} steps of {ds.attrs['integrator']}, "
              f"solve {ds.attrs['solve_wall_time']:.2f} s; worst relative L2 error: {errs}", file=sys.stderr)
    return 0


def _validate(args) -> int:
    sc = load_scenario(args.scenario)
    print(f"{args.scenario}: valid {sc.scene} scenario")
    return 0


def _schema(args) -> int:
    print(json.dumps(json_schema(), indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="soilsph", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario and write its NetCDF result")
    run.add_argument("scenario", help="scenario YAML file")
    run.add_argument("-o", "--output", help="NetCDF file to write (default results/runs/<name>.nc)")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    run.set_defaults(func=_run)
    val = sub.add_parser("validate", help="check a scenario file without running it")
    val.add_argument("scenario")
    val.set_defaults(func=_validate)
    sch = sub.add_parser("schema", help="print the JSON Schema of scenario files")
    sch.set_defaults(func=_schema)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as err:
        print(f"soilsph: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except StabilityError as err:
        print(f"soilsph: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT if "exceeds" in str(err) else EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print("soilsph: interrupted; no result written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

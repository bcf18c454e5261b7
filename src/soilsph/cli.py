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

from . import __version__
from .engine.system import StabilityError, StepRefused
from .scenario import ScenarioError, json_schema, load_scenario, shown
from .threads import ThreadsError

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3


def _run(args) -> int:
    from .io import write
    from .simulate import simulate

    scenario = load_scenario(args.scenario, args.set)
    out = Path(args.output) if args.output else Path("results/runs") / (Path(args.scenario).stem + ".nc")
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = lambda msg, cat, *a, **k: print(f"soilsph: warning: {msg}", file=sys.stderr)
        ds = simulate(scenario, progress=not args.quiet, threads_requested=args.threads)
    write(ds, out)
    if not args.quiet:
        errs = ", ".join(f"{v.split('_')[0]} {ds[v].values.max():.3g}" for v in ds.data_vars if v.endswith("_error_l2"))
        print(f"{out}: {ds.attrs['particles']} particles, {ds.attrs['steps']} steps of {ds.attrs['integrator']}, "
              f"solve {ds.attrs['solve_wall_time']:.2f} s; worst relative L2 error: {errs}", file=sys.stderr)
    return 0


def _particles(args) -> int:
    from .io import write
    from .simulate import particle_dataset

    write(particle_dataset(load_scenario(args.scenario, args.set)), args.output)
    return 0


def _figure(args) -> int:
    from .workflow.figures import FIGURES

    FIGURES[args.name](*args.inputs, output=args.output)
    return 0


def _sweep_run(args) -> int:
    from .workflow.sweeps import parse_point, run_point
    from .workflow.config import load_config

    cfg = load_config(args.config, args.atlas)
    sweep = cfg.sweep(args.sweep).model_dump()
    scene = Path(args.config).parent / "scenes" / f"{sweep['base']}.yaml"
    run_point(scene, sweep, parse_point(sweep, args.point), args.output, args.threads)
    return 0


def _sweep_gather(args) -> int:
    from .workflow.sweeps import write_gathered
    from .workflow.config import load_config

    sweep = load_config(args.config, args.atlas).sweep(args.sweep).model_dump()
    write_gathered(args.inputs, {**sweep, "name": args.sweep}, args.nc, args.csv, args.md)
    return 0


def _validate(args) -> int:
    from .simulate import Engine

    sc = load_scenario(args.scenario, args.set)
    # The stability limit comes from the assembled operator, so validate builds it (as
    # run does, before any step) to refuse what run would refuse.
    engine = Engine.build(sc)
    integrator = engine.integrator()
    stepping = "exact in time" if sc.time.integrator == "krylov" else f"step {shown(integrator.step)} s"
    print(f"{args.scenario}: valid {sc.scene} scenario: {engine.particles.n_inner} particles, explicit step "
          f"limit {shown(engine.system.explicit_step_limit(), 'down')} s, {integrator.name} {stepping}")
    return 0


def _schema(args) -> int:
    print(json.dumps(json_schema(), indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    # Plain words: argparse prints them as they are, so the docstring's ``markup`` would show.
    p = argparse.ArgumentParser(prog="soilsph", description="Heat and moisture in soil by SPH (Chen & Bai 2015): "
                                "run scenarios, sweeps and figures.")
    p.add_argument("--version", action="version", version=f"soilsph {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario and write its NetCDF result")
    run.add_argument("scenario", help="scenario YAML file")
    run.add_argument("-o", "--output", help="NetCDF file to write (default results/runs/<name>.nc)")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    run.set_defaults(func=_run)
    val = sub.add_parser("validate", help="check a scenario file without running it")
    val.add_argument("scenario")
    val.set_defaults(func=_validate)
    part = sub.add_parser("particles", help="write a scenario's particle arrangement (no run) as NetCDF")
    part.add_argument("scenario")
    part.add_argument("-o", "--output", required=True)
    part.set_defaults(func=_particles)
    for p_ in (run, val, part):
        p_.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one scenario value (repeatable), e.g. --set particles.spacing=0.025")
    srun = sub.add_parser("sweep-run", help="run one point of a sweep named in the pipeline config")
    srun.add_argument("config", help="the pipeline config, e.g. config/config.yaml")
    srun.add_argument("sweep", help="sweep name")
    srun.add_argument("point", help="the point, name~value/name~value (Snakemake's Paramspace pattern)")
    srun.add_argument("-o", "--output", required=True)
    srun.set_defaults(func=_sweep_run)
    srun.add_argument("--atlas", help="which sweep set of the config (default: the config's 'atlas')")
    for p_ in (run, srun):
        p_.add_argument("--threads", metavar="N",
                        help="threads for the engine's loops (default: SOILSPH_THREADS, OMP_NUM_THREADS, "
                             "else every CPU this process may use; one thread for small problems)")
    sgat = sub.add_parser("sweep-gather", help="gather a sweep's runs into one dataset and a table")
    sgat.add_argument("config")
    sgat.add_argument("sweep")
    sgat.add_argument("inputs", nargs="+")
    sgat.add_argument("--nc", required=True)
    sgat.add_argument("--csv", required=True)
    sgat.add_argument("--md", required=True)
    sgat.set_defaults(func=_sweep_gather)
    sgat.add_argument("--atlas", help="which sweep set of the config (default: the config's 'atlas')")
    fig = sub.add_parser("figure", help="draw one figure from NetCDF results")
    fig.add_argument("name", help="figure name, e.g. fig05")
    fig.add_argument("inputs", nargs="+", help="NetCDF files the figure reads")
    fig.add_argument("-o", "--output", required=True, help="PNG path (a PDF is written beside it)")
    fig.set_defaults(func=_figure)
    sch = sub.add_parser("schema", help="print the JSON Schema of scenario files")
    sch.set_defaults(func=_schema)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, ThreadsError) as err:
        print(f"soilsph: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except StabilityError as err:  # refused before the work (StepRefused), or a run gone wrong
        scenario = getattr(args, "scenario", None)
        print(f"soilsph: {f'{scenario}: ' if scenario else ''}{err}", file=sys.stderr)
        return EXIT_BAD_INPUT if type(err) is StepRefused else EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print("soilsph: interrupted; no result written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

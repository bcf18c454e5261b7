"""The budget's Krylov basis against the runs' (docs/estimates.md), the shipped scenes and
variants of the buried one: ``python benchmarks/krylov_basis.py [--cases WORD ...]``.

``--estimates-only`` prints the estimates alone, without running anything (to compare
another version of ``soilsph.budget`` on the same cases).  ``--check-growth 1.02`` has the
integrator test convergence every 2 % of basis growth instead of every 25 %, so that
``run`` is close to the size at which the basis converged (and the runs take longer).
"""

from __future__ import annotations

import argparse
import copy
import sys
import warnings
from pathlib import Path

from soilsph import budget, parse_scenario, simulate
from soilsph.scenario import read_yaml
from soilsph.workflow.config import scene_file

ROOT = Path(__file__).resolve().parents[1]
DAY = 86400.0


def scene(name: str, **changes):
    """The shipped scene ``name``, its sections updated and other keys replaced."""
    data = read_yaml(scene_file(ROOT, name))
    for key, value in changes.items():
        data[key] = {**data[key], **value} if isinstance(value, dict) and isinstance(data.get(key), dict) else value
    return parse_scenario(data)


def phases(**changes) -> list[dict]:
    return [dict(s, **changes) for s in copy.deepcopy(read_yaml(scene_file(ROOT, "buried"))["sources"])]


def days(n: float) -> dict:
    end = n * DAY
    return {"end": end, "outputs": [end / 4, end / 2, end]}


def cases() -> dict:
    krylov = {"integrator": "krylov", "step": None}
    return {
        "buried (shipped)": scene("buried"),
        "buried, 3 days": scene("buried", time=days(3)),
        "buried, 1 day": scene("buried", time=days(1)),
        "buried, sources 1.5 m deep": scene("buried", sources=phases(depth=1.5)),
        "buried, sources 0.3 m deep": scene("buried", sources=phases(depth=0.3)),
        "buried, sides insulated": scene("buried", sides="insulated"),
        "buried, surface insulated": scene("buried", surface="insulated"),
        "buried, all insulated": scene("buried", surface="insulated", sides="insulated"),
        "buried, centred source (1 m deep, x = 0)": scene("buried", sources=[dict(phases()[1], depth=1.0)]),
        "buried, spacing 0.02 m": scene("buried", particles={"spacing": 0.02}),
        "buried, two loads (phase_a constant)": scene("buried", sources=[dict(phases()[0], strength=1.5e-3)]
                                                      + phases()[1:]),
        "cylinder (shipped, Krylov)": scene("cylinder", time=krylov),
        "cylinder R = 2 m, 300 days": scene("cylinder", domain={"radius": 2.0}, particles={"spacing": 0.1},
                                            time={"end": 300 * DAY, "outputs": [DAY, 30 * DAY, 300 * DAY],
                                                  "integrator": "krylov"}),
        "rod (shipped, Krylov)": scene("rod", time=krylov),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/krylov_basis.py", description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", help="only the cases whose name contains one of these")
    ap.add_argument("--estimates-only", action="store_true", help="print the estimates, run nothing")
    ap.add_argument("--check-growth", type=float, help="the integrator's Krylov.check_growth (default: its own)")
    args = ap.parse_args(argv)
    if args.check_growth is not None:
        from soilsph.engine.integrators import Krylov

        Krylov.check_growth = args.check_growth
    chosen = {name: sc for name, sc in cases().items() if not args.cases or any(c in name for c in args.cases)}
    if args.estimates_only:
        for name, sc in chosen.items():
            print(f"| {name} | {budget.estimate(sc).steps:.0f} |")
        return 0
    print("| case | particles | loads | estimate | run | estimate / run |\n| --- | --- | --- | --- | --- | --- |")
    for name, sc in chosen.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # moisture leaving [0, 1] near the sources: recorded, expected
            est, ds = budget.estimate(sc), simulate(sc)
        print(f"| {name} | {ds.sizes['particle']:,} | {sc.independent_loads()} | {est.steps:.0f} | "
              f"{ds.attrs['steps']} | {est.steps / ds.attrs['steps']:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Soil that dries: what its nonlinear paths cost beside linear ground's.

    python benchmarks/drying.py step [--size 1e6] [--rounds 6] [--steps 10]
    python benchmarks/drying.py steady [--spacings 0.0125 0.00625 0.003125]

``step``: the explicit step of the shipped buried scene's lattice grown to ``--size``
particles, heat and moisture, in uniform soil of numbers (the stencil path) and in the same
soil given as laws over water content (``DRYING`` of tests/test_drying.py: the nonlinear
loops, coefficients evaluated at every step), taking turns round after round in one
process; best and median million particle-steps per second of each, and their ratio.

``steady``: the nonlinear steady state of three cables in a 1 m x 1 m trench of the DRYING
soil (tests/test_drying.py's ``trench``) at each spacing: Newton and GMRES iterations, the
solve's wall time, and the errors against the Kirchhoff transform.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

from ground import _buried, _grown  # noqa: E402

SOIL = {"conductivity": 1.0, "heat_capacity": 2.0e6, "moisture_diffusivity": 1.5e-6,
        "thermal_moisture_diffusivity": 1.0e-8}


def step(args) -> int:
    from soilsph import parse_scenario
    from soilsph.run import Engine
    from test_drying import DRYING

    shipped = _grown(_buried(), args.size)
    shipped.pop("materials")
    shipped.pop("regions")
    for s in shipped["sources"]:
        s["strength"] = 2e-3
    cases = {"linear": dict(shipped, material=SOIL), "drying": dict(shipped, material=DRYING)}
    engines = {name: Engine.build(parse_scenario(d)) for name, d in cases.items()}
    n = engines["linear"].physics.size
    dt = 0.5 * min(engines["linear"].physics.explicit_step_limit(),
                   engines["drying"].physics.explicit_step_limit(np.zeros(n), np.zeros(n)))
    linear = engines["linear"].physics
    drying = engines["drying"].physics
    lin_fields = [np.zeros(n), np.zeros(n), np.empty(n), np.empty(n)]
    theta, w, f_t, f_w = np.zeros(n), np.zeros(n), np.empty(n), np.empty(n)

    def nonlinear_steps(k):  # engine.newton.NonlinearEuler's loop, without its bound's re-checks
        for _ in range(k):
            drying.rate(theta, w, f_t, f_w)
            theta[:] += dt * f_t
            w[:] += dt * f_w

    runs = {"linear": lambda k: linear.euler_steps(dt, k, *lin_fields), "drying": nonlinear_steps}
    for run in runs.values():  # compile (or load) outside the timing
        run(2)
    print(f"{n:,} particles, {args.steps} steps per timing, {args.rounds} rounds; linear on "
          f"{type(linear.operator).__name__}", flush=True)
    seconds = {name: [] for name in runs}
    order = list(runs)
    for r in range(args.rounds):
        for name in order[::-1] if r % 2 else order:
            start = time.perf_counter()
            runs[name](args.steps)
            seconds[name].append(time.perf_counter() - start)
    rates = {name: n * args.steps / np.array(s) / 1e6 for name, s in seconds.items()}
    for name, rate in rates.items():
        print(f"  {name}: best {rate.max():.1f}, median {np.median(rate):.1f} M particle-steps/s")
    print(f"  drying / linear: best {rates['drying'].max() / rates['linear'].max():.3f}, "
          f"median {np.median(rates['drying']) / np.median(rates['linear']):.3f}")
    return 0


def steady(args) -> int:
    from soilsph import simulate
    from test_drying import DRYING, trench

    print("| spacing | particles | Newton | GMRES | solve (s) | theta error | w error |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for spacing in args.spacings:
        ds = simulate(trench(spacing, DRYING, {"temperature": 15.0, "moisture": 0.2}))
        a = ds.attrs
        print(f"| {spacing:g} | {a['particles']:,} | {a['newton_iterations']} | {a['solver_iterations']} | "
              f"{a['solve_wall_time']:.2f} | {float(ds.temperature_error_l2[0]):.2e} | "
              f"{float(ds.moisture_error_l2[0]):.2e} |", flush=True)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/drying.py", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("step")
    p.add_argument("--size", type=float, default=1e6)
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--steps", type=int, default=10)
    p.set_defaults(run=step)
    p = sub.add_parser("steady")
    p.add_argument("--spacings", type=float, nargs="+", default=[0.0125, 0.00625, 0.003125])
    p.set_defaults(run=steady)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

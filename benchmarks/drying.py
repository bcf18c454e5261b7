"""Soil that dries: what its nonlinear paths cost beside linear ground's.

    python benchmarks/drying.py step [--size 1e6] [--rounds 6] [--steps 10]
    python benchmarks/drying.py steady [--spacings 0.0125 0.00625 0.003125]
    python benchmarks/drying.py cylinder [--spacings 0.1 0.05 0.025] [--arrangements rectangular annular]

``step``: the explicit step of the shipped buried scene's lattice grown to ``--size``
particles, heat and moisture, in uniform soil of numbers (the stencil path) and in the same
soil given as laws over water content (``DRYING`` of tests/test_drying.py: the nonlinear
loops, coefficients evaluated at every step), taking turns round after round in one
process; best and median million particle-steps per second of each, and their ratio.

``steady``: the nonlinear steady state of three cables in a 1 m x 1 m trench of the DRYING
soil (tests/test_drying.py's ``trench``) at each spacing: Newton and GMRES iterations, the
solve's wall time, and the errors against the Kirchhoff transform.

``cylinder``: tests/test_drying_cylinder.py's case (the drying sand at 3e-5 K/s, 5 and 30
days) at each spacing and arrangement against the radial finite-volume reference at R/80,
its held edge at each spacing's boundary radius: theta and w - w0, relative L2 over r <= 4R.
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


def cylinder(args) -> int:
    import test_drying_cylinder as case
    from finite_volumes import radial_nonlinear
    from soilsph import parse_scenario, simulate

    h, steps = case.LEVELS[-1]
    print("| arrangement | spacing | particles | θ 5 d | w 5 d | θ 30 d | w 30 d | run |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for arrangement in args.arrangements:
        for spacing in args.spacings:
            r_fv, theta_fv, w_fv = radial_nonlinear(
                source_radius=case.R, outer_radius=case.DOMAIN + 0.5 * spacing, spacing=h,
                power_density=case._power_density(), initial_water=case.W0, times=case.DAYS, steps=steps,
                **case._laws())
            sc = parse_scenario({
                "scene": "cylinder", "material": case.MATERIAL, "initial": {"temperature": case.T0, "moisture": case.W0},
                "source": {"radius": case.R, "strength": case.STRENGTH}, "domain": {"radius": case.DOMAIN},
                "particles": {"arrangement": arrangement, "spacing": spacing, "kernel": "gaussian",
                              "smoothing_ratio": 1.0, "operator": "corrected"},
                "time": {"end": case.DAYS[-1], "outputs": case.DAYS, "integrator": "rkl2", "step": 3600.0}})
            start = time.perf_counter()
            ds = simulate(sc, exact=False)
            wall = time.perf_counter() - start
            r = ds.r.values
            near = r <= 4 * case.R
            volume = ds.volume.values[near]
            errors = []
            for k, t in enumerate(case.DAYS):
                errors.append(case._relative_l2((ds.temperature.values[k] - case.T0)[near],
                                                np.interp(r[near], r_fv, theta_fv[t]), volume))
                errors.append(case._relative_l2((ds.moisture.values[k] - case.W0)[near],
                                                np.interp(r[near], r_fv, w_fv[t] - case.W0), volume))
            print(f"| {arrangement} | R/{round(case.R / spacing)} | {ds.attrs['particles']:,} | "
                  + " | ".join(f"{e:.2e}" for e in errors) + f" | {wall:.1f} s |", flush=True)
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
    p = sub.add_parser("cylinder")
    p.add_argument("--spacings", type=float, nargs="+", default=[0.1, 0.05, 0.025])
    p.add_argument("--arrangements", nargs="+", default=["rectangular", "annular"])
    p.set_defaults(run=cylinder)
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

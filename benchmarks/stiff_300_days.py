"""Issue 5's comparison: the cylinder over 300 days at R/20, stiff schemes against explicit
Euler at its stability limit (error against the exact solution, operator applications and
wall time).  Run: python benchmarks/stiff_300_days.py [output.md]
"""

import sys
import time
import warnings
from pathlib import Path

from soilsph import load_scenario, simulate
from soilsph.run import Engine
from soilsph.workflow.config import scene_file

SCENE = scene_file(Path(__file__).resolve().parents[1], "cylinder")
R20 = ["particles.spacing=0.025"]


def run(extra):
    sc = load_scenario(SCENE, R20 + extra)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's parameters take w below 0: expected
        start = time.perf_counter()
        ds = simulate(sc)
        total = time.perf_counter() - start
    return ds, total


def main():
    limit = Engine.build(load_scenario(SCENE, R20)).system.explicit_step_limit()
    rows = []
    for label, extra in [
        ("explicit Euler at its stability limit", ["time.integrator=euler", f"time.step={limit!r}"]),
        ("krylov (exact in time)", ["time.integrator=krylov"]),
        ("trbdf2, step 1 day", ["time.integrator=trbdf2", "time.step=86400"]),
        ("rkl2, step 6 hours", ["time.integrator=rkl2", "time.step=21600"]),
    ]:
        ds, total = run(extra)
        rows.append((label, ds.attrs["operator_applications"], ds.attrs["solve_wall_time"], total,
                     float(ds.temperature_error_l2.max()), float(ds.moisture_error_l2.max()), ds.attrs["particles"],
                     ds.attrs["linear_solves"]))
        print(rows[-1], file=sys.stderr, flush=True)
    euler = rows[0]
    lines = [f"# Cylinder, 300 days, spacing R/20 ({euler[6]:,} particles); explicit limit {limit:.4g} s", "",
             "| method | operator applications | fewer than Euler | LU solves | solve wall time (s) | "
             "run wall time (s) | max relative L2 error theta | max relative L2 error w |", "|" + " --- |" * 8]
    for label, apps, solve, total, e_t, e_w, _, solves in rows:
        lines.append(f"| {label} | {apps:,} | {euler[1] / apps:.1f}x | {solves:,} | {solve:.1f} | {total:.1f} | "
                     f"{e_t:.3e} | {e_w:.3e} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if len(sys.argv) > 1:
        Path(sys.argv[1]).parent.mkdir(parents=True, exist_ok=True)
        Path(sys.argv[1]).write_text(text)


if __name__ == "__main__":
    main()

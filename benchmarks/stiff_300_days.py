"""Issue 5's comparison: the cylinder over 300 days at R/20, stiff schemes against explicit
Euler at its stability limit (error against the exact solution, operator applications and
wall time).  Run: python benchmarks/stiff_300_days.py [output.md]

``--lattice``: instead, Krylov on the rectangular lattice at R/20, with the operator
applied as CSR and as the stencil in turn (issue 14): set-up and solve time of each path,
and their errors, which must agree.  Run: python benchmarks/stiff_300_days.py --lattice [output.md]
"""

import argparse
import sys
import time
import warnings
from pathlib import Path

from soilsph import load_scenario, simulate
from soilsph.run import Engine
from soilsph.workflow.config import scene_file

SCENE = scene_file(Path(__file__).resolve().parents[1], "cylinder")
R20 = ["particles.spacing=0.025"]


def run(extra, path=None):
    """The scene at R/20 with ``extra`` settings, the operator applied as ``path`` says
    (None: as the engine chooses)."""
    sc = load_scenario(SCENE, R20 + extra)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's parameters take w below 0: expected
        start = time.perf_counter()
        ds = simulate(sc, engine=Engine.build(sc, path=path))
        total = time.perf_counter() - start
    return ds, total


def write(text, output):
    print(text)
    if output:
        Path(output).parent.mkdir(parents=True, exist_ok=True)
        Path(output).write_text(text)


def lattice(output):
    """Krylov on the rectangular lattice, CSR against the stencil."""
    rows = []
    for path in ("csr", "stencil"):
        ds, total = run(["particles.arrangement=rectangular", "time.integrator=krylov"], path)
        rows.append((path, ds.attrs["particles"], ds.attrs["operator_applications"], ds.attrs["setup_wall_time"],
                     ds.attrs["solve_wall_time"], total, float(ds.temperature_error_l2.max()),
                     float(ds.moisture_error_l2.max()), ds))
        print(rows[-1][:-1], file=sys.stderr, flush=True)
    csr, stencil = rows[0][-1], rows[1][-1]
    scale = abs(csr.temperature.values - load_scenario(SCENE).initial.temperature).max()
    agree = abs(stencil.temperature.values - csr.temperature.values).max() / scale
    lines = [f"# Cylinder, 300 days, spacing R/20, rectangular lattice ({rows[0][1]:,} particles), Krylov", "",
             "| operator applied as | operator applications | set-up wall time (s) | solve wall time (s) | "
             "run wall time (s) | max relative L2 error theta | max relative L2 error w |", "|" + " --- |" * 7]
    for path, _, apps, setup, solve, total, e_t, e_w, _ in rows:
        lines.append(f"| {path} | {apps:,} | {setup:.2f} | {solve:.2f} | {total:.2f} | {e_t:.3e} | {e_w:.3e} |")
    lines += ["", f"Solve time, CSR / stencil: {rows[0][4] / rows[1][4]:.2f}.  The two paths' temperatures "
                  f"differ by at most {agree:.1e} of the largest rise."]
    write("\n".join(lines) + "\n", output)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", nargs="?", help="also write the table (Markdown) here")
    ap.add_argument("--lattice", action="store_true", help="Krylov on the rectangular lattice, CSR against the stencil")
    args = ap.parse_args()
    if args.lattice:
        return lattice(args.output)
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
    write("\n".join(lines) + "\n", args.output)


if __name__ == "__main__":
    main()

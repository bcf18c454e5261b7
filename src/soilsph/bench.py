"""Performance benchmark of the explicit step: ``python -m soilsph.bench [--sizes 1e4 1e5 1e6]``.

For the paper's cylinder at R/10 (the domain radius grown to reach each particle count),
it measures in one run: set-up time (arrangement, neighbour search, operator) and the
spectral bound apart; peak memory per particle; particle-steps per second of the engine's
fused explicit step with 1 and 2 threads and of the scipy.sparse step a user would write;
the machine's memory bandwidth (a NumPy triad on 2 threads); the bound on particle-steps
per second that bandwidth sets for the bytes a step must move, and the engine's ratio to
it; and whether 1- and 2-thread results are identical to the last bit.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

SPACING_RATIO = 10  # R / spacing, the paper's resolution for this project's default scene


def _best(fn, repeats):
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def triad_bandwidth(n: int = 20_000_000, threads: int = 2, repeats: int = 5) -> float:
    """Bytes/s of a = b + s c in NumPy, split over ``threads`` (NumPy frees the GIL in ufuncs).

    NumPy does it in two passes (a = s c; a += b), which move 16 + 24 = 40 bytes per element;
    those are the bytes counted.
    """
    a, b, c = np.zeros(n), np.random.default_rng(1).random(n), np.random.default_rng(2).random(n)
    chunks = np.array_split(np.arange(n), threads)
    bounds = [(int(ch[0]), int(ch[-1]) + 1) for ch in chunks]

    def part(lo_hi):
        lo, hi = lo_hi
        np.multiply(c[lo:hi], 3.0, out=a[lo:hi])
        np.add(a[lo:hi], b[lo:hi], out=a[lo:hi])

    with ThreadPoolExecutor(threads) as pool:
        seconds = _best(lambda: list(pool.map(part, bounds)), repeats)
    return 40.0 * n / seconds


def step_bytes(n: int, nnz: int) -> int:
    """Bytes one coupled explicit step must move: the operator once (8-byte weight and
    4-byte column per entry, 8-byte row pointer and diagonal per row), the source, both
    fields read and both written."""
    return nnz * 12 + n * (8 + 8 + 8) + n * 2 * 8 + n * 2 * 8


def _measure(target: int, out):
    """One size, in its own process (so its peak memory is its own)."""
    import tracemalloc

    import numba

    from . import loops, scenes
    from .operator import assemble
    from .scenario import load_scenario
    from .system import LinearSystem

    scene = Path(__file__).resolve().parents[2] / "config" / "scenes" / "cylinder.yaml"
    base = load_scenario(scene)
    spacing = base.source.radius / SPACING_RATIO
    radius = spacing * math.sqrt(target / math.pi)
    sc = load_scenario(scene, [f"particles.spacing={spacing}", f"domain.radius={radius}"])
    # Compile every loop on a tiny problem first: compilation is not set-up.
    tiny = load_scenario(scene, [f"particles.spacing={spacing}", "domain.radius=1.0"])
    tiny_op = assemble(scenes.build_particles(tiny), "gaussian", 1.0)
    z = np.zeros(tiny_op.size)
    loops.euler_coupled(tiny_op.indptr, tiny_op.indices, tiny_op.weights, tiny_op.diagonal, 0.0, 0.0, 0.0, z, 0.0, 1,
                        z.copy(), z.copy(), z.copy(), z.copy())
    # NumPy reports its allocations to tracemalloc; the rest (the KD-tree's own nodes) is
    # transient and smaller than the pair arrays it returns.
    tracemalloc.start()
    t0 = time.perf_counter()
    particles = scenes.build_particles(sc)
    t1 = time.perf_counter()
    from .operator import neighbour_pairs
    from .kernels import KERNELS
    reach = KERNELS["gaussian"].support * spacing
    neighbour_pairs(particles.position, reach)
    t2 = time.perf_counter()
    op = assemble(particles, "gaussian", 1.0)  # includes its own neighbour search
    t3 = time.perf_counter()
    m = sc.material
    system = LinearSystem(op, m.thermal_diffusivity, sc.source.strength * particles.source_fraction,
                          m.moisture_diffusivity, m.thermal_moisture_diffusivity)
    limit = system.explicit_step_limit()
    t4 = time.perf_counter()
    # Engine memory: set-up and stepping, before the scipy baseline's own copies.
    n, nnz = op.size, op.nnz
    dt = 0.5 * limit
    steps = max(5, int(2e7 // max(nnz, 1)))

    def engine_run(threads):
        numba.set_num_threads(threads)
        theta = np.random.default_rng(3).random(n)
        w = np.random.default_rng(4).random(n)
        work_t, work_w = np.empty(n), np.empty(n)
        args = (op.indptr, op.indices, op.weights, op.diagonal, m.thermal_diffusivity, m.moisture_diffusivity,
                m.thermal_moisture_diffusivity, system.source, dt)
        seconds = _best(lambda: loops.euler_coupled(*args, steps, theta, w, work_t, work_w), 3) / steps
        return seconds, theta, w

    one, theta1, w1 = engine_run(1)
    two, theta2, w2 = engine_run(2)
    identical = bool(np.array_equal(theta1, theta2) and np.array_equal(w1, w2))

    mat = op.matrix()
    theta = np.random.default_rng(3).random(n)
    w = np.random.default_rng(4).random(n)

    def scipy_step():
        nonlocal theta, w
        lt = mat @ theta
        lw = mat @ w
        theta = theta + dt * (m.thermal_diffusivity * lt + system.source)
        w = w + dt * (m.thermal_moisture_diffusivity * lt + m.moisture_diffusivity * lw)

    engine_peak = tracemalloc.get_traced_memory()[1]
    sp_seconds = _best(lambda: [scipy_step() for _ in range(steps)], 3) / steps
    tracemalloc.stop()
    out.put({
        "particles": n, "neighbour_entries": nnz,
        "setup_arrangement_s": t1 - t0, "setup_neighbours_s": t2 - t1,
        "setup_operator_s": (t3 - t2), "setup_s": (t1 - t0) + (t3 - t2),
        "spectral_bound_s": t4 - t3,
        "engine_1_thread_s": one, "engine_2_threads_s": two, "scipy_s": sp_seconds,
        "identical_1_vs_2_threads": identical,
        "peak_bytes_per_particle": engine_peak / n,
        "step_bytes": step_bytes(n, nnz),
    })


def measure(sizes, bandwidth):
    ctx = mp.get_context("spawn")
    rows = []
    for size in sizes:
        q = ctx.Queue()
        p = ctx.Process(target=_measure, args=(int(size), q))
        p.start()
        row = q.get()
        p.join()
        row["bound_particle_steps_per_s"] = bandwidth / (row["step_bytes"] / row["particles"])
        rows.append(row)
        print(f"  measured {row['particles']} particles", file=sys.stderr, flush=True)
    return rows


def table(rows, bandwidth) -> str:
    mps = lambda seconds, n: n / seconds / 1e6  # noqa: E731
    lines = [
        "# soilsph benchmark: the explicit step of the cylinder (R/10, heat and moisture)",
        "",
        f"Memory bandwidth (NumPy triad a = b + s c, 2 threads, 40 B moved per element): "
        f"**{bandwidth / 1e9:.1f} GB/s**.  The bound on particle-steps/s is that bandwidth divided by "
        "the bytes one step must move per particle (the operator once, source, two fields read "
        "and written).  Engine = the fused numba step (one pass over the operator for both "
        "fields); scipy = two CSR products and the update, as a user would write it.",
        "",
        "| particles | set-up (s): arrangement + neighbours + operator | spectral bound (s) | peak engine memory "
        "(B/particle, set-up and stepping) | engine 1 thread (M particle-steps/s) | engine 2 threads | scipy.sparse | engine / scipy "
        "| bound (M/s) | engine / bound | ns per particle-step | 1 vs 2 threads |",
        "|" + " --- |" * 12,
    ]
    for r in rows:
        n = r["particles"]
        lines.append(
            f"| {n:,} | {r['setup_s']:.2f} ({r['setup_arrangement_s']:.2f} + {r['setup_neighbours_s']:.2f} + "
            f"{r['setup_operator_s'] - r['setup_neighbours_s']:.2f}) | {r['spectral_bound_s']:.2f} | "
            f"{r['peak_bytes_per_particle']:.0f} | {mps(r['engine_1_thread_s'], n):.1f} | "
            f"{mps(r['engine_2_threads_s'], n):.1f} | {mps(r['scipy_s'], n):.1f} | "
            f"{r['scipy_s'] / r['engine_2_threads_s']:.2f} | {r['bound_particle_steps_per_s'] / 1e6:.1f} | "
            f"{(n / r['engine_2_threads_s']) / r['bound_particle_steps_per_s']:.0%} | "
            f"{r['engine_2_threads_s'] / n * 1e9:.2f} | "
            f"{'identical' if r['identical_1_vs_2_threads'] else 'DIFFER'} |")
    per = [r["engine_2_threads_s"] / r["particles"] for r in rows]
    lines += ["", f"Cost per particle-step varies by a factor {max(per) / min(per):.2f} from "
              f"{rows[0]['particles']:,} to {rows[-1]['particles']:,} particles (1.00 = exactly linear)."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m soilsph.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5, 1e6])
    ap.add_argument("-o", "--output", help="also write the table (Markdown) and the raw numbers (JSON) here")
    args = ap.parse_args(argv)
    bandwidth = triad_bandwidth()
    rows = measure(args.sizes, bandwidth)
    text = table(rows, bandwidth)
    print(text)
    if args.output:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        out.with_suffix(".json").write_text(json.dumps({"bandwidth_bytes_per_s": bandwidth, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

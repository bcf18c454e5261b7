"""Two or more versions of the engine's loops, timed against each other in one process:
``python benchmarks/loops_ab.py [--size 1e6] [--rounds 30] A/loops.py B/loops.py[:OPTION] ...``.

Each file (``src/soilsph/engine/loops.py`` of some checkout, or an edited copy) is
loaded as a module of its own, and its ``stencil_euler`` takes coupled explicit steps
(heat and moisture) on the benchmark's lattice (``bench.py``: the cylinder at R/10 on the
rectangular lattice, grown to ``--size`` particles), from the stencil tuple that the
``stencil.py`` beside it builds with it (and with the installed soilsph's geometry,
kernels and operator, imported before it), or, where there is none, from the installed
soilsph's stencil.  The versions take turns round after round, the order reversed every
other round, so a slow spell of this shared
machine falls on all of them; the best and the median of each are printed, in million
particle-steps per second on the threads numba has.  Then each takes the same ten steps
from the same fields, and whether its bits are the first version's is printed, or else
the largest differences.

``:OPTION`` sets an LLVM option (``llvmlite.binding.set_option``) before that version
compiles, and LLVM keeps it for every version after it (``-force-vector-width=8``, for
one); each version's label lists the options in effect.  LLVM takes an option it does
not know without a word: a misspelt one shows only as timings that did not change.  The versions compile afresh
(about half a minute each for the Euler loop): a cached loop would not see its option,
and numba (0.68) cannot reload a parallel loop of a module that is not importable by
name, so each loaded dispatcher's cache is replaced by numba's null cache.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def load(path: Path, name: str):
    """``path`` as the module ``name``, its functions compiled on first call, uncached."""
    import numba
    from numba.core.caching import NullCache

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for value in vars(module).values():
        if isinstance(value, numba.core.registry.CPUDispatcher) and hasattr(value, "_cache"):
            value._cache = NullCache()
    return module


def stencil_beside(path: Path, loops, name: str):
    """The ``stencil.py`` next to ``path`` as the module ``name``, reading ``loops`` as its
    loops (the rest of soilsph as installed), or None where there is none."""
    import soilsph.engine as engine

    beside = path.parent / "stencil.py"
    if not beside.is_file():
        return None
    saved = engine.loops, sys.modules["soilsph.engine.loops"]
    engine.loops = sys.modules["soilsph.engine.loops"] = loops  # what its ``from . import loops`` finds
    try:
        spec = importlib.util.spec_from_file_location(f"soilsph.engine.{name}", beside)
        module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # dataclasses look it up
        spec.loader.exec_module(module)
    finally:
        engine.loops, sys.modules["soilsph.engine.loops"] = saved
    return module


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("versions", nargs="+", help="loops.py files, each optionally :LLVM-OPTION")
    parser.add_argument("--size", type=float, default=1e6, help="particles (default 1e6)")
    parser.add_argument("--rounds", type=int, default=30, help="rounds of every version in turn (default 30)")
    parser.add_argument("--steps", type=int, default=None,
                        help="steps per timing (default 20, or 6 from 5e6 particles on)")
    args = parser.parse_args(argv)
    specs = [spec.partition(":") for spec in args.versions]
    if args.rounds < 1 or not math.isfinite(args.size) or args.size < 1e3 or (args.steps is not None and args.steps < 1):
        parser.exit(2, "loops_ab: --rounds and --steps must be at least 1 and --size a number of at least 1e3\n")
    for path, _, option in specs:
        if not Path(path).is_file():
            parser.exit(2, f"loops_ab: no such file: {path}\n")

    import llvmlite.binding as llvm

    import bench
    from soilsph.engine.operator import build
    from soilsph.run import build_system

    # Every file is loaded (not yet compiled) before the lattice is built: a broken one
    # is refused at once.
    modules = []
    for k, (path, _, _) in enumerate(specs):
        try:
            modules.append(load(Path(path), f"loops_ab_{k}"))
        except Exception as error:  # a user's file: whatever it raises, it is refused
            parser.exit(2, f"loops_ab: cannot load {path}: {type(error).__name__}: {error}\n")
        if not hasattr(modules[-1], "stencil_euler"):
            parser.exit(2, f"loops_ab: {path} has no stencil_euler\n")
    sc = bench._scenario(int(args.size))
    particles = sc.build_particles()
    op = build(particles, *bench._kernel(sc), path="stencil")
    system = build_system(sc, particles, op)
    tuples = []
    for k, ((path, _, _), module) in enumerate(zip(specs, modules)):
        try:
            stencil = stencil_beside(Path(path), module, f"loops_ab_stencil_{k}")
            tuples.append(op.loop_args if stencil is None else stencil.build(particles, *bench._kernel(sc)).loop_args)
        except Exception as error:  # as above
            parser.exit(2, f"loops_ab: the stencil.py beside {path} builds no stencil: {type(error).__name__}: "
                           f"{error}\n")
        if hasattr(module, "LAG") and module.LAG + 1 != len(tuples[-1]):
            parser.exit(2, f"loops_ab: {path} reads a stencil tuple of {module.LAG + 1} entries, "
                           f"not the {len(tuples[-1])} its stencil builds\n")
    n = op.size
    dt = 0.5 / op.gershgorin_bound() / system.largest_diffusivity
    coefficients = (system.thermal_diffusivity, system.moisture_diffusivity, system.thermal_moisture_diffusivity,
                    system.source, dt)
    steps = args.steps or (20 if n < 5e6 else 6)

    def step(k, fields, count):
        modules[k].stencil_euler(tuples[k], *coefficients, count, *fields)

    versions, options = [], []
    for k, (path, _, option) in enumerate(specs):
        if option:
            llvm.set_option("", option)
            options.append(option)
        fields = bench._fields(n)
        start = time.perf_counter()
        step(k, fields, 2)
        print(f"v{k} {path} (LLVM options: {' '.join(options) or 'none'}): compiled and ran in "
              f"{time.perf_counter() - start:.1f} s", flush=True)
        versions.append((k, fields, []))
    for r in range(args.rounds):
        for k, fields, seconds in versions[::-1] if r % 2 else versions:
            start = time.perf_counter()
            step(k, fields, steps)
            seconds.append(time.perf_counter() - start)
    print(f"{n:,} particles, {steps} steps per timing, {args.rounds} rounds (M particle-steps/s):")
    results = []
    for k, _, seconds in versions:
        rate = n * steps / np.array(seconds) / 1e6
        print(f"  v{k}: best {rate.max():.0f}, median {np.median(rate):.0f}")
        fields = bench._fields(n)
        step(k, fields, 10)
        results.append(fields[:2])
    for k in range(1, len(results)):
        pairs = list(zip(results[k], results[0]))
        if all(np.array_equal(a.view(np.uint64), b.view(np.uint64)) for a, b in pairs):
            print(f"  v{k} against v0 after 10 steps: the same bits")
        else:
            dtheta, dw = (np.abs(a - b).max() for a, b in pairs)
            print(f"  v{k} against v0 after 10 steps: max |d theta| {dtheta:.2e}, max |d w| {dw:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

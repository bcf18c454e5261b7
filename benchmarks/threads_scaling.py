"""Where a second thread pays: the coupled explicit step on the rectangular cylinder lattice
at several sizes, best of 7 rounds on 1 and 2 threads in turn.
``SIZES="3000 10000 100000" OMP_WAIT_POLICY=PASSIVE python benchmarks/threads_scaling.py``."""

import math
import os
import time
from pathlib import Path

import numba
import numpy as np

from soilsph import load_scenario
from soilsph.engine.integrators import euler_steps
from soilsph.run import Engine
from soilsph.workflow.config import scene_file

SCENE = scene_file(Path(__file__).resolve().parents[1], "cylinder")
sizes = [int(x) for x in os.environ.get("SIZES", "3000 10000 100000 300000").split()]
engines = {}
for n in sizes:
    spacing = 0.05
    sets = [f"particles.spacing={spacing}", f"domain.radius={spacing * math.sqrt(n / math.pi)}",
            "particles.arrangement=rectangular"]
    engines[n] = Engine.build(load_scenario(SCENE, sets))


def seconds_per_step(engine, steps):
    sy = engine.system
    n = sy.operator.size
    theta, w, work, work_w = np.zeros(n), np.zeros(n), np.empty(n), np.empty(n)
    dt = 0.5 * sy.explicit_step_limit()
    euler_steps(sy, dt, 2, theta, w, work, work_w)
    start = time.perf_counter()
    euler_steps(sy, dt, steps, theta, w, work, work_w)
    return (time.perf_counter() - start) / steps


best = {}
for _ in range(7):
    for n, engine in engines.items():
        steps = max(20, int(3e7 / (n * 25)))
        for threads in (1, 2):
            numba.set_num_threads(threads)
            best[n, threads] = min(best.get((n, threads), math.inf), seconds_per_step(engine, steps))
for n, engine in engines.items():
    size = engine.operator.size
    one, two = best[n, 1], best[n, 2]
    print(f"{os.environ.get('OMP_WAIT_POLICY', 'PASSIVE')}: {size} particles, 1 thread {size / one / 1e6:.1f} M/s, "
          f"2 threads {size / two / 1e6:.1f} M/s, 2 vs 1: {one / two:.2f}")

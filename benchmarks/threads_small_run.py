"""A small run's solve time, 5 runs in one process: ``python benchmarks/threads_small_run.py
SCENARIO [--set ...]``.  Start two at once, or beside ``python3 -c 'while True: pass'``, to
see what other work on the machine does to it (docs/measurements.md, Threads)."""

import sys

from soilsph import load_scenario, simulate

sc = load_scenario(sys.argv[1], sys.argv[2:])
ts = sorted(simulate(sc).attrs["solve_wall_time"] for _ in range(5))
print(f"min {ts[0]:.3f} median {ts[2]:.3f} max {ts[-1]:.3f} s")

"""Issue 13's two-source case refined: ``python benchmarks/buried_refinement.py``.

The case of ``tests/test_buried.py`` (``small()``: two sources of radius R = 0.1 m under a
held surface, insulated or held sides), at R/5, R/10 and R/20, with one more output at
k t / R^2 = 0.3 than the test has: the relative L2 errors of theta and w at every output,
the largest source-temperature error, and the observed order from k t / R^2 = 1 on.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_buried import small  # noqa: E402  (the test's own case, not a copy of it)

from soilsph import simulate  # noqa: E402

RADIUS = 0.1  # m, small()'s sources
OUTPUTS = (3e3, 1e4, 3e4, 1e5, 3e5)  # s: k t / R^2 = 0.3, 1, 3, 10, 30


def main() -> int:
    print("| sides | spacing | theta at k t / R^2 = 0.3, 1, 3, 10, 30 | w at the same times | "
          "source temperature, max | order from k t / R^2 = 1 on (theta, w) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for sides in ("insulated", "held"):
        worst = []
        for spacing in (0.02, 0.01, 0.005):
            ds = simulate(small(spacing=spacing, sides=sides, outputs=OUTPUTS))
            theta, w = ds.temperature_error_l2.values, ds.moisture_error_l2.values
            worst.append((theta[1:].max(), w[1:].max()))
            order = "" if len(worst) < 2 else ", ".join(
                f"{x:.2f}" for x in np.log2(np.array(worst[-2]) / np.array(worst[-1])))
            print(f"| {sides} | R/{RADIUS / spacing:.0f} | {', '.join(f'{x:.1e}' for x in theta)} | "
                  f"{', '.join(f'{x:.1e}' for x in w)} | {float(ds.source_temperature_error.max()):.1e} | {order} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

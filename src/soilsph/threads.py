"""How many threads the engine's loops run on, and how idle threads wait.

numba's OpenMP threads spin while they wait for the next parallel loop.  Beside any
other busy process (a second Snakemake job, a compiler, another user's run) a spinning
thread holds the core that the other one needs, and each loop then waits a whole
scheduler slice for the thread that lost its core.  Idle threads therefore sleep
(``OMP_WAIT_POLICY=PASSIVE``, unless the user chose otherwise); a sleeping thread costs a
wake-up per parallel loop, which only small problems notice, and those run on one thread.

The count, first found wins: the ``threads`` a caller passes (``soilsph run --threads``),
``SOILSPH_THREADS``, ``OMP_NUM_THREADS`` (Snakemake sets it to a job's ``threads:``),
then numba's pool (``NUMBA_NUM_THREADS``, else the CPUs this process may use).
"""

from __future__ import annotations

import os
from contextlib import contextmanager

# libgomp reads this once, when numba first loads its OpenMP layer (the first parallel
# loop), so it is set on import of the package, before any loop runs.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: A second thread pays once the operator has this many stored neighbour entries (about
#: 25,000 particles with the Gaussian kernel at h = spacing); below it waking the sleeping
#: thread costs more than half a loop saves.  See docs/measurements.md.
PARALLEL_ENTRIES = 600_000

_VARIABLES = ("SOILSPH_THREADS", "OMP_NUM_THREADS")


class ThreadsError(ValueError):
    """A thread count that is not a whole number of at least one."""


def _parse(value, where: str) -> int:
    text = str(value).strip()
    if not text.isdigit() or int(text) < 1:
        raise ThreadsError(f"{where}: expected a whole number of threads >= 1, got {value!r}")
    return int(text)


def available() -> int:
    """numba's pool size: the most threads a loop can use in this process."""
    import numba

    return numba.config.NUMBA_NUM_THREADS


def requested(threads: int | None = None) -> int:
    """The thread count asked for (see the module doc), capped at numba's pool."""
    count = _asked(threads)
    pool = available()
    return pool if count is None else min(count, pool)


def requested_without_pool(threads=None) -> None:
    """Refuse a bad count (the argument, then the environment) without loading numba, so
    the command line can say so before any work."""
    _asked(threads)


def _asked(threads) -> int | None:
    if threads is not None:
        return _parse(threads, "threads")
    return next((_parse(os.environ[v], v) for v in _VARIABLES if os.environ.get(v, "").strip()), None)


def for_entries(entries: int, threads: int) -> int:
    """Threads for an operator of ``entries`` stored entries: one below PARALLEL_ENTRIES."""
    return 1 if entries < PARALLEL_ENTRIES else threads


@contextmanager
def using(count: int):
    """Run the enclosed loops on ``count`` threads, then restore the previous count.

    Results do not depend on it: every loop sums in an order fixed by the data alone.
    """
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(count)
    try:
        yield count
    finally:
        numba.set_num_threads(before)

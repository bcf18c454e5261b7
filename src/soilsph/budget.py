"""What a run will cost, estimated from its scenario alone before anything is allocated,
and the refusal of a run that does not fit this machine.

- Particles: the domain's area (or length) over spacing^dim, plus the held layer.
- Neighbours per particle and the spectral radius of the operator: from a patch of the
  same arrangement at unit spacing, a few hundred particles whose every row has its
  full support, by a dense eigenvalue solve.  The radius scales as 1/spacing^2, so the
  patch stands for every spacing; tests/test_budget.py holds the explicit limit it gives
  within 5 % of the engine's (from its Lanczos bound on the assembled operator), which a
  row's Gershgorin bound would miss by far more.  The corrected operator's radius is
  taken as the Brookshaw one, which it closely follows (docs/estimates.md).
- Memory: bytes per particle linear in the neighbour count, plus the stored outputs; on a
  lattice, whose operator the engine applies as a stencil with no stored pairs, the
  arrangement's own bytes per particle and the run's, plus the stored outputs.
- Steps: from the explicit limit 2 / (largest diffusivity x radius), as the integrators
  choose them; time at a nominal rate per integrator, and for Krylov its coefficients at
  each shift of a load's response to the load's jumps.
- The exact solution: the scene counts its operations by kind (``Scene.exact_work``),
  priced here; the dataset and its file, per stored value; the process's own start-up
  and memory.  So the time and the peak are the whole run's (``soilsph run``).

The coefficients and rates, and where they were measured, are in docs/estimates.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import TooLargeError
from .engine.kernels import KERNELS, reach
from .methods import INTEGRATORS, KRYLOV_CHECK_GROWTH, KRYLOV_FIRST_CHECK, KRYLOV_MOST, RKL2_SAFETY, \
    RKL2_STEPS_PER_OUTPUT

#: Patch radius in spacings: large enough for the rows' spectral radius to have settled
#: (docs/estimates.md).
PATCH_RADIUS = {1: 32.0, 2: 8.0}

#: Peak bytes per particle (held ones included) while the operator is built: neighbour
#: pairs, distances, weights.  ``SETUP_BYTES[0] + SETUP_BYTES[1] * neighbours``.
SETUP_BYTES = (80.0, 31.0)
#: Bytes per particle while stepping: particles, fields, the dataset's coordinates ...
RESIDENT_BYTES = 190.0
#: ... plus one column index per neighbour entry and its weight.
INDEX_BYTES = 4.0
#: Per output time, field and domain particle: the stored field and the dataset's copy;
#: Krylov keeps one more.
OUTPUT_BYTES, KRYLOV_OUTPUT_BYTES = 17.0, 8.0
#: Krylov's basis, per independent load: about ``KRYLOV_GROWTH * sqrt(rho t) + 32`` vectors
#: (rho the spectral radius, t the last output), until it settles at
#: ``KRYLOV_SETTLED * sqrt(rho_L / slowest)`` (rho_L of the Laplacian, slowest the domain's
#: slowest decay rate held on every edge), or ``KRYLOV_SETTLED_SYMMETRIC`` times that for a
#: centred load, whose basis holds only the symmetric modes; then rounded up to the size at
#: which the integrator tests convergence.  Its tridiagonal's eigenvectors and their work
#: space take ``KRYLOV_BASIS_BYTES`` per (basis vectors)^2.
KRYLOV_GROWTH, KRYLOV_SETTLED, KRYLOV_SETTLED_SYMMETRIC, KRYLOV_BASIS_BYTES = 4.0, 5.0, 3.2, 16.0
#: ``soilsph particles``: the arrangement and its dataset alone, per particle.
PARTICLE_BYTES = 180.0
#: TR-BDF2's LU factors hold about ``LU_FILL[0] * neighbours * n ** LU_FILL[1]`` entries
#: (value and row index, 12 bytes), one factorisation per diffusivity.
LU_FILL = (0.6, 1.35)

#: Particles per second of set-up: arrangement, neighbour search, operator, spectral bound.
SETUP_RATE = 1.5e5
#: The steady solve holds its matrix about this many times over (scipy's copy, the
#: symmetric one it solves, the multigrid hierarchy), 12 bytes an entry.
STEADY_MATRIX_COPIES = 4.0
#: Arnoldi's Gram-Schmidt (Krylov on ground of several materials with moisture), seconds
#: per unknown and (basis vectors)^2.
ARNOLDI_SECONDS = 2e-9
#: Krylov's eigen-decompositions of its tridiagonal at each convergence test, seconds per
#: (vectors at the test)^2; and its second pass, which adds each basis vector into every
#: output of every field, seconds per such vector, output, field and particle.
KRYLOV_DENSE_SECONDS, KRYLOV_SUM_SECONDS = 2e-7, 1e-9
#: Krylov's coefficients for a load that jumps, at each convergence test: per distinct
#: shift (an output time less a jump's) and basis vector, KRYLOV_SHIFT_SECONDS for each
#: diffusivity evaluated (three with moisture: theta, theta_lambda, theta_Dw); per output
#: and jump, KRYLOV_JUMP_SECONDS for each field; KRYLOV_SHIFT_ARRAYS arrays of shifts x
#: basis vectors held at once.
KRYLOV_SHIFT_SECONDS, KRYLOV_JUMP_SECONDS, KRYLOV_SHIFT_ARRAYS = 5e-8, 2.6e-6, 5.0
#: The exact solution's operations by kind (``Scene.exact_work``), seconds each.
EXACT_SECONDS = {
    "modules": 0.4,  # loading the exact solution's modules (scipy's) and compiled loops, once
    "closed_form": 1e-7,  # the rod's erfc terms at one particle and output
    "bessel_term": 3e-8,  # one J0 mode at one radius, and its share of the sum
    "radius_sorted": 1e-7,  # the cylinder's distinct radii, found by sorting
    "pair": 1.7e-9,  # a buried source's image and a point, farther than every profile reaches
    "distance": 2e-8,  # ... in reach: its root, logarithm, piece and the profiles still in reach
    "profile_term": 1.3e-9,  # ... one profile's cubic there
    "mode_term": 1e-9,  # one eigenmode at one point for one profile, past the switch age
    "jump": 3e-7,  # one load change in one profile's Duhamel sum
}
#: The Dataset and its compressed NetCDF file, seconds per stored value: a float of one
#: field, or of its exact counterpart, at one output and particle.
DATASET_SECONDS = 2.5e-7
#: The process's own, before any work: the interpreter with numpy, scipy, xarray, numba
#: and the compiled loops loaded from their cache; resident bytes, and seconds.
BASE_BYTES, START_SECONDS = 2.7e8, 1.8
#: A run estimated to take longer than this is refused (without --allow-large), s.
LONGEST_RUN = 86400.0


@dataclass(frozen=True)
class Estimate:
    """The cost of one scenario's run; counts are floats, as they may not fit an int."""

    integrator: str
    particles: float  # domain particles
    held: float  # the held far-field layer
    neighbours: float  # per particle
    explicit_step_limit: float  # s
    step: float | None  # s; None for Krylov
    steps: float  # time steps (Krylov: basis vectors)
    applications: float  # operator applications
    rate: float  # particle-steps per second taken for them
    memory: float  # peak resident bytes of the whole process
    seconds: float  # the whole run: start-up, set-up, solve, exact solution, dataset and file
    solve_seconds: float  # set-up and solve, at the nominal rate
    exact_seconds: float  # the exact solution (0: none asked for)

    def summary(self) -> str:
        if self.integrator == "steady":
            work = "one sparse solve per field"
        elif self.step is None:
            work = f"about {_count(self.steps)} basis vectors"
        else:
            work = f"{_count(self.steps)} steps of {self.step:.3g} s"
        unit = "particles solved/s" if self.integrator == "steady" else "particle-steps/s"
        exact = f", exact solution {_duration(self.exact_seconds)}" if self.exact_seconds else ", no exact solution"
        return (f"{_count(self.particles)} particles (+{_count(self.held)} held), "
                f"{self.neighbours:.0f} neighbours each, about {_bytes(self.memory)} at the peak, "
                f"explicit limit about {self.explicit_step_limit:.3g} s, {self.integrator}: {work}, "
                f"about {_duration(self.seconds)} in all (solve {_duration(self.solve_seconds)} at "
                f"{self.rate:.2g} {unit}{exact})")


def support(scenario) -> float:
    """The kernel's reach, in spacings."""
    p = scenario.particles
    return reach(p.kernel, p.smoothing_ratio, 1.0)


def patch(scenario) -> tuple[float, float, bool]:
    """(spectral radius of the operator times spacing^2, neighbours per particle, whether
    the arrangement is a lattice, on which the engine stores no pairs) on a patch of the
    scenario's arrangement at unit spacing."""
    p, depth = scenario.particles, support(scenario)
    dim = scenario.dimension
    parts = scenario.patch(1.0, PATCH_RADIUS[dim], depth)
    n, pos = parts.n_inner, parts.position
    dist = np.sqrt(np.sum((pos[:n, None, :] - pos[None, :, :]) ** 2, axis=-1))
    coupling = 2.0 * KERNELS[p.kernel].minus_gradient_over_r(dist, p.smoothing_ratio, dim) * parts.volume
    coupling[np.arange(n), np.arange(n)] = 0.0
    laplacian = coupling[:, :n] - np.diag(coupling.sum(axis=1))
    root = np.sqrt(parts.volume[:n])
    symmetric = laplacian * root[:, None] / root[None, :]  # M^(1/2) L M^(-1/2)
    rho = -np.linalg.eigvalsh(0.5 * (symmetric + symmetric.T))[0]
    return float(rho), float(np.count_nonzero(coupling, axis=1).mean()), parts.lattice is not None


def _stops(outputs, changes) -> np.ndarray:
    """The times a stepping integrator lands on: the outputs and the load changes before
    the last output, s."""
    changes = np.asarray(changes, dtype=float)
    return np.union1d(np.asarray(outputs, dtype=float), changes[changes < outputs[-1]])


def _segments(outputs, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Steps in each output interval, none longer than ``step``, and their length, s
    (as integrators._segments)."""
    gaps = np.diff(np.concatenate([[0.0], outputs]))
    counts = np.maximum(1.0, np.ceil(gaps / step * (1 - 1e-12)))
    return counts, gaps / counts


def _krylov_checks(vectors: float) -> list[int]:
    """The basis sizes at which Krylov tests convergence up to the first with at least
    ``vectors`` vectors (it stops at a test, as integrators.Krylov)."""
    checks = [KRYLOV_FIRST_CHECK]
    while checks[-1] < min(vectors, KRYLOV_MOST):
        checks.append(int(checks[-1] * KRYLOV_CHECK_GROWTH) + 1)
    return checks


def _krylov_checked(vectors: float) -> float:
    """The basis size at which Krylov first tests convergence with at least ``vectors``
    vectors; beyond its largest basis, as given."""
    return float(_krylov_checks(vectors)[-1]) if vectors <= KRYLOV_MOST else vectors


def _krylov_shifts(scenario, basis: float) -> tuple[float, float]:
    """(seconds, peak bytes) of Krylov's coefficients at every shift of each load's
    response: at each convergence test up to ``basis`` vectors, each distinct output time
    less jump time, and each output and jump pair (integrators.Krylov._add_response)."""
    outputs = np.asarray(scenario.time.outputs, dtype=float)
    checks = _krylov_checks(basis) if basis <= KRYLOV_MOST else [basis]
    moisture = scenario.has_moisture
    seconds = held = 0.0
    for jumps in scenario.load_jumps():
        pairs = float(outputs.size) * jumps.size
        if pairs <= 1e7:
            shifts = float(np.count_nonzero(np.unique(np.subtract.outer(outputs, jumps)) > 0.0))
        else:  # at most each pair's
            shifts = pairs
        seconds += (sum(checks) * shifts * (3 if moisture else 1) * KRYLOV_SHIFT_SECONDS
                    + len(checks) * pairs * (2 if moisture else 1) * KRYLOV_JUMP_SECONDS)
        held = max(held, KRYLOV_SHIFT_ARRAYS * 8.0 * shifts * basis)
    return seconds, held


def exact_cost(scenario) -> tuple[float, float]:
    """(seconds, bytes held) of the scenario's exact solution at every output."""
    work = scenario.exact_work()
    return sum(count * EXACT_SECONDS[kind] for kind, count in work.operations.items()), 8.0 * work.held


def estimate(scenario, exact: bool = True) -> Estimate:
    """The cost of running ``scenario`` (``exact``: with the exact solution), from the
    scenario alone (nothing of its size is allocated)."""
    t, has_moisture = scenario.time, scenario.has_moisture
    inner, held, spacing = scenario.particle_counts(support(scenario))
    rho_unit, neighbours, lattice = patch(scenario)
    rho_l = rho_unit / spacing / spacing  # not / spacing**2, which can round to 0
    m = scenario.material
    # The largest of every material's: the stiffest region sets the explicit limit.
    diffusivity = max(max(g.largest_diffusivities()) if hasattr(g, "largest_diffusivities") else g.thermal_diffusivity
                      for g in scenario.material_list())
    limit = 2.0 / (diffusivity * rho_l)
    fields = 2 if has_moisture else 1
    name = t.integrator
    whole_system = has_moisture and bool(scenario.regions)  # Krylov's one Arnoldi basis of both fields
    if name == "steady":
        step, steps, applications = None, 1.0, 1.0
    elif name == "krylov":
        growth = KRYLOV_GROWTH * math.sqrt(rho_l * diffusivity * t.outputs[-1]) + 32.0
        factor = KRYLOV_SETTLED_SYMMETRIC if scenario.load_symmetric() else KRYLOV_SETTLED
        settled = factor * math.sqrt(rho_l / scenario.held_slowest_rate(spacing))
        basis = min(_krylov_checked(min(growth, settled)), inner)  # each load's
        loads = scenario.independent_loads()
        step, steps = None, basis * loads  # the run counts the vectors of every load's basis
        applications = 2.0 * steps  # two passes over each basis
    else:
        step = t.step if t.step is not None else INTEGRATORS[name].default_limits * limit
        with np.errstate(all="ignore"):  # an absurd spacing gives inf and nan, which are refused
            counts, lengths = _segments(_stops(t.outputs, scenario.change_points()), step)
            if name == "rkl2" and t.step is None:  # its default also keeps a few steps per output
                gaps = counts * lengths
                counts = np.maximum(counts, float(RKL2_STEPS_PER_OUTPUT))
                lengths = gaps / counts
            ratio = lengths / (RKL2_SAFETY * limit)
            stages = np.maximum(2.0, np.ceil(0.5 * (-1.0 + np.sqrt(9.0 + 16.0 * ratio))))
        steps = float(counts.sum())
        if name == "rkl2":
            applications = float(np.sum(counts * stages))
        else:
            applications = steps * (4 if name == "trbdf2" and has_moisture else 1)
    total, stored = inner + held, inner * len(t.times) * fields
    weight = 4.0 if scenario.particles.weight_precision == "float32" else 8.0
    # A stencil stores no pair (TR-BDF2 and the steady solve still assemble its matrix from it).
    assembled = name in ("trbdf2", "steady")
    pairs = 0.0 if lattice and not assembled else inner * neighbours * (INDEX_BYTES + weight)
    running = total * RESIDENT_BYTES + pairs + stored * OUTPUT_BYTES
    spec = INTEGRATORS[name]
    rate = spec.lattice_rate if lattice and spec.lattice_rate else spec.rate
    seconds = total / SETUP_RATE + inner * (steps if name == "trbdf2" else applications) / rate
    if name == "steady":
        running += STEADY_MATRIX_COPIES * inner * neighbours * 12.0
    if name == "krylov" and whole_system:  # Arnoldi keeps its basis of both fields, orthogonal to all of it
        running += 2.0 * inner * 8.0 * basis
        seconds += ARNOLDI_SECONDS * 2.0 * inner * basis * basis * loads
    if name == "krylov":
        shift_seconds, shift_bytes = _krylov_shifts(scenario, basis)
        running += stored * KRYLOV_OUTPUT_BYTES + KRYLOV_BASIS_BYTES * basis * basis + shift_bytes
        tests = _krylov_checks(basis) if basis <= KRYLOV_MOST else [basis]
        seconds += loads * (KRYLOV_DENSE_SECONDS * sum(n * n for n in tests)
                            + KRYLOV_SUM_SECONDS * basis * len(t.outputs) * fields * inner) + shift_seconds
    if name == "trbdf2":
        factors = 2 if has_moisture and m.moisture_diffusivity != m.thermal_diffusivity else 1
        fill = LU_FILL[0] * neighbours * (inner ** LU_FILL[1] if inner < 1e200 else math.inf)
        running += factors * 12.0 * fill
    exact_seconds, exact_bytes = exact_cost(scenario) if exact and scenario.has_exact() else (0.0, 0.0)
    whole = START_SECONDS + seconds + exact_seconds + stored * (2 if exact else 1) * DATASET_SECONDS
    setup = PARTICLE_BYTES if lattice else SETUP_BYTES[0] + SETUP_BYTES[1] * neighbours
    memory = BASE_BYTES + max(total * setup, running + exact_bytes)
    return Estimate(name, inner, held, neighbours, limit, step, steps, applications, rate, memory, whole, seconds,
                    exact_seconds)


def memory_available() -> float:
    """Bytes this process may still allocate: MemAvailable, or less under a cgroup
    limit (as a SLURM job's memory request is enforced)."""
    free = math.inf
    try:
        with open("/proc/meminfo") as f:
            free = next(float(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError, IndexError):
        try:
            free = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (OSError, ValueError):
            pass
    return min(free, _cgroup_room())


def _cgroup_room() -> float:
    """Room left under the tightest cgroup v2 memory.max above this process, bytes."""
    try:
        with open("/proc/self/cgroup") as f:
            own = next(line.split(":", 2)[2].strip() for line in f if line.startswith("0::"))
    except (OSError, StopIteration, IndexError):
        return math.inf
    root = Path("/sys/fs/cgroup")
    node, room = root / own.lstrip("/"), math.inf
    while True:
        try:
            limit = (node / "memory.max").read_text().strip()
            if limit != "max":
                room = min(room, float(limit) - float((node / "memory.current").read_text()))
        except (OSError, ValueError):
            pass
        if node == root or root not in node.parents:
            return room
        node = node.parent


def problems(est: Estimate, particles_only: bool = False) -> list[str]:
    """Why the run estimated by ``est`` (or with ``particles_only`` its arrangement alone)
    does not fit this machine: more memory than is available, or longer than LONGEST_RUN."""
    available = memory_available()
    memory = BASE_BYTES + (est.particles + est.held) * PARTICLE_BYTES if particles_only else est.memory
    found = []
    if not memory <= available:  # nan too
        what = "its particles alone need" if particles_only else "it needs"
        found.append(f"{what} about {_bytes(memory)} of memory and {_bytes(available)} is available")
    if not particles_only and not est.seconds <= LONGEST_RUN:
        found.append(f"it would take about {_duration(est.seconds)}, more than {_duration(LONGEST_RUN)}")
    return found


def refuse_if_too_large(scenario, source: str, particles_only: bool = False, exact: bool = True) -> Estimate:
    """Raise TooLargeError (one line: what does not fit, the estimate and what to change)
    when ``problems`` finds any; otherwise return the estimate (``exact``: of a run with
    the exact solution)."""
    est = estimate(scenario, exact)
    found = problems(est, particles_only)
    if not found:
        return est
    coarser = "half" if scenario.dimension == 1 else "a quarter of"
    advice = [f"a coarser particles.spacing (twice as coarse: {coarser} the particles)"]
    if not particles_only and est.integrator != "krylov":
        krylov = estimate(scenario.model_copy(update={"time": scenario.time.model_copy(
            update={"integrator": "krylov", "step": None})}), exact)
        advice.append(f"time.integrator: krylov (about {_count(krylov.applications)} operator applications, "
                      f"{_duration(krylov.seconds)})")
    raise TooLargeError(f"{source}: refused before the run: {' and '.join(found)} (the run: {est.summary()}); "
                        f"use {' or '.join(advice)}; --allow-large runs it anyway")


def _count(x: float) -> str:
    return f"{x:,.0f}" if x < 1e7 else f"{x:.2g}"


def _bytes(x: float) -> str:
    unit, size = next(((u, z) for u, z in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)) if x >= z), ("B", 1.0))
    return f"{x / size:.3g} {unit}"


def _duration(seconds: float) -> str:
    units = (("years", 3.156e7), ("days", 86400.0), ("h", 3600.0), ("min", 60.0))
    unit, size = next(((u, z) for u, z in units if seconds >= 2 * z), ("s", 1.0))
    return f"{seconds / size:.3g} {unit}"

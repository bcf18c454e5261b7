"""The engine's driver: a scene's particles, operator and physics built once (``Engine``),
then the integrator run over its output times (``simulate``), with a guard and a
progress bar.  It writes no files; ``soilsph.results`` labels what it returns.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import threads
from .engine.geometry import Particles
from .engine.integrators import Integrator, State
from .engine import schemes
from .engine.operator import LinearOperator, build
from .engine.physics import Forcing, Physics, spread
from .errors import StabilityError, StepRefused
from .scenes import Scene

if TYPE_CHECKING:  # xarray only where a Dataset is made: validating a scenario builds none
    import xarray as xr


def build_physics(scenario: Scene, particles: Particles, op: LinearOperator) -> Physics:
    """The scenario's equations on ``op``: each particle's material and share of the source
    (and how it changes in time, where it does)."""
    source = scenario.source_term(particles)
    forcing = scenario.forcing(particles)
    coefficient = scenario.source_spread()
    if coefficient:  # the scene's source as its operator sees it (Scene.source_spread)
        if forcing is None:
            source = spread(op, source, coefficient)
        else:
            forcing = Forcing(np.array([spread(op, p, coefficient) for p in forcing.patterns]), forcing.schedules)
            source = forcing.rate(0.0, np.zeros(particles.n_inner))
    if not scenario.is_linear:
        from .engine.nonlinear import KEYS, Curves, NonlinearPhysics

        table = [m.curves() for m in scenario.material_list()]
        curves = {key: Curves.of([c[key] for c in table]) for key in KEYS if key in table[0]}
        return NonlinearPhysics(op, particles, curves, scenario.particle_materials(particles),
                                float(scenario.initial.moisture or 0.0), source, forcing)
    return Physics.of(op, particles, scenario.properties(particles), source, forcing)


@dataclass
class Engine:
    """Everything built once for a scenario: fixed particles, their operator and physics."""

    scenario: Scene
    particles: Particles
    operator: LinearOperator  # a stencil on a complete lattice, CSR elsewhere (operator.build)
    physics: Physics
    setup_wall_time: float
    threads: int  # what the parallel loops run on (see soilsph.threads)

    @classmethod
    def build(cls, scenario: Scene, threads_requested: int | None = None, path: str | None = None) -> "Engine":
        """``threads_requested``: None follows the environment (``threads.requested``).
        ``path``: None lets the particles choose how the operator is applied (a stencil on
        a lattice, CSR elsewhere); "csr" or "stencil" force one, to compare them."""
        count = threads.requested(threads_requested)
        start = _time.perf_counter()
        particles = scenario.build_particles()
        p = scenario.particles
        op = build(particles, p.kernel, p.smoothing_ratio, corrected=p.operator == "corrected",
                   precision=p.weight_precision, path=path)
        physics = build_physics(scenario, particles, op)
        count = threads.for_entries(op.nnz, count)
        with threads.using(count):
            physics.spectral_radius()  # part of set-up: the stability limit comes from it
        return cls(scenario, particles, op, physics, _time.perf_counter() - start, count)

    def integrator(self) -> Integrator:
        """The scenario's integrator on this physics; a step it refuses is named by its key."""
        t = self.scenario.time
        try:
            return schemes.integrator(t.integrator, self.physics, t.step)
        except StepRefused as err:
            err.field = "time.step"
            raise


def _warm_up(engine: Engine) -> None:
    """Compile (or load from cache) the numba loops on a tiny problem, outside the timing."""
    op, physics = engine.operator, engine.physics
    one = np.zeros(op.size)
    op.apply(one, one.copy())
    op.lanczos_step(one, one.copy(), 0.0, one.copy())
    w = one.copy() if physics.has_moisture else None
    if not physics.is_linear:
        physics.rate(one.copy(), w, one.copy(), None if w is None else one.copy())
        return
    physics.euler_steps(0.0, 0, one.copy(), w, one.copy(), None if w is None else one.copy())


class _Guard:
    """Stops a run that goes wrong (NaN, Inf, or growth beyond what the source supplies)."""

    def __init__(self, engine: Engine, integrator: Integrator, progress):
        self.physics = engine.physics
        self.integrator = integrator
        self.progress = progress
        self.last_t = 0.0

    def __call__(self, t, dt, state: State):
        # The steady state (t infinite) has no a priori bound, only finite values.
        theta_bound, w_bound = self.physics.bounds(t) if np.isfinite(t) else (np.inf, np.inf)
        bad = None
        if not np.all(np.isfinite(state.theta)) or (state.w is not None and not np.all(np.isfinite(state.w))):
            bad = "a non-finite value (NaN or Inf)"
        elif np.max(np.abs(state.theta)) > theta_bound:
            bad = f"temperature rise {np.max(np.abs(state.theta)):.6g} K above the {theta_bound:.6g} K the source can supply"
        elif state.w is not None and np.max(np.abs(state.w)) > w_bound:
            bad = f"moisture change {np.max(np.abs(state.w)):.6g} above its bound {w_bound:.6g}"
        if bad:
            limit = self.physics.explicit_step_limit()
            raise StabilityError(
                f"the run went wrong at t = {t:.6g} s with step {dt:.6g} s ({self.integrator.name}): "
                f"{bad}; the explicit stability limit is {limit:.6g} s"
            )
        if self.progress is not None and np.isfinite(t):
            self.progress.simulated(t - self.last_t)
        self.last_t = t


class _Progress:
    """A progress bar on stderr, in what the integrator advances: simulated time for the
    time steppers; for Krylov, which reaches the outputs only at its end, basis vectors,
    first built (a count without an estimate: when the basis converges is not known
    ahead) and then summed (towards a known total)."""

    def __init__(self, integrator: Integrator, t_end: float):
        self.in_time = integrator.advances_in_time
        self.stage = None
        self.bar = self._open(None, t_end, "s(sim)") if self.in_time else None
        if not self.in_time:
            integrator.work_done = self.work

    @staticmethod
    def _open(stage, total, unit):
        from tqdm import tqdm

        return tqdm(desc=stage, total=total, unit=unit, delay=3.0, leave=False, dynamic_ncols=True)

    def simulated(self, dt: float) -> None:
        if self.in_time:
            self.bar.update(dt)

    def work(self, stage: str, done: int, total: int | None) -> None:
        if stage != self.stage:  # a new bar per stage: each gets its own rate and delay
            self.close()
            self.stage, self.bar = stage, self._open(stage, total, " vectors")
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def simulate(scenario: Scene, progress: bool = False, engine: Engine | None = None,
             threads_requested: int | None = None, exact: bool = True) -> xr.Dataset:
    """Run ``scenario`` and return its results as a labelled Dataset (see README: outputs).

    ``threads_requested`` caps the threads (None: the environment's, see soilsph.threads);
    the results are the same to the last bit whatever it is.  ``exact``: False leaves out
    the exact solution and the errors (``results.dataset``).
    """
    engine = engine or Engine.build(scenario, threads_requested)
    with threads.using(engine.threads):
        return _simulate(scenario, progress, engine, exact)


def _simulate(scenario: Scene, progress: bool, engine: Engine, exact: bool = True) -> xr.Dataset:
    integrator = engine.integrator()  # refuses an unstable step before any work
    n = engine.particles.n_inner
    _warm_up(engine)
    state = State(np.zeros(n), np.zeros(n) if scenario.has_moisture else None)
    outputs = scenario.time.times
    theta_out = np.empty((len(outputs), n))
    w_out = np.empty((len(outputs), n)) if scenario.has_moisture else None

    bar = _Progress(integrator, outputs[-1]) if progress else None
    guard = _Guard(engine, integrator, bar)
    solve = 0.0
    try:
        start = _time.perf_counter()
        for k, (t_out, theta, w) in enumerate(integrator.run(state, outputs, guard)):
            solve += _time.perf_counter() - start
            guard(t_out, integrator.step, State(theta, w))
            theta_out[k] = theta
            if w_out is not None:
                w_out[k] = w
            start = _time.perf_counter()
    finally:
        if bar is not None:
            bar.close()
    run = dict(integrator=integrator.name, time_step=float(integrator.step),
               explicit_step_limit=float(engine.physics.explicit_step_limit()),
               spectral_radius=float(engine.physics.spectral_radius()), steps=int(integrator.steps),
               operator_applications=int(integrator.operator_applications),
               linear_solves=int(integrator.linear_solves), neighbour_entries=int(engine.operator.nnz),
               threads=int(engine.threads), setup_wall_time=float(engine.setup_wall_time),
               solve_wall_time=float(solve), **integrator.record())
    from . import results

    return results.dataset(scenario, engine.particles, theta_out, w_out, run, exact=exact, progress=progress)

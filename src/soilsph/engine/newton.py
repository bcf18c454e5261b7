"""The integrators of ground whose properties depend on its state (``nonlinear``), by the
registry's names: explicit Euler and RKL2 with their step or stage count from each state's
bound, TR-BDF2 and the steady state by Newton on the assembled Jacobian.

Explicit schemes re-check the bound every ``chunk`` steps: the coefficients move with the
state, and a step stable at the start may not be later.  A step given above the bound at the
start is refused; one that the state later makes unstable is shortened to the bound, counted
and reported (``steps_shortened``), never kept.  Newton stops at a relative update below
``NEWTON_TOLERANCE``; a stage that does not converge is retaken at half the step, a steady
state by continuation in the load from the linear solution (the coefficients frozen at the
initial state), and a failure says at which load fraction it gave up.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import StabilityError
from ..methods import INTEGRATORS as SPECS
from .integrators import RKL2, TRBDF2, ExplicitEuler, Integrator, _segments

#: Newton stops when the update is below this share of the state's size.
NEWTON_TOLERANCE = 1e-10
NEWTON_MOST = 40
BACKTRACKS = 12
#: Up to this many unknowns a Newton step is solved by LU, above by preconditioned GMRES,
#: to this relative residual (docs/measurements.md: where the two cost about the same).
DIRECT_LARGEST = 4_000
KRYLOV_TOLERANCE = 1e-11
#: GMRES restarts every GMRES_RESTART iterations (its basis: that many vectors of the
#: unknowns), at most GMRES_CYCLES times on a new hierarchy.
GMRES_RESTART, GMRES_CYCLES = 80, 20
#: A kept multigrid hierarchy is rebuilt once GMRES needs this many times the iterations it
#: took on the hierarchy when new.
REBUILD_AFTER = 2
#: The smallest load fraction the steady state's continuation steps by before it gives up.
SMALLEST_LOAD_STEP = 1.0 / 1024


class NonlinearEuler(ExplicitEuler):
    """Explicit Euler at each state's bound (by default at the registry's share of it, as in
    linear ground); a given step above the bound at the start is refused (``check``)."""

    chunk = 20

    def __init__(self, physics, step):
        self.step_given = step is not None
        self.shortened = 0
        super().__init__(physics, step)

    def record(self):
        return {"steps_shortened": int(self.shortened)}

    def _step_now(self, state):
        limit = self.physics.explicit_step_limit(state.theta, state.w)
        if not self.step_given:
            return min(self.step, SPECS[self.name].default_limits * limit)
        if self.step > limit:
            self.shortened += 1
            return limit
        return self.step

    def advance(self, state, t0, t1, chunk_done=None):
        ph = self.physics
        out_t = np.empty_like(state.theta)
        out_w = np.empty_like(state.theta) if ph.has_moisture else None
        t = t0
        while t < t1:
            n, dt = _segments(t, t1, self._step_now(state))
            k = min(self.chunk, n)
            for _ in range(k):
                ph.rate(state.theta, state.w, out_t, out_w)
                state.theta += dt * out_t
                if out_w is not None:
                    state.w += dt * out_w
            t = t1 if k == n else t + k * dt
            self.steps += k
            self.operator_applications += k
            if chunk_done is not None:
                chunk_done(t, dt, state)


class NonlinearRKL2(RKL2):
    """RKL2 with its stage count from each step's starting state."""

    def _limit(self, state):
        return self.physics.explicit_step_limit(*(() if state is None else (state.theta, state.w)))


class _Newton:
    """Newton on G(u) = 0 with the physics' Jacobian, and its counts."""

    #: Whether a multigrid hierarchy is kept from one linear solve to the next (_solve_linear).
    keeps_hierarchy = True

    def _init_counts(self):
        self.iterations = 0  # GMRES iterations, all Newton steps
        self.newton_iterations = 0
        self._cycles = None  # the kept multigrid hierarchy (_hierarchies)
        self._fresh_iterations = 0

    def _solve_linear(self, matrix, rhs):
        """The Newton step's sparse solve: LU (COLAMD ordering) up to ``DIRECT_LARGEST``
        unknowns, above it GMRES preconditioned by one multigrid cycle per field on the
        Jacobian's diagonal blocks, block lower-triangular (``_preconditioner``)."""
        self.linear_solves += 1
        if matrix.shape[0] <= DIRECT_LARGEST:
            return splu(matrix.tocsc(), permc_spec="COLAMD").solve(rhs)
        from scipy.sparse.linalg import gmres

        matrix = matrix.tocsr()
        if not self.keeps_hierarchy:
            self._cycles = None
        fresh = self._cycles is None
        guess = None
        while True:
            if self._cycles is None:
                self._cycles = self._hierarchies(matrix)
            counted = []
            # On a kept hierarchy GMRES is given the iterations it may take before a new one
            # pays; the restart length stays that of a fresh solve, which bounds its memory.
            budget = GMRES_RESTART * GMRES_CYCLES if fresh else REBUILD_AFTER * max(self._fresh_iterations, 5)
            restart = min(GMRES_RESTART, budget)
            x, info = gmres(matrix, rhs, x0=guess, M=self._preconditioner(matrix, self._cycles),
                            rtol=KRYLOV_TOLERANCE, atol=0.0, restart=restart, maxiter=-(-budget // restart),
                            callback=counted.append, callback_type="pr_norm")
            self.iterations += len(counted)
            if fresh:
                self._fresh_iterations = len(counted)
            if info == 0:
                return x
            if fresh:
                self._cycles = None  # a hierarchy that failed when new is not kept
                x[:] = np.nan  # not converged even on a fresh hierarchy: Newton takes this as a failed step
                return x
            # the state has moved on from the hierarchy: rebuild it, from where GMRES got to
            self._cycles, fresh, guess = None, True, x

    def _hierarchies(self, matrix):
        """Classical multigrid on each diagonal block (its symmetric part: the volume-weighted
        frozen Laplacian is symmetric, the slopes' terms a small nonsymmetric rest).  Its set-up
        costs several GMRES solves, and the coefficients move little from one Newton step or
        time step to the next, so it is kept while it serves (``_solve_linear``)."""
        import pyamg

        n = self.physics.size
        blocks = [matrix[:n, :n]] + ([matrix[n:, n:]] if matrix.shape[0] > n else [])
        cycles = []
        for b in blocks:
            sym = (0.5 * (b + b.T)).tocsr()
            sign = -1.0 if sym.diagonal().mean() < 0 else 1.0
            cycles.append((sign, pyamg.ruge_stuben_solver(sign * sym)))
        return cycles

    def _preconditioner(self, matrix, cycles):
        """One V-cycle per field, in block lower-triangular order: theta's block, then w's
        with theta's coupling (the current matrix's)."""
        from scipy.sparse.linalg import LinearOperator as Linear

        n = self.physics.size
        coupling = matrix[n:, :n] if len(cycles) > 1 else None

        def apply(r):
            out = np.empty_like(r)
            sign, h = cycles[0]
            out[:n] = sign * h.solve(r[:n], maxiter=1, cycle="V", tol=1e-30)
            if coupling is not None:
                sign, h = cycles[1]
                out[n:] = sign * h.solve(r[n:] - coupling @ out[:n], maxiter=1, cycle="V", tol=1e-30)
            return out

        return Linear(matrix.shape, matvec=apply, dtype=float)

    def _newton(self, residual_and_jacobian, u, scale, parts=1):
        """u with G(u) = 0 from ``u``, G and dG/du from ``residual_and_jacobian(u)``; returns
        (u, converged, relative update).  Each step is backtracked (halved, up to
        ``BACKTRACKS`` times) until it lowers the residual, each of the ``parts`` fields' share
        measured against its size (``_sizes``): a full Newton step can overshoot where a law
        turns sharply (a two-zone step), and the halved one still descends."""
        g, jac = residual_and_jacobian(u)  # jac: a callable, assembled only where a step is taken
        size = None

        def merit(v):
            return sum(np.float64(np.linalg.norm(p) / s) ** 2 for p, s in zip(np.split(v, parts), size))

        change = np.inf
        for _ in range(NEWTON_MOST):
            if not np.all(np.isfinite(g)):
                return u, False, np.inf
            matrix = jac()
            delta = self._solve_linear(matrix, -g)
            self.newton_iterations += 1
            if not np.all(np.isfinite(delta)):
                return u, False, np.inf
            if size is None:
                size = _sizes(matrix, g, delta, parts)
            now, alpha = merit(g), 1.0
            for _ in range(BACKTRACKS):
                g_new, jac_new = residual_and_jacobian(u + alpha * delta)
                if np.all(np.isfinite(g_new)) and merit(g_new) < now:
                    break
                alpha /= 2
            else:
                # no step lowers it: at round-off already, or stuck
                change = float(np.max(np.abs(delta) / scale))
                return u, change < 1e3 * NEWTON_TOLERANCE, change
            u = u + alpha * delta
            g, jac = g_new, jac_new
            change = float(np.max(np.abs(alpha * delta) / scale))
            if change < NEWTON_TOLERANCE:
                return u, True, change
        return u, False, change


def _sizes(matrix, g, delta, parts):
    """Each field's residual size, for the merit: the larger of its residual at the start
    and of its balance's own terms in the first Newton step (its rows of the Jacobian times
    its share of the step).  A field balanced at the start (the water of a stage from rest,
    or of a converged load step when only the heat's load grows) has a residual of zero, and
    measured against that every step that moves it would be refused; its own terms are what
    the coupling makes of it."""
    n = g.size // parts
    sizes = []
    for k in range(parts):
        own = np.zeros_like(delta)
        own[k * n:(k + 1) * n] = delta[k * n:(k + 1) * n]
        terms = (matrix @ own)[k * n:(k + 1) * n]
        sizes.append(max(float(np.linalg.norm(g[k * n:(k + 1) * n])), float(np.linalg.norm(terms)), 1e-300))
    return sizes


def _scale(physics, theta, w):
    """Each unknown's size for the relative update: 1 K and a water content of 1e-3 at least."""
    parts = [np.full(theta.size, max(1.0, float(np.max(np.abs(theta)))))]
    if w is not None:
        parts.append(np.full(w.size, max(1e-3, float(np.max(np.abs(w))))))
    return np.concatenate(parts)


def _split(physics, u):
    n = physics.size
    return (u[:n], u[n:]) if physics.has_moisture else (u, None)


class NonlinearTRBDF2(Integrator, _Newton):
    """TR-BDF2 (as in linear ground) with Newton on each stage: C(w)(theta - r_theta) =
    c (L(k) theta + q) and w - r_w = c (L(D_w) w + L_cross theta), c = gamma dt / 2."""

    name = "trbdf2"
    gamma = TRBDF2.gamma

    def __init__(self, physics, step):
        self._init_counts()
        self.halvings = 0
        super().__init__(physics, step)

    def record(self):
        return {"newton_iterations": int(self.newton_iterations), "step_halvings": int(self.halvings)}

    def _stage(self, c, r_t, r_w, guess):
        ph = self.physics
        n = ph.size
        moist = ph.has_moisture

        def g_and_j(u):
            theta, w = _split(ph, u)
            state = ph.coefficients(theta, w)
            bal_t, bal_w = np.empty(n), (np.empty(n) if moist else None)
            ph.residual(theta, w, state, bal_t, bal_w)
            self.operator_applications += 1
            cap = state.values["heat_capacity"][:n]
            g_t = cap * (theta - r_t) - c * bal_t
            if not moist:  # heat alone: C has no water content to depend on
                return g_t, lambda: sp.diags(cap) - c * ph.jacobian(theta, w, state)
            g_w = (w - r_w) - c * bal_w

            def jac():
                # C(w) (theta - r_theta): d/dtheta C, d/dw C'(w) (theta - r_theta)
                own = sp.bmat([[sp.diags(cap), sp.diags(state.slopes["heat_capacity"] * (theta - r_t))],
                               [None, sp.identity(n)]], format="csr")
                return own - c * ph.jacobian(theta, w, state)

            return np.concatenate([g_t, g_w]), jac

        u0 = np.concatenate(guess) if moist else guess[0]
        return self._newton(g_and_j, u0.copy(), _scale(ph, *guess), 2 if moist else 1)

    def _step(self, theta, w, dt):
        ph = self.physics
        g = self.gamma
        c = 0.5 * g * dt
        moist = ph.has_moisture
        f_t = np.empty_like(theta)
        f_w = np.empty_like(theta) if moist else None
        ph.rate(theta, w, f_t, f_w)
        self.operator_applications += 1
        u, ok, _ = self._stage(c, theta + c * f_t, None if not moist else w + c * f_w, (theta, w))
        if not ok:
            return None
        mt, mw = _split(ph, u)
        a1, a0 = TRBDF2.bdf2_weights()
        u, ok, _ = self._stage(c, a1 * mt - a0 * theta, None if not moist else a1 * mw - a0 * w, (mt, mw))
        return _split(ph, u) if ok else None

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        t = t0
        theta, w = state.theta.copy(), None if state.w is None else state.w.copy()
        k = 0
        while t < t1 * (1 - 1e-15) and k < 10 ** 9:
            h = min(dt, t1 - t)
            done = None
            for _ in range(12):
                done = self._step(theta, w, h)
                if done is not None:
                    break
                self.halvings += 1
                h /= 2
            if done is None:
                raise StabilityError(f"Newton did not converge on a TR-BDF2 stage at t = {t:.6g} s, even at a step of "
                                     f"{h:.3g} s: the state has left where the laws are smooth")
            theta, w = done[0].copy(), None if done[1] is None else done[1].copy()
            t = t1 if h == t1 - t else t + h
            self.steps += 1
            k += 1
            if chunk_done is not None and (k % 20 == 0 or t >= t1):
                state.theta[:] = theta
                if w is not None:
                    state.w[:] = w
                chunk_done(t, h, state)
        state.theta[:] = theta
        if w is not None:
            state.w[:] = w


class NonlinearSteady(Integrator, _Newton):
    """The steady state: L(k) theta + q = 0, L(D_w) w + L_cross theta = 0, by Newton, with a
    continuation in the load from the linear solution."""

    name = "steady"
    # Its Newton steps move the coefficients far (there is no mass term to anchor the
    # matrix): a kept hierarchy costs more GMRES iterations than its set-up saves.
    keeps_hierarchy = False

    def __init__(self, physics, step):
        self._init_counts()
        self.residual = math.nan
        self.solver = ("Newton, direct" if physics.size * (2 if physics.has_moisture else 1) <= DIRECT_LARGEST
                       else "Newton, multigrid-preconditioned GMRES")
        self.load_steps = 0
        super().__init__(physics, step)

    def record(self):
        return {"steady_residual": float(self.residual), "linear_solver": self.solver,
                "solver_iterations": int(self.iterations), "newton_iterations": int(self.newton_iterations),
                "load_steps": int(self.load_steps)}

    def _balances(self, u, load):
        ph = self.physics
        n = ph.size
        theta, w = _split(ph, u)
        state = ph.coefficients(theta, w)
        bal_t, bal_w = np.empty(n), (np.empty(n) if ph.has_moisture else None)
        ph.residual(theta, w, state, bal_t, bal_w, load)
        self.operator_applications += 1
        return (bal_t if bal_w is None else np.concatenate([bal_t, bal_w])), state

    def run(self, state, outputs, chunk_done=None):
        ph = self.physics
        n = ph.size
        if ph.forcing is not None:
            ph.forcing.rate(0.0, ph.source)
        zero = np.zeros(2 * n if ph.has_moisture else n)
        _, start = self._balances(zero, 0.0)
        frozen = ph.frozen(start)
        q = ph.power()
        rhs = np.concatenate([-q, np.zeros(n)]) if ph.has_moisture else -q
        linear = self._solve_linear(frozen, rhs)  # the linear ground's steady state at full load

        def g_and_j(load):
            def f(u):
                g, st = self._balances(u, load)
                return g, lambda: ph.jacobian(*_split(ph, u), st)
            return f

        u, done, step = zero, 0.0, 1.0
        while done < 1.0:
            load = min(1.0, done + step)
            guess = linear * load if done == 0.0 else u
            found, ok, _ = self._newton(g_and_j(load), guess.copy(), _scale(ph, *_split(ph, linear * load)),
                                        2 if ph.has_moisture else 1)
            self.load_steps += 1
            if ok:
                u, done, step = found, load, min(1.0, 2 * step)
                self._work("Newton continuation in the load", int(round(1000 * done)), 1000)
            else:
                step /= 2
                if step < SMALLEST_LOAD_STEP:
                    raise StabilityError(
                        f"the nonlinear steady state did not converge beyond {done:.4g} of the load (Newton failed at "
                        f"{load:.4g}): the soil may have no steady state at this load (thermal runaway), or its laws "
                        "change too abruptly; try a lower load or a smoother law")
        g, _ = self._balances(u, 1.0)
        theta, w = _split(ph, u)
        scale_t = float(np.linalg.norm(q)) or 1.0
        self.residual = float(np.linalg.norm(g[:n]) / scale_t)
        if w is not None:
            drive = float(np.linalg.norm(g[n:]))
            flux = np.empty(n), np.empty(n)
            st = ph.coefficients(theta, np.zeros(n))
            ph.residual(theta, np.zeros(n), st, *flux, 0.0)
            self.residual = max(self.residual, drive / (float(np.linalg.norm(flux[1])) or 1.0))
        state.theta[:] = theta
        if w is not None:
            state.w[:] = w
        self.steps = 1
        yield outputs[0], state.theta, state.w

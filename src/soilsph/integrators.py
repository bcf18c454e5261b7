"""Time integrators behind one interface: ``Integrator.advance(state, t0, t1)``.

All advance the linear system u' = A u + b of ``system.py`` between output times, and
count the operator applications they spend (one application = L applied to every
field once).  Explicit schemes refuse a step above their stability limit before any
work is done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, expm_multiply, splu

from . import loops
from .system import LinearSystem, StabilityError


@dataclass
class State:
    theta: np.ndarray
    w: np.ndarray | None = None

    def vector(self) -> np.ndarray:
        return self.theta if self.w is None else np.concatenate([self.theta, self.w])

    def assign(self, u: np.ndarray) -> None:
        n = self.theta.size
        self.theta[:] = u[:n]
        if self.w is not None:
            self.w[:] = u[n:]


def _segments(t0: float, t1: float, step: float) -> tuple[int, float]:
    """Whole number of equal steps, none longer than ``step``, that land exactly on t1."""
    n = max(1, math.ceil((t1 - t0) / step * (1 - 1e-12)))
    return n, (t1 - t0) / n


class Integrator:
    name = ""
    explicit = False

    def __init__(self, system: LinearSystem, step: float | None):
        self.system = system
        self.step = self.default_step() if step is None else step
        self.operator_applications = 0
        self.steps = 0
        self.check()

    def default_step(self) -> float:
        raise NotImplementedError

    def check(self) -> None:
        """Refuse a step this scheme cannot take."""

    def advance(self, state: State, t0: float, t1: float, chunk_done=None) -> None:
        raise NotImplementedError


class ExplicitEuler(Integrator):
    """The paper's scheme.  Default step 1 / rho(A): every mode then decays without sign flips."""

    name = "euler"
    explicit = True
    chunk = 200  # steps between blow-up checks and progress updates

    def default_step(self):
        limit = self.system.explicit_step_limit()
        return 0.5 * limit

    def check(self):
        limit = self.system.explicit_step_limit()
        if self.step > limit:
            raise StabilityError(
                f"time.step = {self.step!r} s exceeds the explicit Euler stability limit "
                f"{limit!r} s of the assembled operator (2 / spectral radius); use a smaller "
                "step, omit it, or choose a stiff integrator (trbdf2, rkl2)"
            )

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        op, sy = self.system.operator, self.system
        work = np.empty_like(state.theta)
        work_w = np.empty_like(state.theta) if sy.has_moisture else None
        done = 0
        while done < n:
            k = min(self.chunk, n - done)
            if sy.has_moisture:
                loops.euler_coupled(op.indptr, op.indices, op.weights, op.diagonal, sy.thermal_diffusivity,
                                    sy.moisture_diffusivity, sy.thermal_moisture_diffusivity, sy.source,
                                    dt, k, state.theta, state.w, work, work_w)
            else:
                loops.euler_heat(op.indptr, op.indices, op.weights, op.diagonal, sy.thermal_diffusivity,
                                 sy.source, dt, k, state.theta, work)
            done += k
            self.steps += k
            self.operator_applications += k
            if chunk_done is not None:
                chunk_done(t0 + done * dt, dt, state)


class TRBDF2(Integrator):
    """TR-BDF2 (gamma = 2 - sqrt 2): second order, L-stable, one factorisation per step size.

    Both stages solve with (I - gamma/2 dt A); A's block-triangular form means one LU
    of (I - c dt lambda L) and one of (I - c dt D_w L), reused for every step.
    """

    name = "trbdf2"
    gamma = 2.0 - math.sqrt(2.0)

    def default_step(self):
        # Accuracy, not stability, sets the step: a fixed fraction of the slowest
        # diffusion time of one source-sized region is left to the scenario; absent that,
        # 50 explicit limits is a safe, cheap default.
        return 50.0 * self.system.explicit_step_limit()

    def __init__(self, system, step):
        super().__init__(system, step)
        self._lu: dict[float, tuple] = {}
        self._lap = system.operator.matrix().tocsc()

    def _factors(self, dt):
        if dt not in self._lu:
            c = 0.5 * self.gamma * dt
            eye = sp.identity(self._lap.shape[0], format="csc")
            sy = self.system
            lu_t = splu((eye - c * sy.thermal_diffusivity * self._lap).tocsc())
            lu_w = None
            if sy.has_moisture:
                lu_w = lu_t if sy.moisture_diffusivity == sy.thermal_diffusivity else splu(
                    (eye - c * sy.moisture_diffusivity * self._lap).tocsc())
            self._lu[dt] = (lu_t, lu_w)
        return self._lu[dt]

    def _solve(self, lu, rhs_t, rhs_w, c):
        """(I - c A) u = rhs, by blocks."""
        sy = self.system
        theta = lu[0].solve(rhs_t)
        if rhs_w is None:
            return theta, None
        w = lu[1].solve(rhs_w + c * sy.thermal_moisture_diffusivity * (self._lap @ theta))
        self.operator_applications += 1
        return theta, w

    def _rhs(self, theta, w):
        """A u (no forcing), with one application of L per field."""
        sy = self.system
        lt = self._lap @ theta
        self.operator_applications += 1
        if w is None:
            return sy.thermal_diffusivity * lt, None
        lw = self._lap @ w
        self.operator_applications += 1
        return sy.thermal_diffusivity * lt, sy.thermal_moisture_diffusivity * lt + sy.moisture_diffusivity * lw

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        g = self.gamma
        c = 0.5 * g * dt
        lu = self._factors(dt)
        src = self.system.source
        theta, w = state.theta.copy(), None if state.w is None else state.w.copy()
        a1 = 1.0 / (g * (2.0 - g))
        a0 = (1.0 - g) ** 2 / (g * (2.0 - g))
        ab = (1.0 - g) / (2.0 - g) * dt
        for k in range(n):
            at, aw = self._rhs(theta, w)
            # Trapezoidal stage to t + gamma dt.
            rt = theta + c * at + g * dt * src
            rw = None if w is None else w + c * aw
            mt, mw = self._solve(lu, rt, rw, c)
            # BDF2 stage to t + dt.
            rt = a1 * mt - a0 * theta + ab * src
            rw = None if w is None else a1 * mw - a0 * w
            theta, w = self._solve(lu, rt, rw, c)
            self.steps += 1
            self.operator_applications += 2  # two solves, each at least one sweep over L's pattern
            if chunk_done is not None and (k % 20 == 19 or k == n - 1):
                state.theta[:] = theta
                if w is not None:
                    state.w[:] = w
                chunk_done(t0 + (k + 1) * dt, dt, state)
        state.theta[:] = theta
        if w is not None:
            state.w[:] = w


class RKL2(Integrator):
    """Runge-Kutta-Legendre super-time-stepping, second order (Meyer, Balsara & Aslam 2014).

    s stages are stable up to dt = (s^2 + s - 2) / 4 times the explicit Euler limit, so
    the stage count follows from the step and the spectral bound.
    """

    name = "rkl2"
    explicit = True
    safety = 0.9  # fraction of the stage polynomial's stability interval used

    def default_step(self):
        return 100.0 * self.system.explicit_step_limit()

    def stages(self, dt: float) -> int:
        ratio = dt / (self.safety * self.system.explicit_step_limit())
        # smallest s with (s^2 + s - 2)/4 >= ratio
        s = math.ceil(0.5 * (-1.0 + math.sqrt(9.0 + 16.0 * ratio)))
        return max(2, s)

    def _rhs(self, theta, w, out_t, out_w):
        op, sy = self.system.operator, self.system
        loops.apply_laplacian(op.indptr, op.indices, op.weights, op.diagonal, theta, out_t)
        if w is not None:
            loops.apply_laplacian(op.indptr, op.indices, op.weights, op.diagonal, w, out_w)
            out_w *= sy.moisture_diffusivity
            out_w += sy.thermal_moisture_diffusivity * out_t
        out_t *= sy.thermal_diffusivity
        out_t += sy.source
        self.operator_applications += 1

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        s = self.stages(dt)
        fields = [state.theta] + ([state.w] if state.w is not None else [])
        nf = len(fields)
        b = np.empty(s + 1)
        b[:3] = 1.0 / 3.0
        j = np.arange(3, s + 1)
        b[3:] = (j**2 + j - 2.0) / (2.0 * j * (j + 1.0))
        a = 1.0 - b
        w1 = 4.0 / (s**2 + s - 2.0)
        y0 = [f.copy() for f in fields]
        f0 = [np.empty_like(f) for f in fields]
        ym1 = [np.empty_like(f) for f in fields]
        ym2 = [np.empty_like(f) for f in fields]
        fy = [np.empty_like(f) for f in fields]
        for k in range(n):
            for q in range(nf):
                y0[q][:] = fields[q]
            self._rhs(y0[0], y0[1] if nf > 1 else None, f0[0], f0[1] if nf > 1 else None)
            for q in range(nf):
                ym2[q][:] = y0[q]
                ym1[q][:] = y0[q] + (b[1] * w1) * dt * f0[q]
            for jj in range(2, s + 1):
                mu = (2.0 * jj - 1.0) / jj * b[jj] / b[jj - 1]
                nu = -(jj - 1.0) / jj * b[jj] / b[jj - 2]
                mut = mu * w1
                gat = -a[jj - 1] * mut
                self._rhs(ym1[0], ym1[1] if nf > 1 else None, fy[0], fy[1] if nf > 1 else None)
                for q in range(nf):
                    new = (mu * ym1[q] + nu * ym2[q] + (1.0 - mu - nu) * y0[q]
                           + mut * dt * fy[q] + gat * dt * f0[q])
                    ym2[q], ym1[q] = ym1[q], new
            for q in range(nf):
                fields[q][:] = ym1[q]
            self.steps += 1
            if chunk_done is not None and (k % 20 == 19 or k == n - 1):
                chunk_done(t0 + (k + 1) * dt, dt, state)


class TimeExact(Integrator):
    """u(t1) = exp((t1 - t0) A) u(t0) + the forced part, by scipy's expm_multiply.

    Exact in time (to round-off and the Taylor truncation scipy controls); its cost grows
    with (t1 - t0) times the spectral radius, so it pays for short spans and as a reference.
    """

    name = "expm"

    def default_step(self):
        return np.inf  # no step: one exponential per output interval

    def __init__(self, system, step):
        super().__init__(system, step)
        a = system.matrix()
        b = system.forcing()
        n = a.shape[0]
        # Augmented matrix [[A, b], [0, 0]] turns the forcing into part of the exponential.
        self._aug = sp.bmat([[a, sp.csr_matrix(b[:, None])], [sp.csr_matrix((1, n)), None]], format="csr")

    def advance(self, state, t0, t1, chunk_done=None):
        span = t1 - t0
        aug = self._aug
        counter = self

        class _Counted(LinearOperator):  # counts every product scipy asks for, both ways
            def __init__(self):
                super().__init__(dtype=float, shape=aug.shape)

            def _matvec(self, x):
                counter.operator_applications += 1
                return span * (aug @ x)

            def _rmatvec(self, x):
                counter.operator_applications += 1
                return span * (aug.T @ x)

            def _matmat(self, x):
                counter.operator_applications += x.shape[1]
                return span * (aug @ x)

            def _rmatmat(self, x):
                counter.operator_applications += x.shape[1]
                return span * (aug.T @ x)

        u = np.concatenate([state.vector(), [1.0]])
        out = expm_multiply(_Counted(), u, traceA=span * aug.diagonal().sum())
        state.assign(out[:-1])
        self.steps += 1
        if chunk_done is not None:
            chunk_done(t1, span, state)


INTEGRATORS: dict[str, type[Integrator]] = {
    cls.name: cls for cls in (ExplicitEuler, TRBDF2, RKL2, TimeExact)
}

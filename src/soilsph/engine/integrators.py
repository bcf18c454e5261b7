"""Time integrators behind one interface: ``Integrator.run(state, outputs)``.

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
from scipy.sparse.linalg import splu

from ..coupling import moisture_from_temperature
from ..labels import shown
from .system import LinearSystem, StabilityError, StepRefused, lanczos


@dataclass
class State:
    theta: np.ndarray
    w: np.ndarray | None = None


def _segments(t0: float, t1: float, step: float) -> tuple[int, float]:
    """Whole number of equal steps, none longer than ``step``, that land exactly on t1."""
    n = max(1, math.ceil((t1 - t0) / step * (1 - 1e-12)))
    return n, (t1 - t0) / n


class Integrator:
    """A time stepper defines ``advance(state, t0, t1, chunk_done)``, which ``run`` calls
    between output times; a scheme that is not a time stepper overrides ``run`` instead."""

    name = ""
    #: Whether the run's progress is simulated time (the time steppers), or, for a scheme
    #: that reaches every output only at its end, its own work, reported to ``work_done``.
    advances_in_time = True

    def __init__(self, system: LinearSystem, step: float | None):
        self.system = system
        self.step = self.default_step() if step is None else step
        self.operator_applications = 0
        self.linear_solves = 0  # LU solves of the implicit schemes, counted apart
        self.steps = 0
        self.work_done = None  # callable(stage, done, total or None), set by whoever shows progress
        self.check()

    def _work(self, stage: str, done: int, total: int | None) -> None:
        if self.work_done is not None:
            self.work_done(stage, done, total)

    def default_step(self) -> float:
        raise NotImplementedError

    def check(self) -> None:
        """Refuse a step this scheme cannot take."""

    def run(self, state: State, outputs, chunk_done=None):
        """Yield (t, theta, w) at each output time, advancing ``state`` from rest at t = 0.

        A changing source is advanced piece by piece, so every step lands on its change
        points and no step straddles one.
        """
        t = 0.0
        forcing = self.system.forcing
        if forcing is not None:
            forcing.rate(0.0, self.system.source)
        for t_out in outputs:
            cuts = [t] + ([] if forcing is None else list(forcing.change_points(t, t_out))) + [t_out]
            for a, b in zip(cuts[:-1], cuts[1:]):
                if forcing is not None:
                    forcing.rate(a, self.system.source)
                self.advance(state, a, b, chunk_done)
            yield t_out, state.theta, state.w
            t = t_out


def euler_steps(system: LinearSystem, dt: float, n_steps: int, theta, w, work, work_w) -> None:
    """n_steps explicit Euler steps in place, through the fused loops (w, work_w: None
    for a heat-only system)."""
    sy = system
    if sy.has_moisture:
        sy.operator.euler(sy.thermal_diffusivity, sy.moisture_diffusivity, sy.thermal_moisture_diffusivity,
                          sy.source, dt, n_steps, theta, w, work, work_w)
    else:
        sy.operator.euler(sy.thermal_diffusivity, 0.0, 0.0, sy.source, dt, n_steps, theta, None, work, None)


class ExplicitEuler(Integrator):
    """The paper's scheme.  Default step 1 / rho(A): every mode then decays without sign flips."""

    name = "euler"
    chunk = 200  # steps between blow-up checks and progress updates

    def default_step(self):
        limit = self.system.explicit_step_limit()
        return 0.5 * limit

    def check(self):
        limit = self.system.explicit_step_limit()
        if self.step > limit:
            raise StepRefused(
                f"time.step: {shown(self.step)} s exceeds the explicit Euler stability limit "
                f"{shown(limit, 'down')} s of the assembled operator (2 / spectral radius); use a smaller "
                "step, omit it, or choose a stiff integrator (trbdf2, rkl2)"
            )

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        sy = self.system
        work = np.empty_like(state.theta)
        work_w = np.empty_like(state.theta) if sy.has_moisture else None
        done = 0
        while done < n:
            k = min(self.chunk, n - done)
            euler_steps(sy, dt, k, state.theta, state.w, work, work_w)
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
        self.linear_solves += 1
        if rhs_w is None:
            return theta, None
        w = lu[1].solve(rhs_w + c * sy.thermal_moisture_diffusivity * (self._lap @ theta))
        self.linear_solves += 1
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

    With no step given, stability would allow any step, and accuracy sets it: at most 100
    explicit limits, and at least ``steps_per_output`` steps in every output interval, so
    that the time error stays below the spatial error from the first output on (100
    limits alone can make a short first interval a single step; docs/measurements.md).
    """

    name = "rkl2"
    safety = 0.9  # fraction of the stage polynomial's stability interval used
    steps_per_output = 16

    def __init__(self, system, step):
        super().__init__(system, step)
        self.step_given = step is not None

    def default_step(self):
        return 100.0 * self.system.explicit_step_limit()

    def stages(self, dt: float) -> int:
        ratio = dt / (self.safety * self.system.explicit_step_limit())
        # smallest s with (s^2 + s - 2)/4 >= ratio
        s = math.ceil(0.5 * (-1.0 + math.sqrt(9.0 + 16.0 * ratio)))
        return max(2, s)

    def _rhs(self, theta, w, out_t, out_w):
        op, sy = self.system.operator, self.system
        op.apply(theta, out_t)
        if w is not None:
            op.apply(w, out_w)
            out_w *= sy.moisture_diffusivity
            out_w += sy.thermal_moisture_diffusivity * out_t
        out_t *= sy.thermal_diffusivity
        out_t += sy.source
        self.operator_applications += 1

    def advance(self, state, t0, t1, chunk_done=None):
        step = self.step if self.step_given else min(self.step, (t1 - t0) / self.steps_per_output)
        n, dt = _segments(t0, t1, step)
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


class Krylov(Integrator):
    """Exact in time: every output from one Lanczos basis of the operator.

    From rest with a constant source, theta_k(t) = t phi1(t k L) b with phi1(z) =
    (e^z - 1) / z, and the discrete moisture is D_T / (lambda - D_w) (theta_lambda -
    theta_Dw) (the identity behind exact.py holds for the SPH operator too).  Lanczos on
    the symmetric form S = M^(1/2) L M^(-1/2) gives one small tridiagonal T whose
    eigenpairs evaluate phi1 for both diffusivities and all output times.  Two passes
    (the first builds T and decides when it has converged, the second rebuilds the
    basis and sums it) keep memory to a few vectors.  It needs about sqrt(rho t) times
    a small factor operator applications, where explicit Euler needs rho t / 2.
    """

    name = "krylov"
    advances_in_time = False
    tolerance = 1e-10  # relative size of the next basis coefficient at which to stop
    most = 20000
    # Convergence is tested at first_check vectors, then each time the basis has grown by
    # check_growth: a test decomposes T anew and evaluates every shifted output, O(k^2)
    # each, which at every vector would make pass 1 cubic in the basis size.
    first_check, check_growth = 32, 1.25

    def default_step(self):
        return np.inf  # no time step: exact in time

    @staticmethod
    def _phi_coefficients(alphas, betas, times):
        """theta_of(k) -> basis coefficients of t phi1(t k T) e1, one row per output time.

        T's eigenpairs are computed once and serve every diffusivity asked for.
        """
        from scipy.linalg import eigh_tridiagonal

        mu, q = eigh_tridiagonal(alphas, betas[: len(alphas) - 1])
        times = np.asarray(times, dtype=float)[:, None]

        def theta_of(k):
            z = times * k * mu
            # t phi1(z), accurate for small |z| too
            f = np.where(np.abs(z) > 1e-8, np.expm1(z) / np.where(z == 0, 1, z) * times, times * (1 + z / 2))
            return (f * q[0]) @ q.T

        return theta_of

    def run(self, state, outputs, chunk_done=None):
        """A changing source by superposition: each source's response to a unit step, from
        its own basis, shifted to each of its jumps, so the cost does not grow per change."""
        sy = self.system
        n_out = len(outputs)
        theta_out = np.zeros((n_out, sy.source.size))
        w_out = np.zeros((n_out, sy.source.size)) if sy.has_moisture else None
        if sy.forcing is None:
            drives = [(sy.source, np.zeros(1), np.ones(1))]
        else:
            drives = [(p, *s.jumps(outputs[-1])) for p, s in zip(sy.forcing.patterns, sy.forcing.schedules)]
        for pattern, times, jumps in drives:
            self._add_response(pattern, times, jumps, outputs, theta_out, w_out)
        s_half = np.sqrt(sy.operator.volume)
        for k, t in enumerate(outputs):
            theta_out[k] /= s_half
            if w_out is not None:
                w_out[k] /= s_half
            yield t, theta_out[k], None if w_out is None else w_out[k]

    def _add_response(self, pattern, times, jumps, outputs, theta_out, w_out):
        """Add sum_j jumps[j] U(t - times[j]) to every output, U the response to ``pattern``
        switched on at 0, in the symmetric variables (times M^(1/2))."""
        sy = self.system
        b = np.sqrt(sy.operator.volume) * pattern
        beta0 = float(np.sqrt(b @ b))
        if beta0 == 0.0 or len(times) == 0:  # no source: nothing changes
            return
        start = b / beta0
        outputs = np.asarray(outputs, dtype=float)
        shifts = np.unique(np.concatenate([outputs - t0 for t0 in times]))
        shifts = shifts[shifts > 0]
        where = {float(d): i for i, d in enumerate(shifts)}

        def combined(per_shift):
            """Rows per output: sum over jumps of the coefficients at t_out - t_jump."""
            rows = np.zeros((outputs.size, per_shift.shape[1]))
            for o, t_out in enumerate(outputs):
                for t0, jump in zip(times, jumps):
                    if t_out > t0:
                        rows[o] += jump * per_shift[where[float(t_out - t0)]]
            return rows

        def coefficients(alphas, betas):
            theta_of = self._phi_coefficients(alphas, betas, shifts)
            thermal = combined(theta_of(sy.thermal_diffusivity))
            if not sy.has_moisture:
                return thermal, None
            return thermal, combined(moisture_from_temperature(
                theta_of, thermal_diffusivity=sy.thermal_diffusivity, moisture_diffusivity=sy.moisture_diffusivity,
                thermal_moisture_diffusivity=sy.thermal_moisture_diffusivity))

        # Pass 1: grow T until the trailing coefficients are negligible for every output.
        alphas, betas = [], []
        check = self.first_check
        for k, _, alpha, beta in lanczos(sy.operator, start):
            self.operator_applications += 1
            self._work("building the Krylov basis", k + 1, None)  # when it converges is not known ahead
            alphas.append(alpha)
            betas.append(beta)
            if k + 1 < check and beta != 0.0:
                continue
            thermal, moist = coefficients(np.array(alphas), np.array(betas))
            rows = list(thermal) + ([] if moist is None else list(moist))
            tail = max(np.abs(c[-4:]).max() / max(np.abs(c).max(), 1e-300) for c in rows)
            if tail < self.tolerance or beta == 0.0 or k + 1 >= self.most:
                break
            check = int(check * self.check_growth) + 1
        n_basis = len(alphas)
        if n_basis >= self.most and tail >= self.tolerance:
            raise StabilityError(f"Krylov basis did not converge in {self.most} vectors (tail {tail:.2e})")

        # Pass 2: rebuild the same basis and sum it.
        for k, v, _, _ in lanczos(sy.operator, start):
            self.operator_applications += 1
            self._work("summing the Krylov basis", k + 1, n_basis)
            for j in range(outputs.size):
                theta_out[j] += (beta0 * thermal[j][k]) * v
                if moist is not None:
                    w_out[j] += (beta0 * moist[j][k]) * v
            if k + 1 == n_basis:
                break
        self.steps += n_basis


INTEGRATORS: dict[str, type[Integrator]] = {
    cls.name: cls for cls in (ExplicitEuler, TRBDF2, RKL2, Krylov)
}

"""Time integrators behind one interface: ``Integrator.run(state, outputs)``.

All advance the semi-discrete system u' = A u + b between output times, asking the
physics (``physics.Physics``) for everything: its rate, Jacobian, stability limit and
symmetric forms.  Each counts the operator applications it spends (one application = L
applied to every field once).  Explicit schemes refuse a step above their stability limit
before any work is done; the refusal carries numbers, and the driver words it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..coupling import moisture_from_temperature
from ..errors import StabilityError, StepRefused
from ..methods import INTEGRATORS as SPECS
from ..methods import KRYLOV_CHECK_GROWTH, KRYLOV_FIRST_CHECK, KRYLOV_MOST, KRYLOV_TOLERANCE, RKL2_SAFETY, \
    RKL2_STEPS_PER_OUTPUT
from .lanczos import lanczos
from .physics import Physics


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
    between output times; a scheme that is not a time stepper overrides ``run`` instead.
    Its name, default step and whether it advances in time are its registry entry's
    (``methods.INTEGRATORS``)."""

    name = ""

    def __init__(self, physics: Physics, step: float | None):
        self.physics = physics
        self.step = self.default_step() if step is None else step
        self.operator_applications = 0
        self.linear_solves = 0  # LU solves of the implicit schemes, counted apart
        self.steps = 0
        self.work_done = None  # callable(stage, done, total or None), set by whoever shows progress
        self.check()

    def _work(self, stage: str, done: int, total: int | None) -> None:
        if self.work_done is not None:
            self.work_done(stage, done, total)

    @property
    def advances_in_time(self) -> bool:
        """Whether the run's progress is simulated time (the time steppers), or, for a scheme
        that reaches every output only at its end, its own work, reported to ``work_done``."""
        return SPECS[self.name].advances_in_time

    def default_step(self) -> float:
        limits = SPECS[self.name].default_limits
        return np.inf if limits is None else limits * self.physics.explicit_step_limit()

    def check(self) -> None:
        """Refuse a step this scheme cannot take."""

    def record(self) -> dict:
        """What the run's attributes record of this scheme beyond every scheme's counts."""
        return {}

    def run(self, state: State, outputs, chunk_done=None):
        """Yield (t, theta, w) at each output time, advancing ``state`` from rest at t = 0.

        A changing source is advanced piece by piece, so every step lands on its change
        points and no step straddles one.
        """
        t = 0.0
        forcing = self.physics.forcing
        if forcing is not None:
            forcing.rate(0.0, self.physics.source)
        for t_out in outputs:
            cuts = [t] + ([] if forcing is None else list(forcing.change_points(t, t_out))) + [t_out]
            for a, b in zip(cuts[:-1], cuts[1:]):
                if forcing is not None:
                    forcing.rate(a, self.physics.source)
                self.advance(state, a, b, chunk_done)
            yield t_out, state.theta, state.w
            t = t_out


class ExplicitEuler(Integrator):
    """The paper's scheme.  Default step 1 / rho(A): every mode then decays without sign flips."""

    name = "euler"
    chunk = 200  # steps between blow-up checks and progress updates

    def check(self):
        limit = self.physics.explicit_step_limit()
        if self.step > limit:
            raise StepRefused(step=self.step, limit=limit)

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        ph = self.physics
        work = np.empty_like(state.theta)
        work_w = np.empty_like(state.theta) if ph.has_moisture else None
        done = 0
        while done < n:
            k = min(self.chunk, n - done)
            ph.euler_steps(dt, k, state.theta, state.w, work, work_w)
            done += k
            self.steps += k
            self.operator_applications += k
            if chunk_done is not None:
                chunk_done(t0 + done * dt, dt, state)


class TRBDF2(Integrator):
    """TR-BDF2 (gamma = 2 - sqrt 2): second order, L-stable, one factorisation per step size.

    Both stages solve with (I - gamma/2 dt A); A's block-triangular form means one LU
    of (I - c dt A_theta) and one of (I - c dt A_w), reused for every step.
    """

    name = "trbdf2"
    gamma = 2.0 - math.sqrt(2.0)

    @classmethod
    def bdf2_weights(cls) -> tuple[float, float]:
        """(a1, a0): the BDF2 stage solves u - c dt f(u) = a1 u_gamma - a0 u_n."""
        g = cls.gamma
        return 1.0 / (g * (2.0 - g)), (1.0 - g) ** 2 / (g * (2.0 - g))

    def __init__(self, physics, step):
        super().__init__(physics, step)
        self._lu: dict[float, tuple] = {}
        self._jacobian = physics.jacobian()

    def _factors(self, dt):
        if dt not in self._lu:
            c = 0.5 * self.gamma * dt
            jac = self._jacobian
            lu_t = splu(jac.shifted(c, jac.heat))
            lu_w = None
            if jac.moisture is not None:
                same = jac.moisture.matrix is jac.heat.matrix and jac.moisture.scale == jac.heat.scale
                lu_w = lu_t if same else splu(jac.shifted(c, jac.moisture))
            self._lu[dt] = (lu_t, lu_w)
        return self._lu[dt]

    def _solve(self, lu, rhs_t, rhs_w, c):
        """(I - c A) u = rhs, by blocks."""
        theta = lu[0].solve(rhs_t)
        self.linear_solves += 1
        if rhs_w is None:
            return theta, None
        w = lu[1].solve(rhs_w + self._counted(self._jacobian.coupled, theta, c))
        self.linear_solves += 1
        return theta, w

    def _rhs(self, theta, w):
        """A u (no forcing), with one product per field and block."""
        return self._counted(self._jacobian.product, theta, w)

    def _counted(self, product, *args):
        before = self._jacobian.products
        out = product(*args)
        self.operator_applications += self._jacobian.products - before
        return out

    def advance(self, state, t0, t1, chunk_done=None):
        n, dt = _segments(t0, t1, self.step)
        g = self.gamma
        c = 0.5 * g * dt
        lu = self._factors(dt)
        src = self.physics.source
        theta, w = state.theta.copy(), None if state.w is None else state.w.copy()
        a1, a0 = self.bdf2_weights()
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
    safety = RKL2_SAFETY  # fraction of the stage polynomial's stability interval used
    steps_per_output = RKL2_STEPS_PER_OUTPUT

    def __init__(self, physics, step):
        super().__init__(physics, step)
        self.step_given = step is not None

    def stages(self, dt: float, state: State | None = None) -> int:
        """The fewest stages stable at step dt, from the bound at ``state`` (``_limit``)."""
        ratio = dt / (self.safety * self._limit(state))
        # smallest s with (s^2 + s - 2)/4 >= ratio
        s = math.ceil(0.5 * (-1.0 + math.sqrt(9.0 + 16.0 * ratio)))
        return max(2, s)

    def _limit(self, state: State | None) -> float:
        """The explicit limit a step from ``state`` is stable under: linear ground's is one
        for every state."""
        return self.physics.explicit_step_limit()

    def _rhs(self, theta, w, out_t, out_w):
        self.physics.rate(theta, w, out_t, out_w)
        self.operator_applications += 1

    def advance(self, state, t0, t1, chunk_done=None):
        step = self.step if self.step_given else min(self.step, (t1 - t0) / self.steps_per_output)
        n, dt = _segments(t0, t1, step)
        for k in range(n):
            self._one(state, dt, self.stages(dt, state))
            self.steps += 1
            if chunk_done is not None and (k % 20 == 19 or k == n - 1):
                chunk_done(t0 + (k + 1) * dt, dt, state)

    def _one(self, state, dt, s):
        """One step of s stages, in place."""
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


class Krylov(Integrator):
    """Exact in time: every output from one Krylov basis per load.

    From rest with a constant source, u(t) = t phi1(t A) b with phi1(z) = (e^z - 1) / z.
    The heat block is symmetric in its form y = (V C)^(1/2) theta (``Physics.heat_form``),
    and Lanczos gives one small tridiagonal T whose eigenpairs evaluate phi1 for every
    output time.  In uniform ground the discrete moisture follows from the same basis,
    D_T / (lambda - D_w) (theta_lambda - theta_Dw) (the identity behind exact.py holds for
    the SPH operator too); elsewhere the block-triangular system is taken whole, in one
    Arnoldi basis (``_arnoldi_response``).  Two passes (the first builds T and decides when
    it has converged, the second rebuilds the basis and sums it) keep memory to a few
    vectors.  It needs about sqrt(rho t) times a small factor operator applications, where
    explicit Euler needs rho t / 2.
    """

    name = "krylov"
    tolerance = KRYLOV_TOLERANCE  # relative size of the next basis coefficient at which to stop
    most = KRYLOV_MOST
    first_check, check_growth = KRYLOV_FIRST_CHECK, KRYLOV_CHECK_GROWTH  # see methods.py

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
        ph = self.physics
        n_out = len(outputs)
        theta_out = np.zeros((n_out, ph.source.size))
        w_out = np.zeros((n_out, ph.source.size)) if ph.has_moisture else None
        if ph.forcing is None:
            drives = [(ph.source, np.zeros(1), np.ones(1))]
        else:
            drives = [(p, *s.jumps(outputs[-1])) for p, s in zip(ph.forcing.patterns, ph.forcing.schedules)]
        whole = ph.has_moisture and not ph.is_uniform
        form = None if whole else ph.heat_form()
        for pattern, times, jumps in drives:
            if whole:
                self._arnoldi_response(pattern, times, jumps, outputs, theta_out, w_out)
            else:
                self._add_response(form, pattern, times, jumps, outputs, theta_out, w_out)
        if not whole:  # back from the symmetric variables
            for k in range(n_out):
                theta_out[k] /= form.weight
                if w_out is not None:
                    w_out[k] /= form.weight
        for k, t in enumerate(outputs):
            yield t, theta_out[k], None if w_out is None else w_out[k]

    def _add_response(self, form, pattern, times, jumps, outputs, theta_out, w_out):
        """Add sum_j jumps[j] U(t - times[j]) to every output, U the response to ``pattern``
        switched on at 0, in the symmetric variables (times ``form.weight``)."""
        ph = self.physics
        b = form.weight * pattern
        beta0 = float(np.sqrt(b @ b))
        if beta0 == 0.0 or len(times) == 0:  # no source: nothing changes
            return
        start = b / beta0
        outputs = np.asarray(outputs, dtype=float)
        shifts = np.unique(np.concatenate([outputs - t0 for t0 in times]))
        shifts = shifts[shifts > 0]
        combined = _superposed(outputs, times, jumps, shifts)

        def coefficients(alphas, betas):
            theta_of = self._phi_coefficients(alphas, betas, shifts)
            thermal = combined(theta_of(form.scale))
            if not ph.has_moisture:
                return thermal, None
            return thermal, combined(moisture_from_temperature(
                theta_of, thermal_diffusivity=form.scale, moisture_diffusivity=ph.second,
                thermal_moisture_diffusivity=ph.coupling))

        # Pass 1: grow T until the trailing coefficients are negligible for every output.
        alphas, betas = [], []
        check = self.first_check
        for k, _, alpha, beta in lanczos(form.step, start):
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
        for k, v, _, _ in lanczos(form.step, start):
            self.operator_applications += 1
            self._work("summing the Krylov basis", k + 1, n_basis)
            for j in range(outputs.size):
                theta_out[j] += (beta0 * thermal[j][k]) * v
                if moist is not None:
                    w_out[j] += (beta0 * moist[j][k]) * v
            if k + 1 == n_basis:
                break
        self.steps += n_basis

    def _arnoldi_response(self, pattern, times, jumps, outputs, theta_out, w_out):
        """Add the response to ``pattern`` with strength jumps ``jumps`` at ``times`` to every
        output, from one Arnoldi basis of the whole block-triangular system, in the variables
        y = ((V C)^(1/2) theta, b V^(1/2) w) where its diagonal blocks are symmetric (b a
        number that balances the two fields' sizes).

        The small system g' = H g + q(t) beta e1 is integrated exactly through the load's
        pieces, each by one exponential of the bordered [[d H, d beta e1], [0, 0]] per
        distinct piece length d, so a long schedule costs a matrix-vector product per piece.
        The basis is kept whole (Arnoldi must orthogonalise against all of it)."""
        ph = self.physics
        n = ph.size
        # The water content's change is a small fraction of the temperature's, about D_T / D_w
        # of it at steady state: scaled up by the inverse, both halves of a basis vector
        # carry their field to the same relative accuracy.
        balance = np.sqrt(np.mean(ph.heat_capacity)) * np.mean(ph.second) / max(float(np.max(ph.coupling)), 1e-300) \
            if np.any(ph.coupling > 0) else 1.0
        heat_weight, moist_weight = np.sqrt(ph.operator.volume * ph.heat_capacity), balance * np.sqrt(ph.operator.volume)
        b = np.concatenate([heat_weight * pattern, np.zeros(n)])
        beta0 = float(np.sqrt(b @ b))
        if beta0 == 0.0 or len(times) == 0:
            return
        outputs = np.asarray(outputs, dtype=float)
        x_t, x_w, y_t, y_w = (np.empty(n) for _ in range(4))
        basis = np.empty((self.first_check + 1, 2 * n))  # grown as needed: Arnoldi keeps every vector
        basis[0] = b / beta0
        hessenberg = np.zeros((basis.shape[0], basis.shape[0]))
        check, coefficients, tail = self.first_check, None, np.inf
        for j in range(self.most):
            if j + 1 >= basis.shape[0]:
                basis = np.concatenate([basis, np.empty_like(basis)])
                grown = np.zeros((basis.shape[0], basis.shape[0]))
                grown[: hessenberg.shape[0], : hessenberg.shape[1]] = hessenberg
                hessenberg = grown
            v = basis[j]
            np.divide(v[:n], heat_weight, out=x_t)
            np.divide(v[n:], moist_weight, out=x_w)
            ph.apply(x_t, x_w, y_t, y_w)
            self.operator_applications += 1
            self._work("building the Krylov basis", j + 1, None)
            u = np.concatenate([heat_weight * y_t, moist_weight * y_w])
            known = basis[: j + 1]
            for _ in range(2):  # classical Gram-Schmidt twice: orthogonal to round-off (Giraud et al. 2005)
                h = known @ u
                hessenberg[: j + 1, j] += h
                u -= h @ known
            beta = float(np.sqrt(u @ u))
            hessenberg[j + 1, j] = beta
            if j + 1 >= check or beta == 0.0 or j + 1 == self.most:
                coefficients = _integrated(hessenberg[: j + 1, : j + 1], beta0, outputs, times, jumps)
                tail = np.abs(coefficients[:, -4:]).max() / max(np.abs(coefficients).max(), 1e-300)
                if tail < self.tolerance or beta == 0.0:
                    break
                check = int(check * self.check_growth) + 1
            basis[j + 1] = u / beta
        if tail >= self.tolerance:
            raise StabilityError(f"Krylov basis did not converge in {self.most} vectors (tail {tail:.2e})")
        size = coefficients.shape[1]
        y = coefficients @ basis[:size]
        theta_out += y[:, :n] / heat_weight
        w_out += y[:, n:] / moist_weight
        self.steps += size


def _superposed(outputs, times, jumps, shifts):
    """Rows per output from rows per shift: the sum over jumps of the coefficients at
    t_out - t_jump."""
    where = {float(d): i for i, d in enumerate(shifts)}

    def combined(per_shift):
        rows = np.zeros((outputs.size, per_shift.shape[1]))
        for o, t_out in enumerate(outputs):
            for t0, jump in zip(times, jumps):
                if t_out > t0:
                    rows[o] += jump * per_shift[where[float(t_out - t0)]]
        return rows

    return combined


def _integrated(h: np.ndarray, beta: float, outputs, times, jumps) -> np.ndarray:
    """g at every output for g' = h g + q(t) beta e1, g(0) = 0, q stepping by ``jumps`` at
    ``times``: exactly, piece by piece, one exponential of the bordered matrix per distinct
    piece length (rows: outputs; columns: basis vectors)."""
    from scipy.linalg import expm

    m = h.shape[0]
    cuts = np.unique(np.concatenate([[0.0], times[times < outputs[-1]], outputs]))
    strength = np.cumsum(jumps)
    propagators: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    g, out, o = np.zeros(m), np.zeros((outputs.size, m)), 0
    for a, b_ in zip(cuts[:-1], cuts[1:]):
        d = float(b_ - a)
        if d not in propagators:
            bordered = np.zeros((m + 1, m + 1))
            bordered[:m, :m] = d * h
            bordered[0, m] = d * beta
            e = expm(bordered)
            propagators[d] = (e[:m, :m], e[:m, m])
        step, push = propagators[d]
        k = int(np.searchsorted(times, a, side="right")) - 1
        q = float(strength[k]) if k >= 0 else 0.0
        g = step @ g + q * push
        while o < outputs.size and outputs[o] <= b_:
            out[o] = g
            o += 1
    return out

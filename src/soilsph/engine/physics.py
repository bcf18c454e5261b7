"""The equations and the materials: everything an integrator asks.

    C dtheta/dt = div(k grad theta) + q,        dw/dt = div(D_w grad w) + div(D_T grad theta)

theta the temperature rise, w the change of volumetric water content, each particle with its
own heat capacity C, conductivity k and moisture diffusivities D_w and D_T (w continuous
across interfaces: the paper's water-content form).  On the operator's weighted Laplacians
(``interface``) the semi-discrete system is u' = A u + b,

    theta' = C^-1 L(k) theta + s,     w' = L(D_T) theta + L(D_w) w,

s = q / C the source in K/s.  A is block lower triangular; its diagonal blocks are
self-adjoint in the inner products weighted by V C and by V, so their eigenvalues, and A's,
are real and <= 0.  In uniform ground the coefficients are numbers, L(c) = c L, and this is
the paper's (9)-(10): theta' = lambda L theta + s, w' = D_T L theta + D_w L w.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..schedule import Schedule
from . import lanczos
from .geometry import Particles
from .interface import Corrections
from .loops.vectors import dot
from .operator import LinearOperator


@dataclass(frozen=True)
class Properties:
    """Each particle's material, at every particle of a ``Particles`` (domain first, then
    beyond; an image carries its carrier's): conductivity (W/(m K)), volumetric heat capacity
    (J/(m^3 K)) and the thermal diffusivity k / C (m^2/s), as the scenario states them; the
    moisture and thermal-moisture diffusivities (m^2/s, m^2/(s K)), None for heat alone.
    Where a scenario gives a thermal diffusivity alone, k is it and C is 1."""

    conductivity: np.ndarray
    heat_capacity: np.ndarray
    thermal_diffusivity: np.ndarray
    moisture_diffusivity: np.ndarray | None = None
    thermal_moisture_diffusivity: np.ndarray | None = None

    @property
    def has_moisture(self) -> bool:
        return self.moisture_diffusivity is not None

    def _each(self):
        return [a for a in (self.conductivity, self.heat_capacity, self.thermal_diffusivity,
                            self.moisture_diffusivity, self.thermal_moisture_diffusivity) if a is not None]

    @property
    def uniform(self) -> bool:
        """Whether every particle has the same material."""
        return all(np.all(a == a[0]) for a in self._each())


@dataclass(frozen=True)
class Forcing:
    """A source term that changes in time: sum_k q_k(t) pattern_k, each q_k piecewise
    constant.  ``patterns[k]`` is source k's share at each domain particle (K/s per K/s)."""

    patterns: np.ndarray  # (sources, n)
    schedules: tuple[Schedule, ...]

    def rate(self, t: float, out: np.ndarray) -> np.ndarray:
        """The source term on the piece that starts at t, K/s, into ``out``."""
        out[:] = 0.0
        for pattern, schedule in zip(self.patterns, self.schedules):
            out += schedule.at(t) * pattern
        return out

    def change_points(self, after: float, before: float) -> np.ndarray:
        """Every time in (after, before) at which some strength changes, in order."""
        return np.unique(np.concatenate([s.change_points(after, before) for s in self.schedules]))

    def largest_rate(self) -> float:
        """An upper bound on every particle's source term, K/s."""
        return float(sum(np.max(p, initial=0.0) * s.largest for p, s in zip(self.patterns, self.schedules)))


def spread(op: LinearOperator, pattern: np.ndarray, coefficient: float) -> np.ndarray:
    """pattern + coefficient L pattern: a source pattern smoothed by the operator itself
    (coefficient, m^2, small enough that no entry turns negative), which keeps its total
    sum_i V_i pattern_i wherever the pattern is away from held particles."""
    out = np.empty_like(pattern)
    op.apply(np.ascontiguousarray(pattern), out)
    return pattern + coefficient * out


@dataclass
class Block:
    """One block of the Jacobian, ``scale * matrix`` (uniform ground: a number times L)."""

    scale: float
    matrix: sp.spmatrix


@dataclass
class Jacobian:
    """A = [[heat, 0], [coupling, moisture]] as sparse blocks (moisture and coupling None
    for heat alone).  In uniform ground the three share one matrix, L, and a product with
    theta serves both rows."""

    heat: Block
    moisture: Block | None = None
    coupling: Block | None = None
    products: int = 0  # matrix-vector products taken, one per block and field

    def product(self, theta, w):
        """(A u)'s two rows (w's None for heat alone), no source."""
        lt = self.heat.matrix @ theta
        self.products += 1
        if w is None:
            return self.heat.scale * lt, None
        lc = lt if self.coupling.matrix is self.heat.matrix else self.coupling.matrix @ theta
        lw = self.moisture.matrix @ w
        self.products += 1 + (lc is not lt)
        return self.heat.scale * lt, self.coupling.scale * lc + self.moisture.scale * lw

    def coupled(self, theta, c: float):
        """c A_wtheta theta: what the moisture row of (I - c A) u = rhs takes from theta."""
        self.products += 1
        return c * self.coupling.scale * (self.coupling.matrix @ theta)

    def shifted(self, c: float, block: Block) -> sp.csc_matrix:
        """I - c A on one diagonal block, to factorise."""
        eye = sp.identity(block.matrix.shape[0], format="csc")
        return (eye - c * block.scale * block.matrix).tocsc()


@dataclass
class Physics:
    """The semi-discrete system on an operator (see the module doc).

    ``first``, ``second`` and ``coupling`` are the coefficients of L in theta's rate (k / C),
    in w's own (D_w) and in w's from theta (D_T): numbers in uniform ground, one per domain
    particle elsewhere, where ``interface`` holds the terms of the pairs whose coefficients
    differ (``interface.Corrections``) and ``corrections`` those terms as matrices.
    """

    operator: LinearOperator
    first: float | np.ndarray
    source: np.ndarray  # the source term, K/s, per domain particle (with a forcing: its current piece)
    second: float | np.ndarray | None = None
    coupling: float | np.ndarray | None = None
    forcing: Forcing | None = None  # None: ``source`` holds for all time
    heat_capacity: float | np.ndarray = 1.0  # per domain particle where it varies, J/(m^3 K)
    interface: object | None = None  # loops.interface.Interface
    corrections: list | None = None  # [E_heat / C, E_moisture, E_coupling] (scipy), None in uniform ground
    _radius: float | None = field(default=None, repr=False)

    is_linear = True

    @classmethod
    def uniform(cls, operator: LinearOperator, thermal_diffusivity: float, source: np.ndarray,
                moisture_diffusivity: float | None = None, thermal_moisture_diffusivity: float | None = None,
                forcing: Forcing | None = None) -> Physics:
        """One material everywhere: the paper's (9)-(10), the operator's fast loops as they are."""
        return cls(operator, thermal_diffusivity, source, moisture_diffusivity, thermal_moisture_diffusivity,
                   forcing)

    @classmethod
    def of(cls, operator: LinearOperator, particles: Particles, properties: Properties, source: np.ndarray,
           forcing: Forcing | None = None, general: bool = False) -> Physics:
        """The physics of ``properties``; uniform ground takes the numbers' fast path unless
        ``general`` asks for the per-particle one (the definition, for comparing the two)."""
        m, n = properties, operator.size
        if m.uniform and not general:
            return cls.uniform(operator, float(m.thermal_diffusivity[0]), source,
                               None if not m.has_moisture else float(m.moisture_diffusivity[0]),
                               None if not m.has_moisture else float(m.thermal_moisture_diffusivity[0]), forcing)
        capacity = m.heat_capacity[:n]
        found = Corrections.of(operator, particles, m)
        corrections = found.matrices([capacity, None, None][: len(found.values)])
        interface = operator.interface(found.rows, corrections) if found.rows.size else None
        ordered = corrections + [None] * (3 - len(corrections))
        rates = [np.ascontiguousarray(m.thermal_diffusivity[:n])]
        if m.has_moisture:
            rates += [np.ascontiguousarray(m.moisture_diffusivity[:n]),
                      np.ascontiguousarray(m.thermal_moisture_diffusivity[:n])]
        else:
            rates += [None, None]
        return cls(operator, rates[0], source, rates[1], rates[2], forcing, np.ascontiguousarray(capacity), interface,
                   ordered if found.rows.size else None)

    # -- what it is ------------------------------------------------------------------------

    @property
    def has_moisture(self) -> bool:
        return self.second is not None

    @property
    def is_uniform(self) -> bool:
        return np.ndim(self.first) == 0

    @property
    def size(self) -> int:
        return self.operator.size

    # -- the rate --------------------------------------------------------------------------

    def rate(self, theta, w, out_t, out_w) -> None:
        """out = A u + b (w and out_w None for heat alone): one application of L per field."""
        self.apply(theta, w, out_t, out_w)
        out_t += self.source

    def apply(self, theta, w, out_t, out_w) -> None:
        """out = A u, no source (w and out_w None for heat alone)."""
        op = self.operator
        op.apply(theta, out_t)
        if w is not None:
            op.apply(w, out_w)
            out_w *= self.second
            out_w += self.coupling * out_t
        out_t *= self.first
        if self.corrections is not None:
            heat, moisture, coupling = self.corrections
            out_t += heat @ theta
            if w is not None:
                out_w += moisture @ w + coupling @ theta

    def euler_steps(self, dt: float, n_steps: int, theta, w, work, work_w) -> None:
        """n_steps explicit Euler steps in place, fused into one pass over the fields per
        step (w, work_w None for heat alone)."""
        self.operator.euler_steps(self.first, self.second, self.coupling, self.interface, self.source, dt, n_steps,
                                  theta, w, work, work_w)

    def jacobian(self) -> Jacobian:
        """A as sparse blocks, for the implicit solves."""
        lap = self.operator.matrix().tocsc()
        if self.is_uniform:
            if not self.has_moisture:
                return Jacobian(Block(self.first, lap))
            return Jacobian(Block(self.first, lap), Block(self.second, lap), Block(self.coupling, lap))
        heat, moisture, coupling = self.corrections or (None, None, None)

        def block(rate, correction):
            matrix = sp.diags(rate) @ lap
            return Block(1.0, (matrix if correction is None else matrix + correction).tocsc())

        out = Jacobian(block(self.first, heat))
        if self.has_moisture:
            out.moisture, out.coupling = block(self.second, moisture), block(self.coupling, coupling)
        return out

    # -- stability and bounds ----------------------------------------------------------------

    def spectral_radius(self) -> float:
        """Spectral radius of A, 1/s: the largest of its diagonal blocks', by Lanczos on their
        symmetric forms (within 0.1 % above; ``lanczos.spectral_radius``)."""
        if self._radius is None:
            if self.is_uniform:
                largest = max(self.first, self.second or 0.0)
                self._radius = largest * self.laplacian_spectral_radius()
            else:
                forms = [self.heat_form()] + ([self.moisture_form()] if self.has_moisture else [])
                self._radius = max(lanczos.spectral_radius(f.step, self.size, f.bound) for f in forms)
        return self._radius

    def laplacian_spectral_radius(self) -> float:
        """Spectral radius of L, 1/m^2 (uniform ground: A's is it times the largest diffusivity)."""
        op = self.operator
        return lanczos.spectral_radius(op.lanczos_step, op.size, op.gershgorin_bound())

    def explicit_step_limit(self) -> float:
        """The largest stable explicit Euler step, s: 2 / spectral radius of A."""
        rho = self.spectral_radius()
        return np.inf if rho == 0 else 2.0 / rho

    def bounds(self, t: float) -> tuple[float, float]:
        """A priori bounds on max|theta| and max|w| at time t; exceeding them means blow-up.

        theta obeys a maximum principle: 0 <= theta <= s_max t.  By Duhamel,
        |w| <= t max|L(D_T) theta| <= t ||L(D_T)||_inf s_max t.
        """
        largest = self.forcing.largest_rate() if self.forcing else float(np.max(self.source, initial=0.0))
        phi_t = largest * t
        theta_bound = phi_t * (1 + 1e-6) + 1e-300
        if not self.has_moisture:
            return theta_bound, 0.0
        norm = float(np.max(self.coupling)) * self.operator.gershgorin_bound()
        if self.corrections is not None:
            norm += _largest_row_sum(self.corrections[2])
        return theta_bound, norm * phi_t * t * (1 + 1e-6) + 1e-300

    # -- symmetric forms ---------------------------------------------------------------------

    def heat_form(self) -> SymmetricForm:
        """theta' = A_theta theta + s in y = (V C)^(1/2) theta: y' = S y + (V C)^(1/2) s, S symmetric."""
        op = self.operator
        if self.is_uniform:
            return SymmetricForm(op.lanczos_step, np.sqrt(op.volume), self.first, self.first * op.gershgorin_bound())
        weight = np.sqrt(op.volume * self.heat_capacity)
        return _scaled_form(op, weight, self.first, None if self.corrections is None else self.corrections[0])

    def moisture_form(self) -> SymmetricForm:
        """w's own block in y = V^(1/2) w."""
        op = self.operator
        if self.is_uniform:
            return SymmetricForm(op.lanczos_step, np.sqrt(op.volume), self.second, self.second * op.gershgorin_bound())
        return _scaled_form(op, np.sqrt(op.volume), self.second, None if self.corrections is None else
                            self.corrections[1])


@dataclass(frozen=True)
class SymmetricForm:
    """A diagonal block of A as ``scale`` times the symmetric operator S that ``step`` applies
    (``lanczos``), in the variables y = ``weight`` u; ``bound`` caps its spectral radius."""

    step: object
    weight: np.ndarray
    scale: float
    bound: float


def _scaled_form(op: LinearOperator, weight: np.ndarray, rate: np.ndarray, correction) -> SymmetricForm:
    """S = W A W^-1 for the block A = diag(rate) L + correction, W = diag(weight): symmetric
    where W^2 A is (the volume-weighted inner product, times C for heat)."""
    x, lx = np.empty(op.size), np.empty(op.size)
    ratio = weight * rate

    def step(v, v_prev, beta, u):
        np.divide(v, weight, out=x)
        op.apply(x, lx)
        np.multiply(ratio, lx, out=u)
        if correction is not None:
            u += weight * (correction @ x)
        u -= beta * v_prev
        alpha = dot(v, u)
        u -= alpha * v
        return alpha, float(np.sqrt(dot(u, u)))

    bound = float(np.max(rate)) * op.gershgorin_bound()
    if correction is not None:
        bound += _largest_row_sum(correction)
    return SymmetricForm(step, weight, 1.0, bound)


def _largest_row_sum(matrix: sp.spmatrix) -> float:
    """max_i sum_j |m_ij|: the matrix's infinity norm."""
    return float(np.max(np.asarray(abs(matrix).sum(axis=1)).ravel(), initial=0.0))

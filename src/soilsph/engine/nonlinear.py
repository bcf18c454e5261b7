"""Ground whose properties depend on its state: the physics of

    C(w) dtheta/dt = div(k(w, theta) grad theta) + q,    dw/dt = div(D_w(w) grad w) + div(D_T(w) grad theta)

on the operator's terms, each coefficient a curve per material (``Curves``: piecewise
linear in the water content or the rise, constant beyond its ends), the pair means those of
``interface`` (harmonic for k and D_w, the series rule for D_T across materials), so that
heat and water are conserved pair by pair as in linear ground.  Within one material, and
wherever an end is dry, D_T's mean is its harmonic one: the series rule would let a dry
particle (D_T = 0) lose water through its wet neighbour's D_T, below the water content at
which its law stops the flow (docs/measurements.md).  With constant curves it is linear
ground's semi-discrete system, term for term (the test of these loops).

What an integrator asks: the rate f(u) at a state, the explicit stability bound at that state
(Gershgorin's, on each block's rows: it moves with the coefficients), and the Jacobian of the
rate (every coefficient's slope included), assembled on the terms' pattern for Newton.
The source is a power density, q = s C0 with s the scene's source in K/s at the initial state
and C0 the initial heat capacity: a source heats by its power whatever its soil's water does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .geometry import Particles
from .interface import Terms
from .loops import nonlinear as loops
from .physics import Forcing

#: The coefficients, in the order the arrays below hold them.
KEYS = ("conductivity", "heat_capacity", "moisture_diffusivity", "thermal_moisture_diffusivity")


@dataclass(frozen=True)
class Curves:
    """One coefficient's curve per material: nodes and values of material m at
    start[m]:start[m+1], ``by_rise[m]`` whether it is in the rise (else the water content)."""

    start: np.ndarray
    nodes: np.ndarray
    values: np.ndarray
    by_rise: np.ndarray

    @classmethod
    def of(cls, curves) -> Curves:
        """From objects with ``variable``, ``nodes`` and ``values`` (``laws.Curve``), one per material."""
        start = np.zeros(len(curves) + 1, dtype=np.int64)
        start[1:] = np.cumsum([len(c.nodes) for c in curves])
        return cls(start, np.concatenate([np.asarray(c.nodes, float) for c in curves]),
                   np.concatenate([np.asarray(c.values, float) for c in curves]),
                   np.array([c.variable == "temperature_rise" for c in curves]))

    def at(self, material, w0, theta, w, out, slope):
        loops.evaluate(material, self.start, self.nodes, self.values, self.by_rise, w0, theta, w, out, slope)


@dataclass
class State:
    """Each coefficient's value and slope at each domain particle, then fixed beyond."""

    values: dict
    slopes: dict


@dataclass
class NonlinearPhysics:
    """The semi-discrete nonlinear system (module doc) on an operator's terms."""

    operator: object
    particles: Particles
    curves: dict  # KEYS[k] -> Curves (moisture keys absent for heat alone)
    material: np.ndarray  # each particle's material, beyond ones included
    initial_water: float  # w0, the water content w is a change from
    source: np.ndarray  # K/s at the initial state, per domain particle (with a forcing: its current piece)
    forcing: Forcing | None = None
    _terms: tuple = field(default=None, repr=False)
    _beyond: dict = field(default=None, repr=False)
    _initial_limit: float | None = field(default=None, repr=False)

    is_linear = False
    is_uniform = False

    def __post_init__(self):
        n = self.operator.size
        terms = Terms.of(self.operator, self.particles, np.arange(n))
        order = np.argsort(terms.row, kind="stable")
        row, particle = terms.row[order], terms.particle[order]
        read, sign = terms.column[order].astype(np.int64), terms.sign[order]
        # Beyond the domain a coefficient is fixed at the initial state: a held particle's, and
        # an odd image's (it stands for a held edge, whose state is the initial one); an even
        # image mirrors its carrier, state and coefficient alike.
        mirrors = (particle >= n) & (read >= 0) & (sign > 0)
        partner = np.where((particle < n) | mirrors, np.where(read >= 0, read, 0), particle).astype(np.int64)
        row_start = np.zeros(n + 1, dtype=np.int64)
        row_start[1:] = np.cumsum(np.bincount(row, minlength=n))
        # The Jacobian's pattern, from the terms themselves: the operator's assembled matrix
        # drops a pair whose weights cancel at constant coefficients (the annular rings have
        # such pairs), and with coefficients that vary that pair no longer cancels.
        inside = read >= 0
        pattern = sp.csr_matrix((np.ones(int(inside.sum()) + n), (np.concatenate([row[inside], np.arange(n)]),
                                                                  np.concatenate([read[inside], np.arange(n)]))),
                                shape=(n, n))
        pattern.sum_duplicates()
        pattern.sort_indices()
        diagonal = _positions(pattern, np.arange(n), np.arange(n))
        entry = np.where(read >= 0, _positions(pattern, row, np.where(read >= 0, read, row)), diagonal[row])
        same = self.material[row] == self.material[partner]  # for D_T's pair mean (loops.nonlinear._cross)
        self._terms = (row_start, read, sign.astype(float), partner, terms.weight[order].astype(float), same,
                       diagonal, entry, pattern)
        # Coefficients beyond the domain, at the initial state (rise 0, water content w0).
        nb = self.particles.n_beyond
        zeros = np.zeros(nb)
        self._beyond = {}
        for key, c in self.curves.items():
            out, slope = np.empty(nb), np.empty(nb)
            c.at(self.material[n:], self.initial_water, zeros, zeros, out, slope)
            self._beyond[key] = out
        # Whether each particle's coefficient is in its rise (else its water content), for the Jacobian.
        self._rise = {key: c.by_rise[self.material] for key, c in self.curves.items()}
        self.capacity0 = self.coefficients(np.zeros(n), np.zeros(n) if self.has_moisture else None).values[
            "heat_capacity"][:n].copy()

    # -- what it is ------------------------------------------------------------------------

    @property
    def has_moisture(self) -> bool:
        return "moisture_diffusivity" in self.curves

    @property
    def size(self) -> int:
        return self.operator.size

    @property
    def heat_capacity(self) -> np.ndarray:
        return self.capacity0

    def power(self) -> np.ndarray:
        """q, the source as a power density at each domain particle, W/m^3 (per unit C)."""
        return self.source * self.capacity0

    # -- the state's coefficients -------------------------------------------------------------

    def coefficients(self, theta, w) -> State:
        n = self.size
        w_ = w if w is not None else np.zeros(n)
        values, slopes = {}, {}
        for key, c in self.curves.items():
            out, slope = np.empty(n + self.particles.n_beyond), np.zeros(n)
            c.at(self.material[:n], self.initial_water, theta, w_, out[:n], slope)
            out[n:] = self._beyond[key]
            values[key], slopes[key] = out, slope
        return State(values, slopes)

    # -- the rate and its bound --------------------------------------------------------------

    def residual(self, theta, w, state: State, out_t, out_w, load: float = 1.0) -> None:
        """out_t = L(k) theta + load q, out_w = L(D_w) w + L_cross theta: the balances, per
        unit volume (W/m^3; 1/s), that the rate divides by C and the steady state zeroes."""
        row_start, read, sign, partner, weight, same = self._terms[:6]
        v = state.values
        empty = np.empty(0)
        loops.rates(row_start, read, sign, partner, weight, same, theta, w if w is not None else empty,
                    v["conductivity"], v.get("moisture_diffusivity", empty),
                    v.get("thermal_moisture_diffusivity", empty), out_t, out_w if out_w is not None else empty)
        out_t += load * self.power()

    def rate(self, theta, w, out_t, out_w) -> State:
        """out = f(u): theta' = (L(k) theta + q) / C, w' as the balance; returns the state's coefficients."""
        state = self.coefficients(theta, w)
        self.residual(theta, w, state, out_t, out_w)
        out_t /= state.values["heat_capacity"][: self.size]
        return state

    def explicit_step_limit(self, theta=None, w=None, state: State | None = None) -> float:
        """2 / (a bound on the spectral radius of the rate's Jacobian, frozen coefficients) at
        this state (the initial state where none is given), s."""
        n = self.size
        initial = state is None and theta is None and w is None
        if initial and self._initial_limit is not None:
            return self._initial_limit  # asked by the set-up, the integrator and the records alike
        if state is None:
            state = self.coefficients(np.zeros(n) if theta is None else theta,
                                      None if not self.has_moisture else (np.zeros(n) if w is None else w))
        row_start, _, _, partner, weight = self._terms[:5]
        v = state.values
        heat, moist = loops.row_sums(row_start, partner, weight, v["conductivity"], v["heat_capacity"],
                                     v.get("moisture_diffusivity", np.empty(0)), n)
        rho = max(float(heat.max(initial=0.0)), float(moist.max(initial=0.0)))
        limit = np.inf if rho == 0 else 2.0 / rho
        if initial:
            self._initial_limit = limit
        return limit

    def spectral_radius(self) -> float:
        """At the initial state: the run's records' counterpart of linear ground's."""
        return 2.0 / self.explicit_step_limit()

    def bounds(self, t: float) -> tuple[float, float]:
        """theta obeys a maximum principle (0 <= theta <= t max q / min C); w none that is
        known a priori, so only its finiteness is checked."""
        largest = self.forcing.largest_rate() if self.forcing else float(np.max(self.source, initial=0.0))
        lowest = float(np.min(self.curves["heat_capacity"].values))
        return largest * float(np.max(self.capacity0)) / lowest * t * (1 + 1e-6) + 1e-300, np.inf

    # -- Newton ------------------------------------------------------------------------------

    def jacobian(self, theta, w, state: State) -> sp.csr_matrix:
        """d(residual)/du at this state: [[d_theta, d_w], ...] of (theta balance, w balance),
        with every coefficient's slope; heat alone: the theta block alone."""
        row_start, read, sign, partner, weight, same, diagonal, entry, pattern = self._terms
        n = self.size
        v, s = state.values, state.slopes
        moist = self.has_moisture
        blocks = [np.zeros(pattern.nnz) for _ in range(4 if moist else 1)]
        empty = np.empty(0)
        empty_b = np.empty(0, dtype=np.bool_)
        rise = self._rise
        zeros = np.zeros(pattern.nnz)
        loops.jacobian(row_start, read, sign, partner, weight, same, diagonal, entry, n, theta,
                       w if moist else empty, v["conductivity"], s["conductivity"],
                       v.get("moisture_diffusivity", empty), s.get("moisture_diffusivity", empty),
                       v.get("thermal_moisture_diffusivity", empty), s.get("thermal_moisture_diffusivity", empty),
                       rise["conductivity"], rise.get("moisture_diffusivity", empty_b),
                       rise.get("thermal_moisture_diffusivity", empty_b), blocks[0],
                       blocks[1] if moist else zeros, blocks[2] if moist else zeros, blocks[3] if moist else zeros)

        def matrix(values):
            return sp.csr_matrix((values, pattern.indices, pattern.indptr), shape=(n, n))

        if not moist:
            return matrix(blocks[0])
        return sp.bmat([[matrix(blocks[0]), matrix(blocks[1])], [matrix(blocks[2]), matrix(blocks[3])]], format="csr")

    def frozen(self, state: State):
        """The Jacobian with the coefficients frozen (no slopes): its diagonal blocks are
        symmetric M-matrices after scaling by the volumes, which multigrid preconditions."""
        zero = State(state.values, {k: np.zeros_like(v) for k, v in state.slopes.items()})
        n = self.size
        return self.jacobian(np.zeros(n), np.zeros(n) if self.has_moisture else None, zero)


def _positions(pattern: sp.csr_matrix, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Where each (row, col) lies in ``pattern``'s data (sorted indices)."""
    indptr, indices = pattern.indptr, pattern.indices
    starts = indptr[rows]
    ends = indptr[rows + 1]
    keys = rows.astype(np.int64) * (pattern.shape[1] + 1) + cols
    flat = np.repeat(np.arange(pattern.shape[0], dtype=np.int64), np.diff(indptr)) * (pattern.shape[1] + 1) + indices
    out = np.searchsorted(flat, keys)
    if np.any(out >= len(flat)) or np.any(flat[np.minimum(out, len(flat) - 1)] != keys) or np.any(
            (out < starts) | (out >= ends)):
        raise AssertionError("a term of the operator lies outside the Jacobian's pattern")
    return out

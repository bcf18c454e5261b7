"""The semi-discrete system the integrators advance: u' = A u + b, with u = (theta, w).

    theta' = lambda L theta + phi f
    w'     = D_T L theta + D_w L w          (only when the scene has moisture)

A is block lower triangular, so its eigenvalues are those of lambda L and D_w L, all
real and <= 0 (L is self-adjoint in the volume-weighted inner product).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackNoConvergence, eigsh

from .operator import Operator


class StabilityError(RuntimeError):
    """A step the scheme cannot take stably, or a run that went wrong."""


@dataclass
class LinearSystem:
    operator: Operator
    thermal_diffusivity: float
    source: np.ndarray  # phi * source_fraction, K/s, per domain particle
    moisture_diffusivity: float | None = None
    thermal_moisture_diffusivity: float | None = None
    _rho_l: float | None = field(default=None, repr=False)

    @property
    def has_moisture(self) -> bool:
        return self.moisture_diffusivity is not None

    @property
    def largest_diffusivity(self) -> float:
        return max(self.thermal_diffusivity, self.moisture_diffusivity or 0.0)

    def laplacian_spectral_radius(self) -> float:
        """Spectral radius of L, 1/m^2: Lanczos on the symmetric form, Gershgorin if it stalls."""
        if self._rho_l is None:
            sym = self.operator.symmetric_matrix()
            try:
                if sym.shape[0] < 3:
                    raise ArpackNoConvergence("tiny", [], [])
                # A seeded start vector: ARPACK's own is random, and the limit must be
                # the same number every time the same scenario is built.
                start = np.random.default_rng(0).standard_normal(sym.shape[0])
                val = eigsh(sym, k=1, which="LM", tol=1e-10, maxiter=5000, v0=start,
                            return_eigenvectors=False)
                self._rho_l = float(abs(val[0]))
            except ArpackNoConvergence:
                self._rho_l = self.operator.gershgorin_bound()
        return self._rho_l

    def spectral_radius(self) -> float:
        """Spectral radius of A, 1/s."""
        return self.largest_diffusivity * self.laplacian_spectral_radius()

    def explicit_step_limit(self) -> float:
        """The largest stable explicit Euler step, s: 2 / spectral radius of A."""
        rho = self.spectral_radius()
        return np.inf if rho == 0 else 2.0 / rho

    def matrix(self) -> sp.csr_matrix:
        """A as one sparse matrix over u = (theta, w) (for the scipy-based schemes)."""
        lap = self.operator.matrix()
        if not self.has_moisture:
            return (self.thermal_diffusivity * lap).tocsr()
        return sp.bmat(
            [[self.thermal_diffusivity * lap, None],
             [self.thermal_moisture_diffusivity * lap, self.moisture_diffusivity * lap]],
            format="csr",
        )

    def forcing(self) -> np.ndarray:
        """b over u = (theta, w)."""
        if not self.has_moisture:
            return self.source
        return np.concatenate([self.source, np.zeros_like(self.source)])

    def bounds(self, t: float) -> tuple[float, float]:
        """A priori bounds on max|theta| and max|w| at time t; exceeding them means blow-up.

        theta obeys a maximum principle: 0 <= theta <= phi_max t.  By Duhamel,
        |w| <= D_T t max|L theta| <= D_T t ||L||_inf phi_max t.
        """
        phi_t = float(np.max(self.source, initial=0.0)) * t
        theta_bound = phi_t * (1 + 1e-6) + 1e-300
        if not self.has_moisture:
            return theta_bound, 0.0
        lap_norm = self.operator.gershgorin_bound()
        return theta_bound, self.thermal_moisture_diffusivity * lap_norm * phi_t * t * (1 + 1e-6) + 1e-300

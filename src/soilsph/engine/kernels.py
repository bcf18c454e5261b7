"""Smoothing kernels, as the two radial functions the Brookshaw operator needs.

For a kernel W(r, h) = sigma_d / h^d * f(q), q = r / h, the operator uses only
-(1/r) dW/dr = sigma_d / h^(d+2) * g(q) with g(q) = -f'(q) / q, which is finite at
q = 0 for every kernel here.  All functions are vectorised NumPy: they run once, at
set-up, over the neighbour pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import erf, exp, pi, sqrt
from typing import Callable

import numpy as np

#: Lattice neighbours sit exactly at the support radius (3h on a unit lattice), where
#: round-off would keep some and drop others and break the lattice's symmetry; pairs
#: this close to the edge are dropped consistently.
_EDGE = 1.0 - 1e-9


@dataclass(frozen=True)
class Kernel:
    name: str
    support: float  # in units of h
    shape: Callable[[np.ndarray], np.ndarray]  # f(q)
    gradient_over_q: Callable[[np.ndarray], np.ndarray]  # g(q) = -f'(q) / q
    normalisation: dict[int, float]  # sigma_d, chosen so the truncated kernel integrates to 1

    def value(self, r: np.ndarray, h: float, dim: int) -> np.ndarray:
        q = np.asarray(r) / h
        return np.where(q < self.support * _EDGE, self.normalisation[dim] * self.shape(q), 0.0) / h**dim

    def minus_gradient_over_r(self, r: np.ndarray, h: float, dim: int) -> np.ndarray:
        """-(1/r) dW/dr, in m^-(dim+2); zero beyond the support."""
        q = np.asarray(r) / h
        g = self.normalisation[dim] * self.gradient_over_q(q)
        return np.where(q < self.support * _EDGE, g, 0.0) / h ** (dim + 2)


# The paper's Gaussian, truncated at 3h and renormalised over the truncated support.
GAUSSIAN = Kernel(
    name="gaussian",
    support=3.0,
    shape=lambda q: np.exp(-(q**2)),
    gradient_over_q=lambda q: 2.0 * np.exp(-(q**2)),
    normalisation={1: 1.0 / (sqrt(pi) * erf(3.0)), 2: 1.0 / (pi * (1.0 - exp(-9.0)))},
)

# Wendland C2, support 2h: (1 - q/2)^4 (1 + 2q) in 2D, (1 - q/2)^3 (1 + 3q/2) in 1D.
_WENDLAND_SHAPE = {
    1: lambda q: np.clip(1 - q / 2, 0, None) ** 3 * (1 + 1.5 * q),
    2: lambda q: np.clip(1 - q / 2, 0, None) ** 4 * (1 + 2 * q),
}
_WENDLAND_GRAD = {
    1: lambda q: 3.0 * np.clip(1 - q / 2, 0, None) ** 2,
    2: lambda q: 5.0 * np.clip(1 - q / 2, 0, None) ** 3,
}


def _cubic_shape(q):
    return np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, 0.25 * np.clip(2 - q, 0, None) ** 3)


def _cubic_grad(q):
    q_safe = np.maximum(q, 1e-300)
    return np.where(q < 1, 3.0 - 2.25 * q, 0.75 * np.clip(2 - q, 0, None) ** 2 / q_safe)


CUBIC_SPLINE = Kernel(
    name="cubic_spline",
    support=2.0,
    shape=_cubic_shape,
    gradient_over_q=_cubic_grad,
    normalisation={1: 2.0 / 3.0, 2: 10.0 / (7.0 * pi)},
)


class _Wendland(Kernel):
    """Wendland C2: its polynomial differs by dimension, so value/gradient dispatch on dim."""

    def value(self, r, h, dim):
        q = np.asarray(r) / h
        return np.where(q < 2 * _EDGE, self.normalisation[dim] * _WENDLAND_SHAPE[dim](q), 0.0) / h**dim

    def minus_gradient_over_r(self, r, h, dim):
        q = np.asarray(r) / h
        g = self.normalisation[dim] * _WENDLAND_GRAD[dim](q)
        return np.where(q < 2 * _EDGE, g, 0.0) / h ** (dim + 2)


WENDLAND_C2 = _Wendland(
    name="wendland_c2",
    support=2.0,
    shape=_WENDLAND_SHAPE[2],
    gradient_over_q=_WENDLAND_GRAD[2],
    normalisation={1: 5.0 / 8.0, 2: 7.0 / (4.0 * pi)},
)

KERNELS: dict[str, Kernel] = {k.name: k for k in (GAUSSIAN, WENDLAND_C2, CUBIC_SPLINE)}


def reach(kernel: str, smoothing_ratio: float, spacing: float) -> float:
    """Distance within which two particles interact: the kernel's support times h, m."""
    return KERNELS[kernel].support * smoothing_ratio * spacing

"""The exact steady state of ground whose properties depend on its state, by the Kirchhoff
transform, for one material with its edges held at the initial state.

Where no water flows, D_w(w) grad w + D_T(w) grad theta = 0, so w = W(theta) with
dW/dtheta = -D_T(W) / D_w(W), W(0) = w0; then Phi(theta) = int_0^theta k(W(s), s) ds has
grad Phi = k grad theta, and the heat balance div(k grad theta) + q = 0 becomes the linear
-lap Phi = q with Phi = 0 on the held edges: the linear steady state of conductivity 1, which
``steady_images`` gives.  Both integrals are taken along theta by an adaptive high-order
Runge-Kutta of the laws as written (``laws``' ``exact``), not the engine's sampled curves:
an independent evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Points the transform is tabulated at, up to the largest rise asked for.
POINTS = 200_001


def _law(value):
    """A property as a function of (w, theta): a number, or its law as written."""
    if isinstance(value, (int, float)):
        return lambda w, theta: float(value)
    variable = value.curve().variable
    if variable == "temperature_rise":
        return lambda w, theta: float(value.exact(theta))
    return lambda w, theta: float(value.exact(w))


@dataclass
class Transform:
    """theta(Phi) and W(theta) on a table up to Phi_max."""

    phi: np.ndarray
    theta: np.ndarray
    water: np.ndarray | None

    def rise(self, phi):
        return np.interp(phi, self.phi, self.theta)

    def water_content(self, theta):
        return None if self.water is None else np.interp(theta, self.theta, self.water)


def transform(material, initial_water: float | None, largest_phi: float) -> Transform:
    """The Kirchhoff transform of ``material`` (``materials.Material``) from the initial
    state (rise 0, water content ``initial_water``) up to Phi = ``largest_phi`` (K W/(m K))."""
    from scipy.integrate import solve_ivp

    k = _law(material.conductivity)
    moist = material.has_moisture
    if moist:
        dw = _law(material.moisture_diffusivity)
        dt = _law(material.thermal_moisture_diffusivity)

    def rhs(theta, y):
        w = y[1] if moist else 0.0
        out = [k(w, theta)]
        if moist:
            out.append(-dt(w, theta) / dw(w, theta))
        return out

    # Every k is at least its smallest value, so Phi reaches largest_phi by this rise.
    lowest = _smallest(material.conductivity)
    top = 1.05 * largest_phi / lowest + 1e-12
    y0 = [0.0] + ([float(initial_water)] if moist else [])
    grid = np.linspace(0.0, top, POINTS)
    sol = solve_ivp(rhs, (0.0, top), y0, method="DOP853", t_eval=grid, rtol=1e-12, atol=1e-14, max_step=top / 2000)
    if not sol.success:
        raise RuntimeError(f"the Kirchhoff transform's integration failed: {sol.message}")
    return Transform(sol.y[0], sol.t, sol.y[1] if moist else None)


def _smallest(value) -> float:
    if isinstance(value, (int, float)):
        return float(value)
    return float(np.min(value.curve().values))

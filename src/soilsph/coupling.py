"""The one-way coupling of moisture to heat: w from temperature rises (see soilsph.exact).

Shared by the exact solutions and the Krylov integrator, which applies the same identity
to its basis coefficients; it imports nothing of either.
"""

from __future__ import annotations

# Below this relative difference between lambda and D_w the difference quotient loses
# digits; the derivative form is then exact to O(difference^2).
EQUAL_DIFFUSIVITIES = 1e-6


def moisture_from_temperature(theta_of, *, thermal_diffusivity, moisture_diffusivity,
                              thermal_moisture_diffusivity):
    """w from the temperature rise of media of other diffusivities (see the module doc).

    ``theta_of(k)`` returns Theta_k (any array: values, or Krylov basis coefficients).
    Returns D_T / (lambda - D_w) (Theta_lambda - Theta_Dw), or, when the two are equal to
    EQUAL_DIFFUSIVITIES, D_T dTheta/dk by a central difference (O(eps^2) = 1e-8 relative).
    """
    lam, dw, cross = thermal_diffusivity, moisture_diffusivity, thermal_moisture_diffusivity
    if abs(lam - dw) > EQUAL_DIFFUSIVITIES * lam:
        return cross / (lam - dw) * (theta_of(lam) - theta_of(dw))
    k = 0.5 * (lam + dw)
    eps = 1e-4 * k
    return cross * (theta_of(k + eps) - theta_of(k - eps)) / (2 * eps)

"""The registry of numerical choices: every integrator, operator and weight precision by
name, with the rules and settings that validation, the cost estimate and the engine share.

It imports nothing heavy (no numba, no scipy), so ``parameters.py`` builds its Literals from
it and ``budget.py`` its estimate without loading the engine; the engine reads its defaults
from here.  Each setting has this one home.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class IntegratorSpec:
    """What the rest of the package needs to know of an integrator before it runs."""

    name: str
    summary: str
    #: Whether it takes ``time.step`` (a time stepper), and with none given, its step in
    #: explicit Euler limits (None: it takes no step).
    takes_step: bool
    default_limits: float | None
    #: Nominal particle-steps per second (a step of every field at one particle; an RKL2
    #: stage and a Krylov vector count as one), for the cost estimate (docs/estimates.md);
    #: on a lattice, where the operator is a stencil, ``lattice_rate`` where measured.
    rate: float
    #: Whether it advances in time (outputs as it reaches them) or solves for every output
    #: at its end (its progress is then its own work).
    advances_in_time: bool = True
    #: Whether it needs ``time.end`` and ``time.outputs`` (the steady state has neither).
    has_outputs: bool = True
    lattice_rate: float | None = None
    #: Whether it integrates ground whose properties depend on its state (Newton or a
    #: bound re-checked per state); Krylov's basis is of one linear operator.
    nonlinear: bool = True


#: RKL2's settings: the share of its stage polynomial's stability interval it uses, and,
#: with no step given, the fewest steps it takes in every output interval, so that the
#: time error stays below the spatial error from the first output on (docs/measurements.md).
RKL2_SAFETY = 0.9
RKL2_STEPS_PER_OUTPUT = 16

#: Krylov's settings: the basis grows until its trailing coefficients fall below
#: KRYLOV_TOLERANCE of the largest; convergence is tested at KRYLOV_FIRST_CHECK vectors,
#: then each time the basis has grown by KRYLOV_CHECK_GROWTH (a test decomposes the
#: tridiagonal anew, so testing at every vector would make the basis cubic in its size);
#: KRYLOV_MOST vectors at most.
KRYLOV_TOLERANCE = 1e-10
KRYLOV_FIRST_CHECK, KRYLOV_CHECK_GROWTH, KRYLOV_MOST = 32, 1.25, 20000

INTEGRATORS: dict[str, IntegratorSpec] = {spec.name: spec for spec in (
    # Half the limit: every mode then decays without changing sign.
    IntegratorSpec("euler", "explicit Euler, the paper's scheme", True, 0.5, 5e7),
    # Accuracy, not stability, sets TR-BDF2's step; 50 explicit limits is a safe, cheap default.
    IntegratorSpec("trbdf2", "TR-BDF2: implicit, second order, L-stable", True, 50.0, 5e5),
    IntegratorSpec("rkl2", "Runge-Kutta-Legendre super-time-stepping, second order", True, 100.0, 3e7),
    IntegratorSpec("krylov", "exact in time from one Lanczos (or Arnoldi) basis per load", False, None, 2e7,
                   advances_in_time=False, lattice_rate=1.5e8, nonlinear=False),
    # Its rate is in particles solved per second (docs/estimates.md).
    IntegratorSpec("steady", "the steady state, t -> infinity: one sparse solve per field", False, None, 5e4,
                   advances_in_time=False, has_outputs=False),
)}

#: How the SPH Laplacian is formed: the paper's equation (6), or (6) renormalised per pair so
#: that it is exact for quadratic fields.
OPERATORS = ("brookshaw", "corrected")

#: How the CSR path stores its pair weights (computed in float64 either way).
WEIGHT_PRECISIONS = ("float64", "float32")

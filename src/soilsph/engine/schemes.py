"""Every integrator by the name the registry gives it (``methods.INTEGRATORS``): the time
steppers and Krylov (``integrators``), and the steady state (``steady``)."""

from __future__ import annotations

from ..methods import INTEGRATORS as SPECS
from .integrators import RKL2, TRBDF2, ExplicitEuler, Integrator, Krylov
from .newton import NonlinearEuler, NonlinearRKL2, NonlinearSteady, NonlinearTRBDF2
from .steady import Steady

INTEGRATORS: dict[str, type[Integrator]] = {cls.name: cls for cls in (ExplicitEuler, TRBDF2, RKL2, Krylov, Steady)}

if set(INTEGRATORS) != set(SPECS):
    raise AssertionError("every integrator has its registry entry in methods.py, and every entry its class")

#: Ground whose properties depend on its state: each by the same name; Krylov is linear only.
NONLINEAR: dict[str, type[Integrator]] = {cls.name: cls for cls in (NonlinearEuler, NonlinearTRBDF2, NonlinearRKL2,
                                                                    NonlinearSteady)}
if set(NONLINEAR) != {name for name, spec in SPECS.items() if spec.nonlinear}:
    raise AssertionError("the registry's nonlinear integrators are the ones with a nonlinear class")


def integrator(name: str, physics, step) -> Integrator:
    """The integrator ``name`` on ``physics`` (linear or not), with ``step`` (None: its default)."""
    if getattr(physics, "is_linear", True):
        return INTEGRATORS[name](physics, step)
    if name not in NONLINEAR:
        raise ValueError(f"{name} integrates linear ground only; use one of {', '.join(NONLINEAR)}")
    return NONLINEAR[name](physics, step)

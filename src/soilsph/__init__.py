"""soilsph: SPH simulation of coupled heat and moisture transfer in unsaturated soil."""

__version__ = "0.1.0"

from . import threads  # noqa: E402,F401  (first: how idle threads wait is fixed when they start)

from .io import read, write  # noqa: E402
from .scenario import ScenarioError, load_scenario, parse_scenario  # noqa: E402
from .simulate import simulate  # noqa: E402
from .engine.system import StabilityError  # noqa: E402

__all__ = ["load_scenario", "parse_scenario", "simulate", "write", "read", "ScenarioError",
           "StabilityError", "__version__"]

"""soilsph: SPH simulation of coupled heat and moisture transfer in unsaturated soil."""

import importlib

__version__ = "0.1.0"

from . import threads  # noqa: E402,F401  (first: how idle threads wait is fixed when they start)

# The public names load their modules on first use (PEP 562): ``import soilsph`` stays
# light, so the command line starts, and answers Ctrl-C, before numba and xarray load.
_EXPORTS = {
    "load_scenario": "scenario", "parse_scenario": "scenario", "ScenarioError": "scenario",
    "simulate": "run", "write": "io", "read": "io", "StabilityError": "errors",
}

__all__ = ["load_scenario", "parse_scenario", "simulate", "write", "read", "ScenarioError",
           "StabilityError", "__version__"]


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))

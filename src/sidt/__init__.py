"""sidt — simulate and analyse distributed optimisation controllers (SIDT) on networked
nonlinear systems with input delay.

Quick use::

    import sidt
    problem = sidt.scenarios.load("paper-convex", delay=0.03)
    result = sidt.simulate(problem)
    result.summary()

The names below are imported when first used (``import sidt`` itself loads neither numpy
nor numba), so that the command line starts at once.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import Any

from ._cache import configure_numba_cache

configure_numba_cache()  # before any compiled module is imported

__version__ = "0.1.0"

#: public name -> the module that defines it (a submodule when the name is the module)
_WHERE = {
    "analysis": "analysis", "controllers": "controllers", "costs": "costs", "delays": "delays",
    "plants": "plants", "scenarios": "scenarios", "topologies": "topologies",
    "SIDT": "controllers", "ConfigError": "errors", "SidtError": "errors",
    "SimulationError": "errors", "History": "history", "METHODS": "integrators",
    "Network": "network", "Problem": "problem", "SolverOptions": "problem",
    "Result": "results", "Status": "results", "batch_to_xarray": "results",
    "control_input": "simulate", "simulate": "simulate", "simulate_batch": "simulate",
}

#: the names that a module defines (the others are submodules)
_NAMES_IN = {k for k, v in _WHERE.items() if k != v} | {"simulate"}

__all__ = [
    "ConfigError", "History", "METHODS", "Network", "Problem", "Result", "SIDT", "SidtError",
    "SimulationError", "SolverOptions", "Status", "batch_to_xarray", "analysis", "controllers",
    "costs", "delays", "plants", "scenarios", "topologies", "simulate", "simulate_batch",
    "control_input", "__version__",
]


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:  # a submodule (sidt.engine, sidt.sweep, ...), as after its import
        if name.startswith("_") or importlib.util.find_spec(f"{__name__}.{name}") is None:
            raise AttributeError(f"module 'sidt' has no attribute {name!r}")
        where = name
    module = importlib.import_module(f".{where}", __name__)
    value = getattr(module, name) if name in _NAMES_IN else module
    globals()[name] = value  # (once: later reads do not come here)
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package ``sidt``, whose public ``simulate`` is the function of its submodule of
    that name: the import system binds a submodule to its package's attribute when it
    loads it, which here keeps the function."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "simulate" and isinstance(value, types.ModuleType):
            value = value.simulate
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

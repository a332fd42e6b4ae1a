"""sidt — simulate and analyse distributed optimisation controllers (SIDT) on networked
nonlinear systems with input delay.

Quick use::

    import sidt
    problem = sidt.scenarios.load("paper-convex", delay=0.03)
    result = sidt.simulate(problem)
    result.summary()
"""

from ._cache import configure_numba_cache

configure_numba_cache()  # before any compiled module is imported

from . import analysis, controllers, costs, delays, plants, scenarios, topologies  # noqa: E402
from .controllers import SIDT
from .errors import ConfigError, SidtError, SimulationError
from .history import History
from .integrators import METHODS
from .network import Network
from .problem import Problem, SolverOptions
from .results import Result, Status, batch_to_xarray
from .simulate import control_input, simulate, simulate_batch

__version__ = "0.1.0"

__all__ = [
    "ConfigError", "History", "METHODS", "Network", "Problem", "Result", "SIDT", "SidtError",
    "SimulationError", "SolverOptions", "Status", "batch_to_xarray", "analysis", "controllers", "costs", "delays", "plants",
    "scenarios", "topologies", "simulate", "simulate_batch", "control_input", "__version__",
]

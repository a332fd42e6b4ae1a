"""Distributed controllers.

Each controller is a frozen dataclass of gains (``params()`` gives the parameter vector the
kernel passes on, starting with the controller code) plus a compiled law reached through
the ``feedback`` hook of :mod:`sidt.controllers._dispatch`.  Adding a controller is adding
one such module and one branch in the dispatch.
"""

from typing import Any

from ..errors import ConfigError
from .gradient_consensus import GradientConsensus
from .pi_consensus import PIConsensus
from .sidt import SIDT
from .sidt_predictor import SIDTPredictor
from .zero_gradient_sum import ZeroGradientSum

__all__ = ["SIDT", "GradientConsensus", "PIConsensus", "SIDTPredictor", "ZeroGradientSum", "CONTROLLERS", "make"]

#: controllers selectable by name (``sidt compare --controllers``, ``[controller] kind``)
CONTROLLERS = {"sidt": SIDT, "gradient-consensus": GradientConsensus,
               "pi-consensus": PIConsensus, "zero-gradient-sum": ZeroGradientSum,
               "sidt-predictor": SIDTPredictor}


def make(kind: str, **gains: Any):
    """Build a controller by name; unknown names or gains raise ConfigError."""
    if kind not in CONTROLLERS:
        raise ConfigError(f"controller kind must be one of {', '.join(CONTROLLERS)}; got {kind!r}")
    cls = CONTROLLERS[kind]
    import dataclasses

    valid = {f.name for f in dataclasses.fields(cls)}
    bad = sorted(set(gains) - valid)
    if bad:
        raise ConfigError(f"controller {kind!r} has no gain {bad[0]!r}; valid: {', '.join(sorted(valid))}")
    return cls(**gains)

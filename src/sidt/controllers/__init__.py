"""Distributed controllers.

Each controller is one module: its :class:`~sidt.controllers.base.Declaration` (gains,
parameter layout, controller states, supported delays, needed derivatives) and its
compiled law, reached through the ``feedback`` hook of :mod:`sidt.controllers._dispatch`.
The registry below is the one list of selectable controllers: ``[controller] kind``,
``sidt compare --controllers``, :meth:`sidt.Problem.with_` and the sweep axes read it.
"""

from __future__ import annotations

from typing import Any

from ..errors import ConfigError
from .base import Declaration, Gain, Law
from .gradient_consensus import GradientConsensus
from .pi_consensus import PIConsensus
from .sidt import SIDT
from .sidt_predictor import SIDTPredictor
from .zero_gradient_sum import ZeroGradientSum

__all__ = ["SIDT", "GradientConsensus", "PIConsensus", "SIDTPredictor", "ZeroGradientSum",
           "CONTROLLERS", "Declaration", "Gain", "Law", "make", "register", "gain_names",
           "declared_gains"]

#: controllers selectable by name (``sidt compare --controllers``, ``[controller] kind``)
CONTROLLERS: dict[str, type] = {}


def register(cls: type) -> type:
    """Add a declared controller class (:func:`sidt.controllers.base.controller`) to the
    registry; returns it (usable as a decorator)."""
    decl = getattr(cls, "declaration", None)
    if not isinstance(decl, Declaration):
        raise ConfigError(f"{cls.__name__} is not a declared controller (use "
                          "sidt.controllers.base.controller)")
    for g in decl.gains:  # one gain name means one kind of value in every controller
        other = declared_gains().get(g.name)
        if other is not None and other.numeric != g.numeric:
            raise ConfigError(f"controller {decl.name!r}: gain {g.name!r} is "
                              f"{'numeric' if g.numeric else 'a choice'} but another "
                              "registered controller declares it otherwise")
    CONTROLLERS[decl.name] = cls
    return cls


def declared_gains() -> dict[str, Gain]:
    """Every registered controller's gains by name (the first declaration of a name)."""
    out: dict[str, Gain] = {}
    for cls in CONTROLLERS.values():
        for g in cls.declaration.gains:
            out.setdefault(g.name, g)
    return out


def gain_names() -> tuple[str, ...]:
    """The names of every registered controller's gains."""
    return tuple(declared_gains())


for _cls in (SIDT, GradientConsensus, PIConsensus, ZeroGradientSum, SIDTPredictor):
    register(_cls)


def make(kind: str, **gains: Any):
    """Build a controller by name; unknown names or gains raise ConfigError."""
    if not isinstance(kind, str) or kind not in CONTROLLERS:
        raise ConfigError(f"controller kind must be one of {', '.join(CONTROLLERS)}; got {kind!r}")
    cls = CONTROLLERS[kind]
    for k in gains:
        cls.declaration.gain(k)
    return cls(**gains)

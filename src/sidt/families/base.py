"""What a built-in model family declares: its identity, parameter layout and derivatives.

A family's formulas live in its own module (:mod:`sidt.families.paper`, ...) as compiled
scalar functions, written once; the kernels reach them through the dispatch of
:mod:`sidt.families.dispatch` (m = 1 scalars) and the array hooks of
:mod:`sidt._model_hooks` (any m), both composed from those functions.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Family"]


@dataclass(frozen=True)
class Family:
    """The declaration of a built-in plant or cost family.

    Parameters
    ----------
    name : str
        The family's name (``[plant] kind`` / ``[costs] kind``).
    role : {"plant", "costs"}
        What it models.
    code : float
        Its code, the first entry of each node's parameter row (the kernels' ABI): the
        compiled dispatch selects the family's functions by it.
    layout : str
        The parameter row after the code, for example ``"c"`` or ``"a, c, b[0..m-1]"``.
    hessian : bool
        Whether the family gives its Hessian (zero-gradient-sum, the corner search).
    """

    name: str
    role: str
    code: float
    layout: str
    hessian: bool = True

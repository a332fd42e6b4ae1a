"""The paper's plant: ``f(x) = c x**2`` componentwise, ``g = 1``.  Row: ``(code, c)``."""

from __future__ import annotations

import numba as nb

from .base import Family

FAMILY = Family("paper", "plant", 0.0, "c")
CODE = FAMILY.code

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def drift(c, y):  # pragma: no cover - compiled
    """``f`` of one state component ``y`` with coefficient ``c``."""
    return c * y * y

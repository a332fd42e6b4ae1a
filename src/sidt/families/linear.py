"""The linear plant: ``f(x) = a x``, ``g = b`` (constant per node).  Row: ``(code, a, b)``."""

from __future__ import annotations

import numba as nb

from .base import Family

FAMILY = Family("linear", "plant", 2.0, "a, b")
CODE = FAMILY.code
#: the row column of the input gain b (the other plant families have g = 1)
GAIN_COLUMN = 2

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def drift(c, y):  # pragma: no cover - compiled
    """``f`` of one state component ``y`` with coefficient ``c = a``."""
    return c * y

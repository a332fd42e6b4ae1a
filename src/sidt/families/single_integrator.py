"""The single integrator: ``f = 0``, ``g = 1``.  Row: ``(code,)``."""

from __future__ import annotations

import numba as nb

from .base import Family

FAMILY = Family("single-integrator", "plant", 1.0, "")
CODE = FAMILY.code

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def drift(c, y):  # pragma: no cover - compiled
    """``f`` of one state component (zero; ``c`` and ``y`` unused)."""
    return 0.0

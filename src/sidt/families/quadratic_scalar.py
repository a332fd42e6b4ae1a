"""Table I of the paper: ``phi(x) = a ||x||^2 + b . x + c``.  Row: ``(code, a, c, b[0..m-1])``.

Componentwise: ``phi = c + sum_k term(x_k, a, b_k)``, ``grad_k = grad(x_k, a, b_k)``,
``hess = diag(hess(a))``.
"""

from __future__ import annotations

import numba as nb

from .base import Family

FAMILY = Family("quadratic-scalar", "costs", 0.0, "a, c, b[0..m-1]")
CODE = FAMILY.code

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def value_term(y, a, b):  # pragma: no cover - compiled
    """Component ``y``'s share of ``phi`` (added to ``c``)."""
    return a * y * y + b * y


@nb.njit(**_J)
def grad(y, a, b):  # pragma: no cover - compiled
    """Component ``y`` of ``grad phi``."""
    return 2.0 * a * y + b


@nb.njit(**_J)
def hess(a):  # pragma: no cover - compiled
    """The diagonal entry of the Hessian."""
    return 2.0 * a

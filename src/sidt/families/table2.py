"""Table II of the paper: ``phi(x) = ||x - c||^2 + a sum_k sin^2(x_k - c_k)``.
Row: ``(code, a, c[0..m-1])``.

Componentwise: ``phi = 0 + sum_k term(x_k, a, c_k)``, ``grad_k = grad(x_k, a, c_k)``,
``hess = diag(hess(x_k, a, c_k))``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .base import Family

FAMILY = Family("table2", "costs", 1.0, "a, c[0..m-1]")
CODE = FAMILY.code

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def value_term(y, a, c):  # pragma: no cover - compiled
    """Component ``y``'s share of ``phi`` (added to 0)."""
    e = y - c
    sn = np.sin(e)
    return e * e + a * sn * sn


@nb.njit(**_J)
def grad(y, a, c):  # pragma: no cover - compiled
    """Component ``y`` of ``grad phi``."""
    e = y - c
    return 2.0 * e + a * np.sin(2.0 * e)


@nb.njit(**_J)
def hess(y, a, c):  # pragma: no cover - compiled
    """The diagonal entry of the Hessian at component ``y``."""
    return 2.0 + 2.0 * a * np.cos(2.0 * (y - c))

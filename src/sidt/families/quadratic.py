"""``phi(x) = 1/2 x^T Q x + b . x + c`` in R^m.  Row: ``(code, c, b[0..m-1], Q (row-major))``.

Not componentwise: the row functions read node i's row of states and parameters
(``x[i]``, ``p[i]``; any m).  For m = 1 the row is ``(code, c, b, Q)`` and the row
functions reduce to the same operations on scalars (:func:`value_m1`, :func:`grad_m1`; a
test holds the two forms to the same bits).
"""

from __future__ import annotations

import numba as nb

from .base import Family

FAMILY = Family("quadratic", "costs", 2.0, "c, b[0..m-1], Q[0..m-1, 0..m-1] (row-major)")
CODE = FAMILY.code

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def value_row(x, p, i):  # pragma: no cover - compiled
    """``phi_i(x_i)`` from the states ``x`` (n, m) and parameter rows ``p``."""
    m = x.shape[1]
    s = p[i, 1]
    for k in range(m):
        s += p[i, 2 + k] * x[i, k]
        acc = 0.0
        for l in range(m):
            acc += p[i, 2 + m + k * m + l] * x[i, l]
        s += 0.5 * x[i, k] * acc
    return s


@nb.njit(**_J)
def grad_row(x, p, i, k):  # pragma: no cover - compiled
    """Component k of ``grad phi_i(x_i)``."""
    m = x.shape[1]
    acc = p[i, 2 + k]
    for l in range(m):
        acc += p[i, 2 + m + k * m + l] * x[i, l]
    return acc


@nb.njit(**_J)
def hess_row(p, i, k, l, m):  # pragma: no cover - compiled
    """Entry (k, l) of the Hessian of node i (m components)."""
    return p[i, 2 + m + k * m + l]


@nb.njit(**_J)
def value_m1(y, c, b, q):  # pragma: no cover - compiled
    """:func:`value_row` for m = 1 on scalars."""
    s = c
    s += b * y
    acc = 0.0
    acc += q * y
    s += 0.5 * y * acc
    return s


@nb.njit(**_J)
def grad_m1(y, b, q):  # pragma: no cover - compiled
    """:func:`grad_row` for m = 1 on scalars."""
    acc = b
    acc += q * y
    return acc


@nb.njit(**_J)
def hess_m1(q):  # pragma: no cover - compiled
    """:func:`hess_row` for m = 1 on scalars."""
    return q

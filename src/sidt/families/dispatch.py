"""The built-in families' scalar formulas (m = 1) selected by family code.

The fused and lock-step kernels evaluate the model node by node on scalars through these
functions (inlined); the general kernel's array hooks (:mod:`sidt._model_hooks`) call the
same family functions for any m.  The last branch of each is the last family: every
family code is checked before any kernel runs (:func:`sidt.engine.general.supports`
refuses a code no family has), so the per-node dispatch spends no comparison on an
impossible code (a fourth branch returning NaN made a CSR run with Table II costs ~5 %
slower: 10^4-node random geometric graph, RK4, one process alternating both).  Adding a
family: one module with its functions and ``FAMILY``, a branch in each function here and
in the hooks, and its entry in :data:`PLANTS` / :data:`COSTS`.
"""

from __future__ import annotations

import numba as nb

from . import linear, paper, quadratic, quadratic_scalar, single_integrator, table2

__all__ = ["PLANTS", "COSTS", "drift", "gain", "cost_value", "cost_grad", "cost_hess", "PAPER", "SINGLE",
           "LINEAR", "QS", "T2", "QUAD"]

#: the built-in plant and cost families by name
PLANTS = {f.FAMILY.name: f.FAMILY for f in (paper, single_integrator, linear)}
COSTS = {f.FAMILY.name: f.FAMILY for f in (quadratic_scalar, table2, quadratic)}

# the families' codes, compile-time constants of the dispatch (and of the kernels that
# test a family: they import these names)
PAPER = paper.CODE
SINGLE = single_integrator.CODE
LINEAR = linear.CODE
QS = quadratic_scalar.CODE
T2 = table2.CODE
QUAD = quadratic.CODE

_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def drift(pcode, c1, c2, c3, y):  # pragma: no cover - compiled
    """The plant drift of state ``y`` with the row's parameters ``c1, c2, c3`` (``p[i, 1:4]``,
    0.0 past the row's end)."""
    if pcode == PAPER:
        return paper.drift(c1, y)
    elif pcode == SINGLE:
        return single_integrator.drift(c1, y)
    return linear.drift(c1, y)


@nb.njit(**_J)
def gain(pcode, c1, c2, c3):  # pragma: no cover - compiled
    """The plant's input gain from the row's parameters (the scalar kernels run gains that
    do not depend on the state): ``linear``'s gain column, else 1."""
    return c2 if pcode == LINEAR else 1.0


@nb.njit(**_J)
def cost_value(ccode, y, p1, p2, p3):  # pragma: no cover - compiled
    """``phi_i(y)`` from the row ``(code, p1, p2, p3)``."""
    if ccode == QS:
        ci = p2
        ci += quadratic_scalar.value_term(y, p1, p3)
        return ci
    elif ccode == T2:
        ci = 0.0
        ci += table2.value_term(y, p1, p2)
        return ci
    return quadratic.value_m1(y, p1, p2, p3)


@nb.njit(**_J)
def cost_grad(ccode, y, p1, p2, p3):  # pragma: no cover - compiled
    """``grad phi_i(y)`` from the row ``(code, p1, p2, p3)``."""
    if ccode == QS:
        return quadratic_scalar.grad(y, p1, p3)
    elif ccode == T2:
        return table2.grad(y, p1, p2)
    return quadratic.grad_m1(y, p2, p3)


@nb.njit(**_J)
def cost_hess(ccode, y, p1, p2, p3):  # pragma: no cover - compiled
    """d/dy of :func:`cost_grad` (the corner search's Newton steps)."""
    if ccode == QS:
        return quadratic_scalar.hess(p1)
    elif ccode == T2:
        return table2.hess(y, p1, p2)
    return quadratic.hess_m1(p3)

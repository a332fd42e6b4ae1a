"""The array hooks the general kernel calls, composed from the families' formulas.

The simulator kernels call four hooks by name, each over all nodes at once:

``plant_f(x, p, out)``      drift ``f_i(x_i)`` into the rows of ``out`` (n, m);
``plant_g(x, p, out)``      input gains ``g_i(x_i)`` into ``out`` (n,);
``cost_values(x, p, out)``  ``phi_i(x_i)`` into ``out`` (n,);
``cost_grad(x, p, out)``    ``grad phi_i(x_i)`` into the rows of ``out`` (n, m);

for the state array ``x`` (n, m) and parameter matrix ``p`` (n, P).  For built-in families
``p[0, 0]`` is the family code (one family per problem) and the hooks dispatch on it once
per call, then run a tight loop over the nodes that calls the family's formula
(:mod:`sidt.families`; dispatching per node cost ~10 ns per node-step, more than the
arithmetic).  A code no family has fills NaN.  The hooks are inlined into the kernels and
their node loops are ``prange``: they run in parallel in the node-parallel kernel and
serially elsewhere.  Problems with user callables get a kernel copy whose hooks are the
user's functions (see :mod:`sidt.engine.specialize`).
"""

from __future__ import annotations

import functools

import numba as nb
import numpy as np

from .families import linear, paper, quadratic, quadratic_scalar, single_integrator, table2
from .families.dispatch import COSTS, LINEAR as _LINEAR, PAPER as _PAPER, PLANTS, QS as _QS
from .families.dispatch import QUAD as _QUAD, SINGLE as _SINGLE, T2 as _T2

__all__ = ["plant_f", "plant_g", "cost_values", "cost_grad", "cost_hess_row", "PLANT_CODES",
           "COST_CODES", "for_families"]

#: the built-in families' codes by name (the first entry of each parameter row)
PLANT_CODES = {name: f.code for name, f in PLANTS.items()}
COST_CODES = {name: f.code for name, f in COSTS.items()}

_GAIN = linear.GAIN_COLUMN

_J = dict(cache=True, error_model="numpy", inline="always")

# Build-time constants: the family a copy of the hooks runs (:func:`for_families`), or
# _ANY (a code no family has): dispatch on the code in the parameter rows at run time.
_ANY = -1.0
_PLANT = _ANY
_COST = _ANY


# ---------------------------------------------------------------- plants
@nb.njit(**_J)
def plant_f(x, p, out):  # pragma: no cover - compiled
    """Drift of a built-in plant for all nodes (dispatch on ``p[0, 0]``)."""
    n, m = x.shape
    code = p[0, 0]
    if _PLANT == _PAPER or (_PLANT == _ANY and code == _PAPER):
        for i in nb.prange(n):
            c = p[i, 1]
            for k in range(m):
                out[i, k] = paper.drift(c, x[i, k])
    elif _PLANT == _SINGLE or (_PLANT == _ANY and code == _SINGLE):
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = single_integrator.drift(0.0, x[i, k])
    elif _PLANT == _LINEAR or (_PLANT == _ANY and code == _LINEAR):
        for i in nb.prange(n):
            c = p[i, 1]
            for k in range(m):
                out[i, k] = linear.drift(c, x[i, k])
    else:
        out[:] = np.nan


@nb.njit(**_J)
def plant_g(x, p, out):  # pragma: no cover - compiled
    """Input gains of a built-in plant: ``p[i, 2]`` for ``linear``, else 1."""
    n = x.shape[0]
    if _PLANT == _LINEAR or (_PLANT == _ANY and p[0, 0] == _LINEAR):
        for i in nb.prange(n):
            out[i] = p[i, _GAIN]
    else:
        for i in nb.prange(n):
            out[i] = 1.0


# ---------------------------------------------------------------- costs
@nb.njit(**_J)
def cost_values(x, p, out):  # pragma: no cover - compiled
    """``phi_i(x_i)`` of a built-in cost for all nodes (dispatch on ``p[0, 0]``)."""
    n, m = x.shape
    code = p[0, 0]
    if _COST == _QS or (_COST == _ANY and code == _QS):
        for i in nb.prange(n):
            a = p[i, 1]
            s = p[i, 2]
            for k in range(m):
                s += quadratic_scalar.value_term(x[i, k], a, p[i, 3 + k])
            out[i] = s
    elif _COST == _T2 or (_COST == _ANY and code == _T2):
        for i in nb.prange(n):
            a = p[i, 1]
            s = 0.0
            for k in range(m):
                s += table2.value_term(x[i, k], a, p[i, 2 + k])
            out[i] = s
    elif _COST == _QUAD or (_COST == _ANY and code == _QUAD):
        for i in nb.prange(n):
            out[i] = quadratic.value_row(x, p, i)
    else:
        out[:] = np.nan


@nb.njit(**_J)
def cost_grad(x, p, out):  # pragma: no cover - compiled
    """``grad phi_i(x_i)`` of a built-in cost for all nodes."""
    n, m = x.shape
    code = p[0, 0]
    if _COST == _QS or (_COST == _ANY and code == _QS):
        for i in nb.prange(n):
            a = p[i, 1]
            for k in range(m):
                out[i, k] = quadratic_scalar.grad(x[i, k], a, p[i, 3 + k])
    elif _COST == _T2 or (_COST == _ANY and code == _T2):
        for i in nb.prange(n):
            a = p[i, 1]
            for k in range(m):
                out[i, k] = table2.grad(x[i, k], a, p[i, 2 + k])
    elif _COST == _QUAD or (_COST == _ANY and code == _QUAD):
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = quadratic.grad_row(x, p, i, k)
    else:
        out[:] = np.nan


@nb.njit(**_J)
def cost_hess_row(x, i, p, out):  # pragma: no cover - compiled
    """Hessian of the built-in cost of node ``i`` at ``x[i]`` into ``out`` (m, m)."""
    m = x.shape[1]
    code = p[i, 0]
    for k in range(m):
        for l in range(m):
            out[k, l] = 0.0
    if _COST == _QS or (_COST == _ANY and code == _QS):
        for k in range(m):
            out[k, k] = quadratic_scalar.hess(p[i, 1])
    elif _COST == _T2 or (_COST == _ANY and code == _T2):
        for k in range(m):
            out[k, k] = table2.hess(x[i, k], p[i, 1], p[i, 2 + k])
    elif _COST == _QUAD or (_COST == _ANY and code == _QUAD):
        for k in range(m):
            for l in range(m):
                out[k, l] = quadratic.hess_row(p, i, k, l, m)
    else:
        for k in range(m):
            for l in range(m):
                out[k, l] = np.nan


_PLANT_HOOKS = ("plant_f", "plant_g")
_COST_HOOKS = ("cost_values", "cost_grad", "cost_hess_row")


@functools.lru_cache(maxsize=None)
def for_families(plant: str | None, costs: str | None) -> dict:
    """Copies of the hooks that run built-in families ``plant`` and ``costs`` alone (names
    of :data:`PLANT_CODES`, :data:`COST_CODES`; None: that side keeps the run-time
    dispatch), keyed by the hooks they replace: composed into a loop
    (:mod:`sidt.engine.compose`), they leave the other families' formulas out of its
    compile.  Each copy is cached on disk under its own name (and memoised: do not modify
    the mapping)."""
    from .engine.members import compiled_variant

    out = {}
    for names, family, codes, const in ((_PLANT_HOOKS, plant, PLANT_CODES, "_PLANT"),
                                         (_COST_HOOKS, costs, COST_CODES, "_COST")):
        if family is None:
            continue
        for name in names:
            hook = globals()[name]
            out[hook] = compiled_variant(hook, f"{name}__{family.replace('-', '_')}",
                                         **{const: codes[family]})
    return out

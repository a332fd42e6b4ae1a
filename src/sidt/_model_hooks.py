"""Compiled built-in model functions and the hooks the kernels call.

The simulator kernels call four hooks by name, each over all nodes at once:

``plant_f(x, p, out)``      drift ``f_i(x_i)`` into the rows of ``out`` (n, m);
``plant_g(x, p, out)``      input gains ``g_i(x_i)`` into ``out`` (n,);
``cost_values(x, p, out)``  ``phi_i(x_i)`` into ``out`` (n,);
``cost_grad(x, p, out)``    ``grad phi_i(x_i)`` into the rows of ``out`` (n, m);

for the state array ``x`` (n, m) and parameter matrix ``p`` (n, P).  For built-in families
``p[0, 0]`` is the family code (one family per problem) and the hooks dispatch on it once
per call, then run a tight loop over the nodes: dispatching per node cost ~10 ns per
node-step, more than the arithmetic.  Every built-in problem runs one cached compiled
kernel.  The hooks are inlined into the kernels and their node loops are ``prange``: they
run in parallel in the node-parallel kernel and serially elsewhere.  Problems with user callables get a kernel copy whose hooks are the user's
functions (see :mod:`sidt._specialize`).

Adding a built-in family: give it the next code, add a branch to the hooks here, and a
constructor in :mod:`sidt.plants` or :mod:`sidt.costs`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["plant_f", "plant_g", "cost_values", "cost_grad", "cost_hess_row", "PLANT_CODES",
           "COST_CODES"]

PLANT_CODES = {"paper": 0.0, "single-integrator": 1.0, "linear": 2.0}
COST_CODES = {"quadratic-scalar": 0.0, "table2": 1.0, "quadratic": 2.0}


# ---------------------------------------------------------------- plants
_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def plant_f(x, p, out):  # pragma: no cover - compiled
    """Drift of a built-in plant for all nodes (dispatch on ``p[0, 0]``)."""
    n, m = x.shape
    code = p[0, 0]
    if code == 0.0:  # paper: c x^2
        for i in nb.prange(n):
            c = p[i, 1]
            for k in range(m):
                out[i, k] = c * x[i, k] * x[i, k]
    elif code == 1.0:  # single integrator
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = 0.0
    else:  # linear: a x
        for i in nb.prange(n):
            c = p[i, 1]
            for k in range(m):
                out[i, k] = c * x[i, k]


@nb.njit(**_J)
def plant_g(x, p, out):  # pragma: no cover - compiled
    """Input gains of a built-in plant: 1, or ``p[i, 2]`` for ``linear``."""
    n = x.shape[0]
    if p[0, 0] == 2.0:
        for i in nb.prange(n):
            out[i] = p[i, 2]
    else:
        for i in nb.prange(n):
            out[i] = 1.0


# ---------------------------------------------------------------- costs
@nb.njit(**_J)
def cost_values(x, p, out):  # pragma: no cover - compiled
    """``phi_i(x_i)`` of a built-in cost for all nodes (dispatch on ``p[0, 0]``)."""
    n, m = x.shape
    code = p[0, 0]
    if code == 0.0:  # a ||x||^2 + b.x + c
        for i in nb.prange(n):
            a = p[i, 1]
            s = p[i, 2]
            for k in range(m):
                s += a * x[i, k] * x[i, k] + p[i, 3 + k] * x[i, k]
            out[i] = s
    elif code == 1.0:  # ||x - c||^2 + a sum sin^2(x - c)
        for i in nb.prange(n):
            a = p[i, 1]
            s = 0.0
            for k in range(m):
                e = x[i, k] - p[i, 2 + k]
                sn = np.sin(e)
                s += e * e + a * sn * sn
            out[i] = s
    else:  # 1/2 x^T Q x + b.x + c
        for i in nb.prange(n):
            s = p[i, 1]
            for k in range(m):
                s += p[i, 2 + k] * x[i, k]
                acc = 0.0
                for l in range(m):
                    acc += p[i, 2 + m + k * m + l] * x[i, l]
                s += 0.5 * x[i, k] * acc
            out[i] = s


@nb.njit(**_J)
def cost_grad(x, p, out):  # pragma: no cover - compiled
    """``grad phi_i(x_i)`` of a built-in cost for all nodes."""
    n, m = x.shape
    code = p[0, 0]
    if code == 0.0:
        for i in nb.prange(n):
            a2 = 2.0 * p[i, 1]
            for k in range(m):
                out[i, k] = a2 * x[i, k] + p[i, 3 + k]
    elif code == 1.0:
        for i in nb.prange(n):
            a = p[i, 1]
            for k in range(m):
                e = x[i, k] - p[i, 2 + k]
                out[i, k] = 2.0 * e + a * np.sin(2.0 * e)
    else:
        for i in nb.prange(n):
            for k in range(m):
                acc = p[i, 2 + k]
                for l in range(m):
                    acc += p[i, 2 + m + k * m + l] * x[i, l]
                out[i, k] = acc


@nb.njit(**_J)
def cost_hess_row(x, i, p, out):  # pragma: no cover - compiled
    """Hessian of the built-in cost of node ``i`` at ``x[i]`` into ``out`` (m, m)."""
    m = x.shape[1]
    code = p[i, 0]
    for k in range(m):
        for l in range(m):
            out[k, l] = 0.0
    if code == 0.0:
        for k in range(m):
            out[k, k] = 2.0 * p[i, 1]
    elif code == 1.0:
        for k in range(m):
            e = x[i, k] - p[i, 2 + k]
            out[k, k] = 2.0 + 2.0 * p[i, 1] * np.cos(2.0 * e)
    else:
        for k in range(m):
            for l in range(m):
                out[k, l] = p[i, 2 + m + k * m + l]

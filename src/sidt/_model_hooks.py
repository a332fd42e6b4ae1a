"""Compiled built-in model functions and the hooks the kernels call.

The simulator kernels call four hooks by name — ``plant_f(x, p, out)``, ``plant_g(x, p)``,
``cost_value(x, p)`` and ``cost_grad(x, p, out)`` — for one node's state ``x`` and parameter
row ``p``.  For built-in families ``p[0]`` is the family code and the hooks below dispatch
on it (so nodes may mix families and every built-in problem runs one cached compiled
kernel).  Problems with user callables get a kernel copy whose hooks are the user's
functions (see :mod:`sidt._specialize`).

Adding a built-in family: write its compiled functions here, give it the next code, add a
branch to the hook, and a constructor in :mod:`sidt.plants` or :mod:`sidt.costs`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["plant_f", "plant_g", "cost_value", "cost_grad", "PLANT_CODES", "COST_CODES"]

PLANT_CODES = {"paper": 0.0, "single-integrator": 1.0, "linear": 2.0}
COST_CODES = {"quadratic-scalar": 0.0, "table2": 1.0, "quadratic": 2.0}


# ---------------------------------------------------------------- plants
@nb.njit(cache=True)
def _f_square(x, p, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = p[1] * x[k] * x[k]


@nb.njit(cache=True)
def _f_zero(x, p, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = 0.0


@nb.njit(cache=True)
def _f_linear(x, p, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = p[1] * x[k]


@nb.njit(cache=True)
def _g_one(x, p):  # pragma: no cover - compiled
    return 1.0


@nb.njit(cache=True)
def _g_const(x, p):  # pragma: no cover - compiled
    return p[2]


@nb.njit(cache=True)
def plant_f(x, p, out):  # pragma: no cover - compiled
    """Drift of a built-in plant (dispatch on ``p[0]``)."""
    code = p[0]
    if code == 0.0:
        _f_square(x, p, out)
    elif code == 1.0:
        _f_zero(x, p, out)
    else:
        _f_linear(x, p, out)


@nb.njit(cache=True)
def plant_g(x, p):  # pragma: no cover - compiled
    """Input gain of a built-in plant."""
    if p[0] == 2.0:
        return _g_const(x, p)
    return _g_one(x, p)


# ---------------------------------------------------------------- costs
@nb.njit(cache=True)
def _qs_value(x, p):  # pragma: no cover - compiled
    s = p[2]
    for k in range(x.shape[0]):
        s += p[1] * x[k] * x[k] + p[3 + k] * x[k]
    return s


@nb.njit(cache=True)
def _qs_grad(x, p, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        out[k] = 2.0 * p[1] * x[k] + p[3 + k]


@nb.njit(cache=True)
def _t2_value(x, p):  # pragma: no cover - compiled
    s = 0.0
    for k in range(x.shape[0]):
        e = x[k] - p[2 + k]
        sn = np.sin(e)
        s += e * e + p[1] * sn * sn
    return s


@nb.njit(cache=True)
def _t2_grad(x, p, out):  # pragma: no cover - compiled
    for k in range(x.shape[0]):
        e = x[k] - p[2 + k]
        out[k] = 2.0 * e + p[1] * np.sin(2.0 * e)


@nb.njit(cache=True)
def _q_value(x, p):  # pragma: no cover - compiled
    m = x.shape[0]
    s = p[1]
    for k in range(m):
        s += p[2 + k] * x[k]
        acc = 0.0
        for l in range(m):
            acc += p[2 + m + k * m + l] * x[l]
        s += 0.5 * x[k] * acc
    return s


@nb.njit(cache=True)
def _q_grad(x, p, out):  # pragma: no cover - compiled
    m = x.shape[0]
    for k in range(m):
        acc = p[2 + k]
        for l in range(m):
            acc += p[2 + m + k * m + l] * x[l]
        out[k] = acc


@nb.njit(cache=True)
def cost_value(x, p):  # pragma: no cover - compiled
    """Value of a built-in cost (dispatch on ``p[0]``)."""
    code = p[0]
    if code == 0.0:
        return _qs_value(x, p)
    if code == 1.0:
        return _t2_value(x, p)
    return _q_value(x, p)


@nb.njit(cache=True)
def cost_grad(x, p, out):  # pragma: no cover - compiled
    """Gradient of a built-in cost."""
    code = p[0]
    if code == 0.0:
        _qs_grad(x, p, out)
    elif code == 1.0:
        _t2_grad(x, p, out)
    else:
        _q_grad(x, p, out)

"""``zero-gradient-sum`` (Lu & Tang, "Zero-gradient-sum algorithms for distributed convex
optimization: the continuous-time case", IEEE TAC 57(9), 2012).

Law (through the feedback linearisation ``u_i = g_i^-1 (v_i - f_i)``, at the delayed
time)::

    v_i = gamma [grad^2 phi_i(y_i)]^-1 sum_j a_ij (y_j - y_i)

Started at the local minimisers (``grad phi_i(x_i(0)) = 0``), the sum of the gradients stays
zero along the delay-free flow, so the consensus value it reaches is x*.  It needs the
Hessians (available for the built-in cost families) and the special initial condition:
``sidt compare`` sets the history to the local minimisers for this controller.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._model_hooks import cost_hess_row, plant_f, plant_g
from .base import Declaration, Gain, Law, controller

__all__ = ["ZeroGradientSum", "ZGS_LAW", "zgs_feedback"]

#: the compiled law :func:`zgs_feedback`
ZGS_LAW = Law("zero-gradient-sum", 2.0)


@controller(Declaration(
    "zero-gradient-sum", ZGS_LAW,
    (Gain("gamma", 1.0, "consensus gain", "1/s", search=(1e-2, 10.0)),),
    ("gamma", 0.0, 0.0, 0.0, 0.0), needs=("hess",), start_at_local_minimisers=True))
class ZeroGradientSum:
    """Gain of the zero-gradient-sum baseline.

    Parameters
    ----------
    gamma : float
        Consensus gain (> 0).
    """


@nb.njit(cache=True, inline="always", error_model="numpy")
def zgs_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                 work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """Write the zero-gradient-sum input computed from ``y`` into ``out``."""
    n, m = y.shape
    gamma = ctrl_p[1]
    plant_f(y, plant_p, work_nm2)
    plant_g(y, plant_p, work_n2)
    for i in range(n):
        if not (abs(work_n2[i]) > g_min):
            return i
    H = np.empty((m, m))
    r = np.empty(m)
    for i in range(n):
        for k in range(m):
            r[k] = 0.0
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            for k in range(m):
                r[k] += weights[e] * (y[j, k] - y[i, k])
        cost_hess_row(y, i, cost_p, H)
        if m == 1:
            v0 = gamma * r[0] / H[0, 0]
            out[i, 0] = (v0 - work_nm2[i, 0]) / work_n2[i]
        else:
            sol = np.linalg.solve(H, r)
            for k in range(m):
                out[i, k] = (gamma * sol[k] - work_nm2[i, k]) / work_n2[i]
    return -1

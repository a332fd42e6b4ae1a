"""``pi-consensus``: the proportional-integral (saddle-point) consensus-optimisation law.

Wang & Elia, "Control approach to distributed optimization", Allerton 2010, and
Gharesifard & Cortes, "Distributed continuous-time convex optimization on weight-balanced
digraphs", IEEE TAC 59(3), 2014.  For single integrators ``x' = v``::

    v_i  = -k0 grad phi_i(x_i) - alpha sum_j a_ij (x_i - x_j) - sum_j a_ij (z_i - z_j)
    z_i' = beta sum_j a_ij (x_i - x_j)

i.e. ``v = -k0 grad phi(x) - alpha L x - L z`` and ``z' = beta L x`` with one controller
state ``z_i`` in R^m per node (Wang & Elia: beta = 1; Gharesifard & Cortes: beta = alpha).
The integral state removes the bias of gradient-consensus: at an equilibrium ``L x = 0``
(consensus) and ``k0 grad phi(x) + L z = 0``, whose node sum gives ``sum_i grad phi_i = 0``,
so the consensus value is x* for any ``z(0)`` (sidt starts at ``z(0) = 0``).

Applied to the plant through the same feedback linearisation as SIDT,
``u_i = g_i^-1 (v_i - f_i)``, with the input delay acting on the controller's *output*:
the controller integrates ``z`` from the measurements it has now, ``z' = beta L x(t)``,
and the input applied at time t is the one computed at ``t - d`` from ``x(t - d)`` and
``z(t - d)``.  The law never reads d.  ``z`` is integrated by the same method and step as
the plant (it is part of the kernel's state).
"""

from __future__ import annotations

import numba as nb

from .._model_hooks import cost_grad, plant_f, plant_g
from .base import Declaration, Gain, Law, controller

__all__ = ["PIConsensus", "PI_LAW", "pi_feedback", "pi_state_rhs"]

#: the compiled law :func:`pi_feedback` with the state dynamics :func:`pi_state_rhs`
PI_LAW = Law("pi-consensus", 3.0)


@controller(Declaration(
    "pi-consensus", PI_LAW,
    (Gain("alpha", 1.0, "proportional consensus gain", "1/s", search=(1e-2, 10.0)),
     Gain("beta", 1.0, "integral gain: z' = beta L x", "1/s", search=(1e-2, 10.0)),
     Gain("k0", 1.0, "gradient gain", "1/s", search=(1e-2, 10.0))),
    ("alpha", "beta", "k0", 0.0, 0.0), states_per_dim=1))
class PIConsensus:
    """Gains of the PI-consensus baseline.

    Parameters
    ----------
    alpha : float
        Proportional consensus gain (> 0).
    beta : float
        Integral gain (> 0): ``z' = beta L x``.
    k0 : float
        Gradient gain (> 0).
    """


@nb.njit(cache=True, inline="always", error_model="numpy")
def pi_feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """Write the PI-consensus input computed from states ``y`` and controller states ``z``
    (both at the delayed time) into ``out``; returns -1 or a node with a singular gain."""
    n, m = y.shape
    alpha = ctrl_p[1]
    k0 = ctrl_p[3]
    cost_grad(y, cost_p, work_nm)
    plant_f(y, plant_p, work_nm2)
    plant_g(y, plant_p, work_n2)
    for i in range(n):
        if not (abs(work_n2[i]) > g_min):
            return i
    for i in range(n):
        for k in range(m):
            out[i, k] = -k0 * work_nm[i, k]
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            w = weights[e]
            for k in range(m):
                out[i, k] += alpha * w * (y[j, k] - y[i, k]) + w * (z[j, k] - z[i, k])
        gi = work_n2[i]
        for k in range(m):
            out[i, k] = (out[i, k] - work_nm2[i, k]) / gi
    return -1


@nb.njit(cache=True, inline="always", error_model="numpy")
def pi_state_rhs(x, z, indptr, indices, weights, ctrl_p, out):  # pragma: no cover - compiled
    """``z' = beta L x`` from the current states ``x`` into ``out`` (n, m)."""
    n, m = x.shape
    beta = ctrl_p[2]
    for i in range(n):
        for k in range(m):
            out[i, k] = 0.0
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            w = weights[e]
            for k in range(m):
                out[i, k] += beta * w * (x[i, k] - x[j, k])

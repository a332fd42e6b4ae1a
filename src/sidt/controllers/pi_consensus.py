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

from dataclasses import dataclass

import numba as nb
import numpy as np

from .._model_hooks import cost_grad, plant_f, plant_g
from ..errors import ConfigError

__all__ = ["PIConsensus", "CONTROLLER_CODE", "pi_feedback", "pi_state_rhs"]

CONTROLLER_CODE = 3.0


@dataclass(frozen=True)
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

    alpha: float = 1.0
    beta: float = 1.0
    k0: float = 1.0

    name = "pi-consensus"

    def __post_init__(self) -> None:
        for key in ("alpha", "beta", "k0"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and np.isfinite(v) and v > 0):
                raise ConfigError(f"controller.{key} must be a number > 0, got {v!r}")

    def state_dim(self, m: int) -> int:
        """Controller states per node: one ``z_i`` in R^m."""
        return m

    def params(self) -> np.ndarray:
        """Parameter vector passed to the compiled law (padded to the SIDT width)."""
        return np.array([CONTROLLER_CODE, self.alpha, self.beta, self.k0, 0.0, 0.0])

    def to_dict(self) -> dict:
        """Serialisable description."""
        return {"kind": self.name, "alpha": self.alpha, "beta": self.beta, "k0": self.k0}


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

"""The ``feedback`` hook the kernels call: dispatch on the controller code ``ctrl_p[0]``.

Signature (all controllers)::

    feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
             work_nm, work_nm2, work_n, work_n2, out) -> int

It writes the inputs ``u_i`` computed from the states ``y`` (shape (n, m), the delayed
states) and the controller states ``z`` (shape (n, nz), delayed too; ``nz = 0`` for a
stateless law) into ``out`` and returns -1, or the first node index whose
``|g_i(y_i)| <= g_min``.
``work_*`` are scratch arrays of shapes (n, m), (n, m), (n,), (n,); on return
``work_n2`` must hold the input gains ``g_i(y_i)`` (the kernel watches their signs to catch
a gain that crosses zero between two evaluations).
A controller with internal states (``state_dim(m) > 0``) also gives their dynamics,
evaluated at the current time from the current states::

    controller_state_rhs(x, z, indptr, indices, weights, ctrl_p, out)   # out = z'

A new controller adds a module with its compiled law and one branch here.
"""

from __future__ import annotations

import numba as nb

from .pi_consensus import pi_feedback, pi_state_rhs
from .sidt import sidt_feedback
from .zero_gradient_sum import zgs_feedback

__all__ = ["feedback", "controller_state_rhs"]


@nb.njit(cache=True, inline="always", error_model="numpy")
def feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
             work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """Controller output from states ``y`` and controller states ``z`` (module docstring)."""
    if ctrl_p[0] == 3.0:
        return pi_feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                           work_nm, work_nm2, work_n, work_n2, out)
    if ctrl_p[0] == 2.0:
        return zgs_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                            work_nm, work_nm2, work_n, work_n2, out)
    return sidt_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                         work_nm, work_nm2, work_n, work_n2, out)


@nb.njit(cache=True, inline="always", error_model="numpy")
def controller_state_rhs(x, z, indptr, indices, weights, ctrl_p, out):  # pragma: no cover
    """Derivative of the controller states ``z`` (n, nz) from the current states ``x``."""
    if ctrl_p[0] == 3.0:
        pi_state_rhs(x, z, indptr, indices, weights, ctrl_p, out)

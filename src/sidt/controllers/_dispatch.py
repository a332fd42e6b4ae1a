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

A new law adds a module with its compiled law and one branch here; a controller that runs
an existing law (gradient-consensus runs the SIDT law with eps = 0) adds none.
"""

from __future__ import annotations

import numba as nb

from .pi_consensus import PI_LAW, pi_feedback, pi_state_rhs
from .sidt import SIDT_LAW, sidt_feedback
from .sidt_predictor import PREDICTOR_LAW
from .zero_gradient_sum import ZGS_LAW, zgs_feedback

__all__ = ["feedback", "controller_state_rhs", "LAWS"]

# the laws' codes (compile-time constants of the dispatch)
_PI = PI_LAW.code
_ZGS = ZGS_LAW.code

#: the laws :func:`feedback` runs (the predictor's is the SIDT law on the prediction)
LAWS = (SIDT_LAW, ZGS_LAW, PI_LAW, PREDICTOR_LAW)


@nb.njit(cache=True, inline="always", error_model="numpy")
def feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
             work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """Controller output from states ``y`` and controller states ``z`` (module docstring)."""
    if ctrl_p[0] == _PI:
        return pi_feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                           work_nm, work_nm2, work_n, work_n2, out)
    if ctrl_p[0] == _ZGS:
        return zgs_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                            work_nm, work_nm2, work_n, work_n2, out)
    return sidt_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                         work_nm, work_nm2, work_n, work_n2, out)


@nb.njit(cache=True, inline="always", error_model="numpy")
def controller_state_rhs(x, z, indptr, indices, weights, ctrl_p, out):  # pragma: no cover
    """Derivative of the controller states ``z`` (n, nz) from the current states ``x``."""
    if ctrl_p[0] == _PI:
        pi_state_rhs(x, z, indptr, indices, weights, ctrl_p, out)

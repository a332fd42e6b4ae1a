"""The ``feedback`` hook the kernels call: dispatch on the controller code ``ctrl_p[0]``.

Signature (all controllers)::

    feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
             work_nm, work_nm2, work_n, work_n2, out) -> int

It writes the inputs ``u_i`` computed from the states ``y`` (shape (n, m), the delayed
states) into ``out`` and returns -1, or the first node index whose ``|g_i(y_i)| <= g_min``.
``work_*`` are scratch arrays of shapes (n, m), (n, m), (n,), (n,); on return
``work_n2`` must hold the input gains ``g_i(y_i)`` (the kernel watches their signs to catch
a gain that crosses zero between two evaluations).
A new controller adds a module with its compiled law and one branch here.
"""

from __future__ import annotations

import numba as nb

from .sidt import sidt_feedback
from .zero_gradient_sum import zgs_feedback

__all__ = ["feedback"]


@nb.njit(cache=True, inline="always", error_model="numpy")
def feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
             work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """Controller output from states ``y`` (see module docstring)."""
    if ctrl_p[0] == 2.0:
        return zgs_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                            work_nm, work_nm2, work_n, work_n2, out)
    return sidt_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                         work_nm, work_nm2, work_n, work_n2, out)

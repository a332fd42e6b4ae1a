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

The member loops of the general kernel are composed with one law's pair of these hooks
(:data:`LAW_HOOKS` for loops that inline them, :data:`CALLED_LAW_HOOKS` for those that call
them; :func:`hooks_for`), so each compiles that law alone; :func:`feedback`
itself, which runs every law by its code, serves the loops for Python callables.

A new law adds a module with its compiled law, its pair in :data:`LAW_HOOKS` and
:data:`CALLED_LAW_HOOKS` (the same pair will do) and a branch in :func:`feedback`; a
controller that runs an existing law (gradient-consensus runs the
SIDT law with eps = 0) adds none.
"""

from __future__ import annotations

import numba as nb

from ..engine.members import compiled_variant
from .pi_consensus import PI_LAW, pi_feedback, pi_state_rhs
from .sidt import SIDT_LAW, sidt_feedback
from .sidt_predictor import PREDICTOR_LAW
from .zero_gradient_sum import ZGS_LAW, zgs_feedback

__all__ = ["feedback", "controller_state_rhs", "LAWS", "LAW_HOOKS", "CALLED_LAW_HOOKS",
           "hooks_for"]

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


@nb.njit(cache=True, inline="always", error_model="numpy")
def sidt_hook(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
              work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """:func:`feedback` for the SIDT law alone (also the predictor's, on its prediction)."""
    return sidt_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                         work_nm, work_nm2, work_n, work_n2, out)


@nb.njit(cache=True, inline="always", error_model="numpy")
def zgs_hook(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
             work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """:func:`feedback` for the zero-gradient-sum law alone."""
    return zgs_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                        work_nm, work_nm2, work_n, work_n2, out)


@nb.njit(cache=True, inline="always", error_model="numpy")
def no_state_rhs(x, z, indptr, indices, weights, ctrl_p, out):  # pragma: no cover - compiled
    """:func:`controller_state_rhs` of a law without controller states (never called)."""


# The same hooks as functions of their own, for the loops that call them instead of
# inlining them (the general kernel's ``members`` loops: their node loops are serial).
# Measured (docs/kernels.md): a loop that calls the SIDT or PI feedback compiles in less
# time and runs the paper's examples faster than one that inlines it, with the same bits;
# the zero-gradient-sum feedback runs faster inlined, so it stays so.

sidt_call = compiled_variant(sidt_hook, "sidt_call", inline="never")
pi_call = compiled_variant(pi_feedback, "pi_call", inline="never")
pi_rhs_call = compiled_variant(pi_state_rhs, "pi_rhs_call", inline="never")


#: each law's (feedback, controller_state_rhs) pair, by law name: inlined into the loop
LAW_HOOKS = {
    SIDT_LAW.name: (sidt_hook, no_state_rhs),
    PREDICTOR_LAW.name: (sidt_hook, no_state_rhs),
    ZGS_LAW.name: (zgs_hook, no_state_rhs),
    PI_LAW.name: (pi_feedback, pi_state_rhs),
}

#: the same for loops with serial node loops (the functions they call, or inline)
CALLED_LAW_HOOKS = {
    SIDT_LAW.name: (sidt_call, no_state_rhs),
    PREDICTOR_LAW.name: (sidt_call, no_state_rhs),
    ZGS_LAW.name: (zgs_hook, no_state_rhs),
    PI_LAW.name: (pi_call, pi_rhs_call),
}


def hooks_for(law, called: bool = False) -> dict:
    """The replacements that compose a general-kernel loop for ``law`` (a variant of a law
    runs its base law's hooks): ``{feedback: law's feedback, controller_state_rhs: ...}``.

    ``called``: the hooks of :data:`CALLED_LAW_HOOKS`, for a loop whose node loops are
    serial (a parallel loop must inline the law: its ``prange`` loops are the loop's to
    run on the threads).

    Raises
    ------
    KeyError
        For a law none of :data:`LAWS` is the root of (``supports`` refuses it first).
    """
    fb, rhs = (CALLED_LAW_HOOKS if called else LAW_HOOKS)[law.root.name]
    return {feedback: fb, controller_state_rhs: rhs}

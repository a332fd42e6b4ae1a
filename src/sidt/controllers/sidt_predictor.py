"""``sidt-predictor``: the SIDT law fed with a prediction of the current state (predictor
feedback; Krstic, "Delay Compensation for Nonlinear, Adaptive, and PDE Systems",
Birkhauser 2009, and Artstein's model reduction).

Unlike SIDT this controller **knows the delay d**.  The input applied at time t was
computed at ``t - d`` from the state then, ``x(t - d)``, and from the inputs already sent
and still in flight, the applied inputs ``xi(s)`` for ``s`` in ``[t - d, t)``.  It predicts::

    xhat(t) = x(t - d) + int_{t-d}^{t} f(xhat(s)) + g(xhat(s)) xi(s) ds

with the nominal model (the plant itself), and applies the SIDT law to the prediction::

    xi(t) = g(xhat)^-1 (ubar(xhat) - f(xhat))        (ubar: the SIDT law, :mod:`sidt.controllers.sidt`)

With an exact model and an exact integral, ``xhat(t) = x(t)`` once ``t >= d`` and the
closed loop is the delay-free SIDT loop: the predictor shows what knowing d would buy, an
upper reference rather than a competitor.

Numerics (what sidt computes).  Once ``t >= d`` every input in ``[t - d, t)`` was really
applied, and replaying the model over that interval with the simulation's own method, step
and stored stage inputs reproduces the simulated stage state bit for bit (the model *is*
the plant).  sidt therefore takes the stage state itself as the prediction there, O(1)
instead of O(d / dt) per evaluation, and evaluates the law at every stage (the law now
depends on the stage state, not only on the delayed time).  Before ``t = d`` the
prediction starts from the history, which is not a model trajectory: it is integrated by
explicit Euler on the grid, ``K = d / dt`` substeps (d must be a multiple of dt), with the
inputs applied since t = 0 (the half-step ones for rk4) and zero input before t = 0
(nothing was applied before the start).  With ``history_input = "zero"`` no input is
applied before ``t = d`` and the prediction is not needed there.  The test suite checks
the law against an explicit full-history replay (Euler) and the ``t >= d`` loop against the
delay-free loop started at ``x(d)`` (all methods).  Constant input delays only (no delay
models, no per-node delays); a model mismatch is not modelled.
"""

from __future__ import annotations

import numba as nb

from .._model_hooks import plant_f, plant_g
from .base import Declaration, Law, controller
from .sidt import SIDT, SIDT_GAINS

__all__ = ["SIDTPredictor", "PREDICTOR_LAW", "predict_state"]

#: the SIDT law fed with the prediction (:func:`predict_state` before t = d)
PREDICTOR_LAW = Law("sidt-predictor", 4.0)


@controller(Declaration(
    "sidt-predictor", PREDICTOR_LAW, SIDT_GAINS, ("theta", "eps", "k0", "sigma", "switch"),
    per_node_delays=False, delay_models=False, delay_on_grid=True))
class SIDTPredictor(SIDT):
    """Gains of the predictor-fed SIDT law (the same gains as :class:`sidt.SIDT`)."""


@nb.njit(cache=True, inline="always", error_model="numpy")
def predict_state(y, ring_u, RU, t_half, K, h, plant_p, work_nm, work_n, out):  # pragma: no cover
    """(Used for t < d.)  Euler prediction of x at half-step index ``t_half`` (time ``t_half / 2`` steps)
    from ``y = x(t - d)`` over ``K`` steps, with the applied inputs stored by half-step
    index in the ring ``ring_u`` (``RU`` slots; negative times: zero input)."""
    n, m = y.shape
    for i in range(n):
        for k in range(m):
            out[i, k] = y[i, k]
    for l in range(K):
        hs = t_half - 2 * K + 2 * l  # half-step index of the substep's left end
        plant_f(out, plant_p, work_nm)
        plant_g(out, plant_p, work_n)
        if hs >= 0:
            su = (hs % RU + RU) % RU
            for i in range(n):
                gi = work_n[i]
                for k in range(m):
                    out[i, k] += h * (work_nm[i, k] + gi * ring_u[su, i, k])
        else:
            for i in range(n):
                for k in range(m):
                    out[i, k] += h * work_nm[i, k]

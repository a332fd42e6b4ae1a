"""Heterogeneous delays: a delay per node's actuator and per edge's communication.

Node i's controller computes at time ``t' = t - d_i`` (``d_i``: its actuator delay, so the
input applied at t was computed then) from

* its own state ``y_i = x_i(t - d_i)``,
* each neighbour's state and gradient term received over the edge ``j -> i`` with the
  communication delay ``tau_ij``: ``y_ij = x_j(t - d_i - tau_ij)`` and
  ``ueta_j(t - d_i - tau_ij) = -k0 grad phi_j(y_ij)``,

so the SIDT law of node i reads::

    u_i = g_i(y_i)^-1 ( theta sum_j a_ij (y_ij - y_i)
                        + eps sum_j (||ueta_i|| + ||ueta_ij||) S(y_ij - y_i)
                        - k0 grad phi_i(y_i) - f_i(y_i) )

A node's own value is as fresh as its actuator delay allows; its neighbours' values are
older by the edge delays.  The two models coincide exactly when every ``tau_ij = 0`` and
every ``d_i = d``: that is the paper's input delay d (tested bit for bit... to rounding).
Edge delays all equal to ``tau`` with ``d_i = 0`` are *not* an input delay: the own state,
the gradient and the feedback-linearising ``f_i`` are then undelayed.

The baselines read the same signals: zero-gradient-sum ``x_i(t - d_i)`` and
``x_j(t - d_i - tau_ij)`` (its Hessian at the own state), pi-consensus additionally its
controller states ``z_i(t - d_i)`` and ``z_j(t - d_i - tau_ij)`` (``z`` itself integrates the
current states, like the uniform-delay law).

The law is evaluated node by node (O(n + |E|) interpolations of the past per stage), in the
same compiled loop; a zero delay reads the current stage state.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._model_hooks import cost_grad, cost_hess_row, plant_f, plant_g
from ..controllers.sidt import edge_term, gradient_term, law_input
from .ring import value_at

@nb.njit(cache=True, inline="always", error_model="numpy")
def _row_at(ring_x, ring_dx, R, j, s, hermite, dx_hist_end, kspec, dx_spec, h, ysj, lag,
            out):  # pragma: no cover
    """x_j at time s (steps): the stage state if the lag is 0, else :func:`value_at` with the
    left derivative ``dx_spec[j]`` at index ``kspec[j]``, where x_j' jumps (zero history
    input: u_j switches on at t = d_j)."""
    m = out.shape[1]
    if lag == 0.0:
        for k in range(m):
            out[0, k] = ysj[j, k]
        return
    for k in range(m):
        out[0, k] = value_at(ring_x, ring_dx, R, j, k, s, hermite, dx_hist_end, kspec[j],
                             dx_spec, h)


@nb.njit(cache=True, error_model="numpy")
def hetero_feedback(ring_x, ring_dx, R, hermite, dx_hist_end, kspec, dx_spec, h, t_steps,
                    right_end, ysj, ring_z, ring_dz, zsj, dz_zero, kspec_none, node_d, edge_d,
                    zero_hist, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                    out):  # pragma: no cover - compiled
    """Controller inputs with per-node actuator and per-edge communication delays (module
    docstring); ``t_steps`` is the stage time in steps.  Returns -1 or a singular node.

    Laws (``ctrl_p[0]``): SIDT / gradient-consensus (0), zero-gradient-sum (2),
    pi-consensus (3), whose controller states ``z`` are read like the states: own
    ``z_i(t - d_i)``, neighbour ``z_j(t - d_i - tau_ij)`` (ring ``ring_z``, stage ``zsj``).

    With the zero history input, ``u_i = 0`` for ``t < d_i``; a stage at the right end of a
    step (``right_end``) landing exactly on ``t = d_i`` takes the left limit 0 (the input
    jumps at the step boundary), as the uniform-delay kernel does."""
    n, m = ysj.shape
    code = ctrl_p[0]
    nz = zsj.shape[1]
    zi = np.empty((1, nz))
    zj = np.empty((1, nz))
    H = np.empty((m, m))
    r = np.empty(m)
    theta = ctrl_p[1]
    eps = ctrl_p[2]
    k0 = ctrl_p[3]
    sigma = ctrl_p[4]
    use_sat = ctrl_p[5] > 0.5
    yi = np.empty((1, m))
    yj = np.empty((1, m))
    gi_ = np.empty((1, m))
    gj_ = np.empty((1, m))
    fi = np.empty((1, m))
    gv = np.empty(1)
    for i in range(n):
        si = t_steps - node_d[i]
        if zero_hist and (si < 0.0 or (right_end and si == 0.0)):
            for k in range(m):
                out[i, k] = 0.0
            continue
        _row_at(ring_x, ring_dx, R, i, si, hermite, dx_hist_end, kspec, dx_spec, h, ysj,
                node_d[i], yi)
        pi_ = plant_p[i:i + 1]
        ci = cost_p[i:i + 1]
        if code == 2.0:  # zero-gradient-sum: gamma H_i(y_i)^-1 sum_j a_ij (y_ij - y_i)
            for k in range(m):
                r[k] = 0.0
            for e in range(indptr[i], indptr[i + 1]):
                j = indices[e]
                lag = node_d[i] + edge_d[e]
                _row_at(ring_x, ring_dx, R, j, t_steps - lag, hermite, dx_hist_end, kspec,
                        dx_spec, h, ysj, lag, yj)
                for k in range(m):
                    r[k] += weights[e] * (yj[0, k] - yi[0, k])
            cost_hess_row(yi, 0, ci, H)
            if m == 1:
                out[i, 0] = theta * r[0] / H[0, 0]
            else:
                sol = np.linalg.solve(H, r)
                for k in range(m):
                    out[i, k] = theta * sol[k]
        elif code == 3.0:  # pi-consensus: -k0 grad - alpha sum a (y_i - y_ij) - sum a (z_i - z_ij)
            _row_at(ring_z, ring_dz, R, i, si, hermite, dz_zero, kspec_none, dz_zero, h, zsj,
                    node_d[i], zi)
            cost_grad(yi, ci, gi_)
            for k in range(m):
                out[i, k] = -k0 * gi_[0, k]
            for e in range(indptr[i], indptr[i + 1]):
                j = indices[e]
                lag = node_d[i] + edge_d[e]
                _row_at(ring_x, ring_dx, R, j, t_steps - lag, hermite, dx_hist_end, kspec,
                        dx_spec, h, ysj, lag, yj)
                _row_at(ring_z, ring_dz, R, j, t_steps - lag, hermite, dz_zero, kspec_none,
                        dz_zero, h, zsj, lag, zj)
                w = weights[e]
                for k in range(m):
                    out[i, k] += theta * w * (yj[0, k] - yi[0, k]) + w * (zj[0, k] - zi[0, k])
        else:  # SIDT (gradient-consensus: eps = 0)
            cost_grad(yi, ci, gi_)
            ni = 0.0
            for k in range(m):
                gi_[0, k] = gradient_term(k0, gi_[0, k])
                ni += gi_[0, k] * gi_[0, k]
            ni = np.sqrt(ni)
            for k in range(m):
                out[i, k] = gi_[0, k]
            for e in range(indptr[i], indptr[i + 1]):
                j = indices[e]
                lag = node_d[i] + edge_d[e]
                _row_at(ring_x, ring_dx, R, j, t_steps - lag, hermite, dx_hist_end, kspec, dx_spec, h,
                        ysj, lag, yj)
                cost_grad(yj, cost_p[j:j + 1], gj_)
                nj = 0.0
                for k in range(m):
                    v = gradient_term(k0, gj_[0, k])
                    nj += v * v
                edge_term(out, i, yi, 0, yj, 0, theta * weights[e], eps * (ni + np.sqrt(nj)),
                          sigma, use_sat)
        plant_g(yi, pi_, gv)
        if not (abs(gv[0]) > g_min):
            return i
        plant_f(yi, pi_, fi)
        for k in range(m):
            out[i, k] = law_input(out[i, k], fi[0, k], gv[0])
    return -1

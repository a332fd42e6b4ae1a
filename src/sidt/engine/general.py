"""The general kernel (numba): explicit RK steps over a ring buffer of the past.

Closed loop integrated here (one batch member at a time)::

    x_i'(t) = f_i(x_i(t)) + g_i(x_i(t)) * xi_i(t),     xi(t) = feedback(x(t - d), z(t - d))
    z_i'(t) = controller_state_rhs(x(t), z(t))

``z`` (n, nz) are the controller's own states (``nz = 0`` for a stateless law such as
SIDT); they live in a second ring buffer next to x and are integrated by the same method.
The predictor law (``sidt-predictor``) also keeps the applied inputs, by half-step, in a
third ring (see :mod:`sidt.controllers.sidt_predictor`).

* ``d = (K + frac) h`` with integer ``K >= 1`` (or ``d = 0``: the feedback then reads the
  stage state itself, the delay-free law).
* The ring buffer holds states (and, for Hermite interpolation, derivatives) at the grid
  indices ``k - K - 1 .. k``; it is filled with the initial history at the start.
* The feedback at a delayed time depends only on that time, so it is computed once per
  distinct delayed time: stages with equal ``c`` share it, and the ``c = 1`` stage of a step
  is reused as the ``c = 0`` stage of the next.  RK4 therefore costs two network passes per
  step, Euler one, Heun one.
* Final-window metrics are accumulated every step (not from the decimated saves), so maxima
  such as the chattering spread are measured on the integration grid.

Nothing in this module allocates per step.  The model and controller are reached through
the hooks ``plant_f, plant_g, cost_values, cost_grad, feedback`` (globals, so the loops are
cached on disk).  :func:`kernel_for` returns the loop composed with the problem's law and
its two families alone (:func:`sidt.controllers._dispatch.hooks_for`,
:func:`sidt._model_hooks.for_families`: a loop compiles only what it runs), or a copy
bound to user callables.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._model_hooks import cost_values, plant_f, plant_g
from ..controllers._dispatch import controller_state_rhs, feedback
from ..controllers.sidt import SIDT_LAW
from ..controllers.sidt_predictor import PREDICTOR_LAW, predict_state
from .members import compiled_variant, run_members
from .ring import _slot, hermite_weights, split_time
from .hetero import hetero_feedback
from .abi import (STATUS_DIVERGED, STATUS_OK, STATUS_SINGULAR, S_EFFORT, S_FAIL_NODE, S_FAIL_STEP,
                  S_LAST_STEP, S_MAX_CONS, S_MAX_UB, S_SAVED, S_STATUS, S_SUM_COST, S_WIN_COUNT)
from .general_kinks import MAX_KINKS, _find_kinks

# the laws' codes in the parameter vector (compile-time constants of the loop)
PREDICTOR_CODE = PREDICTOR_LAW.code
SIDT_CODE = SIDT_LAW.code




@nb.njit(cache=True, inline="always", error_model="numpy")
def _interp(ring_x, ring_dx, R, ka, tau, hermite, dx_hist_end, kspec, dx_spec, h,
            out):  # pragma: no cover
    """Write x(t_ka + tau h) (0 <= tau < 1) into ``out``.

    Hermite interpolation on [ka, ka + 1] uses the stored right derivative at ka and the
    derivative at ka + 1, except at breaking points where x' jumps: at index 0 (history ->
    solution) the history's derivative ``dx_hist_end`` is the left derivative, and at index
    ``kspec`` (t = d in the ``zero`` history-input mode, where u jumps) ``dx_spec``."""
    n, m = out.shape
    sa = _slot(ka, R)
    if tau == 0.0:
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = ring_x[sa, i, k]
        return
    sb = _slot(ka + 1, R)
    if hermite:
        h00, h10, h01, h11 = hermite_weights(tau, h)
        hist_end = ka + 1 == 0  # interval [-1, 0]: use the history's derivative at 0
        spec = ka + 1 == kspec
        for i in nb.prange(n):
            for k in range(m):
                if hist_end:
                    dxb = dx_hist_end[i, k]
                elif spec:
                    dxb = dx_spec[i, k]
                else:
                    dxb = ring_dx[sb, i, k]
                out[i, k] = (h00 * ring_x[sa, i, k] + h10 * ring_dx[sa, i, k]
                             + h01 * ring_x[sb, i, k] + h11 * dxb)
    else:
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = (1.0 - tau) * ring_x[sa, i, k] + tau * ring_x[sb, i, k]

# Build-time constants of the member loop's variants (sidt.engine.members.compiled_variant):
# the kinks = "locate" machinery, per-node / per-edge delays and the predictor law are
# compiled only into the variants that run them (each is a large share of the compile).
_KINKS = True
_HETERO = True
_PRED = True

@nb.njit(cache=True, error_model="numpy")
def _stop_singular(stats, t_steps, node, state, last_x, ptr):  # pragma: no cover
    """Record a singular input gain at node ``node``, time ``t_steps`` (in steps)."""
    stats[S_STATUS] = STATUS_SINGULAR
    stats[S_FAIL_STEP] = t_steps
    stats[S_FAIL_NODE] = node
    for i in range(state.shape[0]):
        for k in range(state.shape[1]):
            last_x[i, k] = state[i, k]
    stats[S_SAVED] = ptr


@nb.njit(cache=True, inline="always", error_model="numpy")
def _g_sign_change(g_vals, gsign):  # pragma: no cover
    """Record the signs of the gains just evaluated; return the first node whose sign
    flipped since the previous evaluation (g crossed zero between samples), else -1."""
    bad = -1
    for i in range(g_vals.shape[0]):
        sg = 1.0 if g_vals[i] > 0.0 else -1.0
        if gsign[i] != 0.0 and sg != gsign[i] and bad < 0:
            bad = i
        gsign[i] = sg
    return bad


@nb.njit(cache=True, error_model="numpy")
def _accumulate(x, cost_p, xstar, win_min, win_max, win_mean_sum, stats, mean_buf,
                cost_buf):  # pragma: no cover
    n, m = x.shape
    cost_values(x, cost_p, cost_buf)
    for k in range(m):
        s = 0.0
        for i in range(n):
            s += x[i, k]
        mean_buf[k] = s / n
        win_mean_sum[k] += mean_buf[k]
    cost = 0.0
    for i in range(n):
        ce = 0.0
        ub = 0.0
        for k in range(m):
            v = x[i, k]
            if v < win_min[i, k]:
                win_min[i, k] = v
            if v > win_max[i, k]:
                win_max[i, k] = v
            e = v - mean_buf[k]
            ce += e * e
            u = v - xstar[k]
            ub += u * u
        ce = np.sqrt(ce)
        ub = np.sqrt(ub)
        if ce > stats[S_MAX_CONS]:
            stats[S_MAX_CONS] = ce
        if ub > stats[S_MAX_UB]:
            stats[S_MAX_UB] = ub
        cost += cost_buf[i]
    stats[S_SUM_COST] += cost
    stats[S_WIN_COUNT] += 1.0


@nb.njit(cache=True, error_model="numpy")
def _start_outputs(x, save_steps, out_x, win_start, cost_p, xstar, win_min, win_max,
                   win_mean_sum, stats, mean_buf, cost_buf):  # pragma: no cover
    """A member loop's outputs at t = 0: the saved state if step 0 is saved, the final
    window's sums if it starts at 0, status OK; returns the next save index."""
    ptr = 0
    if save_steps.shape[0] > 0 and save_steps[0] == 0:
        n, m = x.shape
        for i in range(n):
            for k in range(m):
                out_x[0, i, k] = x[i, k]
        ptr = 1
    if win_start == 0:
        _accumulate(x, cost_p, xstar, win_min, win_max, win_mean_sum, stats, mean_buf, cost_buf)
    stats[S_STATUS] = STATUS_OK
    stats[S_LAST_STEP] = 0
    return ptr


@nb.njit(cache=True, error_model="numpy")
def _run_member(x0, z0, hist_x, hist_dx, dx_hist_end, indptr, indices, weights,
                plant_p, cost_p, ctrl_p, g_min, A, bw, cs, hermite, h, nsteps, K, frac,
                s_tab, use_tab, node_d, edge_d, hetero, zero_hist, locate, save_steps, win_start,
                blowup, xstar, out_x, last_x, win_min, win_max, win_mean_sum, stats):  # pragma: no cover
    n, m = x0.shape
    nz = z0.shape[1]
    ns = cs.shape[0]
    delayed = K > 0
    R = K + 3
    H = hist_x.shape[0]
    ring_x = np.empty((R, n, m))
    ring_dx = np.empty((R if hermite else 1, n, m))
    # controller states: constant z0 before t = 0 (derivative 0)
    ring_z = np.empty((R, n, nz))
    ring_dz = np.zeros((R if hermite else 1, n, nz))
    dz_zero = np.zeros((n, nz))
    for idx in range(-(K + 1), 1):
        s = _slot(idx, R)
        hi = H - 1 + idx if H > 1 else 0  # H == 1: a constant history, one sample
        for i in range(n):
            for k in range(m):
                ring_x[s, i, k] = hist_x[hi, i, k]
                if hermite:
                    ring_dx[s, i, k] = hist_dx[hi, i, k]
            for k in range(nz):
                ring_z[s, i, k] = z0[i, k]
    # the current state is the ring's newest slot (x(0) = the history at s = 0): no copies
    x = ring_x[_slot(0, R)]
    z = ring_z[_slot(0, R)]
    kz = np.empty((ns, n, nz))
    zs = np.empty((n, nz))
    zd = np.empty((n, nz))
    # predictor feedback: the applied inputs by half-step index over the last d (+ margin)
    if (hetero and not _HETERO) or (ctrl_p[0] == PREDICTOR_CODE and not _PRED):
        raise ValueError("sidt: this member loop variant does not run per-node delays or "
                         "the predictor law (member_loop_name chooses the one that does)")
    pred = ctrl_p[0] == PREDICTOR_CODE and delayed
    RU = 2 * K + 4 if pred else 1
    ring_u = np.zeros((RU, n, m))
    yp = np.empty((n, m) if pred else (1, m))
    # located kinks: substep fractions of the step, and the substep states
    # (d >= dt, i.e. not d = 0: the delayed interval of a step is stored when it starts)
    locate = locate and K >= 1 and not hetero and not use_tab and ctrl_p[0] == SIDT_CODE
    thetas = np.empty(MAX_KINKS + 2)
    xsub = np.empty((n, m) if locate else (1, m))
    zsub = np.empty((n, nz) if locate else (1, nz))
    kink_y = np.empty((1, m))
    kink_g = np.empty((1, m))
    kink_cache = np.empty(indices.shape[0] * m + n if locate else 1)  # >= the functions' count
    have_kinks = False
    ks = np.empty((ns, n, m))
    xis = np.zeros((ns + 1, n, m))  # index ns: carry from the previous step's c == 1 stage
    src = np.empty(ns, dtype=np.int64)
    ys = np.empty((n, m))
    yd = np.empty((n, m))
    work_nm = np.empty((n, m))
    work_nm2 = np.empty((n, m))
    work_n = np.empty(n)
    work_n2 = np.empty(n)
    cost_buf = np.empty(n)
    mean_buf = np.empty(m)
    # zero history input with d on the grid: x' jumps at t = d (u switches on); keep the
    # left derivative there, f(x(d)) (u = 0 just before d), for Hermite interpolation.
    kspec = K if (zero_hist and delayed and frac == 0.0 and not use_tab) else -(K + 5)
    # the same per node for per-node delays: x_i' jumps at t = d_i (when d_i is on the grid)
    kspec_n = np.full(n, -(K + 5), dtype=np.int64)
    spec_any = False
    if _HETERO and hetero and zero_hist and hermite:
        for i in range(n):
            di = node_d[i]
            if di > 0.0 and di == np.floor(di):
                kspec_n[i] = int(di)
                spec_any = True
    dx_spec_n = np.zeros((n, m))
    kspec_none = np.full(n, -(K + 5), dtype=np.int64)  # z' never jumps
    dx_spec = np.zeros((n, m))
    # sign of g_i at the last feedback evaluation: a sign change means g crossed zero
    gsign = np.zeros(n)
    have_carry = False
    carry_invalid = False
    carry_s = 0.0
    carry_stage = -1
    for j in range(ns):
        if cs[j] == 1.0:
            carry_stage = j

    nsave = save_steps.shape[0]
    ptr = _start_outputs(x, save_steps, out_x, win_start, cost_p, xstar, win_min, win_max,
                         win_mean_sum, stats, mean_buf, cost_buf)

    for step in range(nsteps):
        x = ring_x[_slot(step, R)]
        z = ring_z[_slot(step, R)]
        s1 = _slot(step + 1, R)
        # substeps: [0, 1] unless kinks of the law are located inside the step (also while
        # the law reads the initial history; with the zero history input it is 0 there)
        nsub = 1
        if _KINKS:  # (a build-time constant: the variants without it do not compile this)
            if locate and (step - K - frac >= 0.0 or not zero_hist):
                nsub = _find_kinks(ring_x, ring_dx, R, hermite, dx_hist_end, kspec, dx_spec, h,
                                   step - K - frac, indptr, indices, cost_p, ctrl_p, kink_y,
                                   kink_g, kink_cache, have_kinks, thetas)
                have_kinks = True
        for sub in range(nsub):
            th0 = thetas[sub] if nsub > 1 else 0.0
            th1 = thetas[sub + 1] if nsub > 1 else 1.0
            hq = (th1 - th0) * h if nsub > 1 else h
            last = sub == nsub - 1
            xb = x if sub == 0 else xsub
            zb = z if sub == 0 else zsub
            for j in range(ns):
                # stage state (the first stage is the state itself)
                if j == 0:
                    ysj = xb
                    zsj = zb
                else:
                    for i in nb.prange(n):
                        for k in range(m):
                            acc = xb[i, k]
                            for l in range(j):
                                a = A[j, l]
                                if a != 0.0:
                                    acc += hq * a * ks[l, i, k]
                            ys[i, k] = acc
                        for k in range(nz):
                            acc = zb[i, k]
                            for l in range(j):
                                a = A[j, l]
                                if a != 0.0:
                                    acc += hq * a * kz[l, i, k]
                            zs[i, k] = acc
                    ysj = ys
                    zsj = zs
                # feedback at the delayed time of this stage: the law is evaluated once,
                # below, at the states yfb, zfb of time tfb (in steps), unless the input is
                # shared with an earlier stage, zero, or the per-node-delay law's (one call
                # site: the law is inlined, so each call site costs its compile time)
                law = False
                record_u = False
                yfb = ysj
                zfb = zsj
                tfb = 0.0
                if _HETERO and hetero:  # per-node actuator / per-edge communication delays
                    bad = hetero_feedback(ring_x, ring_dx, R, hermite, dx_hist_end, kspec_n,
                                          dx_spec_n, h, step + cs[j], cs[j] > 0.0, ysj, ring_z,
                                          ring_dz, zsj, dz_zero, kspec_none, node_d, edge_d,
                                          zero_hist, indptr, indices, weights, plant_p, cost_p,
                                          ctrl_p, g_min, xis[j])
                    if bad >= 0:
                        _stop_singular(stats, step + cs[j] - node_d[bad], bad, ysj, last_x, ptr)
                        return
                    xi = xis[j]
                elif delayed and not (pred and step + cs[j] >= K):
                    src[j] = j
                    if pred:
                        pass  # the predictor's law depends on the stage state: nothing is shared
                    elif cs[j] == 0.0 and have_carry and (not use_tab or s_tab[step, j] == carry_s):
                        src[j] = ns
                    else:
                        for l in range(j):
                            if cs[l] == cs[j]:
                                src[j] = src[l]
                                break
                    if src[j] == j:
                        if use_tab:  # delay model: the delayed time (in steps) is tabulated
                            ka, tau = split_time(s_tab[step, j])
                        elif locate:  # a substep: the delayed time of the stage, in steps
                            ka, tau = split_time(step + th0 + cs[j] * (th1 - th0) - K - frac)
                        else:
                            q = cs[j] - frac
                            if q >= 0.0:
                                ka = step - K
                                tau = q
                                if tau >= 1.0:
                                    ka += 1
                                    tau = 0.0
                            else:
                                ka = step - K - 1
                                tau = 1.0 + q
                        # zero history input: u = 0 for t < d, then the feedback.  A stage at the
                        # right end of a step (c > 0) that lands exactly on t = d takes the left
                        # limit (0): the input jumps at the step boundary, not inside the step.
                        left = cs[j] > 0.0 and ka == 0 and tau == 0.0
                        if zero_hist and (ka < 0 or left):
                            if left and j == carry_stage:
                                carry_invalid = True
                            for i in range(n):
                                for k in range(m):
                                    xis[j, i, k] = 0.0
                        else:
                            if tau == 0.0:  # on the grid: read the ring slot in place
                                ydj = ring_x[_slot(ka, R)]
                                zdj = ring_z[_slot(ka, R)]
                            else:
                                _interp(ring_x, ring_dx, R, ka, tau, hermite, dx_hist_end, kspec,
                                        dx_spec, h, yd)
                                ydj = yd
                                if nz > 0:  # z' is continuous: no breaking point but t = 0
                                    _interp(ring_z, ring_dz, R, ka, tau, hermite, dz_zero, -(K + 5),
                                            dz_zero, h, zd)
                                zdj = zd
                            if _PRED and pred:  # t < d: the law sees the prediction from the history
                                predict_state(ydj, ring_u, RU, int(round(2.0 * (step + cs[j]))), K,
                                              h, plant_p, work_nm, work_n, yp)
                                ydj = yp
                            law = True
                            yfb = ydj
                            zfb = zdj
                            tfb = ka + tau
                        record_u = pred  # (the input applied at this stage time)
                    xi = xis[src[j]]
                else:  # d = 0, or the predictor once t >= d (its prediction is the stage state)
                    law = True
                    tfb = step + th0 + cs[j] * (th1 - th0)
                    xi = xis[j]
                if law:
                    bad = feedback(yfb, zfb, indptr, indices, weights, plant_p, cost_p, ctrl_p,
                                   g_min, work_nm, work_nm2, work_n, work_n2, xis[j])
                    if bad < 0:
                        bad = _g_sign_change(work_n2, gsign)
                    if bad >= 0:
                        _stop_singular(stats, tfb, bad, yfb, last_x, ptr)
                        return
                if record_u:
                    su = _slot(int(round(2.0 * (step + cs[j]))), RU)
                    for i in range(n):
                        for k in range(m):
                            ring_u[su, i, k] = xis[j, i, k]
                # control effort: the integral of sum_i ||u_i||^2 with the method's weights
                eff = 0.0
                for i in range(n):
                    for k in range(m):
                        eff += xi[i, k] * xi[i, k]
                stats[S_EFFORT] += hq * bw[j] * eff
                # stage derivative
                kj = ks[j]
                plant_f(ysj, plant_p, kj)
                plant_g(ysj, plant_p, work_n2)
                for i in nb.prange(n):
                    gi = work_n2[i]
                    for k in range(m):
                        kj[i, k] += gi * xi[i, k]
                if nz > 0:
                    controller_state_rhs(ysj, zsj, indptr, indices, weights, ctrl_p, kz[j])
                if j == 0 and sub == 0 and hermite:
                    s0 = _slot(step, R)
                    for i in nb.prange(n):
                        for k in range(m):
                            ring_dx[s0, i, k] = ks[0, i, k]
                        for k in range(nz):
                            ring_dz[s0, i, k] = kz[0, i, k]
            # combine (into the ring slot at the last substep: it held x(t - d - 2h), no longer read)
            xnew = ring_x[s1] if last else xsub
            nbad = 0
            for i in nb.prange(n):
                for k in range(m):
                    acc = xb[i, k]
                    for j in range(ns):
                        acc += hq * bw[j] * ks[j, i, k]
                    xnew[i, k] = acc
                    if not (abs(acc) <= blowup):
                        nbad += 1
            znew = ring_z[s1] if last else zsub
            for i in range(n):
                for k in range(nz):
                    acc = zb[i, k]
                    for j in range(ns):
                        acc += hq * bw[j] * kz[j, i, k]
                    znew[i, k] = acc
                    if not (abs(acc) <= blowup):
                        nbad += 1
            if nbad > 0:
                stats[S_STATUS] = STATUS_DIVERGED
                stats[S_FAIL_STEP] = step + 1
                for i in range(n):
                    for k in range(m):
                        last_x[i, k] = x[i, k]
                stats[S_LAST_STEP] = step
                stats[S_SAVED] = ptr
                return
            if delayed and not hetero and not pred and carry_stage >= 0:
                c_src = src[carry_stage]
                if c_src != ns:
                    for i in range(n):
                        for k in range(m):
                            xis[ns, i, k] = xis[c_src, i, k]
                have_carry = not carry_invalid
                carry_invalid = False
                if use_tab:
                    carry_s = s_tab[step, carry_stage]
        x = ring_x[s1]
        if step + 1 == kspec and hermite:
            plant_f(x, plant_p, dx_spec)
        if spec_any:
            for i in range(n):
                if kspec_n[i] == step + 1:  # left derivative: f_i(x_i(d_i)), u_i = 0 before
                    plant_f(x, plant_p, work_nm)
                    for k in range(m):
                        dx_spec_n[i, k] = work_nm[i, k]
        if ptr < nsave and save_steps[ptr] == step + 1:
            for i in range(n):
                for k in range(m):
                    out_x[ptr, i, k] = x[i, k]
            ptr += 1
        if step + 1 >= win_start:
            _accumulate(x, cost_p, xstar, win_min, win_max, win_mean_sum, stats, mean_buf, cost_buf)
    for i in range(n):
        for k in range(m):
            last_x[i, k] = x[i, k]
    stats[S_LAST_STEP] = nsteps
    stats[S_SAVED] = ptr


@nb.njit(cache=True, error_model="numpy")
def eval_feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min, out):  # pragma: no cover
    """The controller output for states ``y`` (n, m) and controller states ``z`` (n, nz),
    written into ``out``; returns -1 or the index of a node with a singular input gain."""
    n, m = y.shape
    return feedback(y, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                    np.empty((n, m)), np.empty((n, m)), np.empty(n), np.empty(n), out)


# The reads of the past and the per-node-delay law as the ``members`` loops call them, not
# inlined (the ``nodes`` loops inline them: their node loops are theirs to run on the
# threads).  What a member loop inlines is chosen by measurement: the members loops that
# call these, _accumulate, _stop_singular and the SIDT and PI laws' feedback
# (:func:`sidt.controllers._dispatch.hooks_for`) compile in about two thirds of the time and
# run the paper's examples faster than the loops with all of them inlined (the same bits;
# benchmarks/bench_compile.py, docs/kernels.md).
_interp_called = compiled_variant(_interp, "_interp_called", inline="never")
_hetero_called = compiled_variant(hetero_feedback, "hetero_feedback_called", inline="never")

# The compiled member loops (see sidt.engine.members): ``members`` loops run serially over their
# nodes, members on threads; ``nodes`` loops run one member at a time with their node loops
# (``prange``) on numba's threads.  ``plain`` loops run a uniform delay and a law without
# prediction; ``kinks`` loops add the kinks = "locate" machinery (``_find_kinks``), ``full``
# loops per-node / per-edge delays and the predictor law (kinks are located only for a
# uniform delay and the SIDT law).  Each loop is composed with its law's feedback
# (:func:`kernel_for`), so it compiles that law alone.
_run_member_plain = compiled_variant(_run_member, "_run_member_plain", _KINKS=False,
                                     _HETERO=False, _PRED=False, _interp=_interp_called)
_run_member_kinks = compiled_variant(_run_member, "_run_member_kinks", _HETERO=False,
                                     _PRED=False, _interp=_interp_called)
_run_member_full = compiled_variant(_run_member, "_run_member_full", _KINKS=False,
                                    _interp=_interp_called, hetero_feedback=_hetero_called)
_run_member_nodes = compiled_variant(_run_member, "_run_member_nodes", parallel=True,
                                     _KINKS=False, _HETERO=False, _PRED=False)
_run_member_nodes_kinks = compiled_variant(_run_member, "_run_member_nodes_kinks",
                                           parallel=True, _HETERO=False, _PRED=False)
_run_member_nodes_full = compiled_variant(_run_member, "_run_member_nodes_full", parallel=True,
                                          _KINKS=False)

def run_batch(loop, threads, x0, z0, hist_x, hist_dx, dx_hist_end, indptr, indices, weights,
              plant_p, cost_p, ctrl_p, g_min, A, bw, cs, hermite, h, nsteps, K, frac,
              s_tab, use_tab, node_d, edge_d, hetero, zero_hist, locate, save_steps, win_start,
              blowup, xstar, out_x, last_x, win_min, win_max, win_mean_sum, stats):
    """Advance every batch member ``b`` with the compiled member ``loop``, on up to
    ``threads`` threads (see :func:`sidt.engine.members.run_members`).

    Arrays with a leading batch axis: ``x0, z0, hist_x, hist_dx, dx_hist_end, cost_p, ctrl_p,
    K, frac, s_tab, use_tab, node_d, edge_d, hetero, xstar, last_x, win_min, win_max,
    win_mean_sum, stats``; ``out_x`` is (save, batch, node, dim), each member's block
    ``out_x[:, b]`` C-contiguous (one compiled signature for every batch size).  Each
    member writes only its own slices, so the result does not depend on ``threads``.
    Returns the seconds spent compiling ``loop`` (or loading it from the cache) before the
    first member ran (:func:`sidt.engine.members.run_members`).
    """
    def member(b: int) -> tuple:
        return (x0[b], z0[b], hist_x[b], hist_dx[b], dx_hist_end[b], indptr, indices, weights,
                plant_p, cost_p[b], ctrl_p[b], g_min, A, bw, cs, hermite, h, nsteps, K[b],
                frac[b], s_tab[b], use_tab[b], node_d[b], edge_d[b], hetero[b], zero_hist,
                locate, save_steps, win_start, blowup, xstar[b], out_x[:, b], last_x[b],
                win_min[b], win_max[b], win_mean_sum[b], stats[b])

    return run_members(loop, member, x0.shape[0], threads)


# (which loop runs a batch, composed with what: sidt.engine.general_loops)
from .general_loops import (ADAPTIVE_LOOP, ADAPTIVE_NODES_LOOP, kernel_for, member_loop_name,  # noqa: E402,F401
                            needs_full_loop,
                            supports)

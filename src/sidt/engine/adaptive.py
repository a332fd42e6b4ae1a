"""The error-controlled loop: Bogacki-Shampine 3(2) with step-size control on the general
kernel's model and law hooks (``method="bs23"``, :class:`sidt.integrators.BS23`).

Closed loop, as in :mod:`sidt.engine.general`::

    x_i'(t) = f_i(x_i(t)) + g_i(x_i(t)) * xi_i(t),     xi(t) = feedback(x(t - d))

How a run goes
--------------
* **Steps.**  Each step takes the third-order solution of the pair; the embedded
  second-order one gives the error estimate ``h * sum_j b_err[j] k_j``, measured in the
  root-mean-square norm of ``err / (atol + rtol * max(|x|, |x_new|))`` over every node and
  component, as ``scipy.integrate.solve_ivp`` does.  A step is accepted when that norm is
  at most 1; the next step is ``0.9 * norm^(-1/3)`` times this one, within [0.2, 10] (no
  growth right after a rejection).  The first trial step is ``dt``.
* **The past** is stored as the accepted points (time, state, left and right
  derivative) over the last ``d``, in a ring that grows when steps get shorter (its
  memory: three states per step taken within ``d``); a delayed value is the cubic Hermite
  interpolant of the interval that contains it, the pair's own dense output.  Before
  t = 0 it is the initial history's samples on the ``dt`` grid, read as the general kernel
  reads them (the history's derivative at 0 is the left one).
* **Breaking points.**  Steps are at most ``d`` long, so every delayed value lies in the
  stored past, and they land on ``d, 2d, 3d``, where the derivative jumps that start at
  t = 0 (a history whose slope differs from the solution's; with the zero history input
  the input itself switches on at d) reach the solution.  At a landing on ``t = d`` with
  the zero history input the last stage takes the left limit (u = 0) and the next step
  its own first stage (the feedback), as the fixed-step kernel does.
* **Outputs on the ``dt`` grid.**  Saved states and the final-window metrics are sampled
  at the multiples of ``dt`` from each accepted step's Hermite interpolant, so they mean
  what they mean for the fixed-step methods; the control effort is integrated with the
  pair's weights over the accepted steps.
* **Failures.**  A blown-up or non-finite trial step is rejected (the step shrinks); a
  state past ``blowup`` in an accepted step stops the run as diverged at that step's end,
  a singular input gain as singular, and a step size that falls below
  ``STEP_FLOOR * max(1, t_end)`` as diverged with that reason (``stats[S_FAIL_NODE] = -2``).
* **Threads.**  ``_run_member_adaptive`` runs each member on one thread (the members on
  threads); ``_run_member_nodes_adaptive`` (``parallel="nodes"``) one member at a time,
  its node loops on numba's threads.  The sums over the nodes (the error norm, the
  effort) go block by block (:data:`BLOCK` nodes), so both loops give the same bits on
  any number of threads.

It runs a constant delay (or d = 0), laws without controller states and without
prediction; :func:`reason` says why anything else is refused.  ``counts`` receives the
accepted and rejected steps and the right-hand-side evaluations.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._model_hooks import plant_f, plant_g
from ..controllers._dispatch import feedback
from .abi import (STATUS_DIVERGED, S_EFFORT, S_FAIL_NODE, S_FAIL_STEP, S_LAST_STEP, S_SAVED,
                  S_STATUS)
from .general import _accumulate, _g_sign_change, _start_outputs, _stop_singular
from .members import compiled_variant, run_members
from .ring import hermite_weights, split_time

__all__ = ["reason", "run_batch", "FAIL_STEP_SIZE", "STEP_FLOOR", "COUNTS"]

#: ``stats[S_FAIL_NODE]`` of a run stopped because the step size fell below its floor
FAIL_STEP_SIZE = -2.0
#: the floor of the step size, relative to max(1, t_end)
STEP_FLOOR = 1e-12
#: the columns of ``counts``: accepted steps, rejected steps, right-hand-side evaluations
COUNTS = ("steps_accepted", "steps_rejected", "rhs_evaluations")

# the pair's tableau (sidt.integrators.BS23), as literals the compiler folds
_A21 = 0.5
_A32 = 0.75
_B1, _B2, _B3 = 2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0
_E1, _E2, _E3, _E4 = 2.0 / 9.0 - 7.0 / 24.0, 1.0 / 3.0 - 0.25, 4.0 / 9.0 - 1.0 / 3.0, -0.125
#: breaking points the steps land on: d, 2d, 3d
_BREAKS = 3
#: nodes per block of the error norm's and the effort's sums (their order on any number of
#: threads)
BLOCK = 1024


def reason(problems, opts, use_tab, hetero, nz: int) -> str | None:
    """Why the ``bs23`` loop cannot run this batch, or None when it can."""
    from ..controllers.sidt_predictor import PREDICTOR_LAW

    if opts.kinks == "locate":
        return ("kinks = 'locate' is for the fixed-step methods (the error control of bs23 "
                "shortens its steps at the law's corners itself): use kinks = 'step'")
    if use_tab.any() or hetero.any():
        return ("bs23 runs one constant delay (or d = 0), not delay models or per-node / "
                "per-edge delays: use a fixed-step method (rk4)")
    if problems[0].controller.law.root is PREDICTOR_LAW:
        return "bs23 does not run the predictor law: use a fixed-step method (rk4)"
    if nz > 0:
        return (f"bs23 runs laws without controller states; {problems[0].controller.name!r} "
                "has its own: use a fixed-step method (rk4)")
    return None


@nb.njit(cache=True, error_model="numpy")
def _stop_diverged(stats, t_fail, t_last, why, x, last_x, ptr):  # pragma: no cover
    """Record a divergence at ``t_fail`` (in dt), the last finite state ``x`` at ``t_last``;
    ``why``: -1, or :data:`FAIL_STEP_SIZE` when the step size fell below its floor."""
    stats[S_STATUS] = STATUS_DIVERGED
    stats[S_FAIL_STEP] = t_fail
    stats[S_FAIL_NODE] = why
    stats[S_LAST_STEP] = t_last
    stats[S_SAVED] = ptr
    for i in range(x.shape[0]):
        for k in range(x.shape[1]):
            last_x[i, k] = x[i, k]


@nb.njit(cache=True, error_model="numpy")
def _grow(pt_t, pt_x, pt_fl, pt_fr, first, count):  # pragma: no cover
    """The point store with twice the capacity, its points in order from index 0."""
    C = pt_t.shape[0]
    n, m = pt_x.shape[1], pt_x.shape[2]
    nt = np.empty(2 * C)
    nx = np.empty((2 * C, n, m))
    nfl = np.empty((2 * C, n, m))
    nfr = np.empty((2 * C, n, m))
    for q in range(count):
        s = (first + q) % C
        nt[q] = pt_t[s]
        for i in range(n):
            for k in range(m):
                nx[q, i, k] = pt_x[s, i, k]
                nfl[q, i, k] = pt_fl[s, i, k]
                nfr[q, i, k] = pt_fr[s, i, k]
    return nt, nx, nfl, nfr


@nb.njit(cache=True, error_model="numpy")
def _history(hist_x, hist_dx, dx_hist_end, dt, tau, out):  # pragma: no cover
    """Write the initial history at ``tau < 0`` into ``out``, read as the general kernel
    reads it: its samples on the ``dt`` grid (the last at t = 0; one sample: a constant),
    cubic Hermite between them with the history's derivative at 0 as the left one."""
    n, m = out.shape
    H = hist_x.shape[0]
    ka, frac = split_time(tau / dt)
    if H == 1 or frac == 0.0:
        ha = H - 1 + ka if H > 1 else 0
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = hist_x[ha, i, k]
        return
    ha = H - 1 + ka
    h00, h10, h01, h11 = hermite_weights(frac, dt)
    for i in nb.prange(n):
        for k in range(m):
            dxb = dx_hist_end[i, k] if ka + 1 == 0 else hist_dx[ha + 1, i, k]
            out[i, k] = (h00 * hist_x[ha, i, k] + h10 * hist_dx[ha, i, k]
                         + h01 * hist_x[ha + 1, i, k] + h11 * dxb)


@nb.njit(cache=True, error_model="numpy")
def _past(pt_t, pt_x, pt_fl, pt_fr, first, count, tau, out):  # pragma: no cover
    """Write x(tau) (``tau`` >= the first point's time) from the stored points into
    ``out``: the point itself at its time, else the cubic Hermite interpolant of the
    interval that contains ``tau``."""
    C = pt_t.shape[0]
    lo = 0
    hi = count - 1
    if tau >= pt_t[(first + hi) % C]:
        lo = hi
    else:  # the last point at or before tau
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if pt_t[(first + mid) % C] <= tau:
                lo = mid
            else:
                hi = mid
    sa = (first + lo) % C
    n, m = out.shape
    ta = pt_t[sa]
    if tau <= ta or lo == count - 1:
        for i in nb.prange(n):
            for k in range(m):
                out[i, k] = pt_x[sa, i, k]
        return
    sb = (first + lo + 1) % C
    hint = pt_t[sb] - ta
    h00, h10, h01, h11 = hermite_weights((tau - ta) / hint, hint)
    for i in nb.prange(n):
        for k in range(m):
            out[i, k] = (h00 * pt_x[sa, i, k] + h10 * pt_fr[sa, i, k] + h01 * pt_x[sb, i, k]
                         + h11 * pt_fl[sb, i, k])


@nb.njit(cache=True, error_model="numpy")
def _stage(ts, c, y, d, zero_hist, hist, pt_t, pt_x, pt_fl, pt_fr, first, count, indptr,
           indices, weights, plant_p, cost_p, ctrl_p, g_min, z, yd, work_nm, work_nm2, work_n,
           work_n2, gsign, xi, k_out):  # pragma: no cover
    """The stage derivative at time ``ts`` (stage node ``c`` of the step) and state ``y``
    into ``k_out``, the input it applies into ``xi``; returns ``(node, delayed time)`` of a
    singular input gain, node -1 when there is none."""
    n, m = y.shape
    hist_x, hist_dx, dx_hist_end, dt = hist
    law = True
    yfb = y
    tau = ts - d
    if d > 0.0:
        if zero_hist and (tau < 0.0 or (tau == 0.0 and c > 0.0)):
            law = False  # the zero history input (its left limit at t = d)
            for i in nb.prange(n):
                for k in range(m):
                    xi[i, k] = 0.0
        elif tau < pt_t[first]:  # (before t = 0: the initial history)
            _history(hist_x, hist_dx, dx_hist_end, dt, tau, yd)
            yfb = yd
        else:
            _past(pt_t, pt_x, pt_fl, pt_fr, first, count, tau, yd)
            yfb = yd
    if law:
        bad = feedback(yfb, z, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min, work_nm,
                       work_nm2, work_n, work_n2, xi)
        if bad < 0:
            bad = _g_sign_change(work_n2, gsign)
        if bad >= 0:
            for i in range(n):
                for k in range(m):
                    yd[i, k] = yfb[i, k]
            return bad, tau
    plant_f(y, plant_p, k_out)
    plant_g(y, plant_p, work_n2)
    for i in nb.prange(n):
        gi = work_n2[i]
        for k in range(m):
            k_out[i, k] += gi * xi[i, k]
    return -1, tau


@nb.njit(cache=True, error_model="numpy")
def _landing(t, h_try, d, kb, t_end):  # pragma: no cover
    """The end of a trial step of ``h_try`` from ``t``: on the breaking point ``kb * d``
    (``land``) or on ``t_end`` when it reaches them; ``clipped`` when it was shortened."""
    t_new = t + h_try
    land = False
    clipped = False
    if d > 0.0 and kb <= _BREAKS and kb * d < t_end:
        bp = kb * d
        if t_new >= bp - 1e-12 * bp:
            clipped = t_new > bp
            t_new = bp
            land = True
    if t_new >= t_end - 1e-12 * t_end:
        clipped = t_new > t_end
        t_new = t_end
        land = False
    return t_new, land, clipped


@nb.njit(cache=True, error_model="numpy")
def _error_norm(x, xnew, ks, hh, rtol, atol, part):  # pragma: no cover
    """The root-mean-square of the pair's error estimate over ``atol + rtol max(|x|,
    |x_new|)``, every node and component: summed per block of :data:`BLOCK` nodes into
    ``part[:, 0]``, then over the blocks in order (the same sum on any number of
    threads)."""
    n, m = x.shape
    for b in nb.prange(part.shape[0]):
        s = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            for k in range(m):
                e = hh * (_E1 * ks[0, i, k] + _E2 * ks[1, i, k] + _E3 * ks[2, i, k]
                          + _E4 * ks[3, i, k])
                q = e / (atol + rtol * max(abs(x[i, k]), abs(xnew[i, k])))
                s += q * q
        part[b, 0] = s
    tot = 0.0
    for b in range(part.shape[0]):
        tot += part[b, 0]
    return np.sqrt(tot / (n * m))


@nb.njit(cache=True, error_model="numpy")
def _effort_and_blowup(xis, xnew, hh, blowup, part):  # pragma: no cover
    """An accepted step's control effort (the pair's weights on its stages' inputs) and
    the count of components past ``blowup``, summed per block as :func:`_error_norm`."""
    n, m = xnew.shape
    for b in nb.prange(part.shape[0]):
        s = 0.0
        c = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            for k in range(m):
                s += hh * (_B1 * xis[0, i, k] * xis[0, i, k] + _B2 * xis[1, i, k] * xis[1, i, k]
                           + _B3 * xis[2, i, k] * xis[2, i, k])
                if not (abs(xnew[i, k]) <= blowup):
                    c += 1.0
        part[b, 0] = s
        part[b, 1] = c
    eff = 0.0
    nbad = 0.0
    for b in range(part.shape[0]):
        eff += part[b, 0]
        nbad += part[b, 1]
    return eff, nbad


@nb.njit(cache=True, error_model="numpy")
def _solution(x, ks, hh, xnew):  # pragma: no cover
    """The step's third-order solution into ``xnew``; returns the count of its components
    that are not finite."""
    n, m = x.shape
    bad = 0
    for i in nb.prange(n):
        for k in range(m):
            v = x[i, k] + hh * (_B1 * ks[0, i, k] + _B2 * ks[1, i, k] + _B3 * ks[2, i, k])
            xnew[i, k] = v
            if not (abs(v) < np.inf):
                bad += 1
    return bad


@nb.njit(cache=True, error_model="numpy")
def _emit_grid(gnext, ptr, t, hh, t_new, x, xnew, ks, dt, nsteps, save_steps, win_start, out_x,
               ys, cost_p, xstar, win_min, win_max, win_mean_sum, stats, mean_buf,
               cost_buf):  # pragma: no cover
    """Save and accumulate the grid times ``gnext * dt`` in ``(t, t_new]`` that are saved
    or in the final window, from the accepted step's Hermite interpolant; returns the next
    grid index and save index."""
    n, m = x.shape
    nsave = save_steps.shape[0]
    while gnext <= nsteps and gnext * dt <= t_new * (1.0 + 1e-14):
        want_save = ptr < nsave and save_steps[ptr] == gnext
        if want_save or gnext >= win_start:
            if gnext == nsteps or gnext * dt >= t_new:
                for i in range(n):
                    for k in range(m):
                        ys[i, k] = xnew[i, k]
            else:
                h00, h10, h01, h11 = hermite_weights((gnext * dt - t) / hh, hh)
                for i in range(n):
                    for k in range(m):
                        ys[i, k] = (h00 * x[i, k] + h10 * ks[0, i, k] + h01 * xnew[i, k]
                                    + h11 * ks[3, i, k])
            if want_save:
                for i in range(n):
                    for k in range(m):
                        out_x[ptr, i, k] = ys[i, k]
                ptr += 1
            if gnext >= win_start:
                _accumulate(ys, cost_p, xstar, win_min, win_max, win_mean_sum, stats, mean_buf,
                            cost_buf)
        gnext += 1
    return gnext, ptr


@nb.njit(cache=True, error_model="numpy")
def _store_point(s, t_new, xnew, ks, xis, x, pt_t, pt_x, pt_fl, pt_fr):  # pragma: no cover
    """Store the accepted point in slot ``s`` (its last stage as both derivatives) and make
    it the next step's start: ``x``, and the first stage and input (FSAL)."""
    n, m = x.shape
    pt_t[s] = t_new
    for i in nb.prange(n):
        for k in range(m):
            pt_x[s, i, k] = xnew[i, k]
            pt_fl[s, i, k] = ks[3, i, k]
            pt_fr[s, i, k] = ks[3, i, k]
            x[i, k] = xnew[i, k]
            ks[0, i, k] = ks[3, i, k]
            xis[0, i, k] = xis[3, i, k]


@nb.njit(cache=True, error_model="numpy")
def _run_member_adaptive(x0, hist_x, hist_dx, dx_hist_end, indptr, indices, weights, plant_p,
                         cost_p, ctrl_p, g_min, dt, d, nsteps, rtol, atol, zero_hist,
                         save_steps, win_start, blowup, xstar, out_x, last_x, win_min, win_max,
                         win_mean_sum, stats, counts):  # pragma: no cover
    """One batch member from t = 0 to ``nsteps * dt`` (module docstring); the history's
    samples on the ``dt`` grid (``hist_x``, ``hist_dx``: the last at t = 0) cover
    ``[-d, 0]``."""
    n, m = x0.shape
    t_end = nsteps * dt
    z = np.empty((n, 0))
    hist = (hist_x, hist_dx, dx_hist_end, dt)
    # the stored past from t = 0 on (before it, the history is read where it is): the
    # accepted points, the first at t = 0 with the history's derivative as its left one
    C = 64
    pt_t = np.empty(C)
    pt_x = np.empty((C, n, m))
    pt_fl = np.empty((C, n, m))
    pt_fr = np.empty((C, n, m))
    first = 0
    count = 1
    pt_t[0] = 0.0
    for i in range(n):
        for k in range(m):
            pt_x[0, i, k] = x0[i, k]
            pt_fl[0, i, k] = dx_hist_end[i, k]
    x = np.empty((n, m))
    for i in range(n):
        for k in range(m):
            x[i, k] = x0[i, k]
    ks = np.empty((4, n, m))
    xis = np.empty((4, n, m))
    ys = np.empty((n, m))
    xnew = np.empty((n, m))
    yd = np.empty((n, m))
    work_nm = np.empty((n, m))
    work_nm2 = np.empty((n, m))
    work_n = np.empty(n)
    work_n2 = np.empty(n)
    cost_buf = np.empty(n)
    mean_buf = np.empty(m)
    gsign = np.zeros(n)
    part = np.empty(((n + BLOCK - 1) // BLOCK, 2))
    ptr = _start_outputs(x, save_steps, out_x, win_start, cost_p, xstar, win_min, win_max,
                         win_mean_sum, stats, mean_buf, cost_buf)
    gnext = 1  # the next grid index to emit
    t = 0.0
    # the first stage of a step is the last one of the step before, except at t = 0 and
    # where the zero history input switches on (there it is the right derivative)
    need_first = True
    h = dt
    hmax = d if d > 0.0 else t_end
    hmin = STEP_FLOOR * max(1.0, t_end)
    kb = 1  # the next breaking point kb * d
    rejected = False
    while t < t_end:
        if need_first:
            bad, tb = _stage(t, 0.0, x, d, zero_hist, hist, pt_t, pt_x, pt_fl, pt_fr, first,
                             count, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min, z,
                             yd, work_nm, work_nm2, work_n, work_n2, gsign, xis[0], ks[0])
            counts[2] += 1
            if bad >= 0:
                _stop_singular(stats, tb / dt, bad, yd, last_x, ptr)
                return
            s = (first + count - 1) % pt_t.shape[0]
            for i in nb.prange(n):
                for k in range(m):
                    pt_fr[s, i, k] = ks[0, i, k]
            need_first = False
        # the trial step: at most d, landing on the next breaking point and on t_end
        h_try = min(h, hmax)
        t_new, land, clipped = _landing(t, h_try, d, kb, t_end)
        hh = t_new - t
        # stages 2 and 3, the solution, and the last stage (the next step's first)
        for i in nb.prange(n):
            for k in range(m):
                ys[i, k] = x[i, k] + hh * _A21 * ks[0, i, k]
        bad, tb = _stage(t + 0.5 * hh, 0.5, ys, d, zero_hist, hist, pt_t, pt_x, pt_fl, pt_fr, first,
                         count, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min, z, yd,
                         work_nm, work_nm2, work_n, work_n2, gsign, xis[1], ks[1])
        if bad < 0:
            for i in nb.prange(n):
                for k in range(m):
                    ys[i, k] = x[i, k] + hh * _A32 * ks[1, i, k]
            bad, tb = _stage(t + 0.75 * hh, 0.75, ys, d, zero_hist, hist, pt_t, pt_x, pt_fl, pt_fr,
                             first, count, indptr, indices, weights, plant_p, cost_p, ctrl_p,
                             g_min, z, yd, work_nm, work_nm2, work_n, work_n2, gsign, xis[2],
                             ks[2])
        finite = True
        if bad < 0:
            finite = _solution(x, ks, hh, xnew) == 0
            if finite:
                bad, tb = _stage(t_new, 1.0, xnew, d, zero_hist, hist, pt_t, pt_x, pt_fl, pt_fr,
                                 first, count, indptr, indices, weights, plant_p, cost_p, ctrl_p,
                                 g_min, z, yd, work_nm, work_nm2, work_n, work_n2, gsign, xis[3],
                                 ks[3])
                counts[2] += 1
        counts[2] += 2
        if bad >= 0:
            _stop_singular(stats, tb / dt, bad, yd, last_x, ptr)
            return
        # the error estimate (a non-finite one rejects the step)
        err = _error_norm(x, xnew, ks, hh, rtol, atol, part) if finite else np.inf
        if not (err <= 1.0):
            counts[1] += 1
            fac = 0.9 * err ** (-1.0 / 3.0) if err < np.inf else 0.2
            h = hh * max(0.2, fac)
            rejected = True
            if h < hmin:
                _stop_diverged(stats, t / dt, t / dt, FAIL_STEP_SIZE, x, last_x, ptr)
                return
            continue
        # accepted: the control effort with the pair's weights, then blow-up
        counts[0] += 1
        eff, nbad = _effort_and_blowup(xis, xnew, hh, blowup, part)
        stats[S_EFFORT] += eff
        if nbad > 0:
            _stop_diverged(stats, t_new / dt, t / dt, -1.0, x, last_x, ptr)
            return
        # the grid times in (t, t_new] that are saved or in the final window
        gnext, ptr = _emit_grid(gnext, ptr, t, hh, t_new, x, xnew, ks, dt, nsteps, save_steps,
                                win_start, out_x, ys, cost_p, xstar, win_min, win_max,
                                win_mean_sum, stats, mean_buf, cost_buf)
        # store the new point (the next step starts from it), drop the points no delayed
        # time reaches any more
        if count == pt_t.shape[0]:
            pt_t, pt_x, pt_fl, pt_fr = _grow(pt_t, pt_x, pt_fl, pt_fr, first, count)
            first = 0
        C = pt_t.shape[0]
        _store_point((first + count) % C, t_new, xnew, ks, xis, x, pt_t, pt_x, pt_fl, pt_fr)
        count += 1
        t = t_new
        stats[S_LAST_STEP] = t / dt
        if land:
            kb += 1
            need_first = zero_hist and t == d  # (the input switches on at d)
        while count >= 2 and pt_t[(first + 1) % C] <= t - d:
            first = (first + 1) % C
            count -= 1
        # the next step size (a step shortened to land keeps the size it was tried at)
        fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** (-1.0 / 3.0))
        if rejected:
            fac = min(1.0, fac)
        rejected = False
        h = h_try if clipped else hh * fac
    for i in range(n):
        for k in range(m):
            last_x[i, k] = x[i, k]
    stats[S_LAST_STEP] = nsteps
    stats[S_SAVED] = ptr


# The node-parallel variant (``parallel="nodes"``: one member at a time, its node loops on
# numba's threads): the same loop and helpers compiled with ``parallel=True``, each helper
# a parallel function of its own (the law's inlined node loops run in parallel inside the
# stage's); the sums over the nodes go block by block (BLOCK), so it gives the members
# loop's bits on any number of threads.
_history_par = compiled_variant(_history, "_history_par", parallel=True)
_past_par = compiled_variant(_past, "_past_par", parallel=True)
_stage_par = compiled_variant(_stage, "_stage_par", parallel=True, _history=_history_par,
                              _past=_past_par)
_run_member_nodes_adaptive = compiled_variant(
    _run_member_adaptive, "_run_member_nodes_adaptive", parallel=True, _stage=_stage_par,
    _error_norm=compiled_variant(_error_norm, "_error_norm_par", parallel=True),
    _effort_and_blowup=compiled_variant(_effort_and_blowup, "_effort_and_blowup_par",
                                        parallel=True),
    _solution=compiled_variant(_solution, "_solution_par", parallel=True),
    _store_point=compiled_variant(_store_point, "_store_point_par", parallel=True))


def run_batch(loop, threads, x0, hist_x, hist_dx, dx_end, indptr, indices, weights, plant_p,
              cost_p, ctrl_p, g_min, dt, delays, nsteps, rtol, atol, zero_hist, save_steps,
              win_start, blowup, xstar, out_x, last_x, win_min, win_max, win_mean_sum, stats,
              counts) -> float:
    """Advance every batch member ``b`` with the compiled ``loop`` on up to ``threads``
    threads (:func:`sidt.engine.members.run_members`); arrays with a leading batch axis as
    in :func:`sidt.engine.general.run_batch`, ``delays`` (B,) the members' delays,
    ``counts`` (B, 3) (:data:`COUNTS`).  Returns the seconds
    spent compiling ``loop`` (or loading it from the cache)."""
    def member(b: int) -> tuple:
        return (x0[b], hist_x[b], hist_dx[b], dx_end[b], indptr, indices, weights, plant_p,
                cost_p[b], ctrl_p[b], g_min, dt, float(delays[b]), nsteps, rtol, atol,
                zero_hist, save_steps, win_start, blowup, xstar[b], out_x[:, b], last_x[b],
                win_min[b], win_max[b], win_mean_sum[b], stats[b], counts[b])

    return run_members(loop, member, x0.shape[0], threads)

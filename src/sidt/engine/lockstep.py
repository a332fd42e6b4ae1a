"""Lock-step batches: many members of one network advanced together, the member axis innermost.

The fused kernel (:mod:`sidt.engine.fused`) runs each batch member as its own loop: for a
small network such as the paper's five nodes most of a step is fixed cost (the step's
schedule, a call of the node pass) and the node pass is scalar code.  When the members of
a batch share the delay (so every step reads the same ring slots with the same
interpolation weights) and the switch, they can run in **lock step**: one schedule per
step for all of them, and for every node and every stage the same arithmetic applied to a
vector of members.  The ring buffer is laid out ``(slot, node, member)``, so each of those
operations is a loop over contiguous members that the compiler vectorises (SIMD), and the
fixed cost per step is shared by the members of a chunk.

Within a step, each of the law's points is one pass over the nodes that reads every node's
delayed state and gradient term once (into ``(node, member)`` rows), then one pass that
sums each node's edge slots from those rows; the stages are combined last, with the classic
RK4 tableau written out (no branch on the tableau inside the member loop).  The final
window's statistics are kept in lane rows of the chunk and written back after the last
step.  Measured on the 2-core Zen 3 VM (benchmarks/bench_ensemble.py's batch, 1000 members
of the paper's example, RK4, 60 000 steps, two threads): kernel time 3.69 s before these
three changes, 1.98 s after (the whole call, results included: 4.17 s and 2.35 s).

Members are processed in chunks of :data:`CHUNK` (the chunks on threads, see
:mod:`sidt.engine.members`).  Each member's arithmetic is exactly the fused kernel's (the same
operations in the same order, no reassociation, no ``fastmath``), so results are bitwise
equal to single runs; only the order in which independent members are computed changes.
A member that diverges is recorded (status, time, last finite state, saved count) and then
carried along on zeros with its outputs frozen: the other members run on.

Scope (:func:`supports`): the fused kernel's scope with ``kinks="step"``, at least
:data:`MIN_BATCH` members of at most ``sidt.engine.fused.ONE_BLOCK_MAX`` nodes, one ``(K, frac)`` split of the delay for all members, one switch
(sign or sat) for all, and input gains away from zero (a singular gain runs on the fused
kernel, which reports it).
"""

from __future__ import annotations

from typing import Any, Sequence

import numba as nb
import numpy as np

from ..controllers.sidt import gradient_term, law_edge, law_input
from .compose import composed_models, for_models, kernel_rows
from .members import run_members
from .ring import _slot, hermite_weights
from .abi import (S_EFFORT, S_FAIL_NODE, S_FAIL_STEP, S_LAST_STEP, S_MAX_CONS, S_MAX_UB,
                     S_SAVED, S_STATUS, S_SUM_COST, S_WIN_COUNT, STATUS_DIVERGED, STATUS_OK)
from ..families import linear, paper, quadratic, quadratic_scalar, single_integrator, table2
from ..families.dispatch import LINEAR as _LINEAR, PAPER as _PAPER, QS as _QS, QUAD as _QUAD
from ..families.dispatch import SINGLE as _SINGLE, T2 as _T2
from ..families.dispatch import cost_grad as _grad_val, cost_value as _cost_val, drift as _f_val
from ..families.dispatch import gain as _g_val
from .fused import (ONE_BLOCK_MAX, _CARRY, _GRID, _HEND, _HSPEC, _LIN, _ZERO,
                          _fam_codes, _rk4_classic, _rk_combine, _stage_coeffs, classic_rk4,
                          method_points, point_kind)

__all__ = ["CHUNK", "MIN_BATCH", "supports", "run", "chunk_loop"]

#: members advanced together by one thread (the SIMD and cache unit)
CHUNK = 64
#: smallest batch the lock-step kernel takes (below it the per-member fused kernel runs)
MIN_BATCH = 8

_J = dict(cache=True, error_model="numpy")


@nb.njit(cache=True, error_model="numpy", inline="always")
def _read_lanes(kd, ring_x, ring_dx, dxs, sa, sb, i, tau, w0, w1, w2, w3, W,
                out):  # pragma: no cover - compiled
    """Node i's delayed state for every lane into ``out`` (the fused kernel's
    ``_interp_val``; ``dxs``: the right-derivative rows of a Hermite read)."""
    if kd == _GRID:
        for w in range(W):
            out[w] = ring_x[sa, i, w]
    elif kd == _LIN:
        for w in range(W):
            out[w] = (1.0 - tau) * ring_x[sa, i, w] + tau * ring_x[sb, i, w]
    else:
        for w in range(W):
            out[w] = (w0 * ring_x[sa, i, w] + w1 * ring_dx[sa, i, w] + w2 * ring_x[sb, i, w]
                      + w3 * dxs[i, w])


@nb.njit(cache=True, error_model="numpy", inline="always")
def _grad_lanes(ccode, y, p1, p2, p3, W, out):  # pragma: no cover - compiled
    """``grad phi_i`` for every lane (the family's formula, the branch on the family
    hoisted out of the lane loop)."""
    if ccode == _QS:
        for w in range(W):
            out[w] = quadratic_scalar.grad(y[w], p1[w], p3[w])
    elif ccode == _T2:
        for w in range(W):
            out[w] = table2.grad(y[w], p1[w], p2[w])
    elif ccode == _QUAD:
        for w in range(W):
            out[w] = quadratic.grad_m1(y[w], p2[w], p3[w])
    else:  # a family of your own (sidt.families.scalar), through the composed dispatch
        for w in range(W):
            out[w] = _grad_val(ccode, y[w], p1[w], p2[w], p3[w])


@nb.njit(cache=True, error_model="numpy", inline="always")
def _fval_lanes(pcode, c, c2, c3, y, W, out):  # pragma: no cover - compiled
    """The plant drift for every lane (the family's formula, the branch hoisted)."""
    if pcode == _PAPER:
        for w in range(W):
            out[w] = paper.drift(c, y[w])
    elif pcode == _SINGLE:
        for w in range(W):
            out[w] = single_integrator.drift(c, y[w])
    elif pcode == _LINEAR:
        for w in range(W):
            out[w] = linear.drift(c, y[w])
    else:  # a family of your own (sidt.families.scalar), through the composed dispatch
        for w in range(W):
            out[w] = _f_val(pcode, c, c2, c3, y[w])


@nb.njit(**_J)
def _accumulate_lanes(ring_x, s, n, W, alive, cp1, cp2, cp3, ccode, xs, wmin, wmax, wacc, mean,
                      cost):  # pragma: no cover - compiled
    """The final-window statistics of every live member of the chunk at ring slot ``s``:
    :func:`sidt.engine.general._accumulate` for m = 1 (the same operations in the same order), into
    the chunk's lane copies (member axis innermost, so that the lane loops are vectorised):
    ``wmin, wmax`` (n, W) the window's extremes, ``wacc`` (5, W) the sum of the means, the
    largest consensus error and distance to ``xs`` (the optimum, per lane), the sum of the
    costs and the count of the window's samples.  A member no longer alive is left as it was."""
    for w in range(W):
        mean[w] = 0.0
        cost[w] = 0.0
    for i in range(n):
        for w in range(W):
            mean[w] += ring_x[s, i, w]
    for w in range(W):
        mean[w] = mean[w] / n
    for w in range(W):
        acc = wacc[0, w]
        acc += mean[w]
        wacc[0, w] = acc if alive[w] else wacc[0, w]
    for i in range(n):
        for w in range(W):
            v = ring_x[s, i, w]
            ci = _cost_val(ccode, v, cp1[i, w], cp2[i, w], cp3[i, w])  # phi_i(v)
            live = alive[w]
            lo = wmin[i, w]
            wmin[i, w] = v if (live and v < lo) else lo
            hi = wmax[i, w]
            wmax[i, w] = v if (live and v > hi) else hi
            e = v - mean[w]
            ce = 0.0
            ce += e * e
            u = v - xs[w]
            ub = 0.0
            ub += u * u
            ce = np.sqrt(ce)
            ub = np.sqrt(ub)
            mc = wacc[1, w]
            wacc[1, w] = ce if (live and ce > mc) else mc
            mu = wacc[2, w]
            wacc[2, w] = ub if (live and ub > mu) else mu
            cost[w] += ci
    for w in range(W):
        acc = wacc[3, w]
        acc += cost[w]
        cnt = wacc[4, w]
        cnt += 1.0
        wacc[3, w] = acc if alive[w] else wacc[3, w]
        wacc[4, w] = cnt if alive[w] else wacc[4, w]


@nb.njit(nogil=True, **_J)  # (nogil: chunks run on Python threads, see run_lockstep)
def _chunk(b0, W, hist_x, hist_dx, dx_end_all, indptr, indices, weights, pp, cost_p, ctrl_p, A,
           bw, cs, pt_c, pt_first, stage_pt, carry_stage, hermite, h, nsteps, K, frac,
           zero_hist, save_steps, win_start, blowup, xstar, out_x, last_x, win_min, win_max,
           win_mean_sum, stats, fam):  # pragma: no cover - compiled
    """Members ``b0 .. b0 + W - 1`` in lock step, every step; outputs written in place.
    ``fam = (0,)``: the paper's plant with quadratic costs, compiled with the family codes
    as constants (``len(fam)`` is part of its type; as in sidt.engine.fused); ``()``: any."""
    n = hist_x.shape[2]
    H = hist_x.shape[1]
    ns = cs.shape[0]
    npts = pt_c.shape[0]
    R = K + 3
    pcode = pp[0, 0]
    ccode = cost_p[0, 0, 0]
    pcode, ccode = _fam_codes(fam, pcode, ccode)
    use_sat = ctrl_p[b0, 5] > 0.5
    pcols = pp.shape[1]
    # per-member parameters, member axis innermost
    theta = np.empty(W)
    eps = np.empty(W)
    k0 = np.empty(W)
    sigma = np.empty(W)
    for w in range(W):
        theta[w] = ctrl_p[b0 + w, 1]
        eps[w] = ctrl_p[b0 + w, 2]
        k0[w] = ctrl_p[b0 + w, 3]
        sigma[w] = ctrl_p[b0 + w, 4]
    cp1 = np.empty((n, W))
    cp2 = np.empty((n, W))
    cp3 = np.empty((n, W))
    for i in range(n):
        for w in range(W):
            cp1[i, w] = cost_p[b0 + w, i, 1]
            cp2[i, w] = cost_p[b0 + w, i, 2]
            cp3[i, w] = cost_p[b0 + w, i, 3]
    ring_x = np.empty((R, n, W))
    ring_dx = np.zeros((R if hermite else 1, n, W))
    dx_end = np.empty((n, W))
    for idx in range(-(K + 1), 1):
        s = _slot(idx, R)
        hi = H - 1 + idx if H > 1 else 0
        for i in range(n):
            for w in range(W):
                ring_x[s, i, w] = hist_x[b0 + w, hi, i]
                if hermite:
                    ring_dx[s, i, w] = hist_dx[b0 + w, hi, i]
    for i in range(n):
        for w in range(W):
            dx_end[i, w] = dx_end_all[b0 + w, i]
    carry = np.zeros((n if carry_stage >= 0 else 1, W))
    kspec = K if (zero_hist and frac == 0.0) else -(K + 5)
    dx_spec = np.zeros((n if (hermite and kspec == K) else 1, W))
    pkind = np.zeros(npts, dtype=np.int64)
    psa = np.zeros(npts, dtype=np.int64)
    psb = np.zeros(npts, dtype=np.int64)
    ptau = np.zeros(npts)
    pw = np.zeros((npts, 4))
    carry_pt = stage_pt[carry_stage] if carry_stage >= 0 else -1
    # lanes: the law's values at each point, and its running pieces
    xi = np.zeros((3, n, W))
    yv = np.empty((n, W))  # each node's delayed state at the point,
    vv = np.empty((n, W))  # its gradient term -k0 grad phi_i,
    nv = np.empty((n, W))  # and that term's magnitude
    gv = np.empty(W)
    out = np.empty(W)
    eff = np.zeros((3, W))
    nbad = np.zeros(W)
    alive = np.ones(W, dtype=np.bool_)
    mean = np.empty(W)
    cost = np.empty(W)
    # the final window's statistics, lane copies (written back after the last step)
    wmin = np.empty((n, W))
    wmax = np.empty((n, W))
    wacc = np.empty((5, W))
    xs = np.empty(W)
    for w in range(W):
        b = b0 + w
        xs[w] = xstar[b, 0]
        wacc[0, w] = win_mean_sum[b, 0]
        wacc[1, w] = stats[b, S_MAX_CONS]
        wacc[2, w] = stats[b, S_MAX_UB]
        wacc[3, w] = stats[b, S_SUM_COST]
        wacc[4, w] = stats[b, S_WIN_COUNT]
        for i in range(n):
            wmin[i, w] = win_min[b, i, 0]
            wmax[i, w] = win_max[b, i, 0]
    have_carry = False
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    # (RK4's stencil copy in sidt.engine.fused takes the same test; Hermite always)
    rk4c = classic_rk4(ns, A, stage_pt) and hermite

    ptr = 0
    nsave = save_steps.shape[0]
    s0 = _slot(0, R)
    if ptr < nsave and save_steps[ptr] == 0:
        for w in range(W):
            for i in range(n):
                out_x[ptr, b0 + w, i] = ring_x[s0, i, w]
        ptr += 1
    if win_start == 0:
        _accumulate_lanes(ring_x, s0, n, W, alive, cp1, cp2, cp3, ccode, xs, wmin, wmax, wacc,
                          mean, cost)
    for w in range(W):
        stats[b0 + w, S_STATUS] = STATUS_OK
        stats[b0 + w, S_LAST_STEP] = 0

    for step in range(nsteps):
        s0 = _slot(step, R)
        s1 = _slot(step + 1, R)
        carry_invalid = False
        # the step's schedule (sidt.engine.fused._member_fast): shared by all members
        for p in range(npts):
            kd, ka, tau, left = point_kind(pt_c[p], step, K, frac, have_carry, zero_hist,
                                           hermite, kspec)
            pkind[p] = kd
            if kd == _ZERO and left and pt_first[p] == carry_stage:
                carry_invalid = True
            if kd == _CARRY or kd == _ZERO:
                continue
            ptau[p] = tau
            psa[p] = _slot(ka, R)
            psb[p] = _slot(ka + 1, R)
            if tau != 0.0 and hermite:
                w00, w10, w01, w11 = hermite_weights(tau, h)
                pw[p, 0] = w00
                pw[p, 1] = w10
                pw[p, 2] = w01
                pw[p, 3] = w11
        spec_now = hermite and step + 1 == kspec
        for p in range(3):
            for w in range(W):
                eff[p, w] = 0.0
        for w in range(W):
            nbad[w] = 0.0
        # the law at each point, for every node: first each node's delayed state and
        # gradient term (read once, not once per edge slot that names it), then the sums
        # over its edge slots; the same operations per lane as the fused kernel's node loop
        for p in range(npts):
            kd = pkind[p]
            if kd == _ZERO:
                for i in range(n):
                    for w in range(W):
                        xi[p, i, w] = 0.0
            elif kd == _CARRY:
                for i in range(n):
                    for w in range(W):
                        xi[p, i, w] = carry[i, w]
            else:
                sa = psa[p]
                sb = psb[p]
                tau = ptau[p]
                w0 = pw[p, 0]
                w1 = pw[p, 1]
                w2 = pw[p, 2]
                w3 = pw[p, 3]
                # the right derivative of a Hermite read: the history's, the left one at
                # t = d, or the ring's (chosen once: the lane loops stay branch-free)
                if kd == _HEND:
                    dxs = dx_end
                elif kd == _HSPEC:
                    dxs = dx_spec
                else:
                    dxs = ring_dx[sb]
                for i in range(n):
                    _read_lanes(kd, ring_x, ring_dx, dxs, sa, sb, i, tau, w0, w1, w2, w3, W,
                                yv[i])
                    _grad_lanes(ccode, yv[i], cp1[i], cp2[i], cp3[i], W, gv)
                    for w in range(W):
                        vi = gradient_term(k0[w], gv[w])
                        vv[i, w] = vi
                        nv[i, w] = abs(vi)
                for i in range(n):
                    fi = pp[i, 1] if pcols > 1 else 0.0
                    c2 = pp[i, 2] if pcols > 2 else 0.0
                    c3 = pp[i, 3] if pcols > 3 else 0.0
                    gi = _g_val(pcode, fi, c2, c3)
                    for w in range(W):
                        out[w] = vv[i, w]
                    for e in range(indptr[i], indptr[i + 1]):
                        j = indices[e]
                        we = weights[e]
                        # (the switch as a literal in each lane loop: no test per lane)
                        if use_sat:
                            for w in range(W):
                                out[w] = law_edge(out[w], nv[i, w], yv[i, w], yv[j, w],
                                                  vv[j, w], theta[w] * we, eps[w], sigma[w],
                                                  True)
                        else:
                            for w in range(W):
                                out[w] = law_edge(out[w], nv[i, w], yv[i, w], yv[j, w],
                                                  vv[j, w], theta[w] * we, eps[w], sigma[w],
                                                  False)
                    _fval_lanes(pcode, fi, c2, c3, yv[i], W, gv)
                    for w in range(W):
                        xi[p, i, w] = law_input(out[w], gv[w], gi)
            # control effort per point, over the nodes in order (as the fused kernel adds it)
            for i in range(n):
                for w in range(W):
                    eff[p, w] += xi[p, i, w] * xi[p, i, w]
        # stages and combination (sidt.engine.fused._block's operations, per lane); the
        # classic RK4 tableau by its own combination (its zeros skipped, as _rk_combine
        # skips them), so that the lane loop has no branch on the tableau and is vectorised
        for i in range(n):
            fi = pp[i, 1] if pcols > 1 else 0.0
            c2 = pp[i, 2] if pcols > 2 else 0.0
            c3 = pp[i, 3] if pcols > 3 else 0.0
            gi = _g_val(pcode, fi, c2, c3)
            if rk4c:
                for w in range(W):
                    acc, k_0 = _rk4_classic(ring_x[s0, i, w], xi[0, i, w], xi[1, i, w],
                                            xi[2, i, w], pcode, fi, c2, c3, gi, h, a10, a21, a32, hb0,
                                            hb1, hb2, hb3)
                    ring_dx[s0, i, w] = k_0
                    ring_x[s1, i, w] = acc
                    nbad[w] += 0.0 if abs(acc) <= blowup else 1.0
                if carry_pt >= 0:
                    for w in range(W):
                        carry[i, w] = xi[carry_pt, i, w]
                if spec_now:
                    for w in range(W):
                        dx_spec[i, w] = _f_val(pcode, fi, c2, c3, ring_x[s1, i, w])
                continue
            for w in range(W):
                x = ring_x[s0, i, w]
                acc, k_0 = _rk_combine(x, xi[0, i, w], xi[1, i, w], xi[2, i, w], pcode, fi, c2,
                                       c3, gi, h, ns, a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3,
                                       sp0, sp1, sp2, sp3)
                if hermite:
                    ring_dx[s0, i, w] = k_0
                ring_x[s1, i, w] = acc
                if not (abs(acc) <= blowup):
                    nbad[w] += 1.0
                if carry_pt >= 0:
                    carry[i, w] = xi[carry_pt, i, w]
                if spec_now:
                    dx_spec[i, w] = _f_val(pcode, fi, c2, c3, acc)
        # per member: control effort (stage by stage, as the fused kernel adds it), blow-up
        for w in range(W):
            if not alive[w]:
                continue
            b = b0 + w
            for jst in range(ns):
                stats[b, S_EFFORT] += h * bw[jst] * eff[stage_pt[jst], w]
            if nbad[w] > 0.0:
                stats[b, S_STATUS] = STATUS_DIVERGED
                stats[b, S_FAIL_STEP] = step + 1
                for i in range(n):
                    last_x[b, i] = ring_x[s0, i, w]
                stats[b, S_LAST_STEP] = step
                stats[b, S_SAVED] = ptr
                alive[w] = False
                # carried on zeros from here (finite, ignored)
                for s in range(R):
                    for i in range(n):
                        ring_x[s, i, w] = 0.0
                        if hermite:
                            ring_dx[s, i, w] = 0.0
                for i in range(carry.shape[0]):
                    carry[i, w] = 0.0
                for i in range(dx_spec.shape[0]):
                    dx_spec[i, w] = 0.0
                for i in range(n):
                    dx_end[i, w] = 0.0
        if carry_stage >= 0:
            have_carry = not carry_invalid
        if ptr < nsave and save_steps[ptr] == step + 1:
            for w in range(W):
                if alive[w]:
                    for i in range(n):
                        out_x[ptr, b0 + w, i] = ring_x[s1, i, w]
            ptr += 1
        if step + 1 >= win_start:
            _accumulate_lanes(ring_x, s1, n, W, alive, cp1, cp2, cp3, ccode, xs, wmin, wmax,
                              wacc, mean, cost)
    s1 = _slot(nsteps, R)
    for w in range(W):
        if alive[w]:
            b = b0 + w
            for i in range(n):
                last_x[b, i] = ring_x[s1, i, w]
            stats[b, S_LAST_STEP] = nsteps
            stats[b, S_SAVED] = ptr
    for w in range(W):
        b = b0 + w
        win_mean_sum[b, 0] = wacc[0, w]
        stats[b, S_MAX_CONS] = wacc[1, w]
        stats[b, S_MAX_UB] = wacc[2, w]
        stats[b, S_SUM_COST] = wacc[3, w]
        stats[b, S_WIN_COUNT] = wacc[4, w]
        for i in range(n):
            win_min[b, i, 0] = wmin[i, w]
            win_max[b, i, 0] = wmax[i, w]


def run_lockstep(hist_x, hist_dx, dx_end, indptr, indices, weights, pp, cost_p, ctrl_p, A, bw,
                 cs, pt_c, pt_first, stage_pt, carry_stage, hermite, h, nsteps, K, frac,
                 zero_hist, save_steps, win_start, blowup, xstar, out_x, last_x, win_min,
                 win_max, win_mean_sum, stats, chunk, threads, loop=None) -> float:
    """All members, ``chunk`` at a time in lock step, the chunks on up to ``threads``
    threads (:func:`sidt.engine.members.run_members`; arrays shaped as for
    :func:`sidt.engine.fused.run_batch_fast`, ``K, frac`` shared scalars).
    Each chunk writes only its members' slices: results do not depend on the threads.
    Returns the seconds spent compiling (or loading) the chunk loop before the run.
    ``loop``: the chunk loop (default :func:`_chunk`; a composed copy of it for families of
    your own)."""
    B = hist_x.shape[0]
    nch = (B + chunk - 1) // chunk
    # the paper's plant with quadratic costs: the chunk loop compiled for those families
    fam = (0,) if pp[0, 0] == _PAPER and cost_p[0, 0, 0] == _QS else ()

    def one(c: int) -> tuple:
        b0 = c * chunk
        return (b0, min(chunk, B - b0), hist_x, hist_dx, dx_end, indptr, indices, weights, pp,
                cost_p, ctrl_p, A, bw, cs, pt_c, pt_first, stage_pt, carry_stage, hermite, h,
                nsteps, K, frac, zero_hist, save_steps, win_start, blowup, xstar, out_x,
                last_x, win_min, win_max, win_mean_sum, stats, fam)

    return run_members(_chunk if loop is None else loop, one, nch, threads)


# ------------------------------------------------------------- Python side
def supports(problems: Sequence[Any], splits: Sequence[tuple[int, float]], ctrl_p: np.ndarray,
             locate: bool) -> str | None:
    """Why the lock-step kernel does not take this batch (which the fused kernel does
    support), or None when it does."""
    if locate:
        return "kinks = 'locate' splits steps per node and member"
    if problems[0].dim != 1:
        return f"the state dimension is m = {problems[0].dim} (the lanes hold m = 1)"
    if len(problems) < MIN_BATCH:
        return f"fewer than {MIN_BATCH} members"
    if problems[0].n > ONE_BLOCK_MAX:
        return f"more than {ONE_BLOCK_MAX} nodes (one member at a time uses the cores better there)"
    if len(set(splits)) != 1:
        return "the members' delays differ (each step would read other ring slots)"
    if np.any(ctrl_p[:, 5] != ctrl_p[0, 5]):
        return "the members' switches differ"
    composed = composed_models(problems[0].plant, problems[0].costs)
    if len({float(kernel_rows(p.costs, composed)[0, 0]) for p in problems}) != 1:
        return "the members' cost families differ (a chunk runs one family)"
    first = problems[0]
    g = first.plant.gain(np.zeros((first.n, 1)))  # (gains that do not depend on the state)
    if np.any(~(np.abs(g) > first.plant.g_min)):
        return "an input gain is singular (the fused kernel reports it)"
    return None


def run(hist_x: np.ndarray, hist_dx: np.ndarray, dx_end: np.ndarray, network: Any,
        plant_p: np.ndarray, cost_p: np.ndarray, ctrl_p: np.ndarray, method: Any, h: float,
        nsteps: int, K: int, frac: float, zero_hist: bool, save_steps: np.ndarray,
        win_start: int, blowup: float, xstar: np.ndarray, out_x: np.ndarray,
        last_x: np.ndarray, win_min: np.ndarray, win_max: np.ndarray, win_mean_sum: np.ndarray,
        stats: np.ndarray, chunk: int = CHUNK, models: tuple = (None, None, None)) -> float:
    """Run the lock-step kernel on arrays shaped as :func:`sidt.simulate.simulate_batch`
    builds them (``m = 1``); outputs are written in place.  Returns the seconds spent
    compiling (or loading) the chunk loop before the run.  ``models``: the batch's plant,
    costs and law (:func:`sidt.engine.compose.for_models`)."""
    pt_c, pt_first, stage_pt, carry_stage = method_points(method)
    return run_lockstep(hist_x[..., 0], hist_dx[..., 0], dx_end[..., 0], network.indptr,
                        network.indices, network.weights, plant_p, cost_p, ctrl_p,
                        np.ascontiguousarray(method.A, float), np.asarray(method.b, float),
                        np.asarray(method.c, float), pt_c, pt_first, stage_pt, int(carry_stage),
                        bool(method.hermite()), float(h), int(nsteps), int(K), float(frac),
                        bool(zero_hist), save_steps, int(win_start), float(blowup), xstar,
                        out_x[..., 0], last_x[..., 0], win_min, win_max, win_mean_sum, stats,
                        int(chunk), nb.get_num_threads(), chunk_loop(models))


def chunk_loop(models: tuple) -> Any:
    """The chunk loop :func:`run` calls for ``models`` (plant, costs, law), composed, not
    compiled yet."""
    return for_models(_chunk, *models)

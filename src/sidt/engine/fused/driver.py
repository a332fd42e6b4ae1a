"""The fused kernel's member loop (:func:`_member_fast`): the schedule of every step, the
choice of block per step, tiles, saves and the final window; its compiled variants
(:data:`MEMBER_LOOPS`) and the batch driver."""

from __future__ import annotations

from typing import Any
import numba as nb
import numpy as np

from ...families.dispatch import PAPER as _PAPER, QS as _QS, gain as _g_val
from ..abi import (STATUS_DIVERGED, STATUS_OK, STATUS_SINGULAR, S_EFFORT, S_FAIL_NODE,
                   S_FAIL_STEP, S_LAST_STEP, S_SAVED, S_STATUS)
from ..members import compiled_variant, run_members
from ..ring import _slot, hermite_weights
from .common import (FAST_METHODS, _CARRY, _GRID, _HEND, _HRING, _HSPEC, _LIN, _ZERO, block_size,
                     classic_rk4)
from .csr import _block, _block_grid, _block_hg, _hg_points
from .locate import SCRATCH, _init_codes
from .locate_blocks import _block_locate, _block_locate_hg
from .stencil import ST_ROWS, _ST_CW, _ST_PW
from .stencil_runs import _carry_effort, _grid_runs, _hg_runs, _rk4_runs_csr
from .steps import _tile_slots, _window_pass, _yd_all

# Build-time constants of the member loops (MEMBER_LOOPS; True in the template): the loops
# with kinks = "locate" see _LOCATE; those for Euler / Heun (no Hermite reads of the past)
# the grid blocks, and each only its own method's stencil copies (_EULER_RUNS,
# _HEUN_RUNS); those for RK4 the carried-Hermite-grid blocks.  Steps a loop has no
# dispatch-free block for run through _block, which gives the same bits.
_LOCATE = True
_GRID_BLOCKS = True
_EULER_RUNS = True
_HEUN_RUNS = True
_HG_BLOCKS = True

@nb.njit(cache=True, error_model="numpy")
def _member_fast(hist_x, hist_dx, dx_end, indptr, indices, weights, st_off, st_ptr, st_lo, st_hi,
                 nthr, tile, pp, cp, ctrl, g_min, A, bw, cs, pt_c, pt_first, stage_pt, carry_stage,
                 hermite, h, nsteps, K, frac, zero_hist, pdet, save_steps, win_start, blowup, xstar,
                 out_x, last_x, win_min, win_max, win_mean_sum, stats):  # pragma: no cover - compiled
    """One member (m = 1), with the corners located in the variants built with
    ``_LOCATE = True`` (:data:`MEMBER_LOOPS`); the arrays are the member's, with the unit
    dimension dropped where noted: ``hist_x, hist_dx`` (H, n), ``dx_end`` (n,), ``out_x``
    (S, n), ``last_x`` (n,); ``win_min, win_max`` (n, 1) and ``xstar, win_mean_sum`` (1,)
    as in the general kernel, whose ``_accumulate`` :func:`_window_pass` reproduces bit for
    bit; ``st_off, st_ptr, st_lo, st_hi`` the network's stencil runs
    (:func:`stencil_runs`); ``nthr`` the threads the node blocks are split over (numba's,
    in the node-parallel loop; 1 otherwise): thread t takes blocks ``t nblk / nthr`` to
    ``(t + 1) nblk / nthr - 1``, with its own stencil scratch; ``tile`` the most steps a
    block advances at a time in the RK4 stencil steps (see "Step tiles"; 1: one step at a
    time, as every other step)."""
    n = hist_x.shape[1]
    ns = cs.shape[0]
    npts = pt_c.shape[0]
    H = hist_x.shape[0]
    pcode = pp[0, 0]
    ccode = cp[0, 0]
    theta = ctrl[1]
    eps = ctrl[2]
    k0 = ctrl[3]
    sigma = ctrl[4]
    use_sat = ctrl[5] > 0.5
    law = (theta, eps, k0, sigma, use_sat)
    fam00 = pcode == _PAPER and ccode == _QS  # the paper's plant, quadratic costs
    # (0,) built from a run-time zero: a literal (0,) is typed Literal[int] in the serial
    # loop and int64 inside the parallel loop's body, which compiled each block once more
    fam1 = (n - n,)
    # stencil runs (the paper's plant with quadratic costs only: see "Stencil runs")
    st_on = (fam00 and st_off.shape[0] > 0 and st_ptr[st_ptr.shape[0] - 1] > 0
             and pp.shape[1] == _ST_PW and cp.shape[1] == _ST_CW)
    # the stencil blocks read the plant coefficient and the costs' quadratic weight as
    # scalars (so these must be uniform) and the linear terms from a compact copy
    pc_u = pp[0, 1] if st_on else 0.0  # (st_on: the rows have these columns)
    ca_u = cp[0, 1] if st_on else 0.0
    if st_on:
        for i in range(n):
            if pp[i, 1] != pc_u or cp[i, 1] != ca_u:
                st_on = False
                break
    # the RK4 stencil copy has the classic tableau's zeros and points written out
    rk4_classic = classic_rk4(ns, A, stage_pt)
    cb = np.empty(n if st_on else 1)
    if st_on:
        for i in nb.prange(n):
            cb[i] = cp[i, 3]
    # the ring's RK4 copy reads theta a_{i, i+1} (the weight of CSR slot 1) from a compact
    # copy too: the strided reads were ~7 % of the copy; the same products
    ring_rk4 = st_on and st_off.shape[0] == 2 and not _rk4_runs_csr(st_off) and rk4_classic
    tw = np.zeros(n if ring_rk4 else 1)
    if ring_rk4:
        for i in nb.prange(n):
            if indptr[i + 1] - indptr[i] >= 2:
                tw[i] = theta * weights[indptr[i] + 1]
    # step tiles (RK4 stencil steps with the delay on the grid only; see "Step tiles"): a
    # block may run up to ntile steps ahead of the others, so the ring keeps ntile - 1 more
    # slots than the K + 3 a step needs; a tile step's latest delayed read (x' at step
    # - K + 1) was then written before the tile began: ntile <= K - 1
    ntile = 1
    if (tile > 1 and st_on and rk4_classic and hermite and npts == 3 and carry_stage >= 0
            and frac == 0.0 and not (_LOCATE and eps != 0.0)):
        ntile = max(1, min(tile, K - 1))
    R = K + 2 + ntile
    ring_x = np.empty((R, n))
    ring_dx = np.empty((R if hermite else 1, n))
    # (prange: in the node-parallel loop the threads share the first touch of the ring's
    # pages, which at 10^6 nodes costs about as much as 20 steps on one thread)
    for idx in range(-(K + 1), 1):
        s = _slot(idx, R)
        hi = H - 1 + idx if H > 1 else 0
        for i in nb.prange(n):
            ring_x[s, i] = hist_x[hi, i]
            if hermite:
                ring_dx[s, i] = hist_dx[hi, i]
    carry = np.zeros(n if carry_stage >= 0 else 1)
    kspec = K if (zero_hist and frac == 0.0) else -(K + 5)
    dx_spec = np.zeros(n if (hermite and kspec == K) else 1)
    bsz = block_size(n)
    nblk = (n + bsz - 1) // bsz
    part = np.zeros((ntile, nblk, 5))
    # a tile's slots, step by step: s0, s1, the Hermite point's two slots, the grid point's
    tsl = np.zeros((ntile, 5), dtype=np.int64)
    # the stencil runs' scratch rows, one set per thread, allocated once here rather than
    # per block and step (~0.5 ns per node-step with 1024-node blocks: see "Stencil runs")
    nthr = max(1, min(nthr, nblk))
    st_w = 1
    if st_on:
        st_w = bsz + 1
        for s_ in range(st_off.shape[0]):
            st_w += abs(st_off[s_])
    st_scr = np.empty((nthr if st_on else 1, ST_ROWS, st_w))
    # RK4 on CSR rows: every node's delayed states and gradient terms at the step's points
    # 1 and 2, computed once per step for the edge slots that read them (_hg_points)
    hg_pts = np.empty((n if hermite else 0, 4))
    # kinks = "locate" (not for eps = 0: the law is smooth): kink-function signs at the
    # start of the delayed interval, per edge slot and per node, and per-block scratch
    # _LOCATE is a build-time constant (MEMBER_LOOPS): numba prunes the branches on it
    # before typing, so the plain loops do not compile the locate blocks at all (each
    # call of one is guarded by it, not only by loc_on)
    if _LOCATE:
        loc_on = eps != 0.0
    else:
        loc_on = False
    ecode = np.zeros(indices.shape[0] if loc_on else 1, dtype=np.int8)
    # a point at the middle of the delayed interval (RK4's c = 1/2): the signs are compared
    # there too, which catches a function crossing and crossing back within the step
    pmid = -1
    for p in range(npts):
        if pt_c[p] == 0.5 and p < pdet:
            pmid = p
    ocode = np.zeros(n if loc_on else 1, dtype=np.int8)
    scratch = np.empty((nblk if loc_on else 1, SCRATCH))
    codes_ready = False
    pkind = np.zeros(npts, dtype=np.int64)
    psa = np.zeros(npts, dtype=np.int64)
    psb = np.zeros(npts, dtype=np.int64)
    pka = np.zeros(npts, dtype=np.int64)
    ptau = np.zeros(npts)
    pw = np.zeros((npts, 4))
    carry_pt = stage_pt[carry_stage] if carry_stage >= 0 else -1
    # Assumption 1: the gains the fused step runs do not depend on x, so the first node with
    # |g_i| <= g_min fails at the first evaluation of the law, as in the general kernel
    bad = -1
    pcols = pp.shape[1]
    for i in range(n):
        gi = _g_val(pcode, pp[i, 1] if pcols > 1 else 0.0, pp[i, 2] if pcols > 2 else 0.0,
                    pp[i, 3] if pcols > 3 else 0.0)
        if not (abs(gi) > g_min):
            bad = i
            break
    have_carry = False

    ptr = 0
    nsave = save_steps.shape[0]
    s0 = _slot(0, R)
    if ptr < nsave and save_steps[ptr] == 0:
        for i in range(n):
            out_x[ptr, i] = ring_x[s0, i]
        ptr += 1
    if win_start == 0:
        _window_pass(ring_x[s0], cp, ccode, xstar, win_min, win_max, win_mean_sum, stats)
    stats[S_STATUS] = STATUS_OK
    stats[S_LAST_STEP] = 0

    step = 0
    while step < nsteps:
        s0 = _slot(step, R)
        s1 = _slot(step + 1, R)
        carry_invalid = False
        first_eval = -1
        # (point_kind's logic, written out: calling the inlined helper here made the small
        # networks' step ~15% slower, measured on the paper example)
        for p in range(npts):
            c = pt_c[p]
            if c == 0.0 and have_carry:
                pkind[p] = _CARRY
                continue
            q = c - frac
            if q >= 0.0:
                ka = step - K
                tau = q
                if tau >= 1.0:
                    ka += 1
                    tau = 0.0
            else:
                ka = step - K - 1
                tau = 1.0 + q
            left = c > 0.0 and ka == 0 and tau == 0.0
            if zero_hist and (ka < 0 or left):
                if left and pt_first[p] == carry_stage:
                    carry_invalid = True
                pkind[p] = _ZERO
                continue
            if first_eval < 0:
                first_eval = p
            pka[p] = ka
            ptau[p] = tau
            psa[p] = _slot(ka, R)
            psb[p] = _slot(ka + 1, R)
            if tau == 0.0:
                pkind[p] = _GRID
            elif not hermite:
                pkind[p] = _LIN
            elif ka + 1 == 0:
                pkind[p] = _HEND
            elif ka + 1 == kspec:
                pkind[p] = _HSPEC
            else:
                pkind[p] = _HRING
            if tau != 0.0 and hermite:
                w00, w10, w01, w11 = hermite_weights(tau, h)
                pw[p, 0] = w00
                pw[p, 1] = w10
                pw[p, 2] = w01
                pw[p, 3] = w11
        if bad >= 0 and first_eval >= 0:
            p = first_eval
            _yd_all(pkind[p], ring_x, ring_dx, psa[p], psb[p], ptau[p], pw[p], dx_end, dx_spec,
                    last_x)
            stats[S_STATUS] = STATUS_SINGULAR
            stats[S_FAIL_STEP] = pka[p] + ptau[p]
            stats[S_FAIL_NODE] = bad
            stats[S_SAVED] = ptr
            return
        spec_now = hermite and step + 1 == kspec
        sv0 = float(step - K) - frac
        # (also while the law reads the initial history; with the zero history input it
        # is 0 there, and smooth)
        loc_now = loc_on and (sv0 >= 0.0 or not zero_hist)
        if _LOCATE and loc_now and not codes_ready:  # (_LOCATE: see MEMBER_LOOPS)
            _init_codes(sv0, ring_x, ring_dx, R, hermite, dx_end, kspec, dx_spec, h, indptr,
                        indices, cp, ccode, sigma, use_sat, ecode, ocode)
            codes_ready = True
        # one evaluation of the law, at a grid time (Euler, Heun; d on the grid): the
        # dispatch-free block
        pg = -1
        ngrid = 0
        nother = 0
        for p in range(npts):
            if pkind[p] == _GRID:
                pg = p
                ngrid += 1
            elif pkind[p] != _CARRY and pkind[p] != _ZERO:
                nother += 1
        grid1 = ngrid == 1 and nother == 0
        sag = psa[pg] if grid1 else 0
        # RK4's usual step, d on the grid: carried, Hermite, grid (the dispatch-free block)
        hg = (npts == 3 and pkind[0] == _CARRY and pkind[1] == _HRING and pkind[2] == _GRID
              and carry_pt == 2)
        hg_loc = hg and loc_now and pdet == 2 and pmid == 1
        # the stencil copies are called with the step's shape as literal constants (Euler,
        # Heun, RK4; the switch): with these as run-time values their node loop stayed
        # ~2.5x slower (see "Stencil runs")
        st_shape = 0
        if st_on and not loc_now and not spec_now and not hermite:
            if grid1 and npts == 1 and pg == 0 and carry_pt == -1 and ns == 1:
                st_shape = 1
            elif grid1 and npts == 2 and pg == 1 and carry_pt == 1 and ns == 2:
                st_shape = 2
        elif st_on and not loc_now and not spec_now and hg and rk4_classic:
            st_shape = 4
        # a step tile: this step and the next ones of the same shape, up to ntile, which
        # each block advances in turn (see "Step tiles")
        # the scalars of the block calls in tuples (see "Calls of at most 30 arguments")
        stp = (h, blowup, spec_now)
        hw1 = (pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3]) if npts > 1 else (0.0, 0.0, 0.0, 0.0)
        nt = 1
        if ntile > 1 and st_shape == 4:
            nt = _tile_slots(step, min(ntile, nsteps - step), K, frac, zero_hist, hermite, kspec,
                             pt_c, ptau[1], R, tsl)
        hg_pre = _HG_BLOCKS and hg and not loc_now and st_shape != 4
        if hg_pre:  # (all nodes' before any block's edge slots read them)
            for tid in nb.prange(nthr):
                for blk in range(tid * nblk // nthr, (tid + 1) * nblk // nthr):
                    if fam00:
                        _hg_points(blk * bsz, min(n, blk * bsz + bsz), ring_x, ring_dx, psa[1],
                                   psb[1], hw1, psa[2], cp, ccode, k0, fam1, pcode, hg_pts)
                    else:
                        _hg_points(blk * bsz, min(n, blk * bsz + bsz), ring_x, ring_dx, psa[1],
                                   psb[1], hw1, psa[2], cp, ccode, k0, (), pcode, hg_pts)
        for tid in nb.prange(nthr):
            # thread tid's blocks, each in its own scratch; the results are stored in the
            # loop body itself: numba's parfor analysis then sees the writes to ``part``
            # (stored by the callee, they were read stale); each dispatch-free block twice:
            # the copy with the family codes as constants for the paper's plant with
            # quadratic costs, and the general one (see the module docstring)
            for blk in range(tid * nblk // nthr, (tid + 1) * nblk // nthr):
                blo = blk * bsz
                bhi = min(n, blo + bsz)
                if _HG_BLOCKS and nt > 1:
                    # the tile's steps, one after the other for this block; the point-0
                    # effort sum of a step is the previous one's point-2 sum (_hg_runs)
                    e2p = _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry,
                                        st_scr[tid])
                    for j in range(nt):
                        if use_sat:
                            r0, r1, r2, r3 = _hg_runs(
                                blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u, cb, ring_x,
                                ring_dx, carry, dx_spec, tsl[j, 0], tsl[j, 1], tsl[j, 2], tsl[j, 3],
                                pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3], tsl[j, 4], stage_pt, 4, A,
                                bw, h, blowup, False, indptr, indices, weights, pp, pcode, cp,
                                ccode, theta, eps, k0, sigma, True, fam1, st_scr[tid], e2p, tw)
                        else:
                            r0, r1, r2, r3 = _hg_runs(
                                blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u, cb, ring_x,
                                ring_dx, carry, dx_spec, tsl[j, 0], tsl[j, 1], tsl[j, 2], tsl[j, 3],
                                pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3], tsl[j, 4], stage_pt, 4, A,
                                bw, h, blowup, False, indptr, indices, weights, pp, pcode, cp,
                                ccode, theta, eps, k0, sigma, False, fam1, st_scr[tid], e2p, tw)
                        e2p = r2
                        part[j, blk, 0] = r0
                        part[j, blk, 1] = r1
                        part[j, blk, 2] = r2
                        part[j, blk, 3] = r3
                        part[j, blk, 4] = 0.0  # (no located corners in tiles)
                    continue
                if _EULER_RUNS and st_shape == 1 and use_sat:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 1, pkind, 0, sag, stage_pt, -1, 1, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, True, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _EULER_RUNS and st_shape == 1:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 1, pkind, 0, sag, stage_pt, -1, 1, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, False, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _HEUN_RUNS and st_shape == 2 and use_sat:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 2, pkind, 1, sag, stage_pt, 1, 2, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, True, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _HEUN_RUNS and st_shape == 2:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 2, pkind, 1, sag, stage_pt, 1, 2, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, False, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _GRID_BLOCKS and grid1 and not loc_now and fam00:
                    r0, r1, r2, r3 = _block_grid(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                 hermite, npts, pkind, pg, sag, stage_pt, carry_pt,
                                                 ns, A, bw, stp, indptr, indices, weights, pp,
                                                 pcode, cp, ccode, law, fam1, (0.0, 0.0, 0.0))
                    r4 = 0.0
                elif _GRID_BLOCKS and grid1 and not loc_now:
                    r0, r1, r2, r3 = _block_grid(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                 hermite, npts, pkind, pg, sag, stage_pt, carry_pt,
                                                 ns, A, bw, stp, indptr, indices, weights, pp,
                                                 pcode, cp, ccode, law, (), (0.0, 0.0, 0.0))
                    r4 = 0.0
                elif _HG_BLOCKS and st_shape == 4 and use_sat:
                    e2p = _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry,
                                        st_scr[tid])
                    r0, r1, r2, r3 = _hg_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u,
                                              cb, ring_x, ring_dx, carry, dx_spec, s0, s1, psa[1],
                                              psb[1], pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3],
                                              psa[2], stage_pt, 4, A, bw, h, blowup, False, indptr,
                                              indices, weights, pp, pcode, cp, ccode, theta, eps,
                                              k0, sigma, True, fam1, st_scr[tid], e2p, tw)
                    r4 = 0.0
                elif _HG_BLOCKS and st_shape == 4:
                    e2p = _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry,
                                        st_scr[tid])
                    r0, r1, r2, r3 = _hg_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u,
                                              cb, ring_x, ring_dx, carry, dx_spec, s0, s1, psa[1],
                                              psb[1], pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3],
                                              psa[2], stage_pt, 4, A, bw, h, blowup, False, indptr,
                                              indices, weights, pp, pcode, cp, ccode, theta, eps,
                                              k0, sigma, False, fam1, st_scr[tid], e2p, tw)
                    r4 = 0.0
                elif hg_pre and fam00:
                    r0, r1, r2, r3 = _block_hg(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                               psa[1], psb[1], hw1, psa[2], stage_pt, ns, A, bw,
                                               stp, indptr, indices, weights, pp, pcode, cp,
                                               ccode, law, fam1, (0.0, 0.0, 0.0), hg_pts, True)
                    r4 = 0.0
                elif hg_pre:
                    r0, r1, r2, r3 = _block_hg(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                               psa[1], psb[1], hw1, psa[2], stage_pt, ns, A, bw,
                                               stp, indptr, indices, weights, pp, pcode, cp,
                                               ccode, law, (), (0.0, 0.0, 0.0), hg_pts, True)
                    r4 = 0.0
                elif _LOCATE and _HG_BLOCKS and hg_loc and fam00:
                    r0, r1, r2, r3, r4 = _block_locate_hg(
                        (blk, bsz, n, s0, s1), ring_x, ring_dx, carry, dx_spec, dx_end, psa[1],
                        psb[1], hw1, psa[2], stage_pt, ns, A, bw, stp, indptr, indices, weights,
                        pp, pcode, cp, ccode, law, (sv0, R, kspec), cs, ecode, ocode, scratch,
                        fam1)
                elif _LOCATE and _HG_BLOCKS and hg_loc:
                    r0, r1, r2, r3, r4 = _block_locate_hg(
                        (blk, bsz, n, s0, s1), ring_x, ring_dx, carry, dx_spec, dx_end, psa[1],
                        psb[1], hw1, psa[2], stage_pt, ns, A, bw, stp, indptr, indices, weights,
                        pp, pcode, cp, ccode, law, (sv0, R, kspec), cs, ecode, ocode, scratch,
                        ())
                elif _LOCATE and loc_now:
                    r0, r1, r2, r3, r4 = _block_locate(
                        (blk, bsz, n, s0, s1), ring_x, ring_dx, carry, dx_spec, dx_end,
                        (hermite, npts, carry_pt, ns, pdet, pmid), pkind, psa, psb, ptau, pw,
                        stage_pt, A, bw, stp, indptr, indices, weights, pp, pcode, cp, ccode, law,
                        (sv0, R, kspec), cs, ecode, ocode, scratch)
                else:
                    r0, r1, r2, r3 = _block((blk, bsz, n), ring_x, ring_dx, carry, dx_spec, dx_end,
                                            s0, s1, hermite, npts, pkind, psa, psb, ptau, pw,
                                            stage_pt, carry_pt, ns, A, bw, stp, indptr, indices,
                                            weights, pp, pcode, cp, ccode, law)
                    r4 = 0.0
                part[0, blk, 0] = r0
                part[0, blk, 1] = r1
                part[0, blk, 2] = r2
                part[0, blk, 3] = r3
                part[0, blk, 4] = r4
        # the tile's steps in order (one step outside tiles): every slot they wrote is
        # still in the ring (nt < R)
        for jt in range(nt):
            stq = step + jt
            s0 = _slot(stq, R)
            s1 = _slot(stq + 1, R)
            # control effort, stage by stage as the general kernel adds it (points shared)
            e0 = part[jt, 0, 0]
            e1 = part[jt, 0, 1]
            e2 = part[jt, 0, 2]
            nbad = part[jt, 0, 3]
            ext = part[jt, 0, 4]
            for blk in range(1, nblk):
                e0 += part[jt, blk, 0]
                e1 += part[jt, blk, 1]
                e2 += part[jt, blk, 2]
                nbad += part[jt, blk, 3]
                ext += part[jt, blk, 4]
            for j in range(ns):
                pt = stage_pt[j]
                eff = e0 if pt == 0 else (e1 if pt == 1 else e2)
                stats[S_EFFORT] += h * bw[j] * eff
            if ext != 0.0:
                stats[S_EFFORT] += ext
            if nbad > 0.0:
                stats[S_STATUS] = STATUS_DIVERGED
                stats[S_FAIL_STEP] = stq + 1
                for i in range(n):
                    last_x[i] = ring_x[s0, i]
                stats[S_LAST_STEP] = stq
                stats[S_SAVED] = ptr
                return
            if carry_stage >= 0:
                have_carry = not carry_invalid
            if ptr < nsave and save_steps[ptr] == stq + 1:
                for i in nb.prange(n):
                    out_x[ptr, i] = ring_x[s1, i]
                ptr += 1
            if stq + 1 >= win_start:
                _window_pass(ring_x[s1], cp, ccode, xstar, win_min, win_max, win_mean_sum, stats)
        step += nt
    s1 = _slot(nsteps, R)
    for i in range(n):
        last_x[i] = ring_x[s1, i]
    stats[S_LAST_STEP] = nsteps
    stats[S_SAVED] = ptr


# The compiled member loops (see sidt.engine.members), keyed (mode, locate, method name):
# ``members`` loops run serially over their node blocks, members on threads; ``nodes``
# loops run one member at a time with the block loop on numba's threads (one parallel
# region a step).  Each loop holds only the blocks its method and kink mode use (the
# constants above): measured cold on a 2-core Zen 3 VM (benchmarks/bench_compile.py), the
# RK4 loop without located kinks compiles in ~35 s, where one loop with every block took
# ~250 s (in both locate variants).
def _member_loop(mode: str, locate: bool, method: str) -> Any:
    """The member loop for ``mode``, located kinks or not, and the method ``method``."""
    name = f"_member_fast_{mode}{'_locate' if locate else ''}_{method}"
    rk4 = method == "rk4"
    return compiled_variant(_member_fast, name, parallel=mode == "nodes", _LOCATE=locate,
                            _GRID_BLOCKS=not rk4, _EULER_RUNS=method == "euler",
                            _HEUN_RUNS=method == "heun", _HG_BLOCKS=rk4)


#: (mode, locate, method) -> compiled loop; each compiles on first use, for one signature
MEMBER_LOOPS = {(mode, locate, method): _member_loop(mode, locate, method)
                for mode in ("members", "nodes") for locate in (False, True)
                for method in FAST_METHODS}


def run_batch_fast(loop, threads, nthr, tile, hist_x, hist_dx, dx_end, indptr, indices, weights,
                   st_off, st_ptr, st_lo, st_hi, pp, cost_p, ctrl_p, g_min, A, bw, cs, pt_c,
                   pt_first, stage_pt, carry_stage, hermite, h, nsteps, K, frac, zero_hist, pdet,
                   save_steps, win_start, blowup, xstar, out_x, last_x, win_min, win_max,
                   win_mean_sum, stats) -> float:
    """Advance every member with the compiled member ``loop`` (:data:`MEMBER_LOOPS`), on up
    to ``threads`` threads (:func:`sidt.engine.members.run_members`); ``nthr``: the threads a
    node-parallel ``loop`` splits each member's node blocks over (1 for a members loop);
    ``tile``: the most steps of a step tile (see "Step tiles"; 1 for none).

    Batch-leading arrays: ``hist_x, hist_dx`` (B, H, n), ``dx_end`` (B, n), ``cost_p``
    (B, n, P), ``ctrl_p`` (B, C), ``K, frac`` (B,), ``xstar`` (B, 1), ``out_x`` (S, B, n)
    with each ``out_x[:, b]`` C-contiguous, ``last_x`` (B, n), ``win_min, win_max``
    (B, n, 1), ``win_mean_sum`` (B, 1), ``stats`` (B, N_STATS).  Each member writes only
    its own slices: results do not depend on the number of threads.  Returns the seconds
    spent compiling ``loop`` (or loading it from the cache) before the first member ran."""
    def member(b: int) -> tuple:
        return (hist_x[b], hist_dx[b], dx_end[b], indptr, indices, weights, st_off, st_ptr,
                st_lo, st_hi, nthr, tile, pp, cost_p[b], ctrl_p[b], g_min, A, bw, cs, pt_c,
                pt_first, stage_pt, carry_stage, hermite, h, nsteps, K[b], frac[b], zero_hist,
                pdet,
                save_steps, win_start, blowup, xstar[b], out_x[:, b], last_x[b], win_min[b],
                win_max[b], win_mean_sum[b], stats[b])

    return run_members(loop, member, hist_x.shape[0], threads)



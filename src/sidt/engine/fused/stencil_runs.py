"""The stencil runs of a network (:func:`stencil_runs`) and the drivers that take a block's
runs through the stencil copies and the nodes between them through the CSR blocks."""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.sparse as sp

from .common import _J
from .csr import _block_grid, _block_hg
from .stencil import (STENCIL_DEGREES, STENCIL_MIN_RUN, _SR_EV, _SR_UV, _SR_VG, _SR_YV,
                      _block_grid_st, _block_hg_st, _block_hg_st_1, _block_hg_st4,
                      _block_hg_st_fma, _block_hg_st_fma_1, _hg_scratch, _sum_efforts)

@nb.njit(cache=True, error_model="numpy")
def _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc, ca, cb, ring_x, ring_dx, carry, dx_spec, s0,
               s1, hermite, npts, pkind, pg, sa, stage_pt, carry_pt, ns, A, bw, h, blowup,
               spec_now, indptr, indices, weights, pp, pcode, cp, ccode, theta, eps, k0, sigma,
               use_sat, fam, scr):  # pragma: no cover - compiled
    """Block ``blk`` of a :func:`_block_grid` step taken in pieces: its stencil runs
    (``st_lo[r] .. st_hi[r] - 1`` for ``r`` in ``st_ptr[blk] .. st_ptr[blk + 1] - 1``) by
    :func:`_block_grid_st`, the nodes between them by :func:`_block_grid`, in node order,
    the effort sums carried from piece to piece (bitwise the block in one piece for the
    states; on networks of several blocks the runs add their effort terms in lanes).
    ``scr`` is the thread's scratch (:data:`ST_ROWS` rows of at least a block's nodes plus
    the stencil's reach: allocated once by the member loop, reused by the thread's blocks)."""
    lo = blk * bsz
    hi = min(n, lo + bsz)
    D = st_off.shape[0]
    lanes = bsz < n  # several blocks: the runs' effort terms are summed in lanes

    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    nbad = 0.0
    a = lo
    for r in range(st_ptr[blk], st_ptr[blk + 1]):
        ra = st_lo[r]
        if ra > a:
            e0, e1, e2, nb_ = _block_grid(a, ra, ring_x, ring_dx, carry, dx_spec, s0, s1, hermite,
                                          npts, pkind, pg, sa, stage_pt, carry_pt, ns, A, bw,
                                          (h, blowup, spec_now), indptr, indices, weights, pp,
                                          pcode, cp, ccode, (theta, eps, k0, sigma, use_sat), fam,
                                          (e0, e1, e2))
            nbad += nb_
        if D == 2:
            e0, e1, e2, nb_ = _block_grid_st(ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, s0,
                                             s1, hermite, npts, pkind, pg, sa, stage_pt,
                                             carry_pt, ns, A, bw, h, blowup, spec_now, indptr,
                                             weights, pc, ca, cb, theta, eps, k0, sigma, use_sat,
                                             e0, e1, e2, lanes,
                                             (st_off[0], st_off[1]), scr[_SR_EV:_SR_EV + 3],
                                             scr[_SR_UV])
        else:
            e0, e1, e2, nb_ = _block_grid_st(ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, s0,
                                             s1, hermite, npts, pkind, pg, sa, stage_pt,
                                             carry_pt, ns, A, bw, h, blowup, spec_now, indptr,
                                             weights, pc, ca, cb, theta, eps, k0, sigma, use_sat,
                                             e0, e1, e2, lanes,
                                             (st_off[0], st_off[1], st_off[2], st_off[3]),
                                             scr[_SR_EV:_SR_EV + 3], scr[_SR_UV])
        nbad += nb_
        a = st_hi[r]
    if a < hi:
        e0, e1, e2, nb_ = _block_grid(a, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, hermite,
                                      npts, pkind, pg, sa, stage_pt, carry_pt, ns, A, bw,
                                      (h, blowup, spec_now), indptr, indices, weights, pp, pcode,
                                      cp, ccode, (theta, eps, k0, sigma, use_sat), fam,
                                      (e0, e1, e2))
        nbad += nb_
    return e0, e1, e2, nbad


@nb.njit(**_J)
def _rk4_runs_csr(st_off):  # pragma: no cover - compiled
    """Whether RK4 takes the CSR block for the stencil runs of pattern ``st_off``: a
    two-slot pattern other than a ring's (i +- o, o > 1), since :func:`_block_hg_st`
    carries the edge to i - 1 from node i - 1.  One predicate for :func:`_hg_runs` and
    :func:`_carry_effort`, whose orders of the effort sums must agree."""
    return st_off.shape[0] == 2 and st_off[1] != 1


@nb.njit(cache=True, error_model="numpy")
def _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry, scr):  # pragma: no cover
    """Block ``blk``'s control-effort sum at point 0 of an RK4 step of :func:`_hg_runs`:
    the squares of the carried feedback ``carry`` (point 0 is carried) added in the order
    the block's pieces add their point-2 terms (the CSR nodes one by one, each run through
    :func:`_sum_efforts`, in lanes if the network has several blocks), so that it is
    bitwise the previous step's point-2 sum of the same block (``carry`` holds that
    step's point-2 law values).  Called before the block's step writes ``carry``."""
    lo = blk * bsz
    hi = min(n, lo + bsz)
    lanes = bsz < n
    csr_runs = _rk4_runs_csr(st_off)
    ev = scr[_SR_EV:_SR_EV + 1]
    e0 = 0.0
    a = lo
    for r in range(st_ptr[blk], st_ptr[blk + 1]):
        if csr_runs:
            break
        ra = st_lo[r]
        for ii in range(a, ra):
            x = carry[nb.uint64(ii)]
            e0 += x * x
        m = st_hi[r] - ra
        for q in range(m):
            x = carry[nb.uint64(ra + q)]
            ev[0, nb.uint64(q)] = x * x
        e0, _, _ = _sum_efforts(ev, m, 1, lanes, e0, 0.0, 0.0)
        a = st_hi[r]
    for ii in range(a, hi):
        x = carry[nb.uint64(ii)]
        e0 += x * x
    return e0


@nb.njit(cache=True, error_model="numpy")
def _hg_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc, ca, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
             ha, hb, w0, w1, w2, w3, sg, stage_pt, ns, A, bw, h, blowup, spec_now, indptr,
             indices, weights, pp, pcode, cp, ccode, theta, eps, k0, sigma, use_sat,
             fam, scr, e0, tw):  # pragma: no cover - compiled
    """:func:`_grid_runs` for :func:`_block_hg` / :func:`_block_hg_st` (``scr``: the same;
    on networks of several blocks the rings' runs take :func:`_block_hg_st_fma`, whose
    states agree with the block in one piece to rounding: "Fused multiply-adds").

    The block's point-0 effort sum is not added here: it is the previous step's point-2
    sum of the block, bit for bit (point 0 is carried from point 2), which the member loop
    passes as ``e0`` (from its last step in a step tile, else :func:`_carry_effort`) and
    gets back.  Squaring and summing it again was ~4 % of an RK4 block on a ring."""
    lo = blk * bsz
    hi = min(n, lo + bsz)
    D = st_off.shape[0]
    lanes = bsz < n  # several blocks: the runs' effort terms are summed in lanes

    rfirst = st_ptr[blk]
    rend = st_ptr[blk + 1]
    if _rk4_runs_csr(st_off):
        rend = rfirst  # (the CSR block for all the block's nodes: the same bits)
    # D = 4: the scratch rows of the block's runs (:func:`_hg_scratch`), from the first
    # run's lowest neighbour to the last run's highest
    base = 0
    if D != 2 and rend > rfirst:
        omin = 0
        omax = 0
        for s in range(D):
            omin = min(omin, st_off[s])
            omax = max(omax, st_off[s])
        base = st_lo[rfirst] + omin
        _hg_scratch(base, st_hi[rend - 1] + omax - base, ring_x, ring_dx, ha, hb, w0, w1, w2, w3,
                    sg, ca, cb, k0, scr[_SR_YV], scr[_SR_VG:_SR_VG + 2])
    # (the pieces' point-0 sums are left at zero: see above)
    e1 = 0.0
    e2 = 0.0
    nbad = 0.0
    a = lo
    for r in range(rfirst, rend):
        ra = st_lo[r]
        if ra > a:
            _, e1, e2, nb_ = _block_hg(a, ra, ring_x, ring_dx, carry, dx_spec, s0, s1, ha, hb,
                                       (w0, w1, w2, w3), sg, stage_pt, ns, A, bw,
                                       (h, blowup, spec_now), indptr, indices, weights, pp,
                                       pcode, cp, ccode, (theta, eps, k0, sigma, use_sat), fam,
                                       (0.0, e1, e2), ring_x[:0], False)
            nbad += nb_
        if D == 2:  # (one call site per copy: see sidt.engine.fused.stencil)
            sl = (s0, s1, ha, hb, sg)
            hw = (w0, w1, w2, w3)
            stp = (h, blowup)
            cf = (pc, ca, theta, eps, k0, sigma)
            offs = (st_off[0], st_off[1])
            # several blocks: the contracted copies ("Fused multiply-adds")
            if lanes and pc == 1.0:
                blk_out = _block_hg_st_fma_1(
                    ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw,
                    stp, spec_now, indptr, weights, tw, cf, cb, use_sat, (0.0, e1, e2), lanes,
                    offs, scr)
            elif lanes:
                blk_out = _block_hg_st_fma(
                    ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw,
                    stp, spec_now, indptr, weights, tw, cf, cb, use_sat, (0.0, e1, e2), lanes,
                    offs, scr)
            elif pc == 1.0:
                blk_out = _block_hg_st_1(
                    ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw,
                    stp, spec_now, indptr, weights, tw, cf, cb, use_sat, (0.0, e1, e2), lanes,
                    offs, scr)
            else:
                blk_out = _block_hg_st(
                    ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw,
                    stp, spec_now, indptr, weights, tw, cf, cb, use_sat, (0.0, e1, e2), lanes,
                    offs, scr)
            _, e1, e2, nb_ = blk_out
        else:
            _, e1, e2, nb_ = _block_hg_st4(ra, st_hi[r], ring_x, ring_dx, carry, dx_spec, s0,
                                           s1, sg, stage_pt, ns, A, bw, h, blowup, spec_now,
                                           indptr, weights, pc, theta, eps, sigma, use_sat, 0.0,
                                           e1, e2, lanes,
                                           (st_off[0], st_off[1], st_off[2], st_off[3]), base,
                                           scr)
        nbad += nb_
        a = st_hi[r]
    if a < hi:
        _, e1, e2, nb_ = _block_hg(a, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, ha, hb,
                                   (w0, w1, w2, w3), sg, stage_pt, ns, A, bw,
                                   (h, blowup, spec_now), indptr, indices, weights, pp, pcode, cp,
                                   ccode, (theta, eps, k0, sigma, use_sat), fam, (0.0, e1, e2),
                                   ring_x[:0], False)
        nbad += nb_
    return e0, e1, e2, nbad


def stencil_runs(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray,
                 bsz: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The stencil runs of a network for the fused blocks, per block of ``bsz`` nodes.

    A *stencil node* i has the CSR row ``i + off[0], ..., i + off[D - 1]`` (in CSR order)
    for one offset pattern ``off`` of the network, with D in :data:`STENCIL_DEGREES`, and
    each of its edge weights equal to the mirrored one (a_ij = a_ji exactly: RK4's stencil
    copy computes each edge's consensus term once, for both ends; a network built with
    ``validate=False`` may lack it); the pattern is symmetric (``off[D - 1 - s] = -off[s]``),
    else there are no runs.  The
    interior of a ring (``off = (-1, 1)``), of a 2k-regular ring with k = 2, of a row-major
    2-D grid (``(-W, -1, 1, W)``; its runs end at the border columns, so a grid needs more
    than ``STENCIL_MIN_RUN + 1`` columns).  The pattern is that of the one of a few nodes in
    the middle of the network (degree in :data:`STENCIL_DEGREES`) that fits most nodes.  Runs of
    consecutive stencil nodes are cut at the block boundaries; pieces shorter than
    :data:`STENCIL_MIN_RUN` are left to the CSR blocks.  O(n) time and memory.

    Returns
    -------
    off : numpy.ndarray of int64, shape (D,)
        The offsets (empty: no stencil runs).
    ptr : numpy.ndarray of int64, shape (nblk + 1,)
        The runs of block b are ``ptr[b] .. ptr[b + 1] - 1``.
    lo, hi : numpy.ndarray of int64
        Run r covers nodes ``lo[r] .. hi[r] - 1``.
    """
    n = indptr.size - 1
    nblk = (n + bsz - 1) // bsz
    none = (np.zeros(0, np.int64), np.zeros(nblk + 1, np.int64), np.zeros(0, np.int64),
            np.zeros(0, np.int64))
    if n < STENCIL_MIN_RUN:
        return none
    deg = np.diff(indptr)
    node = np.arange(n, dtype=np.int64)
    # the pattern of the candidate that covers the most nodes (one candidate can sit on a
    # border or a wrap-around, e.g. column 0 of a torus with an even number of rows)
    best_ok, off = None, None
    for cand in (n // 2, n // 2 + 1, n // 3, (2 * n) // 3 + 1):
        D = int(deg[cand])
        if D not in STENCIL_DEGREES:
            continue
        c_off = (indices[indptr[cand]:indptr[cand + 1]] - cand).astype(np.int64)
        ok = deg == D
        start = np.minimum(indptr[:-1], max(indices.size - D, 0))
        for s in range(D):
            ok &= indices[start + s] == node + c_off[s]
        if best_ok is None or ok.sum() > best_ok.sum():
            best_ok, off = ok, c_off
    if best_ok is None or not np.array_equal(off, -off[::-1]):
        return none
    # the mirrored weight of every stored entry (the position of entry (j, i) for (i, j)),
    # by a counting-sort transpose of the entry positions; O(n + nnz)
    pos = sp.csr_matrix((np.arange(1, indices.size + 1, dtype=np.int64), indices, indptr),
                        shape=(n, n)).T.tocsr()
    pos.sort_indices()
    if not (np.array_equal(pos.indptr, indptr) and np.array_equal(pos.indices, indices)):
        return none  # (not a symmetric pattern: validate=False)
    mirrored = weights[pos.data - 1] == weights
    ok = best_ok
    D = off.size
    start = np.minimum(indptr[:-1], max(indices.size - D, 0))
    for s in range(D):
        ok &= mirrored[start + s]
    edges = np.diff(np.concatenate(([0], ok.view(np.int8), [0])))
    r_lo = np.flatnonzero(edges == 1)
    r_hi = np.flatnonzero(edges == -1)
    keep = r_hi - r_lo >= STENCIL_MIN_RUN
    lo_l: list[int] = []
    hi_l: list[int] = []
    counts = np.zeros(nblk, np.int64)
    for a, b in zip(r_lo[keep].tolist(), r_hi[keep].tolist()):
        while a < b:
            blk = a // bsz
            c = min(b, (blk + 1) * bsz)
            if c - a >= STENCIL_MIN_RUN:
                lo_l.append(a)
                hi_l.append(c)
                counts[blk] += 1
            a = c
    if not lo_l:
        return none
    ptr = np.zeros(nblk + 1, np.int64)
    np.cumsum(counts, out=ptr[1:])
    return off, ptr, np.array(lo_l, np.int64), np.array(hi_l, np.int64)


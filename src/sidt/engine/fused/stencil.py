"""The stencil copies of the dispatch-free blocks (vectorised node loops for rings, 2k-rings
and grids; see "Stencil runs" in :mod:`sidt.engine.fused`) and their effort sums."""

from __future__ import annotations

import numba as nb

from ...families.dispatch import (PAPER as _PAPER, QS as _QS, cost_grad as _grad_val,
                                  drift as _f_val)
from ...controllers.sidt import edge_share, gradient_term, law_edge
from ..vector_sum import lane_sums16
from .common import _CARRY, _J, _ZERO, _rk4_classic, _rk_combine, _stage_coeffs

# ------------------------------------------------------------- stencil runs (vectorised)
#: node degrees with a stencil copy of the dispatch-free blocks (a ring, a 2k-regular ring
#: with k = 2, the inside of a 2-D grid); each is one more compiled copy of each block
STENCIL_DEGREES = (2, 4)

#: runs of stencil nodes shorter than this take the CSR blocks (a stencil piece has a
#: vector prologue and epilogue in each of its loops)
STENCIL_MIN_RUN = 64

# the row widths of the paper's plant and of quadratic costs (the stencil copies' families)
_ST_PW = 2
_ST_CW = 4


#: rows of a thread's stencil scratch (``st_scr`` of the member loop): the Hermite states
#: (RK4, four edge slots), the gradient terms at two points (the same), the effort terms of
#: three points, the law at two points
_SR_YV = 0
_SR_VG = 1
_SR_EV = 3
_SR_UV = 6
ST_ROWS = 8

#: interleaved partial sums of a stencil run's effort terms (networks of several blocks;
#: :func:`_lane_sum` and :func:`sidt.engine.vector_sum.lane_sums16` are written out for this count)
EFFORT_LANES = 16


@nb.njit(cache=True, error_model="numpy")
def _lane_sum(ev, p, m):  # pragma: no cover - compiled
    """``ev[p, 0] + ... + ev[p, m - 1]`` in :data:`EFFORT_LANES` interleaved partial sums
    (lane l takes the terms q with q mod 16 = l, in order of q), combined pairwise: sixteen
    independent chains of additions instead of one, in four 4-wide vectors
    (:func:`sidt.engine.vector_sum.lane_sums16`; the last ``m mod 16`` terms here)."""
    m16 = m - m % EFFORT_LANES
    (l0, l1, l2, l3, l4, l5, l6, l7, l8, l9, l10, l11, l12, l13, l14,
     l15) = lane_sums16(ev, p, m16)
    t = m - m16
    if t > 0:
        l0 += ev[p, nb.uint64(m16)]
    if t > 1:
        l1 += ev[p, nb.uint64(m16 + 1)]
    if t > 2:
        l2 += ev[p, nb.uint64(m16 + 2)]
    if t > 3:
        l3 += ev[p, nb.uint64(m16 + 3)]
    if t > 4:
        l4 += ev[p, nb.uint64(m16 + 4)]
    if t > 5:
        l5 += ev[p, nb.uint64(m16 + 5)]
    if t > 6:
        l6 += ev[p, nb.uint64(m16 + 6)]
    if t > 7:
        l7 += ev[p, nb.uint64(m16 + 7)]
    if t > 8:
        l8 += ev[p, nb.uint64(m16 + 8)]
    if t > 9:
        l9 += ev[p, nb.uint64(m16 + 9)]
    if t > 10:
        l10 += ev[p, nb.uint64(m16 + 10)]
    if t > 11:
        l11 += ev[p, nb.uint64(m16 + 11)]
    if t > 12:
        l12 += ev[p, nb.uint64(m16 + 12)]
    if t > 13:
        l13 += ev[p, nb.uint64(m16 + 13)]
    if t > 14:
        l14 += ev[p, nb.uint64(m16 + 14)]
    return ((((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7)))
            + (((l8 + l9) + (l10 + l11)) + ((l12 + l13) + (l14 + l15))))


@nb.njit(cache=True, error_model="numpy", fastmath=False)  # (see "Fused multiply-adds")
def _sum_efforts(ev, m, npts, lanes, e0, e1, e2):  # pragma: no cover - compiled
    """Add a stencil run's stored effort terms ``ev[p, :m]`` (p < ``npts``) to the running
    sums ``e0, e1, e2``.

    ``lanes`` False (a network of one block, :data:`ONE_BLOCK_MAX` nodes at most): term by
    term in node order, the general kernel's sum exactly; the sums of the points advance
    together in one loop (independent chains, not one after the other).
    ``lanes`` True (several blocks, whose effort is the fused kernel's own sum, block by
    block): the run's terms by :func:`_lane_sum`, its total added to the running sum (a
    single chain of dependent additions is latency-bound).  Either way the order depends on the network alone, so every
    number of threads gives the same bits."""
    if lanes:
        e0 += _lane_sum(ev, 0, m)
        if npts > 1:
            e1 += _lane_sum(ev, 1, m)
        if npts > 2:
            e2 += _lane_sum(ev, 2, m)
    elif npts == 1:
        for q in range(m):
            e0 += ev[0, nb.uint64(q)]
    elif npts == 2:
        for q in range(m):
            e0 += ev[0, nb.uint64(q)]
            e1 += ev[1, nb.uint64(q)]
    else:
        for q in range(m):
            e0 += ev[0, nb.uint64(q)]
            e1 += ev[1, nb.uint64(q)]
            e2 += ev[2, nb.uint64(q)]
    return e0, e1, e2


@nb.njit(cache=True, error_model="numpy")
def _block_grid_st(lo, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, hermite, npts, pkind, pg,
                   sa, stage_pt, carry_pt, ns, A, bw, h, blowup, spec_now, indptr, weights, pc,
                   ca, cb, theta, eps, k0, sigma, use_sat, e0, e1, e2, lanes,
                   offs, ev, uv):  # pragma: no cover - compiled
    """:func:`_block_grid` for a run of *stencil nodes* ``lo .. hi - 1``: node i's CSR row is
    ``i + offs[0], ..., i + offs[D - 1]`` (D = ``len(offs)``, a compile-time constant), so
    every node of the run has D edge slots, numbered on from ``indptr[lo]``.  The same
    operations in the same order on every node (bitwise the same results), arranged so that
    LLVM vectorises the node loops (the law, then the stages; see "Stencil runs" in the
    module docstring): the
    neighbours are ``i + offs[s]`` (no index loads), the D-slot loop is unrolled, and the
    effort terms are stored and summed after the loop (:func:`_sum_efforts`; ``lanes``:
    in interleaved lanes, for networks of several blocks).  The paper's plant with coefficient ``pc`` and quadratic costs with weight
    ``ca`` (both uniform) and linear terms ``cb`` (n,); ``ev`` (3, >= m) and ``uv``
    (>= m,) are scratch rows (the thread's, allocated once per call of the member loop and
    reused by its blocks)."""
    pcode = _PAPER  # the paper's plant, quadratic costs (only)
    ccode = _QS
    D = len(offs)
    m = hi - lo
    # ev: the effort terms of the run's nodes, per point
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    kind0 = pkind[0]  # (the kinds of the other points: carried or zero)
    kind1 = pkind[1] if npts > 1 else _ZERO
    kind2 = pkind[2] if npts > 2 else _ZERO
    eb = indptr[lo]
    # two loops: the law at the grid point into ``uv``, then the stages and the combination
    # (one loop of both ran ~10 % slower; see "Stencil runs")
    for ii in range(lo, hi):
        i = nb.uint64(ii)
        ci = pc
        yi = ring_x[sa, i]
        # the gradient terms -k0 grad phi_k(y_k) recomputed where they are read (the
        # same operations: bitwise the values a scratch row would hold, one pass fewer)
        vi = gradient_term(k0, _grad_val(ccode, yi, ca, 0.0, cb[i]))
        ni = abs(vi)
        out = vi
        e = eb + D * (ii - lo)
        for s in range(D):
            j = nb.uint64(ii + offs[s])
            yj = ring_x[sa, j]
            vj = gradient_term(k0, _grad_val(ccode, yj, ca, 0.0, cb[j]))
            out = law_edge(out, ni, yi, yj, vj, theta * weights[nb.uint64(e + s)], eps, sigma,
                           use_sat)
        uv[nb.uint64(ii - lo)] = out - _f_val(pcode, ci, 0.0, 0.0, yi)  # (g = 1: no division)
    nbad = 0
    for ii in range(lo, hi):
        i = nb.uint64(ii)
        gi = 1.0
        ci = pc
        v = uv[nb.uint64(ii - lo)]
        cv = carry[i] if carry_pt >= 0 else 0.0
        xi0 = v if pg == 0 else (cv if kind0 == _CARRY else 0.0)
        q0 = nb.uint64(ii - lo)
        ev[0, q0] = xi0 * xi0
        xi1 = 0.0
        xi2 = 0.0
        if npts > 1:
            xi1 = v if pg == 1 else (cv if kind1 == _CARRY else 0.0)
            ev[1, q0] = xi1 * xi1
        if npts > 2:
            xi2 = v if pg == 2 else (cv if kind2 == _CARRY else 0.0)
            ev[2, q0] = xi2 * xi2
        x = ring_x[s0, i]
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, 0.0, 0.0, gi, h, ns, a10, a20, a21, a30,
                               a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        if hermite:
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        nbad += 0 if abs(acc) <= blowup else 1
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, 0.0, 0.0, acc)
    e0, e1, e2 = _sum_efforts(ev, m, npts, lanes, e0, e1, e2)
    return e0, e1, e2, float(nbad)


@nb.njit(**_J)
def _mirror_term(g, use_sat):  # pragma: no cover - compiled
    """The term of the edge's other end from the ``g`` of one end
    (:func:`sidt.controllers.sidt.edge_share`; the
    consensus terms are antisymmetric: a_ij = a_ji, y_i - y_j = -(y_j - y_i) and |v_i| +
    |v_j| = |v_j| + |v_i| exactly, so the other end's term is exactly ``-g``).  Only a zero's
    sign needs care: sat: ``0.0 - g`` (the other end's ``ta * dk + c * dk`` at ``dk = 0`` is
    +0.0); sign: -0.0 stays -0.0 (both ends leave their sums as they are).  What remains is a
    zero's sign in a law value that is exactly zero (e.g. y_j = -0.0, y_i = +0.0), which no
    later operation of the step turns into a different number."""
    if use_sat:
        return 0.0 - g
    return g if g == 0.0 else -g


# Build-time constants of the variants of _block_hg_st_ops (sidt.engine.members.compiled_variant;
# False in the template): the plant coefficient is 1.0; the law's edge terms are summed in the
# contracted copy's order
_PC1 = False
_REASSOC = False


@nb.njit(cache=True, error_model="numpy")
def _block_hg_st_ops(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw, stp,
                     spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes, offs,
                     scr):  # pragma: no cover - compiled
    """:func:`_block_hg` for a run of stencil nodes with two edge slots ``offs = (-1, 1)``
    (rings), arranged as :func:`_block_grid_st` (bitwise the same results, a zero's sign
    aside: :func:`_mirror_term`, when compiled as written, :func:`_block_hg_st`; to
    rounding as :func:`_block_hg_st_fma`).  ``sl`` the slots ``(s0, s1, ha, hb, sg)``, ``hw`` the
    Hermite weights, ``stp = (h, blowup)``, ``cf = (pc, ca, theta, eps, k0, sigma)``,
    ``tw`` theta times each node's CSR slot-1 weight (n,: the member loop's compact copy;
    node ``lo``'s slot-0 weight is read from ``weights``), ``es`` the running effort sums
    (``e0`` is passed through: see :func:`_hg_runs`), ``scr`` the thread's scratch
    (:data:`ST_ROWS` rows, as in :func:`_hg_runs`).  The template of the four copies the
    runs call (below): ``_REASSOC`` whether the law's edge terms are summed as the CSR
    block does or in the shorter order of the contracted copy, ``_PC1`` whether the plant
    coefficient ``pc`` is the constant 1.0.

    Each edge's consensus term is computed once: node i computes its edge to i + 1 and
    takes its edge to i - 1 from node i - 1's iteration (:func:`_mirror_term` of it; the
    weights are mirrored, which :func:`stencil_runs` checks), a value carried from one
    iteration of the vectorised node loop to the next.  The same loop evaluates both
    ends' delayed states at the cubic Hermite point (point 1) and their gradient terms at
    both points (point 2 is a grid time, read in place) straight from the ring, and sums
    the law per node in CSR order: in a pass of their own (:func:`_hg_scratch`, as
    :func:`_block_hg_st4` still has) these were ~15 % of an RK4 run on a 10^4 ring, and
    evaluated twice here they fill the time of the edge terms' divisions; the edge terms
    in scratch rows, read by a separate law pass, cost 3-6 % more.  The
    stages and the combination follow in a second node loop (see "Stencil runs" in the
    module docstring for the measurements).  The combination is :func:`_rk_combine`'s for
    the classic RK4 tableau with its zeros and stage points written out (the member loop
    takes this copy only for that tableau): with them as run-time values the vector loop
    kept their selects (~12 % of the block, D = 2, in cache)."""
    pcode = _PAPER  # the paper's plant, quadratic costs (only)
    ccode = _QS
    s0, s1, ha, hb, sg = sl
    w0, w1, w2, w3 = hw
    h, blowup = stp
    pc, ca, theta, eps, k0, sigma = cf
    if _PC1:  # (a build-time constant: LLVM drops the multiplications by it, exactly)
        pc = 1.0
    e0, e1, e2 = es
    m = hi - lo
    ev = scr[_SR_EV + 1:_SR_EV + 3]  # (points 1 and 2; point 0's sum: see _hg_runs)
    uv = scr[_SR_UV:_SR_UV + 2]
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    eb = indptr[lo]
    # the edge (lo - 1, lo) at both points: the terms of its lower end, with node lo's
    # slot-0 weight (mirrored: the same value)
    j = nb.uint64(lo - 1)
    k = nb.uint64(lo)
    ya = w0 * ring_x[ha, j] + w1 * ring_dx[ha, j] + w2 * ring_x[hb, j] + w3 * ring_dx[hb, j]
    yb = w0 * ring_x[ha, k] + w1 * ring_dx[ha, k] + w2 * ring_x[hb, k] + w3 * ring_dx[hb, k]
    ga = ring_x[sg, j]
    gb = ring_x[sg, k]
    ta = theta * weights[nb.uint64(eb)]
    t1 = edge_share(abs(gradient_term(k0, _grad_val(ccode, ya, ca, 0.0, cb[j]))), ya, yb,
                    gradient_term(k0, _grad_val(ccode, yb, ca, 0.0, cb[k])), ta, eps, sigma,
                    use_sat)
    t2 = edge_share(abs(gradient_term(k0, _grad_val(ccode, ga, ca, 0.0, cb[j]))), ga, gb,
                    gradient_term(k0, _grad_val(ccode, gb, ca, 0.0, cb[k])), ta, eps, sigma,
                    use_sat)
    # the law at both points into ``uv`` (point 1: the past by cubic Hermite; point 2: at
    # a grid time, the ring), node by node: node i's edge to i + 1 is computed here, and
    # its edge to i - 1 is the previous node's (``t1``, ``t2``, mirrored); both ends'
    # states and gradient terms are evaluated from the ring
    for ii in range(lo, hi):
        i = nb.uint64(ii)
        k = nb.uint64(ii + 1)
        ya = w0 * ring_x[ha, i] + w1 * ring_dx[ha, i] + w2 * ring_x[hb, i] + w3 * ring_dx[hb, i]
        yb = w0 * ring_x[ha, k] + w1 * ring_dx[ha, k] + w2 * ring_x[hb, k] + w3 * ring_dx[hb, k]
        ga = ring_x[sg, i]
        gb = ring_x[sg, k]
        va = gradient_term(k0, _grad_val(ccode, ya, ca, 0.0, cb[i]))
        vb = gradient_term(k0, _grad_val(ccode, yb, ca, 0.0, cb[k]))
        ua = gradient_term(k0, _grad_val(ccode, ga, ca, 0.0, cb[i]))
        ub = gradient_term(k0, _grad_val(ccode, gb, ca, 0.0, cb[k]))
        ta = tw[i]  # (theta a_{i, i+1}: weights[eb + 2 (ii - lo) + 1] times theta)
        n1 = edge_share(abs(va), ya, yb, vb, ta, eps, sigma, use_sat)
        n2 = edge_share(abs(ua), ga, gb, ub, ta, eps, sigma, use_sat)
        if _REASSOC:
            # (the edge terms' sum in another order, equal to rounding and for a zero's
            # sign: ~4 % of the block)
            o1 = (va + n1) - t1
            o2 = (ua + n2) - t2
        else:
            o1 = va
            o2 = ua
            o1 += _mirror_term(t1, use_sat)
            o2 += _mirror_term(t2, use_sat)
            o1 += n1
            o2 += n2
        r = nb.uint64(ii - lo)
        uv[0, r] = o1 - _f_val(pcode, pc, 0.0, 0.0, ya)  # (g = 1: no division)
        uv[1, r] = o2 - _f_val(pcode, pc, 0.0, 0.0, ga)
        t1 = n1
        t2 = n2
    nbad = 0
    for ii in range(lo, hi):
        i = nb.uint64(ii)
        gi = 1.0
        ci = pc
        q0 = nb.uint64(ii - lo)
        xi0 = carry[i]
        xi1 = uv[0, q0]
        xi2 = uv[1, q0]
        ev[0, q0] = xi1 * xi1
        ev[1, q0] = xi2 * xi2
        acc, k_0 = _rk4_classic(ring_x[s0, i], xi0, xi1, xi2, pcode, ci, 0.0, 0.0, gi, h, a10, a21, a32,
                                hb0, hb1, hb2, hb3)
        ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        nbad += 0 if abs(acc) <= blowup else 1
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, 0.0, 0.0, acc)
    e1, e2, _ = _sum_efforts(ev, m, 2, lanes, e1, e2, 0.0)
    return e0, e1, e2, float(nbad)


@nb.njit(cache=True, error_model="numpy")
def _block_hg_st4(lo, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, sg, stage_pt, ns, A, bw, h,
                  blowup, spec_now, indptr, weights, pc, theta, eps, sigma, use_sat, e0, e1, e2,
                  lanes, offs, base, scr):  # pragma: no cover - compiled
    """:func:`_block_hg` for a run of stencil nodes with four edge slots (2k-rings, grids),
    arranged as :func:`_block_grid_st` (bitwise the same results): the delayed states at the cubic Hermite point and the law's
    gradient terms at both evaluated points (the Hermite one and the grid one, whose states
    are read from the ring in place) of every node the run reads are read from the scratch
    rows ``yv`` (states) and ``vg`` (gradient terms) that :func:`_hg_scratch` filled for the
    block's runs from node ``base`` on; the law, the stages and the combination run in
    vectorised node loops.  The combination is :func:`_rk_combine`'s for the classic RK4
    tableau with its zeros and stage points written out (the member loop takes this copy
    only for that tableau): with them as run-time values the vector loop kept their
    selects (~12 % of the block, D = 2, in cache).  ``scr`` is the thread's scratch
    (:data:`ST_ROWS` rows, as in :func:`_hg_runs`); ``e0`` is passed through (see
    :func:`_hg_runs`).  (For D = 2 :func:`_block_hg_st`
    computes each edge's term once; in that form D = 4 ran slower: on a 300 x 300 grid
    and on a 2k-ring of 10^5 nodes, two threads, 1.39x and 1.16x the time of this copy.)"""
    pcode = _PAPER  # the paper's plant, quadratic costs (only)
    yv = scr[_SR_YV]
    vg = scr[_SR_VG:_SR_VG + 2]
    ev = scr[_SR_EV + 1:_SR_EV + 3]  # (points 1 and 2; point 0's sum: see _hg_runs)
    uv = scr[_SR_UV:_SR_UV + 2]
    D = len(offs)
    m = hi - lo
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    eb = indptr[lo]
    # two loops: the law at both points into ``uv``, then the stages and the combination
    # (in one loop of both, LLVM did not vectorise the D = 4 copy: 4x slower; see
    # "Stencil runs")
    for ii in range(lo, hi):
        r = ii - base  # (the scratch is indexed unsigned too: see the module docstring)
        q0 = nb.uint64(ii - lo)
        e = eb + D * (ii - lo)
        # point 1: the past by cubic Hermite (scratch); point 2: at a grid time (the ring);
        # both in one pass over the edge slots, each weight read once for both
        y1 = yv[nb.uint64(r)]
        y2 = ring_x[sg, nb.uint64(ii)]
        v1 = vg[0, nb.uint64(r)]
        v2 = vg[1, nb.uint64(r)]
        n1 = abs(v1)
        n2 = abs(v2)
        o1 = v1
        o2 = v2
        for s in range(D):
            ta = theta * weights[nb.uint64(e + s)]
            k = nb.uint64(r + offs[s])
            o1 = law_edge(o1, n1, y1, yv[k], vg[0, k], ta, eps, sigma, use_sat)
            o2 = law_edge(o2, n2, y2, ring_x[sg, nb.uint64(ii + offs[s])], vg[1, k], ta, eps,
                           sigma, use_sat)
        uv[0, q0] = o1 - _f_val(pcode, pc, 0.0, 0.0, y1)  # (g = 1: no division)
        uv[1, q0] = o2 - _f_val(pcode, pc, 0.0, 0.0, y2)
    nbad = 0
    for ii in range(lo, hi):
        i = nb.uint64(ii)
        gi = 1.0
        ci = pc
        q0 = nb.uint64(ii - lo)
        xi0 = carry[i]
        xi1 = uv[0, q0]
        xi2 = uv[1, q0]
        ev[0, q0] = xi1 * xi1
        ev[1, q0] = xi2 * xi2
        acc, k_0 = _rk4_classic(ring_x[s0, i], xi0, xi1, xi2, pcode, ci, 0.0, 0.0, gi, h, a10, a21, a32,
                                hb0, hb1, hb2, hb3)
        ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        nbad += 0 if abs(acc) <= blowup else 1
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, 0.0, 0.0, acc)
    e1, e2, _ = _sum_efforts(ev, m, 2, lanes, e1, e2, 0.0)
    return e0, e1, e2, float(nbad)


@nb.njit(cache=True, error_model="numpy")
def _hg_scratch(base, nv, ring_x, ring_dx, ha, hb, w0, w1, w2, w3, sg, ca, cb, k0, yv,
                vg):  # pragma: no cover - compiled
    """The scratch rows of :func:`_block_hg_st` for nodes ``base .. base + nv - 1``: ``yv``
    the delayed states at the Hermite point (point 1), ``vg[q]`` the gradient terms
    ``-k0 grad phi_k(y_k)`` at point 1 (q = 0) and at point 2, a grid time (q = 1).
    Computed once per block for all its runs: a grid's runs are its rows, and per run the
    rows above and below were computed again (3x the run's nodes on a 300 x 300 grid)."""
    ccode = _QS  # quadratic costs (only)
    for kk in range(nv):
        k = nb.uint64(base + kk)
        y = (w0 * ring_x[ha, k] + w1 * ring_dx[ha, k] + w2 * ring_x[hb, k]
             + w3 * ring_dx[hb, k])
        yv[nb.uint64(kk)] = y
        vg[0, nb.uint64(kk)] = gradient_term(k0, _grad_val(ccode, y, ca, 0.0, cb[k]))
        y = ring_x[sg, k]
        vg[1, nb.uint64(kk)] = gradient_term(k0, _grad_val(ccode, y, ca, 0.0, cb[k]))


# The copies of _block_hg_st_ops that the runs call (sidt.engine.fused.stencil_runs._hg_runs),
# each compiled once, none inlined (inlined into one caller, the four made the fused RK4
# loop compile ~1.6x longer, and ran at the same speed):
#
# * _block_hg_st: as written, the CSR blocks' operations in their order, the general
#   kernel's bits (networks of one block);
# * _block_hg_st_fma: LLVM free to contract each multiply and the add that takes its
#   product into one fused multiply-add (``fastmath={"contract"}``, nothing else), and the
#   law's edge terms summed in another order: each contracted pair rounds once instead of
#   twice, so the states differ from _block_hg_st's in the last bits.  Networks of several
#   blocks only (see "Fused multiply-adds" in the module docstring): 1.10-1.15x on the
#   10^4 ring (RK4, both switches, one and two threads), the reassociation 1.13-1.20x more
#   with the exact changes;
# * _block_hg_st_1, _block_hg_st_fma_1: the same with the plant coefficient the constant
#   1.0 (the paper's x^2).
from ..members import compiled_variant  # noqa: E402  (after the functions it copies)

_block_hg_st = compiled_variant(_block_hg_st_ops, "_block_hg_st")
_block_hg_st_1 = compiled_variant(_block_hg_st_ops, "_block_hg_st_1", _PC1=True)
_block_hg_st_fma = compiled_variant(_block_hg_st_ops, "_block_hg_st_fma",
                                    fastmath={"contract"}, _REASSOC=True)
_block_hg_st_fma_1 = compiled_variant(_block_hg_st_ops, "_block_hg_st_fma_1",
                                      fastmath={"contract"}, _REASSOC=True, _PC1=True)

"""The fused kernel's node blocks over CSR rows: :func:`_block` (every step shape) and the
dispatch-free blocks of the two most common steps, :func:`_block_grid` (Euler and Heun,
the delay on the grid) and :func:`_block_hg` (RK4, the delay on the grid)."""

from __future__ import annotations

import numba as nb

from ...controllers.sidt import gradient_term, law_edge, law_input
from ...families.dispatch import cost_grad as _grad_val, drift as _f_val, gain as _g_val
from .common import (_CARRY, _GRID, _HEND, _HRING, _HSPEC, _ZERO, _fam_codes, _interp_val,
                     _rk_combine, _stage_coeffs)

@nb.njit(cache=True, error_model="numpy")
def _block(geo, ring_x, ring_dx, carry, dx_spec, dx_end, s0, s1, hermite, npts, pkind, psa,
           psb, ptau, pw, stage_pt, carry_pt, ns, A, bw, stp, indptr, indices, weights, pp,
           pcode, cp, ccode, law):  # pragma: no cover - compiled
    """Advance the nodes of block ``blk`` by one step; return the block's partial sums
    ``(sum of u_i^2 at point 0, 1, 2, number of blown-up nodes)``.

    For every node: u_i at each point (the law evaluated from the ring for the node and its
    neighbours, or carried, or zero), then the stages and the combination, in the general
    kernel's operations and order.  Scalars in tuples (see "Calls of at most 30
    arguments"): ``geo = (blk, bsz, n)``, ``stp = (h, blowup, spec_now)``, ``law =
    (theta, eps, k0, sigma, use_sat)``."""
    blk, bsz, n = geo
    h, blowup, spec_now = stp
    theta, eps, k0, sigma, use_sat = law
    lo = blk * bsz
    hi = min(n, lo + bsz)
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    pcols = pp.shape[1]
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    nbad = 0.0
    for i in range(lo, hi):
        ci = pp[i, 1] if pcols > 1 else 0.0
        c2 = pp[i, 2] if pcols > 2 else 0.0
        c3 = pp[i, 3] if pcols > 3 else 0.0
        gi = _g_val(pcode, ci, c2, c3)
        xi0 = 0.0
        xi1 = 0.0
        xi2 = 0.0
        for p in range(npts):
            kd = pkind[p]
            if kd == _ZERO:
                v = 0.0
            elif kd == _CARRY:
                v = carry[i]
            else:
                sa = psa[p]
                sb = psb[p]
                tau = ptau[p]
                w0 = pw[p, 0]
                w1 = pw[p, 1]
                w2 = pw[p, 2]
                w3 = pw[p, 3]
                herm = kd >= _HRING
                # own delayed state
                xa = ring_x[sa, i]
                xb = ring_x[sb, i] if kd != _GRID else 0.0
                dxa = ring_dx[sa, i] if herm else 0.0
                if kd == _HEND:
                    dxb = dx_end[i]
                elif kd == _HSPEC:
                    dxb = dx_spec[i]
                elif herm:
                    dxb = ring_dx[sb, i]
                else:
                    dxb = 0.0
                yi = _interp_val(kd, xa, dxa, xb, dxb, tau, w0, w1, w2, w3)
                vi = gradient_term(k0, _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3]))
                ni = abs(vi)
                out = vi
                for e in range(indptr[i], indptr[i + 1]):
                    j = indices[e]
                    xa = ring_x[sa, j]
                    xb = ring_x[sb, j] if kd != _GRID else 0.0
                    dxa = ring_dx[sa, j] if herm else 0.0
                    if kd == _HEND:
                        dxb = dx_end[j]
                    elif kd == _HSPEC:
                        dxb = dx_spec[j]
                    elif herm:
                        dxb = ring_dx[sb, j]
                    else:
                        dxb = 0.0
                    yj = _interp_val(kd, xa, dxa, xb, dxb, tau, w0, w1, w2, w3)
                    vj = gradient_term(k0, _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
                    out = law_edge(out, ni, yi, yj, vj, theta * weights[e], eps, sigma, use_sat)
                v = law_input(out, _f_val(pcode, ci, c2, c3, yi), gi)
            if p == 0:
                xi0 = v
                e0 += v * v
            elif p == 1:
                xi1 = v
                e1 += v * v
            else:
                xi2 = v
                e2 += v * v
        x = ring_x[s0, i]
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, c2, c3, gi, h, ns, a10, a20, a21, a30,
                                 a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        if hermite:
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, c2, c3, acc)
    return e0, e1, e2, nbad


@nb.njit(cache=True, error_model="numpy")
def _block_grid(lo, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, hermite, npts, pkind, pg, sa,
                stage_pt, carry_pt, ns, A, bw, stp, indptr, indices, weights, pp, pcode, cp,
                ccode, law, fam, es):  # pragma: no cover
    """:func:`_block` for a step whose only evaluation of the law is at a grid time (point
    ``pg``, ring slot ``sa``; the other points carried or zero): Euler and Heun with the
    delay on the grid.  The same operations in the same order (bitwise the same results),
    without the per-point dispatch and interpolation: Euler at 10^6 nodes, one thread,
    16-18 ns per node-step against 23-26 ns through :func:`_block` (interleaved runs).  The
    law and the node's update are written out here as in :func:`_block` on purpose: a
    helper taking the ring arrays costs reference counting per node (module docstring).

    Nodes ``lo .. hi - 1``; the control-effort sums of the step's points continue from
    ``es = (e0, e1, e2)`` node by node, so that a block taken in pieces (:func:`_grid_runs`) sums
    in the same order as in one piece."""
    h, blowup, spec_now = stp  # (scalars in tuples: see "Calls of at most 30 arguments")
    theta, eps, k0, sigma, use_sat = law
    e0, e1, e2 = es
    pcode, ccode = _fam_codes(fam, pcode, ccode)
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    kind0 = pkind[0]  # (the kinds of the other points: carried or zero)
    kind1 = pkind[1] if npts > 1 else _ZERO
    kind2 = pkind[2] if npts > 2 else _ZERO
    pcols = pp.shape[1]
    nbad = 0.0
    for ii in range(lo, hi):
        i = nb.uint64(ii)  # unsigned indices: no negative-index fix per read
        ci = pp[i, 1] if pcols > 1 else 0.0
        c2 = pp[i, 2] if pcols > 2 else 0.0
        c3 = pp[i, 3] if pcols > 3 else 0.0
        gi = _g_val(pcode, ci, c2, c3)
        yi = ring_x[sa, i]
        vi = gradient_term(k0, _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3]))
        ni = abs(vi)
        out = vi
        for e in range(indptr[ii], indptr[ii + 1]):
            j = nb.uint64(indices[e])
            yj = ring_x[sa, j]
            vj = gradient_term(k0, _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
            out = law_edge(out, ni, yi, yj, vj, theta * weights[e], eps, sigma, use_sat)
        v = law_input(out, _f_val(pcode, ci, c2, c3, yi), gi)
        cv = carry[i] if carry_pt >= 0 else 0.0
        xi0 = v if pg == 0 else (cv if kind0 == _CARRY else 0.0)
        e0 += xi0 * xi0
        xi1 = 0.0
        xi2 = 0.0
        if npts > 1:
            xi1 = v if pg == 1 else (cv if kind1 == _CARRY else 0.0)
            e1 += xi1 * xi1
        if npts > 2:
            xi2 = v if pg == 2 else (cv if kind2 == _CARRY else 0.0)
            e2 += xi2 * xi2
        x = ring_x[s0, i]
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, c2, c3, gi, h, ns, a10, a20, a21, a30,
                                 a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        if hermite:
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, c2, c3, acc)
    return e0, e1, e2, nbad


@nb.njit(cache=True, error_model="numpy")
def _block_hg(lo, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, ha, hb, hw, sg, stage_pt, ns, A,
              bw, stp, indptr, indices, weights, pp, pcode, cp, ccode, law, fam, es, yv,
              pre):  # pragma: no cover - compiled
    """:func:`_block` for RK4's usual step with the delay on the grid: point 0 (c = 0)
    carried, point 1 (c = 1/2) by cubic Hermite from the ring (slots ``ha``, ``hb``, weights
    ``w0..w3``), point 2 (c = 1) at a grid time (slot ``sg``), whose value is the next
    step's carry.  The same operations in the same order as :func:`_block` (bitwise the
    same results), without its per-point dispatch; written out for the reason given in
    :func:`_block_grid`.  At 10^6 nodes on one thread 38-42 ns per node-step against
    58-62 ns through :func:`_block` (interleaved runs).  Nodes ``lo .. hi - 1``, the sums
    continued from ``es = (e0, e1, e2)`` (as in :func:`_block_grid`).

    ``pre``: every node's delayed states and gradient terms at points 1 and 2 are in
    ``yv`` (n, 4) (:func:`_hg_points`, the same operations: the same bits), so that an edge
    slot reads its neighbour's two numbers instead of interpolating its state and
    evaluating its gradient again; else they are computed where they are read (the stencil
    runs' pieces, whose neighbours are few, take this).

    Scalars come in tuples (see "Calls of at most 30 arguments"): ``hw = (w0, w1, w2,
    w3)``, ``stp = (h, blowup, spec_now)``, ``law = (theta, eps, k0, sigma, use_sat)``."""
    w0, w1, w2, w3 = hw
    h, blowup, spec_now = stp
    theta, eps, k0, sigma, use_sat = law
    e0, e1, e2 = es
    pcode, ccode = _fam_codes(fam, pcode, ccode)
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    pcols = pp.shape[1]
    nbad = 0.0
    for ii in range(lo, hi):
        i = nb.uint64(ii)  # unsigned indices: no negative-index fix per read
        ci = pp[i, 1] if pcols > 1 else 0.0
        c2 = pp[i, 2] if pcols > 2 else 0.0
        c3 = pp[i, 3] if pcols > 3 else 0.0
        gi = _g_val(pcode, ci, c2, c3)
        xi0 = carry[i]
        e0 += xi0 * xi0
        xi1 = 0.0
        xi2 = 0.0
        for q in range(2):
            # q = 0: point 1, the past by cubic Hermite; q = 1: point 2, at a grid time
            if pre:
                yi = yv[i, 2 * q]
                vi = yv[i, 2 * q + 1]
            else:  # (written out: an inlined helper with array arguments costs reference
                # counting per call, see "Calls of at most 30 arguments")
                if q == 0:
                    yi = (w0 * ring_x[ha, i] + w1 * ring_dx[ha, i] + w2 * ring_x[hb, i]
                          + w3 * ring_dx[hb, i])
                else:
                    yi = ring_x[sg, i]
                vi = gradient_term(k0, _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3]))
            ni = abs(vi)
            out = vi
            for e in range(indptr[ii], indptr[ii + 1]):
                j = nb.uint64(indices[e])
                if pre:
                    yj = yv[j, 2 * q]
                    vj = yv[j, 2 * q + 1]
                else:
                    if q == 0:
                        yj = (w0 * ring_x[ha, j] + w1 * ring_dx[ha, j] + w2 * ring_x[hb, j]
                              + w3 * ring_dx[hb, j])
                    else:
                        yj = ring_x[sg, j]
                    vj = gradient_term(k0, _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
                out = law_edge(out, ni, yi, yj, vj, theta * weights[e], eps, sigma, use_sat)
            v = law_input(out, _f_val(pcode, ci, c2, c3, yi), gi)
            if q == 0:
                xi1 = v
                e1 += v * v
            else:
                xi2 = v
                e2 += v * v
        x = ring_x[s0, i]
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, c2, c3, gi, h, ns, a10, a20, a21, a30,
                                 a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, c2, c3, acc)
    return e0, e1, e2, nbad



@nb.njit(cache=True, error_model="numpy", inline="always")
def _hg_point(q, j, ring_x, ring_dx, ha, hb, w0, w1, w2, w3, sg, cp, ccode,
              k0):  # pragma: no cover - compiled
    """Node j's delayed state and gradient term at point 1 (``q = 0``: cubic Hermite from
    ring slots ``ha, hb``) or point 2 (``q = 1``: grid slot ``sg``) of :func:`_block_hg`
    (the operations :func:`_block_hg` writes out)."""
    if q == 0:
        y = w0 * ring_x[ha, j] + w1 * ring_dx[ha, j] + w2 * ring_x[hb, j] + w3 * ring_dx[hb, j]
    else:
        y = ring_x[sg, j]
    return y, gradient_term(k0, _grad_val(ccode, y, cp[j, 1], cp[j, 2], cp[j, 3]))


@nb.njit(cache=True, error_model="numpy")
def _hg_points(lo, hi, ring_x, ring_dx, ha, hb, hw, sg, cp, ccode, k0, fam, pcode,
               yv):  # pragma: no cover - compiled
    """Nodes ``lo .. hi - 1``'s delayed states and gradient terms at points 1 and 2 of
    :func:`_block_hg` into the rows of ``yv`` (n, 4): ``(y1, v1, y2, v2)``, a node's four
    numbers in one cache line for the edge slots that read them."""
    w0, w1, w2, w3 = hw
    pcode, ccode = _fam_codes(fam, pcode, ccode)
    for ii in range(lo, hi):
        i = nb.uint64(ii)
        for q in range(2):
            y, v = _hg_point(q, i, ring_x, ring_dx, ha, hb, w0, w1, w2, w3, sg, cp, ccode, k0)
            yv[i, 2 * q] = y
            yv[i, 2 * q + 1] = v

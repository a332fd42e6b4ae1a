"""The located blocks: :func:`_block` and :func:`_block_hg` with each node's corners
detected and its step split there (:func:`sidt.engine.fused.locate._split_node`)."""

from __future__ import annotations

import numba as nb

from ...controllers.sidt import gradient_term, law_edge, law_input
from ...families.dispatch import cost_grad as _grad_val, drift as _f_val, gain as _g_val
from .common import (_CARRY, _GRID, _HEND, _HRING, _HSPEC, _ZERO, _fam_codes, _interp_val,
                     _rk_combine, _stage_coeffs)
from .locate import MAX_NODE_KINKS, _PEND, _detect, _edge_code, _split_node

@nb.njit(cache=True, error_model="numpy")
def _block_locate(geo, ring_x, ring_dx, carry, dx_spec, dx_end, pts, pkind, psa, psb, ptau, pw,
                  stage_pt, A, bw, stp, indptr, indices, weights, pp, pcode, cp, ccode, law, loc,
                  cs, ecode, ocode, scratch):  # pragma: no cover
    """:func:`_block` with the corners of each node's input located (``kinks="locate"``).

    The law is evaluated at the step's points as in :func:`_block`; at point ``pdet`` (the
    end of the delayed interval ``[sv0, sv0 + 1]``) the signs of node i's kink functions
    (its pairs at the boundary layer or sign switch, its own and its neighbours'
    gradients) are compared with those at the start.  A node whose signs all agree takes
    the plain step (the same operations as :func:`_block`); a node with a change takes its
    step in substeps between the located corners (:func:`_split_node`).  With d >= dt the
    substeps are local: a node's stages read only the stored past and its own values.
    Returns ``(e0, e1, e2, nbad, effort of the split nodes)``.  Scalars in tuples (see
    "Calls of at most 30 arguments"): ``geo = (blk, bsz, n, s0, s1)``, ``pts = (hermite,
    npts, carry_pt, ns, pdet, pmid)``, ``stp = (h, blowup, spec_now)``, ``law = (theta,
    eps, k0, sigma, use_sat)``, ``loc = (sv0, R, kspec)``."""
    blk, bsz, n, s0, s1 = geo
    hermite, npts, carry_pt, ns, pdet, pmid = pts
    h, blowup, spec_now = stp
    theta, eps, k0, sigma, use_sat = law
    sv0, R, kspec = loc
    lo = blk * bsz
    hi = min(n, lo + bsz)
    th = scratch[blk]
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    pcols = pp.shape[1]
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    ext = 0.0
    nbad = 0.0
    for i in range(lo, hi):
        ci = pp[i, 1] if pcols > 1 else 0.0
        c2 = pp[i, 2] if pcols > 2 else 0.0
        c3 = pp[i, 3] if pcols > 3 else 0.0
        gi = _g_val(pcode, ci, c2, c3)
        xi0 = 0.0
        xi1 = 0.0
        xi2 = 0.0
        npend = 0
        acc = 0.0
        kf = 0.0
        eff = 0.0
        for p in range(npts):
            kd = pkind[p]
            if kd == _ZERO:
                v = 0.0
            elif kd == _CARRY:
                v = carry[i]
            else:
                det = p == pdet
                mid = p == pmid
                # where a change is seen (_split_node's brackets): 2 at the midpoint, 1 at
                # the end after an unchanged midpoint, 0 at the end without a midpoint
                phase = 2 if mid else (1 if pmid >= 0 else 0)
                sa = psa[p]
                sb = psb[p]
                tau = ptau[p]
                w0 = pw[p, 0]
                w1 = pw[p, 1]
                w2 = pw[p, 2]
                w3 = pw[p, 3]
                herm = kd >= _HRING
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
                gv = _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3])
                vi = gradient_term(k0, gv)
                if mid or det:
                    # own gradient: bit 1 its sign at the start, bit 2 "pending since the
                    # midpoint" (a change there, even one undone by the end, is a root)
                    code = 2 if gv < 0.0 else 0
                    old = ocode[i]
                    if (old & 2) != code and not (old & 4) and npend < MAX_NODE_KINKS:
                        th[_PEND + 2 * npend] = 1.0 + 2.0 * phase
                        th[_PEND + 2 * npend + 1] = i
                        npend += 1
                        if mid:
                            ocode[i] = old | 4
                    if det and old != code:
                        ocode[i] = code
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
                    gj = _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3])
                    out = law_edge(out, ni, yi, yj, gradient_term(k0, gj), theta * weights[e],
                                   eps, sigma, use_sat)
                    if mid or det:
                        code = _edge_code(yj - yi, gj, sigma, use_sat)
                        if ecode[e] != code:  # (the helper only on a change)
                            npend = _detect(ecode, e, code, det, th, npend, j, phase)
                v = law_input(out, _f_val(pcode, ci, c2, c3, yi), gi)
            if p == 0:
                xi0 = v
            elif p == 1:
                xi1 = v
            else:
                xi2 = v
        x = ring_x[s0, i]
        changed = npend > 0
        if changed:
            u1 = xi0 if pdet == 0 else (xi1 if pdet == 1 else xi2)
            acc, kf, eff = _split_node(i, sv0, x, xi0, u1, th, npend, ring_x, ring_dx, R,
                                       hermite, dx_end, kspec, dx_spec, h, indptr, indices,
                                       weights, pp, pcode, cp, ccode, theta, eps, k0, sigma,
                                       use_sat, A, bw, cs)
            changed = kf == kf
        if changed:
            if hermite:
                ring_dx[s0, i] = kf
            ext += eff
        else:
            e0 += xi0 * xi0
            if npts > 1:
                e1 += xi1 * xi1
            if npts > 2:
                e2 += xi2 * xi2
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
    return e0, e1, e2, nbad, ext

@nb.njit(cache=True, error_model="numpy")
def _block_locate_hg(geo, ring_x, ring_dx, carry, dx_spec, dx_end, ha, hb, hw, sg, stage_pt, ns,
                     A, bw, stp, indptr, indices, weights, pp, pcode, cp, ccode, law, loc, cs,
                     ecode, ocode, scratch, fam):  # pragma: no cover - compiled
    """:func:`_block_locate` for RK4's usual step with the delay on the grid (the points of
    :func:`_block_hg`: carried, Hermite at the midpoint of the delayed interval, grid at its
    end), without the per-point dispatch: the same operations in the same order (bitwise
    the same results).  The signs are compared at the Hermite point (the midpoint check,
    phase 2) and at the grid point (the end, phase 1).  Written out for the reason given in
    :func:`_block_grid`: on a ring where ~6 % of the nodes split their step, most node-steps
    are plain ones and pay :func:`_block_locate`'s dispatch.  Returns ``(e0, e1, e2, nbad,
    effort of the split nodes)``.  Scalars in tuples (see "Calls of at most 30
    arguments"): ``geo = (blk, bsz, n, s0, s1)``, ``hw = (w0, w1, w2, w3)``, ``stp = (h,
    blowup, spec_now)``, ``law = (theta, eps, k0, sigma, use_sat)``, ``loc = (sv0, R,
    kspec)``."""
    blk, bsz, n, s0, s1 = geo
    w0, w1, w2, w3 = hw
    h, blowup, spec_now = stp
    theta, eps, k0, sigma, use_sat = law
    sv0, R, kspec = loc
    pcode, ccode = _fam_codes(fam, pcode, ccode)
    lo = blk * bsz
    hi = min(n, lo + bsz)
    th = scratch[blk]
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    pcols = pp.shape[1]
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    ext = 0.0
    nbad = 0.0
    for ii in range(lo, hi):
        i = nb.uint64(ii)  # unsigned indices: no negative-index fix per read
        ci = pp[i, 1] if pcols > 1 else 0.0
        c2 = pp[i, 2] if pcols > 2 else 0.0
        c3 = pp[i, 3] if pcols > 3 else 0.0
        gi = _g_val(pcode, ci, c2, c3)
        xi0 = carry[i]
        xi1 = 0.0
        xi2 = 0.0
        npend = 0
        for q in range(2):
            # q = 0: the Hermite point (midpoint, phase 2); q = 1: the grid point (end, phase 1)
            det = q == 1
            phase = 1 if det else 2
            if q == 0:
                yi = (w0 * ring_x[ha, i] + w1 * ring_dx[ha, i] + w2 * ring_x[hb, i]
                      + w3 * ring_dx[hb, i])
            else:
                yi = ring_x[sg, i]
            gv = _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3])
            vi = gradient_term(k0, gv)
            code = 2 if gv < 0.0 else 0
            old = ocode[i]
            if (old & 2) != code and not (old & 4) and npend < MAX_NODE_KINKS:
                th[_PEND + 2 * npend] = 1.0 + 2.0 * phase
                th[_PEND + 2 * npend + 1] = ii
                npend += 1
                if not det:
                    ocode[i] = old | 4
            if det and old != code:
                ocode[i] = code
            ni = abs(vi)
            out = vi
            for e in range(indptr[ii], indptr[ii + 1]):
                j = nb.uint64(indices[e])
                if q == 0:
                    yj = (w0 * ring_x[ha, j] + w1 * ring_dx[ha, j] + w2 * ring_x[hb, j]
                          + w3 * ring_dx[hb, j])
                else:
                    yj = ring_x[sg, j]
                gj = _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3])
                out = law_edge(out, ni, yi, yj, gradient_term(k0, gj), theta * weights[e], eps,
                               sigma, use_sat)
                code = _edge_code(yj - yi, gj, sigma, use_sat)
                if ecode[e] != code:  # (the helper only on a change)
                    npend = _detect(ecode, e, code, det, th, npend, indices[e], phase)
            v = law_input(out, _f_val(pcode, ci, c2, c3, yi), gi)
            if q == 0:
                xi1 = v
            else:
                xi2 = v
        x = ring_x[s0, i]
        changed = npend > 0
        acc = 0.0
        kf = 0.0
        eff = 0.0
        if changed:
            acc, kf, eff = _split_node(ii, sv0, x, xi0, xi2, th, npend, ring_x, ring_dx, R,
                                       True, dx_end, kspec, dx_spec, h, indptr, indices,
                                       weights, pp, pcode, cp, ccode, theta, eps, k0, sigma,
                                       use_sat, A, bw, cs)
            changed = kf == kf
        if changed:
            ring_dx[s0, i] = kf
            ext += eff
        else:
            e0 += xi0 * xi0
            e1 += xi1 * xi1
            e2 += xi2 * xi2
            acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, c2, c3, gi, h, ns, a10, a20, a21, a30,
                                     a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, c2, c3, acc)
    return e0, e1, e2, nbad, ext


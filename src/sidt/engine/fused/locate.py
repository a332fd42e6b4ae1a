"""Located corners, per node (``kinks="locate"``): the kink codes of each node's input,
their detection during the pass, and :func:`_split_node`, which splits one node's step
at its corners."""

from __future__ import annotations

import numba as nb
import numpy as np

from ...controllers.sidt import gradient_term, law_edge, law_input
from ...families.dispatch import (cost_grad as _grad_val, cost_hess as _hess_val, drift as _f_val,
                                  gain as _g_val)
from ..ring import _slot, hermite_weights, split_time

# ------------------------------------------------------------- located corners, per node
#: corners located per node and step at most (the rest are stepped over, as without locate)
MAX_NODE_KINKS = 16


# scratch row of a block (floats): the substep fractions, the stage derivatives and inputs
# of a split step, and the pending roots as (kind, node) pairs
_TH = 0
_KS = MAX_NODE_KINKS + 2
_US = _KS + 4
_PEND = _US + 4
SCRATCH = _PEND + 2 * MAX_NODE_KINKS


@nb.njit(cache=True, error_model="numpy", inline="always")
def _reader(sv, R, kspec, h, hermite, ka0, sa0):  # pragma: no cover - compiled
    """How to read the stored past at time ``sv`` (steps), as :func:`sidt.engine.hetero.value_at`
    does: ``(sa, sb, src, w0, w1, w2, w3, grid)`` with the slots of the interval, the source
    of the right derivative (0 ring, 1 the history's at index 0, 2 ``dx_spec``), the
    weights (Hermite, or linear in ``w0, w2``) and whether ``sv`` is a grid time.  Scalars
    only: the reads themselves are written out where they are needed (an inlined helper
    taking the ring arrays costs reference counting on every call).

    ``sa0`` is the slot of grid index ``ka0`` (a split step reads the past near one index):
    slots are counted on from it, without the integer division of :func:`_slot` (~20
    cycles; a split step reads the past ~10 times)."""
    ka, tau = split_time(sv)
    dk = ka - ka0
    if 0 <= dk < R:
        sa = sa0 + dk
        if sa >= R:
            sa -= R
    else:
        sa = _slot(ka, R)
    sb = sa + 1
    if sb == R:
        sb = 0
    src = 1 if ka + 1 == 0 else (2 if ka + 1 == kspec else 0)
    if tau == 0.0:
        return sa, sb, src, 1.0, 0.0, 0.0, 0.0, True
    if hermite:
        w0, w1, w2, w3 = hermite_weights(tau, h)
        return sa, sb, src, w0, w1, w2, w3, False
    return sa, sb, src, 1.0 - tau, 0.0, tau, 0.0, False


@nb.njit(cache=True, error_model="numpy", inline="always")
def _dweights(sv, h, hermite):  # pragma: no cover - compiled
    """Weights of d/dsv of the interpolant :func:`_reader` describes (at a grid time, the
    right derivative): ``(d0, d1, d2, d3)`` on ``(x_a, x'_a, x_b, x'_b)``."""
    ka, tau = split_time(sv)
    if hermite:
        t2 = tau * tau
        return 6.0 * t2 - 6.0 * tau, (3.0 * t2 - 4.0 * tau + 1.0) * h, 6.0 * tau - 6.0 * t2, \
            (3.0 * t2 - 2.0 * tau) * h
    return -1.0, 0.0, 1.0, 0.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def _edge_code(dk, gj, sigma, use_sat):  # pragma: no cover - compiled
    """Edge slot i -> j's kink-function signs for ``dk = x_j - x_i`` and ``gj = grad
    phi_j(x_j)``: bit 0 = the pair function is negative (sat: ``|dk| < sigma``; sign:
    ``dk < 0``), bit 1 = ``gj < 0``."""
    f = abs(dk) - sigma if use_sat else dk
    return (1 if f < 0.0 else 0) | (2 if gj < 0.0 else 0)


@nb.njit(cache=True, error_model="numpy")
def _init_codes(s0, ring_x, ring_dx, R, hermite, dx_end, kspec, dx_spec, h, indptr, indices, cp,
                ccode, sigma, use_sat, ecode, ocode):  # pragma: no cover - compiled
    """Every node's kink-function signs at the start ``s0`` of the first located step: per
    edge slot e (i -> j) bit 0 = pair function < 0 (sat: ``|x_j - x_i| < sigma``; sign:
    ``x_j < x_i``), bit 1 = ``grad phi_j(x_j) < 0``; per node bit 1 = ``grad phi_i < 0``."""
    n = indptr.shape[0] - 1
    ka0 = split_time(s0)[0]
    sa, sb, src, w0, w1, w2, w3, grid = _reader(s0, R, kspec, h, hermite, ka0, _slot(ka0, R))
    yv = np.empty(2)
    for i in range(n):
        for e in range(indptr[i] - 1, indptr[i + 1]):
            j = i if e < indptr[i] else indices[e]
            for q in range(2):
                nd = j if q == 0 else i
                xa = ring_x[sa, nd]
                if grid:
                    yv[q] = xa
                elif hermite:
                    dxb = dx_end[nd] if src == 1 else (dx_spec[nd] if src == 2 else ring_dx[sb, nd])
                    yv[q] = w0 * xa + w1 * ring_dx[sa, nd] + w2 * ring_x[sb, nd] + w3 * dxb
                else:
                    yv[q] = w0 * xa + w2 * ring_x[sb, nd]
            g = _grad_val(ccode, yv[0], cp[j, 1], cp[j, 2], cp[j, 3])
            code = 2 if g < 0.0 else 0
            if e < indptr[i]:
                ocode[i] = code
            else:
                ecode[e] = _edge_code(yv[0] - yv[1], g, sigma, use_sat)


@nb.njit(cache=True, error_model="numpy")
def _pend(th, npend, diff, j, phase):  # pragma: no cover - compiled
    """Record the kink functions of edge (i, j) whose sign bits ``diff`` changed as pending
    ``(kind + 2 phase, node)`` pairs in the scratch row (at most MAX_NODE_KINKS; kind 0 the
    pair, 1 node j's gradient; ``phase`` where the change was seen, see
    :func:`_split_node`); the new count."""
    if diff & 1 and npend < MAX_NODE_KINKS:
        th[_PEND + 2 * npend] = 2.0 * phase
        th[_PEND + 2 * npend + 1] = j
        npend += 1
    if diff & 2 and npend < MAX_NODE_KINKS:
        th[_PEND + 2 * npend] = 1.0 + 2.0 * phase
        th[_PEND + 2 * npend + 1] = j
        npend += 1
    return npend


@nb.njit(cache=True, error_model="numpy")
def _detect(ecode, e, code, det, th, npend, j, phase):  # pragma: no cover - compiled
    """Compare edge slot ``e``'s kink-function signs ``code`` (bits 0-1) with those at the
    start of the delayed interval, at its midpoint (``det`` False) or end (``det`` True).
    A change at the midpoint is recorded as pending at once and flagged in bits 2-3 (the
    function crossed, whether or not it crosses back before the end: the pair that dips
    into the boundary layer and out within one step); the end records the changes not yet
    pending and stores the new start signs.  Returns the new pending count."""
    old = ecode[e]
    if det:
        if old != code:
            diff = (old ^ code) & 3 & (((old >> 2) & 3) ^ 3)
            if diff:
                npend = _pend(th, npend, diff, j, phase)
            ecode[e] = code
    else:
        diff = (old ^ code) & 3
        if diff:
            npend = _pend(th, npend, diff, j, phase)
            ecode[e] = old | (diff << 2)
    return npend


@nb.njit(cache=True, error_model="numpy")
def _split_node(i, s0, x, u0, u1, th, npend, ring_x, ring_dx, R, hermite, dx_end, kspec,
                dx_spec, h, indptr, indices, weights, pp, pcode, cp, ccode, theta, eps, k0, sigma,
                use_sat, A, bw, cs):  # pragma: no cover - compiled
    """Node i's step split at the corners of its input.

    The ``npend`` kink functions whose sign changed over the delayed interval
    ``[s0, s0 + 1]`` (listed by the caller as ``(kind, node)`` pairs in ``th[_PEND:]``) are
    solved for their roots (safeguarded Newton on the interpolant the stages read, to
    ~1e-10 of the interval); the step is then taken as RK substeps between the sorted
    roots, every stage reading u_i at its own delayed time (``u0``, ``u1``: u_i at the
    interval's ends).  ``th`` is the block's scratch row (``SCRATCH`` floats).  Returns ``(x(t + h), k_0,
    effort)``: ``k_0`` the derivative at the step's start, ``effort`` the step's share of
    the control-effort integral; ``k_0`` is NaN when no root lies inside the interval (the
    caller then takes the plain step).

    Every read of the past is written out in this body: helpers taking the ring arrays
    were 2-3x slower (reference counting per call)."""
    lo = indptr[i]
    hi = indptr[i + 1]
    ka0 = split_time(s0)[0]  # every read is near this grid index (see _reader)
    sa0 = _slot(ka0, R)
    # the roots of the pending functions: safeguarded Newton on the interpolant (its
    # derivative from the Hermite / linear weights) in each bracket with a sign change.
    # Phase 0 (no midpoint check): the bracket is [0, 1].  Phase 1 (seen at the end, the
    # midpoint unchanged): [1/2, 1].  Phase 2 (seen at the midpoint): [0, 1/2], and
    # [1/2, 1] if the function changes sign again (a pair that dips into the boundary
    # layer and out within one step has a root in each half).
    cnt = 0
    for q in range(npend):
        code = int(th[_PEND + 2 * q])
        kind = code & 1
        phase = code >> 1
        j = int(th[_PEND + 2 * q + 1])
        c0 = 0.5 if phase == 1 else 0.0
        c1 = 0.5 if phase == 2 else 1.0
        nsamp = 3 if phase == 2 else 2
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        a = 0.0
        b = 1.0
        fa = 0.0
        c = c0
        root = -1.0
        stage = 0  # < nsamp: the samples at c0, c1 (and 1); then Newton in [a, b]
        half = 0  # the next bracket to search
        nit = 0
        while True:
            sv = s0 + c
            sa, sb, src, w0, w1, w2, w3, grid = _reader(sv, R, kspec, h, hermite, ka0, sa0)
            d0, d1, d2, d3 = _dweights(sv, h, hermite)
            xa = ring_x[sa, j]
            xb = xa if grid else ring_x[sb, j]  # (at a grid end sb may be the slot being written)
            if hermite:
                dxa = ring_dx[sa, j]
                dxb = 0.0 if grid else (dx_end[j] if src == 1 else
                                   (dx_spec[j] if src == 2 else ring_dx[sb, j]))
                yj = xa if grid else w0 * xa + w1 * dxa + w2 * xb + w3 * dxb
                dyj = d0 * xa + d1 * dxa + d2 * xb + d3 * dxb
            else:
                yj = xa if grid else w0 * xa + w2 * xb
                dyj = xb - xa
            if kind == 1:
                fc = _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3])
                dfc = _hess_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]) * dyj
            else:
                xa = ring_x[sa, i]
                xb = xa if grid else ring_x[sb, i]  # (at a grid end sb may be the slot being written)
                if hermite:
                    dxa = ring_dx[sa, i]
                    dxb = 0.0 if grid else (dx_end[i] if src == 1 else
                                       (dx_spec[i] if src == 2 else ring_dx[sb, i]))
                    yi = xa if grid else w0 * xa + w1 * dxa + w2 * xb + w3 * dxb
                    dyi = d0 * xa + d1 * dxa + d2 * xb + d3 * dxb
                else:
                    yi = xa if grid else w0 * xa + w2 * xb
                    dyi = xb - xa
                dk = yj - yi
                ddk = dyj - dyi
                if use_sat:
                    fc = abs(dk) - sigma
                    dfc = ddk if dk >= 0.0 else -ddk
                else:
                    fc = dk
                    dfc = ddk
            if stage < nsamp:
                if stage == 0:
                    f0 = fc
                    c = c1
                elif stage == 1:
                    f1 = fc
                    c = 1.0
                else:
                    f2 = fc
                stage += 1
                if stage < nsamp:
                    continue
            else:
                # one safeguarded Newton iteration in [a, b]
                nit += 1
                done = fc == 0.0
                if done:
                    root = c
                else:
                    if (fc < 0.0) == (fa < 0.0):
                        a = c
                        fa = fc
                    else:
                        b = c
                    cn = c - fc / dfc if dfc != 0.0 else -1.0
                    if not (a < cn < b):
                        cn = 0.5 * (a + b)
                    root = cn
                    # 1e-10 of the step: far below what moves the solution, and above the
                    # noise of the function's rounding (~1e-16 / |f'|, |f'| ~ dt |x'|)
                    done = abs(cn - c) < 1e-10 or b - a < 1e-10 or nit >= 40
                    c = cn
                if not done:
                    continue
                if 1e-6 < root < 1.0 - 1e-6 and cnt < MAX_NODE_KINKS:
                    cnt += 1
                    th[_TH + cnt] = root
            # the next half with a sign change (a bracket: a root is in it whatever the
            # iterations do), started from the secant
            found = False
            while half < nsamp - 1 and not found:
                ga = f0 if half == 0 else f1
                gb = f1 if half == 0 else f2
                if (ga < 0.0) != (gb < 0.0):
                    found = True
                    a = c0 if half == 0 else c1
                    b = c1 if half == 0 else 1.0
                    fa = ga
                    c = a + (b - a) * ga / (ga - gb)
                    root = c
                    nit = 0
                half += 1
            if not found:
                break
    # sort, drop near-duplicates (as the general kernel's search does)
    th[_TH] = 0.0
    for a in range(2, cnt + 1):
        v = th[_TH + a]
        b = a - 1
        while b >= 1 and th[_TH + b] > v:
            th[_TH + b + 1] = th[_TH + b]
            b -= 1
        th[_TH + b + 1] = v
    kept = 0
    for a in range(1, cnt + 1):
        if th[_TH + a] - th[_TH + kept] > 1e-6:
            kept += 1
            th[_TH + kept] = th[_TH + a]
    if kept > 0 and 1.0 - th[_TH + kept] <= 1e-6:
        kept -= 1
    if kept == 0:
        return 0.0, np.nan, 0.0
    th[_TH + kept + 1] = 1.0
    nsub = kept + 1
    # 3. the substeps
    pcols = pp.shape[1]
    ci = pp[i, 1] if pcols > 1 else 0.0
    c2 = pp[i, 2] if pcols > 2 else 0.0
    c3 = pp[i, 3] if pcols > 3 else 0.0
    gi = _g_val(pcode, ci, c2, c3)
    ns = cs.shape[0]
    xs = x
    ua = u0
    effort = 0.0
    k_first = 0.0
    for sub in range(nsub):
        t0 = th[_TH + sub]
        t1 = th[_TH + sub + 1]
        span = t1 - t0
        hq = span * h
        last = sub == nsub - 1
        ub = np.nan
        for jst in range(ns + 1):
            # jst == ns: u at the substep's end, when no stage reads it (Euler)
            if jst == ns:
                if last or ub == ub:
                    break
                c = 1.0
            else:
                c = cs[jst]
            if c == 0.0:
                uj = ua
            elif c == 1.0 and last:
                uj = u1
            else:
                uj = np.nan
                for l in range(min(jst, ns)):
                    if cs[l] == c:
                        uj = th[_US + l]
                        break
                if uj != uj:  # the law at this stage's delayed time
                    sv = s0 + t1 if c == 1.0 else s0 + t0 + c * span
                    sa, sb, src, w0, w1, w2, w3, grid = _reader(sv, R, kspec, h, hermite, ka0,
                                                                sa0)
                    xa = ring_x[sa, i]
                    if grid:
                        yi = xa
                    elif hermite:
                        dxb = dx_end[i] if src == 1 else (dx_spec[i] if src == 2 else ring_dx[sb, i])
                        yi = w0 * xa + w1 * ring_dx[sa, i] + w2 * ring_x[sb, i] + w3 * dxb
                    else:
                        yi = w0 * xa + w2 * ring_x[sb, i]
                    vi = gradient_term(k0, _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3]))
                    ni = abs(vi)
                    out = vi
                    for e in range(lo, hi):
                        j = indices[e]
                        xa = ring_x[sa, j]
                        if grid:
                            yj = xa
                        elif hermite:
                            dxb = dx_end[j] if src == 1 else (dx_spec[j] if src == 2 else ring_dx[sb, j])
                            yj = w0 * xa + w1 * ring_dx[sa, j] + w2 * ring_x[sb, j] + w3 * dxb
                        else:
                            yj = w0 * xa + w2 * ring_x[sb, j]
                        vj = gradient_term(k0, _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
                        out = law_edge(out, ni, yi, yj, vj, theta * weights[e], eps, sigma,
                                       use_sat)
                    uj = law_input(out, _f_val(pcode, ci, c2, c3, yi), gi)
            if c == 1.0:
                ub = uj
            if jst == ns:
                break
            th[_US + jst] = uj
            ys = xs
            for l in range(jst):
                al = A[jst, l]
                if al != 0.0:
                    ys += hq * al * th[_KS + l]
            kj = _f_val(pcode, ci, c2, c3, ys)
            kj += gi * uj
            th[_KS + jst] = kj
            if sub == 0 and jst == 0:
                k_first = kj
            effort += hq * bw[jst] * uj * uj
        acc = xs
        for jst in range(ns):
            acc += hq * bw[jst] * th[_KS + jst]
        xs = acc
        ua = ub
    return xs, k_first, effort


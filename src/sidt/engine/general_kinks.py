"""The general kernel's located kinks (``kinks="locate"``): the functions whose zeros are
the SIDT law's corners, and their search in the stored past of a step."""

from __future__ import annotations

import numba as nb
import numpy as np

from .._model_hooks import cost_grad
from .ring import value_at

MAX_KINKS = 16  # kinks located per step at most (the rest are stepped over)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _kink_fn(kind, ring_x, ring_dx, R, i, j, k, sv, hermite, dx_hist_end, kspec, dx_spec, h,
             sigma, cost_p, yv, gv):  # pragma: no cover
    """The function whose zero is a kink of the SIDT law at the delayed time ``sv``:
    kind 0: ``||x_j - x_i|| - sigma`` (sat boundary layer), kind 1: ``x_jk - x_ik`` (a sign
    switch), kind 2: ``grad phi_i(x_i)`` (m = 1: the corner of ``||ueta_i||``)."""
    m = yv.shape[1]
    if kind == 0:
        s2 = 0.0
        for c in range(m):
            dk = (value_at(ring_x, ring_dx, R, j, c, sv, hermite, dx_hist_end, kspec, dx_spec, h)
                  - value_at(ring_x, ring_dx, R, i, c, sv, hermite, dx_hist_end, kspec, dx_spec, h))
            s2 += dk * dk
        return np.sqrt(s2) - sigma
    if kind == 1:
        return (value_at(ring_x, ring_dx, R, j, k, sv, hermite, dx_hist_end, kspec, dx_spec, h)
                - value_at(ring_x, ring_dx, R, i, k, sv, hermite, dx_hist_end, kspec, dx_spec, h))
    yv[0, 0] = value_at(ring_x, ring_dx, R, i, 0, sv, hermite, dx_hist_end, kspec, dx_spec, h)
    cost_grad(yv, cost_p[i:i + 1], gv)
    return gv[0, 0]


@nb.njit(cache=True, error_model="numpy")
def _find_kinks(ring_x, ring_dx, R, hermite, dx_hist_end, kspec, dx_spec, h, s0, indptr,
                indices, cost_p, ctrl_p, yv, gv, fcache, use_cache, thetas):  # pragma: no cover
    """Locate the kinks (and, for the sign switch, the jumps) of the SIDT law inside the
    step whose delayed interval is ``[s0, s0 + 1]`` (steps, all in the stored past).

    The law is smooth in the delayed state except where a pair crosses the boundary layer
    ``||x_j - x_i|| = sigma`` (sat), a difference changes sign (sign), or (m = 1) a gradient
    crosses zero (the corner of ``||ueta_i||``).  Each such function is sampled at the
    interval's ends and midpoint, and a sign change in either half is bisected on the same
    interpolant the stages read (so a crossing undone within the step is found too); the sorted
    fractions go to ``thetas[1:nsub]`` with ``thetas[0] = 0``, ``thetas[nsub] = 1``.
    The functions' values at ``s0 + 1`` are kept in ``fcache``: they are the next step's
    values at its ``s0`` (same stored data), used when ``use_cache``.
    Returns the number of substeps ``nsub``."""
    n = indptr.shape[0] - 1
    m = yv.shape[1]
    eps = ctrl_p[2]
    sigma = ctrl_p[4]
    use_sat = ctrl_p[5] > 0.5
    cnt = 0
    idx = 0
    thetas[0] = 0.0
    if eps != 0.0:
        for i in range(n):
            # kind 0/1 on each undirected edge once (i < j); kind 2 on each node (m == 1)
            for e in range(indptr[i], indptr[i + 1] + 1):
                if e < indptr[i + 1]:
                    j = indices[e]
                    if j <= i:
                        continue
                    kinds0, kinds1 = (0, 1) if use_sat else (0, m)
                    kind = 0 if use_sat else 1
                else:
                    if m != 1:
                        continue
                    j = i
                    kinds0, kinds1 = 0, 1
                    kind = 2
                for k in range(kinds0, kinds1):
                    if use_cache:
                        fa = fcache[idx]
                    else:
                        fa = _kink_fn(kind, ring_x, ring_dx, R, i, j, k, s0, hermite,
                                      dx_hist_end, kspec, dx_spec, h, sigma, cost_p, yv, gv)
                    fb = _kink_fn(kind, ring_x, ring_dx, R, i, j, k, s0 + 1.0, hermite,
                                  dx_hist_end, kspec, dx_spec, h, sigma, cost_p, yv, gv)
                    fcache[idx] = fb
                    idx += 1
                    # the midpoint too: a function that crosses and crosses back within
                    # the step (a pair dipping into the boundary layer) has a root in
                    # each half
                    fh = _kink_fn(kind, ring_x, ring_dx, R, i, j, k, s0 + 0.5, hermite,
                                  dx_hist_end, kspec, dx_spec, h, sigma, cost_p, yv, gv)
                    for half in range(2):
                        ga = fa if half == 0 else fh
                        gb = fh if half == 0 else fb
                        if (ga < 0.0) == (gb < 0.0) or ga == 0.0 or gb == 0.0 or cnt >= MAX_KINKS:
                            continue
                        lo = 0.5 * half
                        hi = lo + 0.5
                        for _ in range(40):
                            mid = 0.5 * (lo + hi)
                            fm = _kink_fn(kind, ring_x, ring_dx, R, i, j, k, s0 + mid, hermite,
                                          dx_hist_end, kspec, dx_spec, h, sigma, cost_p, yv, gv)
                            if (fm < 0.0) == (ga < 0.0):
                                lo = mid
                            else:
                                hi = mid
                        th = 0.5 * (lo + hi)
                        if 1e-6 < th < 1.0 - 1e-6:
                            cnt += 1
                            thetas[cnt] = th
    # sort, then drop near-duplicates
    for a in range(2, cnt + 1):
        v = thetas[a]
        b = a - 1
        while b >= 1 and thetas[b] > v:
            thetas[b + 1] = thetas[b]
            b -= 1
        thetas[b + 1] = v
    kept = 0
    for a in range(1, cnt + 1):
        if thetas[a] - thetas[kept] > 1e-6:
            kept += 1
            thetas[kept] = thetas[a]
    if 1.0 - thetas[kept] <= 1e-6 and kept > 0:
        kept -= 1
    thetas[kept + 1] = 1.0
    return kept + 1


"""Per-step helpers of the member loop: the final window's statistics, the delayed states
of a point, and the steps of a step tile."""

from __future__ import annotations

import numba as nb
import numpy as np

from ...families.dispatch import cost_value as _cost_val
from ..abi import S_MAX_CONS, S_MAX_UB, S_SUM_COST, S_WIN_COUNT
from ..ring import _slot
from .common import _GRID, _HEND, _HRING, _HSPEC, _interp_val, point_kind

@nb.njit(cache=True, error_model="numpy")
def _window_pass(x, cp, ccode, xstar, win_min, win_max, win_mean_sum,
                 stats):  # pragma: no cover - compiled
    """One step's final-window statistics of the state ``x`` (n,): :func:`sidt.engine.general._accumulate`
    for m = 1, with the same values bit for bit, in one pass over the nodes.

    The mean and the cost are summed in node order, as there (two chains of additions,
    which bound the pass; the costs, as :func:`sidt._model_hooks.cost_values` computes them,
    and the window minima and maxima fit in their latency).  The largest consensus and
    ultimate-bound distances are taken at the smallest and largest state only: rounding is
    monotone, so ``|fl(v - c)|`` and its correctly rounded square and root are largest at
    one of the two, and the maximum over the nodes is the same number (NaN states, which
    the step's blow-up check stops before this pass, are skipped as there).  The general
    kernel's pass computed both distances, with two square roots, at every node: on a
    10^4 ring 117 -> 22 us a window step on two threads and 141 -> 15 us serial (see
    benchmarks/README.md)."""
    n = x.shape[0]
    s = 0.0
    cost = 0.0
    vmin = np.inf
    vmax = -np.inf
    for i in range(n):
        v = x[i]
        s += v
        cost += _cost_val(ccode, v, cp[i, 1], cp[i, 2], cp[i, 3])
        # (stored unconditionally: selects, no branches)
        w = win_min[i, 0]
        win_min[i, 0] = v if v < w else w
        w = win_max[i, 0]
        win_max[i, 0] = v if v > w else w
        vmin = v if v < vmin else vmin
        vmax = v if v > vmax else vmax
    mean = s / n
    win_mean_sum[0] += mean
    # (no node with a number: vmin = inf > vmax = -inf, and the general kernel's NaN
    # distances update nothing)
    if vmin <= vmax:
        for v in (vmin, vmax):
            e = v - mean
            u = v - xstar[0]
            # (max(a, b) is a unless b > a: the general kernel's update)
            stats[S_MAX_CONS] = max(stats[S_MAX_CONS], np.sqrt(0.0 + e * e))
            stats[S_MAX_UB] = max(stats[S_MAX_UB], np.sqrt(0.0 + u * u))
    stats[S_SUM_COST] += cost
    stats[S_WIN_COUNT] += 1.0


@nb.njit(cache=True, error_model="numpy")
def _yd_all(kind, ring_x, ring_dx, sa, sb, tau, w, dx_end, dx_spec, out):  # pragma: no cover
    """All nodes' states at a point's delayed time into ``out`` (the singular-gain record)."""
    for i in range(out.shape[0]):
        herm = kind >= _HRING
        dxa = ring_dx[sa, i] if herm else 0.0
        if kind == _HEND:
            dxb = dx_end[i]
        elif kind == _HSPEC:
            dxb = dx_spec[i]
        elif herm:
            dxb = ring_dx[sb, i]
        else:
            dxb = 0.0
        out[i] = _interp_val(kind, ring_x[sa, i], dxa, ring_x[sb, i], dxb, tau, w[0], w[1],
                             w[2], w[3])


@nb.njit(cache=True, error_model="numpy")
def _tile_slots(step, most, K, frac, zero_hist, hermite, kspec, pt_c, tau1,
                R, tsl):  # pragma: no cover - compiled
    """The steps ``step, step + 1, ...`` (at most ``most``) of one step tile: the first
    (an RK4 stencil step: points carried, Hermite, grid) and every next one whose points
    are of the same kinds, at the same fraction ``tau1`` for the Hermite one, with no
    switch of the stored derivative at its end.  Writes their slots into ``tsl`` (s0, s1,
    the Hermite point's two, the grid point's) and returns their number."""
    nt = 0
    for j in range(most):
        q = step + j
        if j > 0 and hermite and q + 1 == kspec:
            break
        k1, ka1, ta1, l1 = point_kind(pt_c[1], q, K, frac, True, zero_hist, hermite, kspec)
        k2, ka2, ta2, l2 = point_kind(pt_c[2], q, K, frac, True, zero_hist, hermite, kspec)
        if j > 0 and (k1 != _HRING or k2 != _GRID or ta1 != tau1):
            break
        tsl[j, 0] = _slot(q, R)
        tsl[j, 1] = _slot(q + 1, R)
        tsl[j, 2] = _slot(ka1, R)
        tsl[j, 3] = _slot(ka1 + 1, R)
        tsl[j, 4] = _slot(ka2, R)
        nt += 1
    return nt


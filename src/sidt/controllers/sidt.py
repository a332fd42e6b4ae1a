"""The SIDT law of the paper (eq. SIDT), with the sign switch or its boundary layer.

With ``y = x(t - d)`` (the controller only ever sees delayed states; it never reads ``d``)::

    u_i     = g_i(y_i)^-1 (ubar_i - f_i(y_i))
    ubar_i  = theta sum_j a_ij (y_j - y_i)
              + eps sum_{j in N_i} wp_ij S(y_j - y_i)
              + ueta_i
    wp_ij   = ||ueta_i|| + ||ueta_j||,      ueta_i = -k0 grad phi_i(y_i)

``S`` is ``sign`` (componentwise; ``sign(0) = 0``), the paper's main law, or
``sat_sigma(s) = s / max(sigma, ||s||)``, the boundary layer of the paper's remark on
chattering.  Note the sign term is summed over neighbours *without* the weights ``a_ij``,
exactly as in the paper.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .._model_hooks import cost_grad, plant_f, plant_g
from .base import Declaration, Gain, Law, controller

__all__ = ["SIDT", "SWITCHES", "SIDT_LAW", "SIDT_GAINS", "gradient_term", "sat_scale",
           "switch_share", "edge_share", "law_edge", "law_input", "edge_term", "sidt_feedback"]

SWITCHES = ("sign", "sat")
#: the compiled law :func:`sidt_feedback` (also runs gradient-consensus: eps = 0)
SIDT_LAW = Law("sidt", 0.0)
#: the SIDT gains (shared by the predictor-fed law)
SIDT_GAINS = (
    Gain("theta", 0.1, "consensus (Laplacian) gain", "1/s", search=(1e-3, 10.0)),
    Gain("eps", 11.0, "gain of the switching term; Theorems 1 and 2 need eps >= 2n", "-",
         strict=False, search=(0.1, 100.0)),
    Gain("k0", 0.1, "gradient gain", "1/s", search=(1e-3, 10.0)),
    Gain("switch", "sign", "the switching function: sign (the paper's law) or its boundary "
         "layer sat_sigma", choices=SWITCHES),
    Gain("sigma", 0.05, "boundary-layer width of sat (unused by sign)", "state units",
         search=(1e-3, 1.0)),
)


@controller(Declaration("sidt", SIDT_LAW, SIDT_GAINS, ("theta", "eps", "k0", "sigma", "switch")))
class SIDT:
    """Gains of the SIDT controller.

    Parameters
    ----------
    theta : float
        Consensus (Laplacian) gain ``theta > 0``; paper: 0.1.
    eps : float
        Gain ``eps >= 0`` of the sign term; Theorems 1 and 2 need ``eps >= 2 n``; paper: 11.
    k0 : float
        Gradient gain ``k0 > 0``; paper: 0.1.
    switch : {"sign", "sat"}
        ``sign`` (the paper's law) or the boundary layer ``sat_sigma``.
    sigma : float
        Boundary-layer width of ``sat`` (ignored for ``sign``); must be > 0.
    """


_J = dict(cache=True, inline="always", error_model="numpy")


# The law's terms, written once.  Every kernel composes its loops from these scalar
# functions (the general kernel's array law below, the fused kernel's CSR, stencil and
# kink-locating node loops, the lock-step kernel's lanes); they are inlined, so a loop
# that calls them compiles to the same code as the terms written out in it.

@nb.njit(**_J)
def gradient_term(k0, grad):  # pragma: no cover - compiled
    """``ueta_i = -k0 grad phi_i`` (one state component)."""
    return -k0 * grad


@nb.njit(**_J)
def sat_scale(wp, nrm, sigma):  # pragma: no cover - compiled
    """``wp / max(sigma, ||s||)``: the factor of ``s`` in ``wp sat_sigma(s)``."""
    return wp / (sigma if nrm < sigma else nrm)


@nb.njit(**_J)
def switch_share(dk, ta, wp, c, use_sat):  # pragma: no cover - compiled
    """One state component's share of an edge slot, for ``dk = y_j - y_i``: ``ta dk + c dk``
    with sat (``c`` from :func:`sat_scale`), ``ta dk + wp sign(dk)`` with sign.  Where the
    sign switch has ``dk == 0`` (or NaN) the share is -0.0, which leaves every sum it is
    added to as it is (``x + -0.0 == x`` for every x, -0.0 included): the sign is computed
    as two sums and two selects, with no branch (it flips at random while the law chatters,
    and branches mispredict)."""
    if use_sat:
        return ta * dk + c * dk
    t = ta * dk
    tp = t + wp
    tm = t - wp
    r = tm if dk < 0.0 else -0.0
    return tp if dk > 0.0 else r


@nb.njit(**_J)
def edge_share(ni, yi, yj, vj, ta, eps, sigma, use_sat):  # pragma: no cover - compiled
    """The term node i's law adds for its edge slot to j (m = 1): ``yi, yj`` the delayed
    states, ``vj`` the neighbour's gradient term, ``ta = theta a_ij``, ``ni = |ueta_i|``."""
    wp = eps * (ni + abs(vj))
    dk = yj - yi
    c = sat_scale(wp, abs(dk), sigma) if use_sat else 0.0
    return switch_share(dk, ta, wp, c, use_sat)


@nb.njit(**_J)
def law_edge(out, ni, yi, yj, vj, ta, eps, sigma, use_sat):  # pragma: no cover - compiled
    """The law's sum ``out`` after node i's edge slot to j (m = 1): ``out +``
    :func:`edge_share`."""
    return out + edge_share(ni, yi, yj, vj, ta, eps, sigma, use_sat)


@nb.njit(**_J)
def law_input(out, fy, gi):  # pragma: no cover - compiled
    """``u_i = g_i^-1 (ubar_i - f_i)`` from the sum ``out = ubar_i`` and ``fy = f_i(y_i)``
    (no division where ``g_i == 1``: ``x / 1.0 == x``, so skipping it changes no bit)."""
    v = out - fy
    if gi != 1.0:
        v = v / gi
    return v


@nb.njit(**_J)
def edge_term(out, i, ya, ia, yb, ib, ta, wp, sigma, use_sat):  # pragma: no cover - compiled
    """Add one edge's share of the SIDT law to ``out[i]``, with ``s = yb[ib] - ya[ia]``
    (any m): ``ta s + wp S(s)``, ``S`` = componentwise sign or ``sat_sigma(s) = s /
    max(sigma, ||s||)``.  Shared by the uniform-delay law and the heterogeneous-delay law
    (:mod:`sidt.engine.hetero`)."""
    m = out.shape[1]
    c = 0.0
    if use_sat:
        if m == 1:
            # ||s|| = |s|: the same bits as sqrt(s^2) wherever s^2 neither overflows nor
            # underflows (and an underflow gives sigma either way); the scalar loops use
            # the same |s|, which keeps a square root off each edge's dependency chain
            nrm = abs(yb[ib, 0] - ya[ia, 0])
        else:
            nrm = 0.0
            for k in range(m):
                dk = yb[ib, k] - ya[ia, k]
                nrm += dk * dk
            nrm = np.sqrt(nrm)
        c = sat_scale(wp, nrm, sigma)
    for k in range(m):
        out[i, k] += switch_share(yb[ib, k] - ya[ia, k], ta, wp, c, use_sat)


@nb.njit(cache=True, inline="always", error_model="numpy")
def sidt_feedback(y, indptr, indices, weights, plant_p, cost_p, ctrl_p, g_min,
                  work_nm, work_nm2, work_n, work_n2, out):  # pragma: no cover - compiled
    """Write the SIDT input computed from states ``y`` into ``out``; see module docstring."""
    n, m = y.shape
    theta = ctrl_p[1]
    eps = ctrl_p[2]
    k0 = ctrl_p[3]
    sigma = ctrl_p[4]
    use_sat = ctrl_p[5] > 0.5
    cost_grad(y, cost_p, work_nm)
    plant_f(y, plant_p, work_nm2)
    plant_g(y, plant_p, work_n2)
    for i in range(n):  # Assumption 1 at the delayed state (before any division)
        if not (abs(work_n2[i]) > g_min):
            return i
    if m == 1:  # ||v|| = |v| (sqrt(fl(v^2)) == |v| exactly, so this changes no bit)
        for i in nb.prange(n):
            v = gradient_term(k0, work_nm[i, 0])
            work_nm[i, 0] = v
            work_n[i] = abs(v)
        # the edge sum in a register (law_edge: the same terms in the same order as
        # edge_term adds them to out[i], so the same bits): summed in out[i] edge by edge,
        # as for m > 1 below, the sum is stored and reloaded after every edge (out may
        # alias y for the compiler)
        for i in nb.prange(n):
            acc = work_nm[i, 0]
            yi = y[i, 0]
            ni = work_n[i]
            for e in range(indptr[i], indptr[i + 1]):
                j = indices[e]
                acc = law_edge(acc, ni, yi, y[j, 0], work_nm[j, 0], theta * weights[e], eps,
                               sigma, use_sat)
            out[i, 0] = law_input(acc, work_nm2[i, 0], work_n2[i])
        return -1
    for i in nb.prange(n):
        s = 0.0
        for k in range(m):
            v = gradient_term(k0, work_nm[i, k])
            work_nm[i, k] = v
            s += v * v
        work_n[i] = np.sqrt(s)
    for i in nb.prange(n):
        gi = work_n2[i]
        for k in range(m):
            out[i, k] = work_nm[i, k]
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            edge_term(out, i, y, i, y, j, theta * weights[e], eps * (work_n[i] + work_n[j]),
                      sigma, use_sat)
        for k in range(m):
            out[i, k] = law_input(out[i, k], work_nm2[i, k], gi)
    return -1

"""The ring buffer of the past and its reads, shared by every kernel: slots, cubic Hermite
weights, splitting a delayed time into a grid index and a fraction, and one value of the
past."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always", error_model="numpy")
def _slot(k, R):  # pragma: no cover
    """Ring slot of grid index ``k`` (any sign) in a ring of ``R`` slots: ``k mod R`` in
    [0, R).  One modulo: numba's integer ``%`` takes the divisor's sign, as Python's does."""
    return k % R


@nb.njit(cache=True, inline="always", error_model="numpy")
def hermite_weights(tau, h):  # pragma: no cover
    """Cubic Hermite basis at ``tau`` in [0, 1] for an interval of length ``h``:
    ``x(tau) = h00 x_a + h10 x'_a + h01 x_b + h11 x'_b`` (h10, h11 include h)."""
    t2 = tau * tau
    t3 = t2 * tau
    return (2.0 * t3 - 3.0 * t2 + 1.0, (t3 - 2.0 * t2 + tau) * h, -2.0 * t3 + 3.0 * t2,
            (t3 - t2) * h)


@nb.njit(cache=True, inline="always", error_model="numpy")
def split_time(sv):  # pragma: no cover
    """``sv`` (a time in steps) as grid index ``ka`` and fraction ``tau`` in [0, 1), with
    fractions within 1e-12 of a grid point snapped onto it."""
    ka = int(np.floor(sv))
    tau = sv - ka
    if tau >= 1.0 - 1e-12:
        ka += 1
        tau = 0.0
    elif tau <= 1e-12:
        tau = 0.0
    return ka, tau


@nb.njit(cache=True, inline="always", error_model="numpy")
def value_at(ring_x, ring_dx, R, i, k, sv, hermite, dx_hist_end, kspec, dx_spec, h):  # pragma: no cover
    """Component k of node i at time ``sv`` (steps, in the stored past): the ring slot on the
    grid, else linear or cubic Hermite interpolation.  Hermite uses the history's
    derivative at index 0 and the left derivative ``dx_spec[i, k]`` at index ``kspec``
    (where x_i' jumps), as :func:`sidt.engine.general._interp` does for a whole state."""
    ka, tau = split_time(sv)
    sa = _slot(ka, R)
    if tau == 0.0:
        return ring_x[sa, i, k]
    sb = _slot(ka + 1, R)
    if hermite:
        h00, h10, h01, h11 = hermite_weights(tau, h)
        if ka + 1 == 0:
            dxb = dx_hist_end[i, k]
        elif ka + 1 == kspec:
            dxb = dx_spec[i, k]
        else:
            dxb = ring_dx[sb, i, k]
        return h00 * ring_x[sa, i, k] + h10 * ring_dx[sa, i, k] + h01 * ring_x[sb, i, k] + h11 * dxb
    return (1.0 - tau) * ring_x[sa, i, k] + tau * ring_x[sb, i, k]


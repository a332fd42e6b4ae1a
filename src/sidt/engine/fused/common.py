"""The fused kernel's shared pieces: block sizes, the step's points and their kinds, the RK
combination of one node, and the interpolation of the past (scalars only: inlined into
the node loops)."""

from __future__ import annotations

import numba as nb

from ...families.dispatch import COSTS, PAPER as _PAPER, PLANTS, QS as _QS, drift as _f_val

#: networks of at most this many nodes are one block: their control effort is summed node
#: by node, the general kernel's sum exactly (and the lock-step kernel's, which takes only
#: networks this small); larger networks' is summed block by block, and in the stencil runs
#: in interleaved lanes (:func:`_sum_efforts`), close to the general kernel's (1e-12)
ONE_BLOCK_MAX = 4096

#: nodes per block in larger networks: the unit of work of a thread and of the
#: control-effort partial sums.  Small enough that a network just above ONE_BLOCK_MAX
#: spreads evenly over the threads (10^4 nodes: 10 blocks; with 4096-node blocks it was 3,
#: so 2 threads could be at most 1.22x faster than one)
BLOCK = 1024

#: nodes per block in networks of at least :data:`BIG_BLOCK_MIN` nodes.  A block cost
#: ~1 us besides its nodes (its scratch rows' allocation, now once per call;
#: the set-up and remainder of its vector loops): benchmarks/bench_scale.py at 10^6 nodes
#: measured 1.7 -> 1.1 ns per node-step for Euler and 3.8 -> 3.3 for RK4 (two threads)
#: going from 1024- to 8192-node blocks (benchmarks/README.md); such networks
#: still have at least 16 blocks for the threads (tuned on 2 cores: with many threads a
#: network just above the threshold balances less well)
BIG_BLOCK = 8192
BIG_BLOCK_MIN = 16 * BIG_BLOCK

#: the most steps of a step tile (RK4 stencil steps: each node block advances up to this
#: many steps before the next block starts; see "Step tiles"); 1 turns the tiles off.
#: Read by :func:`run` at each call.  The ring keeps TILE_STEPS - 1 more slots.
TILE_STEPS = 8

#: the Runge-Kutta methods the fused step implements (at most 4 stages, c in {0, 1/2, 1})
FAST_METHODS = ("euler", "heun", "rk4")

#: built-in family codes the scalar formulas implement (sidt.families.dispatch)
_PLANT_CODES = tuple(f.code for f in PLANTS.values())
_COST_CODES = tuple(f.code for f in COSTS.values())

# kinds of a point (one "point" per distinct delayed time of a step): how u_i is obtained
_ZERO = 0    # zero history input before t = d: u = 0
_CARRY = 1   # the c = 1 feedback of the previous step, carried
_GRID = 2    # the law at a grid time: the ring slot read in place
_LIN = 3     # the law at an off-grid time, the past by linear interpolation
_HRING = 4   # ... by cubic Hermite, right derivative from the ring
_HEND = 5    # ... by cubic Hermite on [-1, 0]: right derivative = the history's
_HSPEC = 6   # ... by cubic Hermite on [kspec - 1, kspec]: left derivative at the switch

# Helpers inlined into the node loop take scalars only: an inlined helper with array
# arguments leaves NRT reference-count updates (atomic operations) in the loop, which made
# it 3-4x slower.
_J = dict(cache=True, error_model="numpy", inline="always")


@nb.njit(**_J)
def block_size(n):  # pragma: no cover - compiled (also callable from Python)
    """Nodes per block of an n-node network: n itself up to :data:`ONE_BLOCK_MAX`; else the
    network in an even number of blocks of at most :data:`BLOCK` nodes (:data:`BIG_BLOCK`
    from :data:`BIG_BLOCK_MIN` on), all of one size but the last, which is less than one
    node per block shorter.  Even and equal: the threads of a node-parallel
    run take contiguous ranges of blocks, so on two threads each has the same number of
    nodes (a 10^4 ring: 10 blocks of 1000 nodes; of 1024, one thread had 5120 nodes and the
    other 4880).  It depends on n only, so every number of threads sums the same blocks."""
    if n <= ONE_BLOCK_MAX:
        return n
    most = BIG_BLOCK if n >= BIG_BLOCK_MIN else BLOCK
    nblk = (n + most - 1) // most
    nblk += nblk % 2
    return (n + nblk - 1) // nblk


@nb.njit(**_J)
def _fam_codes(fam, pcode, ccode):  # pragma: no cover - compiled
    """The plant and cost family codes a node loop runs with: ``fam = (0,)`` (the caller
    checked that they are the paper's plant and quadratic costs) gives those codes as
    constants, since ``len(fam)`` is part of the tuple's type, so that copy of the loop is
    compiled without the formulas' per-node branches; ``fam = ()`` passes the run-time
    codes on."""
    if len(fam) == 1:
        return _PAPER, _QS
    return pcode, ccode


@nb.njit(cache=True, error_model="numpy")
def classic_rk4(ns, A, stage_pt):  # pragma: no cover - compiled (also callable from Python)
    """Whether a 4-stage tableau ``A`` with stage points ``stage_pt`` (see
    :func:`method_points`) has the classic RK4 pattern that :func:`_block_hg_st` writes
    out: ``a10, a21, a32`` nonzero, ``a20 = a30 = a31 = 0``, points ``0, 1, 1, 2``."""
    return (ns == 4 and A[1, 0] != 0.0 and A[2, 0] == 0.0 and A[2, 1] != 0.0
            and A[3, 0] == 0.0 and A[3, 1] == 0.0 and A[3, 2] != 0.0
            and stage_pt[0] == 0 and stage_pt[1] == 1 and stage_pt[2] == 1
            and stage_pt[3] == 2)


@nb.njit(cache=True, error_model="numpy", fastmath=False)  # (see "Fused multiply-adds")
def _stage_coeffs(A, bw, stage_pt, ns, h):  # pragma: no cover - compiled
    """The RK tableau as the scalars :func:`_rk_combine` takes (once per block or chunk,
    not per node): ``(a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2,
    sp3)`` with ``hb_j = h b_j`` and ``sp_j`` the point stage j reads; zeros past ``ns``."""
    a10 = A[1, 0] if ns > 1 else 0.0
    a20 = A[2, 0] if ns > 2 else 0.0
    a21 = A[2, 1] if ns > 2 else 0.0
    a30 = A[3, 0] if ns > 3 else 0.0
    a31 = A[3, 1] if ns > 3 else 0.0
    a32 = A[3, 2] if ns > 3 else 0.0
    hb0 = h * bw[0]
    hb1 = h * bw[1] if ns > 1 else 0.0
    hb2 = h * bw[2] if ns > 2 else 0.0
    hb3 = h * bw[3] if ns > 3 else 0.0
    sp0 = stage_pt[0]
    sp1 = stage_pt[1] if ns > 1 else 0
    sp2 = stage_pt[2] if ns > 2 else 0
    sp3 = stage_pt[3] if ns > 3 else 0
    return a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3


@nb.njit(**_J)
def _rk_combine(x, u0, u1, u2, pcode, ci, c2, c3, gi, h, ns, a10, a20, a21, a30, a31, a32, hb0, hb1,
                hb2, hb3, sp0, sp1, sp2, sp3):  # pragma: no cover - compiled
    """One node's RK step from ``x`` with the inputs ``u0, u1, u2`` at the step's points
    (stage j reads point ``sp_j``): ``(x(t + h), k_0)``.  The stage derivatives
    ``k_j = f(ys_j) + g u`` are combined as ``x + sum (h b_j) k_j`` in stage order, with
    ``ys_j = x + sum_l (h a_jl) k_l`` over the nonzero ``a_jl`` (the general kernel's
    operations, in its order).  Scalars only (inlined into the node loops)."""
    xv = u0 if sp0 == 0 else (u1 if sp0 == 1 else u2)
    k_0 = _f_val(pcode, ci, c2, c3, x)
    k_0 += gi * xv
    acc = x
    acc += hb0 * k_0
    if ns > 1:
        ys = x
        if a10 != 0.0:
            ys += h * a10 * k_0
        xv = u0 if sp1 == 0 else (u1 if sp1 == 1 else u2)
        k_1 = _f_val(pcode, ci, c2, c3, ys)
        k_1 += gi * xv
        acc += hb1 * k_1
        if ns > 2:
            ys = x
            if a20 != 0.0:
                ys += h * a20 * k_0
            if a21 != 0.0:
                ys += h * a21 * k_1
            xv = u0 if sp2 == 0 else (u1 if sp2 == 1 else u2)
            k_2 = _f_val(pcode, ci, c2, c3, ys)
            k_2 += gi * xv
            acc += hb2 * k_2
            if ns > 3:
                ys = x
                if a30 != 0.0:
                    ys += h * a30 * k_0
                if a31 != 0.0:
                    ys += h * a31 * k_1
                if a32 != 0.0:
                    ys += h * a32 * k_2
                xv = u0 if sp3 == 0 else (u1 if sp3 == 1 else u2)
                k_3 = _f_val(pcode, ci, c2, c3, ys)
                k_3 += gi * xv
                acc += hb3 * k_3
    return acc, k_0

@nb.njit(**_J)
def _rk4_classic(x, u0, u1, u2, pcode, ci, c2, c3, gi, h, a10, a21, a32, hb0, hb1, hb2,
                 hb3):  # pragma: no cover - compiled
    """:func:`_rk_combine` for the classic RK4 tableau, its zeros and stage points (0, 1, 1,
    2) written out: ``(x(t + h), k_0)`` with the same operations in the same order, and no
    selects on the tableau left in a vectorised node loop (the RK4 stencil copies)."""
    k_0 = _f_val(pcode, ci, c2, c3, x)
    k_0 += gi * u0
    acc = x
    acc += hb0 * k_0
    ys = x
    ys += h * a10 * k_0
    k_1 = _f_val(pcode, ci, c2, c3, ys)
    k_1 += gi * u1
    acc += hb1 * k_1
    ys = x
    ys += h * a21 * k_1
    k_2 = _f_val(pcode, ci, c2, c3, ys)
    k_2 += gi * u1
    acc += hb2 * k_2
    ys = x
    ys += h * a32 * k_2
    k_3 = _f_val(pcode, ci, c2, c3, ys)
    k_3 += gi * u2
    acc += hb3 * k_3
    return acc, k_0


@nb.njit(**_J)
def point_kind(c, step, K, frac, have_carry, zero_hist, hermite,
               kspec):  # pragma: no cover - compiled
    """How a step reads u_i at its point ``c`` (the delayed time ``step + c - K - frac``
    in steps): ``(kind, ka, tau, left)`` with the kind (``_CARRY``: the previous step's
    c = 1 value; ``_ZERO``: zero history input before t = d; else the law on the stored
    interval ``[ka, ka + 1]`` at fraction ``tau``, read on the grid, linearly, or by cubic
    Hermite with the right derivative from the ring, the history (``_HEND``) or the left
    derivative at t = d (``_HSPEC``)) and ``left``: the point is t = d approached from the
    left.  Scalars only (inlined into the step loops of this module and of
    :mod:`sidt.engine.lockstep`)."""
    if c == 0.0 and have_carry:
        return _CARRY, 0, 0.0, False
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
        return _ZERO, ka, tau, left
    if tau == 0.0:
        kd = _GRID
    elif not hermite:
        kd = _LIN
    elif ka + 1 == 0:
        kd = _HEND
    elif ka + 1 == kspec:
        kd = _HSPEC
    else:
        kd = _HRING
    return kd, ka, tau, left

@nb.njit(**_J)
def _interp_val(kind, xa, dxa, xb, dxb, tau, w0, w1, w2, w3):  # pragma: no cover - compiled
    """x at a point's delayed time from the stored values, as ``sidt.engine.general._interp``."""
    if kind == _GRID:
        return xa
    if kind == _LIN:
        return (1.0 - tau) * xa + tau * xb
    return w0 * xa + w1 * dxa + w2 * xb + w3 * dxb


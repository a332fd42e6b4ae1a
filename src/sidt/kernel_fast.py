"""A fused, scalar compiled step for the common case: built-in models, SIDT law, constant delay.

The general kernel (:mod:`sidt.kernel`) runs a step as array passes over the nodes through
plant and cost hooks. This module runs **one pass over the nodes per step**: each node reads
its own and its neighbours' delayed states from the ring buffer, evaluates the SIDT law,
every Runge-Kutta stage and the combination in scalar code (no hooks, no work arrays) and
writes its new state (RK4: and derivative) to the ring.

**Why one pass is possible.**  With ``d = (K + frac) h``, ``K >= 1``, every delayed time a
step reads (``t + c h - d``) is at or before the step's start: a stage's feedback depends
only on the stored past, a node's stages only on its own values. Neighbours' delayed states
and gradient norms (``||ueta_j||``) are recomputed from the ring where read (same
operations, same bits); the ``c = 0`` feedback is the previous step's ``c = 1`` one, carried
in n floats. The slot a step writes (``k + 1``) and step k's derivative slot are not read in
that step (RK4 needs ``K >= 2``), so nodes run in any order, in parallel.

**Layout and blocks.**  ``m = 1``. The ring is ``(K + 3, n)``, for RK4 twice (derivatives),
with ``K + 2 + min(TILE_STEPS, K - 1)`` slots where RK4 runs in step tiles
(:func:`ring_slots`); the carry ``(n,)``. Other n-sized arrays only where needed:
``dx_spec`` (derivative at the zero history input's switch), the located corners' sign
codes, the stencil runs' compact copies ``cb`` (linear cost terms) and ``tw`` (theta times
the edge weights; the ring's RK4 copy). Blocks (:func:`block_size`, a function of n only):
the network up to :data:`ONE_BLOCK_MAX` nodes, else an even number of equal blocks of at
most :data:`BLOCK` (:data:`BIG_BLOCK` from :data:`BIG_BLOCK_MIN`). :func:`run_batch_fast`
runs a loop of :data:`MEMBER_LOOPS` per member on Python threads (:mod:`sidt._members`):
``members`` loops are serial, ``nodes`` loops split the blocks over numba's threads in
contiguous ranges, one parallel region per step (or tile). Loops are built with constants
numba prunes (``_LOCATE``, ``_GRID_BLOCKS``, ``_EULER_RUNS``, ``_HEUN_RUNS``,
``_HG_BLOCKS``): each compiles only its run's paths. :mod:`sidt.kernel_lockstep` reuses the
scalar formulas and schedule, members innermost.

**How the blocks are written.**  :func:`_block` takes every step shape (first steps, the
zero history input's switch, off-grid delays); :func:`_block_grid` (Euler, Heun) and
:func:`_block_hg` (RK4) take the delay on the grid without per-point dispatch (bitwise
:func:`_block`). These and :func:`_block_locate_hg` take a last argument ``fam``, a tuple
whose length is part of the type: the member loop calls the ``(0,)`` copy for the paper's
plant with quadratic costs (family codes constant, hook branches gone), else ``()`` (the
choice is in the member loop: a wrapper block's extra call cost the 5-node example 10-20 %).
Indices are ``numba.uint64`` (a signed index adds a negative-index fix per read and keeps
vector loops scalar); inlined helpers take scalars only (array arguments leave NRT reference
counting in the loop); the sign switch uses selects (its branches mispredict while the law
chatters); block partial sums are stored into ``part`` in the parallel loop's own body
(stored by a callee they were read one step stale).

**Calls of at most 30 arguments.**  CPython compiles a call with more as ``f(*args)``, and
numba builds a tuple per call with a reference-count pair per array (~17 % of a 5-node RK4
run). The blocks for small networks (:func:`_block`, :func:`_block_grid`, :func:`_block_hg`,
:func:`_block_locate`, :func:`_block_locate_hg`) take scalars in tuples (``geo``, ``pts``,
``hw``, ``stp``, ``law``, ``loc``, ``es``), as do :func:`_block_hg_st` (24) and
:func:`_block_hg_st4` (30); :func:`_grid_runs`, :func:`_hg_runs`, :func:`_block_grid_st`
take more, but serve only stencil runs (of at least :data:`STENCIL_MIN_RUN` nodes), where
the pairs cost ~0.5 %.

**Stencil runs.**  On rings, 2k-rings (k = 2) and 2-D grids most CSR rows are ``i + offs``
(:func:`stencil_runs` finds the runs per block and checks mirrored weights). For the paper's
plant with quadratic costs of uniform coefficient and quadratic weight they take vectorised
copies of the CSR blocks' operations, in their order: :func:`_block_grid_st`,
:func:`_block_hg_st` (D = 2) and :func:`_block_hg_st4` (D = 4), via :func:`_grid_runs` /
:func:`_hg_runs` (nodes between runs take the CSR blocks, effort sums carried across). To
vectorise: the ``D = len(offs)`` slots unrolled; coefficient and quadratic weight as
scalars, linear terms from ``cb`` (strided rows become gathers); the step's shape (Euler /
Heun / RK4, sat / sign) as literal constants, one call site each (run-time flags keep the
branches: ~2.5x slower); unsigned scratch, :data:`ST_ROWS` rows per thread allocated once
per member-loop call; effort terms stored, then summed by :func:`_sum_efforts`; the law in a
scratch row per point, the stages in a second loop (in one loop the D = 4 RK4 copy stayed
scalar). For D = 4 the block's Hermite states and gradient terms are computed once
(:func:`_hg_scratch`); Euler and Heun recompute gradient terms where they read them. The
ring's RK4 copy (``offs = (-1, 1)``) computes each edge term once, node i carrying its edge
to i + 1 in the vector loop, and takes point 0's effort from the previous step's point-2 sum
of the block (:func:`_carry_effort`, same bits); other two-slot patterns (``i +- o``, o > 1)
take the CSR block in RK4 (:func:`_rk4_runs_csr`). :func:`_block_hg_st_pc` inlines it twice,
once with the plant coefficient the constant 1.0 (multiplications by it drop out, exactly).
Tested against the CSR blocks in tests/unit/test_kernel_stencil.py.

**Step tiles.**  Step k reads other nodes at most at the derivative stored at step
``k - K + 1``, so RK4 stencil steps (delay on the grid, classic tableau, no located kinks)
run in tiles of up to :data:`TILE_STEPS` steps (:func:`_tile_slots`): each block runs the
tile's steps, then the member loop takes them in order (effort, divergence check, saves,
final window).
The ring keeps ``K + 2 + T`` slots instead of ``K + 3``; no operation or sum order changes
(bitwise one step at a time; a divergence inside a tile ends at the same step). Euler and
Heun steps are not tiled (their memory is at budget).

**Bitwise agreement with the general kernel.**  The per-node arithmetic is the general
kernel's in its order (a division by a gain of exactly 1 skipped), so states, saves, status,
failure times and final-window metrics are bitwise equal, except: (1) for ``n >
ONE_BLOCK_MAX`` the effort is summed block by block (blocks added in order), within stencil
runs in sixteen lanes (:func:`sidt._vector_sum.lane_sums16`): the same bits for every thread
count, the general kernel's to rounding (tested to 1e-12); one-block networks sum in node
order, the general kernel's sum exactly. (2) The ring RK4 copy's shared edge terms are exact
(antisymmetric to the last bit) but an exactly zero law value may be -0.0 for +0.0
(:func:`_mirror_term`; they compare equal). (3) Fused multiply-adds, below. (4) Located
kinks, below.

**Fused multiply-adds.**  For ``n > ONE_BLOCK_MAX`` RK4 runs of pattern ``offs = (-1, 1)``
(rings, or any CSR with those rows) take :func:`_block_hg_st_fma`, the same source
(:func:`_block_hg_st_ops`) compiled with ``fastmath={"contract"}`` (contraction only: no
reassociation, no NaN or infinity assumptions) and adding node i's edge terms as ``(v_i +
g_{i,i+1}) - g_{i-1,i}`` (``reassoc``). States, saves, effort and metrics then agree to
rounding (~1e-15 relative in the tests' short runs, asserted 1e-12; a run at the blow-up
threshold may end a step apart), the bits depend on whether the CPU has FMA, and with the
sign switch a flipped sign decision between neighbours within rounding of each other makes
runs differ by up to the chattering's size. Batch members, single runs and all thread counts
take the same copy (same bits); one-block networks, hence lock-step batches, keep the
general kernel's bits. :func:`_sum_efforts` and :func:`_stage_coeffs`, called from that
copy, pin ``fastmath=False``: a callee without a flag inherits its first caller's, and
numba's cache keys a function by signature only. Other copies stay uncontracted (no reliable
gain).

**Located corners (``kinks="locate"``).**  By the one-pass argument node i can split *its
own* step at the corners of its input (a pair at the sat boundary layer or a sign switch,
its own or a neighbour's gradient crossing zero) while the others take the plain step.
:func:`_block_locate` and :func:`_block_locate_hg` (RK4, delay on the grid; bitwise the
same, tests/unit/test_kernel_fast_blocks.py) compare the kink functions' signs at the end
(RK4: and the midpoint) of the delayed interval with those at its start (a byte per edge
slot and node, ``ecode`` / ``ocode``); a node with a change goes to :func:`_split_node`
(safeguarded Newton on the interpolant, then RK substeps). They repeat :func:`_block`'s law
rather than share it through a flag, and ``_LOCATE`` is a build-time constant: detection in
the plain path made it ~20-40 % slower. Split nodes agree with the general kernel's
whole-network splits to truncation error.

**Scope** (:func:`supports`): built-in plant and cost families, the SIDT law (controller
code 0, gradient-consensus included), a constant delay ``d >= dt`` (``K >= 2`` for RK4), no
delay model, no per-node / per-edge delays, ``m = 1``, Euler, Heun or RK4, either kink mode.
Anything else runs on the general kernel.
"""

from __future__ import annotations

from typing import Any, Sequence

import numba as nb
import numpy as np
import scipy.sparse as sp

from .controllers.sidt import SIDT_LAW
from .families.dispatch import COSTS, LINEAR as _LINEAR, PAPER as _PAPER, PLANTS, QS as _QS
from .families.dispatch import SINGLE as _SINGLE
from .families.dispatch import cost_grad as _grad_val, cost_hess as _hess_val
from .families.dispatch import cost_value as _cost_val, drift as _f_val
from .hetero import _slot, hermite_weights, split_time
from ._members import compiled_variant, run_members
from ._vector_sum import lane_sums16
from .kernel import (N_STATS, S_EFFORT, S_FAIL_NODE, S_FAIL_STEP, S_LAST_STEP, S_SAVED, S_STATUS,
                     STATUS_DIVERGED, STATUS_OK, STATUS_SINGULAR, S_MAX_CONS, S_MAX_UB,
                     S_SUM_COST, S_WIN_COUNT)

__all__ = ["BIG_BLOCK", "BIG_BLOCK_MIN", "BLOCK", "ONE_BLOCK_MAX", "block_size", "classic_rk4",
           "FAST_METHODS",
           "STENCIL_DEGREES", "STENCIL_MIN_RUN", "supports", "method_points", "point_kind", "run", "run_batch_fast",
           "MEMBER_LOOPS", "stencil_runs", "ring_slots", "TILE_STEPS"]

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
#: ~1 us besides its nodes (its scratch rows' allocation, since session 13 once per call;
#: the set-up and remainder of its vector loops): benchmarks/bench_scale.py at 10^6 nodes
#: measured 1.7 -> 1.1 ns per node-step for Euler and 3.8 -> 3.3 for RK4 (two threads)
#: going from 1024- to 8192-node blocks (benchmarks/README.md, session 9); such networks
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
def _rk_combine(x, u0, u1, u2, pcode, ci, gi, h, ns, a10, a20, a21, a30, a31, a32, hb0, hb1,
                hb2, hb3, sp0, sp1, sp2, sp3):  # pragma: no cover - compiled
    """One node's RK step from ``x`` with the inputs ``u0, u1, u2`` at the step's points
    (stage j reads point ``sp_j``): ``(x(t + h), k_0)``.  The stage derivatives
    ``k_j = f(ys_j) + g u`` are combined as ``x + sum (h b_j) k_j`` in stage order, with
    ``ys_j = x + sum_l (h a_jl) k_l`` over the nonzero ``a_jl`` (the general kernel's
    operations, in its order).  Scalars only (inlined into the node loops)."""
    xv = u0 if sp0 == 0 else (u1 if sp0 == 1 else u2)
    k_0 = _f_val(pcode, ci, x)
    k_0 += gi * xv
    acc = x
    acc += hb0 * k_0
    if ns > 1:
        ys = x
        if a10 != 0.0:
            ys += h * a10 * k_0
        xv = u0 if sp1 == 0 else (u1 if sp1 == 1 else u2)
        k_1 = _f_val(pcode, ci, ys)
        k_1 += gi * xv
        acc += hb1 * k_1
        if ns > 2:
            ys = x
            if a20 != 0.0:
                ys += h * a20 * k_0
            if a21 != 0.0:
                ys += h * a21 * k_1
            xv = u0 if sp2 == 0 else (u1 if sp2 == 1 else u2)
            k_2 = _f_val(pcode, ci, ys)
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
                k_3 = _f_val(pcode, ci, ys)
                k_3 += gi * xv
                acc += hb3 * k_3
    return acc, k_0

@nb.njit(**_J)
def _rk4_classic(x, u0, u1, u2, pcode, ci, gi, h, a10, a21, a32, hb0, hb1, hb2,
                 hb3):  # pragma: no cover - compiled
    """:func:`_rk_combine` for the classic RK4 tableau, its zeros and stage points (0, 1, 1,
    2) written out: ``(x(t + h), k_0)`` with the same operations in the same order, and no
    selects on the tableau left in a vectorised node loop (the RK4 stencil copies)."""
    k_0 = _f_val(pcode, ci, x)
    k_0 += gi * u0
    acc = x
    acc += hb0 * k_0
    ys = x
    ys += h * a10 * k_0
    k_1 = _f_val(pcode, ci, ys)
    k_1 += gi * u1
    acc += hb1 * k_1
    ys = x
    ys += h * a21 * k_1
    k_2 = _f_val(pcode, ci, ys)
    k_2 += gi * u1
    acc += hb2 * k_2
    ys = x
    ys += h * a32 * k_2
    k_3 = _f_val(pcode, ci, ys)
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
    :mod:`sidt.kernel_lockstep`)."""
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
    """x at a point's delayed time from the stored values, as ``sidt.kernel._interp``."""
    if kind == _GRID:
        return xa
    if kind == _LIN:
        return (1.0 - tau) * xa + tau * xb
    return w0 * xa + w1 * dxa + w2 * xb + w3 * dxb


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
    plin = pcode == _LINEAR
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    nbad = 0.0
    for i in range(lo, hi):
        gi = pp[i, 2] if plin else 1.0
        ci = pp[i, 1] if pcode != _SINGLE else 0.0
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
                vi = -k0 * _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3])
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
                    nj = abs(-k0 * _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
                    ta = theta * weights[e]
                    wp = eps * (ni + nj)
                    dk = yj - yi
                    if use_sat:
                        nrm = abs(dk)
                        c = wp / (sigma if nrm < sigma else nrm)
                        out += ta * dk + c * dk
                    else:  # sign: the general kernel's branches, as selects (the sign of
                        # dk flips at random while the law chatters: branches mispredict)
                        t = ta * dk
                        vp = out + (t + wp)
                        vm = out + (t - wp)
                        out = vp if dk > 0.0 else (vm if dk < 0.0 else out)
                v = out - _f_val(pcode, ci, yi)
                if gi != 1.0:  # x / 1.0 == x exactly: skipping the division changes no bit
                    v = v / gi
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
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, gi, h, ns, a10, a20, a21, a30,
                                 a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        if hermite:
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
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
    plin = pcode == _LINEAR
    nbad = 0.0
    for ii in range(lo, hi):
        i = nb.uint64(ii)  # unsigned indices: no negative-index fix per read
        gi = pp[i, 2] if plin else 1.0
        ci = pp[i, 1] if pcode != _SINGLE else 0.0
        yi = ring_x[sa, i]
        vi = -k0 * _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3])
        ni = abs(vi)
        out = vi
        for e in range(indptr[ii], indptr[ii + 1]):
            j = nb.uint64(indices[e])
            yj = ring_x[sa, j]
            nj = abs(-k0 * _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
            ta = theta * weights[e]
            wp = eps * (ni + nj)
            dk = yj - yi
            if use_sat:
                nrm = abs(dk)
                c = wp / (sigma if nrm < sigma else nrm)
                out += ta * dk + c * dk
            else:
                t = ta * dk
                vp = out + (t + wp)
                vm = out + (t - wp)
                out = vp if dk > 0.0 else (vm if dk < 0.0 else out)
        v = out - _f_val(pcode, ci, yi)
        if gi != 1.0:
            v = v / gi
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
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, gi, h, ns, a10, a20, a21, a30,
                                 a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        if hermite:
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
    return e0, e1, e2, nbad


@nb.njit(cache=True, error_model="numpy")
def _block_hg(lo, hi, ring_x, ring_dx, carry, dx_spec, s0, s1, ha, hb, hw, sg, stage_pt, ns, A,
              bw, stp, indptr, indices, weights, pp, pcode, cp, ccode, law, fam,
              es):  # pragma: no cover - compiled
    """:func:`_block` for RK4's usual step with the delay on the grid: point 0 (c = 0)
    carried, point 1 (c = 1/2) by cubic Hermite from the ring (slots ``ha``, ``hb``, weights
    ``w0..w3``), point 2 (c = 1) at a grid time (slot ``sg``), whose value is the next
    step's carry.  The same operations in the same order as :func:`_block` (bitwise the
    same results), without its per-point dispatch; written out for the reason given in
    :func:`_block_grid`.  At 10^6 nodes on one thread 38-42 ns per node-step against
    58-62 ns through :func:`_block` (interleaved runs).  Nodes ``lo .. hi - 1``, the sums
    continued from ``es = (e0, e1, e2)`` (as in :func:`_block_grid`).

    Scalars come in tuples (see "Calls of at most 30 arguments"): ``hw = (w0, w1, w2,
    w3)``, ``stp = (h, blowup, spec_now)``, ``law = (theta, eps, k0, sigma, use_sat)``."""
    w0, w1, w2, w3 = hw
    h, blowup, spec_now = stp
    theta, eps, k0, sigma, use_sat = law
    e0, e1, e2 = es
    pcode, ccode = _fam_codes(fam, pcode, ccode)
    a10, a20, a21, a30, a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3 = _stage_coeffs(
        A, bw, stage_pt, ns, h)
    plin = pcode == _LINEAR
    nbad = 0.0
    for ii in range(lo, hi):
        i = nb.uint64(ii)  # unsigned indices: no negative-index fix per read
        gi = pp[i, 2] if plin else 1.0
        ci = pp[i, 1] if pcode != _SINGLE else 0.0
        xi0 = carry[i]
        e0 += xi0 * xi0
        xi1 = 0.0
        xi2 = 0.0
        for q in range(2):
            # q = 0: point 1, the past by cubic Hermite; q = 1: point 2, at a grid time
            if q == 0:
                yi = (w0 * ring_x[ha, i] + w1 * ring_dx[ha, i] + w2 * ring_x[hb, i]
                      + w3 * ring_dx[hb, i])
            else:
                yi = ring_x[sg, i]
            vi = -k0 * _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3])
            ni = abs(vi)
            out = vi
            for e in range(indptr[ii], indptr[ii + 1]):
                j = nb.uint64(indices[e])
                if q == 0:
                    yj = (w0 * ring_x[ha, j] + w1 * ring_dx[ha, j] + w2 * ring_x[hb, j]
                          + w3 * ring_dx[hb, j])
                else:
                    yj = ring_x[sg, j]
                nj = abs(-k0 * _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
                ta = theta * weights[e]
                wp = eps * (ni + nj)
                dk = yj - yi
                if use_sat:
                    nrm = abs(dk)
                    c = wp / (sigma if nrm < sigma else nrm)
                    out += ta * dk + c * dk
                else:
                    t = ta * dk
                    vp = out + (t + wp)
                    vm = out + (t - wp)
                    out = vp if dk > 0.0 else (vm if dk < 0.0 else out)
            v = out - _f_val(pcode, ci, yi)
            if gi != 1.0:
                v = v / gi
            if q == 0:
                xi1 = v
                e1 += v * v
            else:
                xi2 = v
                e2 += v * v
        x = ring_x[s0, i]
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, gi, h, ns, a10, a20, a21, a30,
                                 a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
    return e0, e1, e2, nbad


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
#: :func:`_lane_sum` and :func:`sidt._vector_sum.lane_sums16` are written out for this count)
EFFORT_LANES = 16


@nb.njit(cache=True, error_model="numpy")
def _lane_sum(ev, p, m):  # pragma: no cover - compiled
    """``ev[p, 0] + ... + ev[p, m - 1]`` in :data:`EFFORT_LANES` interleaved partial sums
    (lane l takes the terms q with q mod 16 = l, in order of q), combined pairwise: sixteen
    independent chains of additions instead of one, in four 4-wide vectors
    (:func:`sidt._vector_sum.lane_sums16`; the last ``m mod 16`` terms here)."""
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
        vi = -k0 * _grad_val(ccode, yi, ca, 0.0, cb[i])
        ni = abs(vi)
        out = vi
        e = eb + D * (ii - lo)
        for s in range(D):
            j = nb.uint64(ii + offs[s])
            yj = ring_x[sa, j]
            nj = abs(-k0 * _grad_val(ccode, yj, ca, 0.0, cb[j]))
            ta = theta * weights[nb.uint64(e + s)]
            wp = eps * (ni + nj)
            dk = yj - yi
            if use_sat:
                nrm = abs(dk)
                c = wp / (sigma if nrm < sigma else nrm)
                out += ta * dk + c * dk
            else:
                t = ta * dk
                vp = out + (t + wp)
                vm = out + (t - wp)
                out = vp if dk > 0.0 else (vm if dk < 0.0 else out)
        uv[nb.uint64(ii - lo)] = out - _f_val(pcode, ci, yi)  # (g = 1: no division)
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
        acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, gi, h, ns, a10, a20, a21, a30,
                               a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
        if hermite:
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        nbad += 0 if abs(acc) <= blowup else 1
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
    e0, e1, e2 = _sum_efforts(ev, m, npts, lanes, e0, e1, e2)
    return e0, e1, e2, float(nbad)


@nb.njit(**_J)
def _edge_term(ni, yi, yj, vj, ta, eps, sigma, use_sat):  # pragma: no cover - compiled
    """The term node i's law adds for its edge slot to j (gradient term ``vj``, weight term
    ``ta`` = theta a_ij, ``ni`` = |v_i|): the CSR blocks' operations in their order (sign
    switch: -0.0 where ``yj == yi``, which leaves every sum as it is)."""
    nj = abs(vj)
    wp = eps * (ni + nj)
    dk = yj - yi
    if use_sat:
        nrm = abs(dk)
        c = wp / (sigma if nrm < sigma else nrm)
        return ta * dk + c * dk
    t = ta * dk
    # both sums, then the selects: written as nested conditional sums, the ring copy's
    # node loop (which carries this term to the next node) was not vectorised (2x slower)
    tp = t + wp
    tm = t - wp
    r = tm if dk < 0.0 else -0.0
    return tp if dk > 0.0 else r


@nb.njit(**_J)
def _law_edge(out, ni, yi, yj, vj, ta, eps, sigma, use_sat):  # pragma: no cover - compiled
    """The law's sum ``out`` after node i's edge slot to j: ``out +`` :func:`_edge_term`,
    the CSR blocks' value bit for bit (their sign switch leaves ``out`` as it is where
    ``yj == yi``; adding -0.0 does the same to every ``out``)."""
    return out + _edge_term(ni, yi, yj, vj, ta, eps, sigma, use_sat)


@nb.njit(**_J)
def _mirror_term(g, use_sat):  # pragma: no cover - compiled
    """The term of the edge's other end from :func:`_edge_term`'s ``g`` of one end (the
    consensus terms are antisymmetric: a_ij = a_ji, y_i - y_j = -(y_j - y_i) and |v_i| +
    |v_j| = |v_j| + |v_i| exactly, so the other end's term is exactly ``-g``).  Only a zero's
    sign needs care: sat: ``0.0 - g`` (the other end's ``ta * dk + c * dk`` at ``dk = 0`` is
    +0.0); sign: -0.0 stays -0.0 (both ends leave their sums as they are).  What remains is a
    zero's sign in a law value that is exactly zero (e.g. y_j = -0.0, y_i = +0.0), which no
    later operation of the step turns into a different number."""
    if use_sat:
        return 0.0 - g
    return g if g == 0.0 else -g


@nb.njit(cache=True, error_model="numpy")
def _block_hg_st(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw, stp,
                 spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes, offs,
                 scr):  # pragma: no cover - compiled
    """:func:`_block_hg_st_ops` as written: the CSR blocks' operations in their order, the
    general kernel's bits (networks of one block), through :func:`_block_hg_st_pc`."""
    return _block_hg_st_pc(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A,
                           bw, stp, spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes,
                           offs, scr, False)


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _block_hg_st_fma(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw,
                     stp, spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes, offs,
                     scr):  # pragma: no cover - compiled
    """:func:`_block_hg_st_ops` with LLVM free to contract each multiply and the add that
    takes its product into one fused multiply-add (``fastmath={"contract"}``, nothing
    else), and its law's edge terms summed in another order (``reassoc``): each contracted
    pair rounds once instead of twice, so the states differ from :func:`_block_hg_st`'s in
    the last bits.  Networks of several blocks only (see "Fused multiply-adds" in the
    module docstring): 1.10-1.15x on the 10^4 ring (RK4, both switches, one and two
    threads; session 18), the reassociation 1.13-1.20x more with the exact changes
    (session 19); through :func:`_block_hg_st_pc`, as :func:`_block_hg_st`."""
    return _block_hg_st_pc(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A,
                           bw, stp, spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes,
                           offs, scr, True)


@nb.njit(**_J)
def _block_hg_st_pc(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw, stp,
                    spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes, offs, scr,
                    reassoc):  # pragma: no cover - compiled
    """:func:`_block_hg_st_ops` inlined twice: with the plant coefficient ``cf[0]`` the
    constant 1.0 where it is 1 (the paper's ``x^2``), so that LLVM drops the
    multiplications by it (exact: ``1 * y`` is ``y``; "Fused multiply-adds" in the module
    docstring), else as given."""
    if cf[0] == 1.0:
        return _block_hg_st_ops(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns,
                                A, bw, stp, spec_now, indptr, weights, tw,
                                (1.0, cf[1], cf[2], cf[3], cf[4], cf[5]), cb, use_sat, es, lanes,
                                offs, scr, reassoc)
    return _block_hg_st_ops(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A,
                            bw, stp, spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes,
                            offs, scr, reassoc)


@nb.njit(**_J)
def _block_hg_st_ops(lo, hi, ring_x, ring_dx, carry, dx_spec, sl, hw, stage_pt, ns, A, bw, stp,
                     spec_now, indptr, weights, tw, cf, cb, use_sat, es, lanes, offs, scr,
                     reassoc):  # pragma: no cover - compiled
    """:func:`_block_hg` for a run of stencil nodes with two edge slots ``offs = (-1, 1)``
    (rings), arranged as :func:`_block_grid_st` (bitwise the same results, a zero's sign
    aside: :func:`_mirror_term`, when compiled as written, :func:`_block_hg_st`; to
    rounding as :func:`_block_hg_st_fma`).  ``sl`` the slots ``(s0, s1, ha, hb, sg)``, ``hw`` the
    Hermite weights, ``stp = (h, blowup)``, ``cf = (pc, ca, theta, eps, k0, sigma)``,
    ``tw`` theta times each node's CSR slot-1 weight (n,: the member loop's compact copy;
    node ``lo``'s slot-0 weight is read from ``weights``), ``es`` the running effort sums
    (``e0`` is passed through: see :func:`_hg_runs`), ``scr`` the thread's scratch
    (:data:`ST_ROWS` rows, as in :func:`_hg_runs`), ``reassoc`` (a constant) whether the
    law's edge terms are summed as the CSR block does or in the shorter order of the
    contracted copy.

    Each edge's consensus term is computed once: node i computes its edge to i + 1 and
    takes its edge to i - 1 from node i - 1's iteration (:func:`_mirror_term` of it; the
    weights are mirrored, which :func:`stencil_runs` checks), a value carried from one
    iteration of the vectorised node loop to the next.  The same loop evaluates both
    ends' delayed states at the cubic Hermite point (point 1) and their gradient terms at
    both points (point 2 is a grid time, read in place) straight from the ring, and sums
    the law per node in CSR order: in a pass of their own (:func:`_hg_scratch`, as
    :func:`_block_hg_st4` still has) these were ~15 % of an RK4 run on a 10^4 ring, and
    evaluated twice here they fill the time of the edge terms' divisions; the edge terms
    in scratch rows, read by a separate law pass, cost 3-6 % more (session 17).  The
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
    t1 = _edge_term(abs(-k0 * _grad_val(ccode, ya, ca, 0.0, cb[j])), ya, yb,
                    -k0 * _grad_val(ccode, yb, ca, 0.0, cb[k]), ta, eps, sigma, use_sat)
    t2 = _edge_term(abs(-k0 * _grad_val(ccode, ga, ca, 0.0, cb[j])), ga, gb,
                    -k0 * _grad_val(ccode, gb, ca, 0.0, cb[k]), ta, eps, sigma, use_sat)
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
        va = -k0 * _grad_val(ccode, ya, ca, 0.0, cb[i])
        vb = -k0 * _grad_val(ccode, yb, ca, 0.0, cb[k])
        ua = -k0 * _grad_val(ccode, ga, ca, 0.0, cb[i])
        ub = -k0 * _grad_val(ccode, gb, ca, 0.0, cb[k])
        ta = tw[i]  # (theta a_{i, i+1}: weights[eb + 2 (ii - lo) + 1] times theta)
        n1 = _edge_term(abs(va), ya, yb, vb, ta, eps, sigma, use_sat)
        n2 = _edge_term(abs(ua), ga, gb, ub, ta, eps, sigma, use_sat)
        if reassoc:
            # (the edge terms' sum in another order, equal to rounding and for a zero's
            # sign: ~4 % of the block, session 19)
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
        uv[0, r] = o1 - _f_val(pcode, pc, ya)  # (g = 1: no division)
        uv[1, r] = o2 - _f_val(pcode, pc, ga)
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
        acc, k_0 = _rk4_classic(ring_x[s0, i], xi0, xi1, xi2, pcode, ci, gi, h, a10, a21, a32,
                                hb0, hb1, hb2, hb3)
        ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        nbad += 0 if abs(acc) <= blowup else 1
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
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
            o1 = _law_edge(o1, n1, y1, yv[k], vg[0, k], ta, eps, sigma, use_sat)
            o2 = _law_edge(o2, n2, y2, ring_x[sg, nb.uint64(ii + offs[s])], vg[1, k], ta, eps,
                           sigma, use_sat)
        uv[0, q0] = o1 - _f_val(pcode, pc, y1)  # (g = 1: no division)
        uv[1, q0] = o2 - _f_val(pcode, pc, y2)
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
        acc, k_0 = _rk4_classic(ring_x[s0, i], xi0, xi1, xi2, pcode, ci, gi, h, a10, a21, a32,
                                hb0, hb1, hb2, hb3)
        ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        nbad += 0 if abs(acc) <= blowup else 1
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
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
        vg[0, nb.uint64(kk)] = -k0 * _grad_val(ccode, y, ca, 0.0, cb[k])
        y = ring_x[sg, k]
        vg[1, nb.uint64(kk)] = -k0 * _grad_val(ccode, y, ca, 0.0, cb[k])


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
                                       (0.0, e1, e2))
            nbad += nb_
        if D == 2 and lanes:  # several blocks: the contracted copy (see "Fused multiply-adds")
            _, e1, e2, nb_ = _block_hg_st_fma(ra, st_hi[r], ring_x, ring_dx, carry, dx_spec,
                                              (s0, s1, ha, hb, sg), (w0, w1, w2, w3), stage_pt,
                                              ns, A, bw, (h, blowup), spec_now, indptr, weights, tw,
                                              (pc, ca, theta, eps, k0, sigma), cb, use_sat,
                                              (0.0, e1, e2), lanes, (st_off[0], st_off[1]), scr)
        elif D == 2:
            _, e1, e2, nb_ = _block_hg_st(ra, st_hi[r], ring_x, ring_dx, carry, dx_spec,
                                          (s0, s1, ha, hb, sg), (w0, w1, w2, w3), stage_pt,
                                          ns, A, bw, (h, blowup), spec_now, indptr, weights, tw,
                                          (pc, ca, theta, eps, k0, sigma), cb, use_sat,
                                          (0.0, e1, e2), lanes, (st_off[0], st_off[1]), scr)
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
                                   ccode, (theta, eps, k0, sigma, use_sat), fam, (0.0, e1, e2))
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


# ------------------------------------------------------------- located corners, per node
#: corners located per node and step at most (the rest are stepped over, as without locate)
MAX_NODE_KINKS = 16
# Build-time constants of the member loops (MEMBER_LOOPS; True in the template): the loops
# with kinks = "locate" see _LOCATE; those for Euler / Heun (no Hermite reads of the past)
# the grid blocks, and each only its own method's stencil copies (_EULER_RUNS,
# _HEUN_RUNS); those for RK4 the carried-Hermite-grid blocks.  Steps a loop has no
# dispatch-free block for run through _block, which gives the same bits.
_LOCATE = True
_GRID_BLOCKS = True
_EULER_RUNS = True
_HEUN_RUNS = True
_HG_BLOCKS = True


# scratch row of a block (floats): the substep fractions, the stage derivatives and inputs
# of a split step, and the pending roots as (kind, node) pairs
_TH = 0
_KS = MAX_NODE_KINKS + 2
_US = _KS + 4
_PEND = _US + 4
SCRATCH = _PEND + 2 * MAX_NODE_KINKS


@nb.njit(cache=True, error_model="numpy", inline="always")
def _reader(sv, R, kspec, h, hermite, ka0, sa0):  # pragma: no cover - compiled
    """How to read the stored past at time ``sv`` (steps), as :func:`sidt.hetero.value_at`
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
                dk = yv[0] - yv[1]
                f = abs(dk) - sigma if use_sat else dk
                ecode[e] = code | (1 if f < 0.0 else 0)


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
    gi = pp[i, 2] if pcode == _LINEAR else 1.0
    ci = pp[i, 1] if pcode != _SINGLE else 0.0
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
                    vi = -k0 * _grad_val(ccode, yi, cp[i, 1], cp[i, 2], cp[i, 3])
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
                        nj = abs(-k0 * _grad_val(ccode, yj, cp[j, 1], cp[j, 2], cp[j, 3]))
                        ta = theta * weights[e]
                        wp = eps * (ni + nj)
                        dk = yj - yi
                        if use_sat:
                            nrm = abs(dk)
                            cc = wp / (sigma if nrm < sigma else nrm)
                            out += ta * dk + cc * dk
                        else:
                            t = ta * dk
                            out = out + (t + wp) if dk > 0.0 else (out + (t - wp) if dk < 0.0 else out)
                    uj = out - _f_val(pcode, ci, yi)
                    if gi != 1.0:
                        uj = uj / gi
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
            kj = _f_val(pcode, ci, ys)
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
    plin = pcode == _LINEAR
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    ext = 0.0
    nbad = 0.0
    for i in range(lo, hi):
        gi = pp[i, 2] if plin else 1.0
        ci = pp[i, 1] if pcode != _SINGLE else 0.0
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
                vi = -k0 * gv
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
                    nj = abs(-k0 * gj)
                    ta = theta * weights[e]
                    wp = eps * (ni + nj)
                    dk = yj - yi
                    if use_sat:
                        nrm = abs(dk)
                        c = wp / (sigma if nrm < sigma else nrm)
                        out += ta * dk + c * dk
                        if mid or det:
                            code = (1 if nrm < sigma else 0) | (2 if gj < 0.0 else 0)
                            if ecode[e] != code:  # (the helper only on a change)
                                npend = _detect(ecode, e, code, det, th, npend, j, phase)
                    else:
                        t = ta * dk
                        vp = out + (t + wp)
                        vm = out + (t - wp)
                        out = vp if dk > 0.0 else (vm if dk < 0.0 else out)
                        if mid or det:
                            code = (1 if dk < 0.0 else 0) | (2 if gj < 0.0 else 0)
                            if ecode[e] != code:  # (the helper only on a change)
                                npend = _detect(ecode, e, code, det, th, npend, j, phase)
                v = out - _f_val(pcode, ci, yi)
                if gi != 1.0:
                    v = v / gi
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
            acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, gi, h, ns, a10, a20, a21, a30,
                                     a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
            if hermite:
                ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        if carry_pt >= 0:
            carry[i] = xi0 if carry_pt == 0 else (xi1 if carry_pt == 1 else xi2)
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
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
    plin = pcode == _LINEAR
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    ext = 0.0
    nbad = 0.0
    for ii in range(lo, hi):
        i = nb.uint64(ii)  # unsigned indices: no negative-index fix per read
        gi = pp[i, 2] if plin else 1.0
        ci = pp[i, 1] if pcode != _SINGLE else 0.0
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
            vi = -k0 * gv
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
                nj = abs(-k0 * gj)
                ta = theta * weights[e]
                wp = eps * (ni + nj)
                dk = yj - yi
                if use_sat:
                    nrm = abs(dk)
                    c = wp / (sigma if nrm < sigma else nrm)
                    out += ta * dk + c * dk
                    code = (1 if nrm < sigma else 0) | (2 if gj < 0.0 else 0)
                else:
                    t = ta * dk
                    vp = out + (t + wp)
                    vm = out + (t - wp)
                    out = vp if dk > 0.0 else (vm if dk < 0.0 else out)
                    code = (1 if dk < 0.0 else 0) | (2 if gj < 0.0 else 0)
                if ecode[e] != code:  # (the helper only on a change)
                    npend = _detect(ecode, e, code, det, th, npend, indices[e], phase)
            v = out - _f_val(pcode, ci, yi)
            if gi != 1.0:
                v = v / gi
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
            acc, k_0 = _rk_combine(x, xi0, xi1, xi2, pcode, ci, gi, h, ns, a10, a20, a21, a30,
                                     a31, a32, hb0, hb1, hb2, hb3, sp0, sp1, sp2, sp3)
            ring_dx[s0, i] = k_0
        ring_x[s1, i] = acc
        if not (abs(acc) <= blowup):
            nbad += 1.0
        carry[i] = xi2
        if spec_now:
            dx_spec[i] = _f_val(pcode, ci, acc)
    return e0, e1, e2, nbad, ext


@nb.njit(cache=True, error_model="numpy")
def _window_pass(x, cp, ccode, xstar, win_min, win_max, win_mean_sum,
                 stats):  # pragma: no cover - compiled
    """One step's final-window statistics of the state ``x`` (n,): :func:`sidt.kernel._accumulate`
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
    benchmarks/README.md, session 11)."""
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


@nb.njit(cache=True, error_model="numpy")
def _member_fast(hist_x, hist_dx, dx_end, indptr, indices, weights, st_off, st_ptr, st_lo, st_hi,
                 nthr, tile, pp, cp, ctrl, g_min, A, bw, cs, pt_c, pt_first, stage_pt, carry_stage,
                 hermite, h, nsteps, K, frac, zero_hist, pdet, save_steps, win_start, blowup, xstar,
                 out_x, last_x, win_min, win_max, win_mean_sum, stats):  # pragma: no cover - compiled
    """One member (m = 1), with the corners located in the variants built with
    ``_LOCATE = True`` (:data:`MEMBER_LOOPS`); the arrays are the member's, with the unit
    dimension dropped where noted: ``hist_x, hist_dx`` (H, n), ``dx_end`` (n,), ``out_x``
    (S, n), ``last_x`` (n,); ``win_min, win_max`` (n, 1) and ``xstar, win_mean_sum`` (1,)
    as in the general kernel, whose ``_accumulate`` :func:`_window_pass` reproduces bit for
    bit; ``st_off, st_ptr, st_lo, st_hi`` the network's stencil runs
    (:func:`stencil_runs`); ``nthr`` the threads the node blocks are split over (numba's,
    in the node-parallel loop; 1 otherwise): thread t takes blocks ``t nblk / nthr`` to
    ``(t + 1) nblk / nthr - 1``, with its own stencil scratch; ``tile`` the most steps a
    block advances at a time in the RK4 stencil steps (see "Step tiles"; 1: one step at a
    time, as every other step)."""
    n = hist_x.shape[1]
    ns = cs.shape[0]
    npts = pt_c.shape[0]
    H = hist_x.shape[0]
    pcode = pp[0, 0]
    ccode = cp[0, 0]
    theta = ctrl[1]
    eps = ctrl[2]
    k0 = ctrl[3]
    sigma = ctrl[4]
    use_sat = ctrl[5] > 0.5
    law = (theta, eps, k0, sigma, use_sat)
    fam00 = pcode == _PAPER and ccode == _QS  # the paper's plant, quadratic costs
    # (0,) built from a run-time zero: a literal (0,) is typed Literal[int] in the serial
    # loop and int64 inside the parallel loop's body, which compiled each block once more
    fam1 = (n - n,)
    # stencil runs (the paper's plant with quadratic costs only: see "Stencil runs")
    st_on = (fam00 and st_off.shape[0] > 0 and st_ptr[st_ptr.shape[0] - 1] > 0
             and pp.shape[1] == _ST_PW and cp.shape[1] == _ST_CW)
    # the stencil blocks read the plant coefficient and the costs' quadratic weight as
    # scalars (so these must be uniform) and the linear terms from a compact copy
    pc_u = pp[0, 1] if st_on else 0.0  # (st_on: the rows have these columns)
    ca_u = cp[0, 1] if st_on else 0.0
    if st_on:
        for i in range(n):
            if pp[i, 1] != pc_u or cp[i, 1] != ca_u:
                st_on = False
                break
    # the RK4 stencil copy has the classic tableau's zeros and points written out
    rk4_classic = classic_rk4(ns, A, stage_pt)
    cb = np.empty(n if st_on else 1)
    if st_on:
        for i in nb.prange(n):
            cb[i] = cp[i, 3]
    # the ring's RK4 copy reads theta a_{i, i+1} (the weight of CSR slot 1) from a compact
    # copy too: the strided reads were ~7 % of the copy (session 19); the same products
    ring_rk4 = st_on and st_off.shape[0] == 2 and not _rk4_runs_csr(st_off) and rk4_classic
    tw = np.zeros(n if ring_rk4 else 1)
    if ring_rk4:
        for i in nb.prange(n):
            if indptr[i + 1] - indptr[i] >= 2:
                tw[i] = theta * weights[indptr[i] + 1]
    # step tiles (RK4 stencil steps with the delay on the grid only; see "Step tiles"): a
    # block may run up to ntile steps ahead of the others, so the ring keeps ntile - 1 more
    # slots than the K + 3 a step needs; a tile step's latest delayed read (x' at step
    # - K + 1) was then written before the tile began: ntile <= K - 1
    ntile = 1
    if (tile > 1 and st_on and rk4_classic and hermite and npts == 3 and carry_stage >= 0
            and frac == 0.0 and not (_LOCATE and eps != 0.0)):
        ntile = max(1, min(tile, K - 1))
    R = K + 2 + ntile
    ring_x = np.empty((R, n))
    ring_dx = np.empty((R if hermite else 1, n))
    # (prange: in the node-parallel loop the threads share the first touch of the ring's
    # pages, which at 10^6 nodes costs about as much as 20 steps on one thread)
    for idx in range(-(K + 1), 1):
        s = _slot(idx, R)
        hi = H - 1 + idx if H > 1 else 0
        for i in nb.prange(n):
            ring_x[s, i] = hist_x[hi, i]
            if hermite:
                ring_dx[s, i] = hist_dx[hi, i]
    carry = np.zeros(n if carry_stage >= 0 else 1)
    kspec = K if (zero_hist and frac == 0.0) else -(K + 5)
    dx_spec = np.zeros(n if (hermite and kspec == K) else 1)
    bsz = block_size(n)
    nblk = (n + bsz - 1) // bsz
    part = np.zeros((ntile, nblk, 5))
    # a tile's slots, step by step: s0, s1, the Hermite point's two slots, the grid point's
    tsl = np.zeros((ntile, 5), dtype=np.int64)
    # the stencil runs' scratch rows, one set per thread, allocated once here rather than
    # per block and step (~0.5 ns per node-step with 1024-node blocks: see "Stencil runs")
    nthr = max(1, min(nthr, nblk))
    st_w = 1
    if st_on:
        st_w = bsz + 1
        for s_ in range(st_off.shape[0]):
            st_w += abs(st_off[s_])
    st_scr = np.empty((nthr if st_on else 1, ST_ROWS, st_w))
    # kinks = "locate" (not for eps = 0: the law is smooth): kink-function signs at the
    # start of the delayed interval, per edge slot and per node, and per-block scratch
    # _LOCATE is a build-time constant (MEMBER_LOOPS): numba prunes the branches on it
    # before typing, so the plain loops do not compile the locate blocks at all (each
    # call of one is guarded by it, not only by loc_on)
    if _LOCATE:
        loc_on = eps != 0.0
    else:
        loc_on = False
    ecode = np.zeros(indices.shape[0] if loc_on else 1, dtype=np.int8)
    # a point at the middle of the delayed interval (RK4's c = 1/2): the signs are compared
    # there too, which catches a function crossing and crossing back within the step
    pmid = -1
    for p in range(npts):
        if pt_c[p] == 0.5 and p < pdet:
            pmid = p
    ocode = np.zeros(n if loc_on else 1, dtype=np.int8)
    scratch = np.empty((nblk if loc_on else 1, SCRATCH))
    codes_ready = False
    pkind = np.zeros(npts, dtype=np.int64)
    psa = np.zeros(npts, dtype=np.int64)
    psb = np.zeros(npts, dtype=np.int64)
    pka = np.zeros(npts, dtype=np.int64)
    ptau = np.zeros(npts)
    pw = np.zeros((npts, 4))
    carry_pt = stage_pt[carry_stage] if carry_stage >= 0 else -1
    # Assumption 1: the built-in gains do not depend on x, so the first node with
    # |g_i| <= g_min fails at the first evaluation of the law, as in the general kernel
    bad = -1
    for i in range(n):
        gi = pp[i, 2] if pcode == _LINEAR else 1.0
        if not (abs(gi) > g_min):
            bad = i
            break
    have_carry = False

    ptr = 0
    nsave = save_steps.shape[0]
    s0 = _slot(0, R)
    if ptr < nsave and save_steps[ptr] == 0:
        for i in range(n):
            out_x[ptr, i] = ring_x[s0, i]
        ptr += 1
    if win_start == 0:
        _window_pass(ring_x[s0], cp, ccode, xstar, win_min, win_max, win_mean_sum, stats)
    stats[S_STATUS] = STATUS_OK
    stats[S_LAST_STEP] = 0

    step = 0
    while step < nsteps:
        s0 = _slot(step, R)
        s1 = _slot(step + 1, R)
        carry_invalid = False
        first_eval = -1
        # (point_kind's logic, written out: calling the inlined helper here made the small
        # networks' step ~15% slower, measured on the paper example)
        for p in range(npts):
            c = pt_c[p]
            if c == 0.0 and have_carry:
                pkind[p] = _CARRY
                continue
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
                if left and pt_first[p] == carry_stage:
                    carry_invalid = True
                pkind[p] = _ZERO
                continue
            if first_eval < 0:
                first_eval = p
            pka[p] = ka
            ptau[p] = tau
            psa[p] = _slot(ka, R)
            psb[p] = _slot(ka + 1, R)
            if tau == 0.0:
                pkind[p] = _GRID
            elif not hermite:
                pkind[p] = _LIN
            elif ka + 1 == 0:
                pkind[p] = _HEND
            elif ka + 1 == kspec:
                pkind[p] = _HSPEC
            else:
                pkind[p] = _HRING
            if tau != 0.0 and hermite:
                w00, w10, w01, w11 = hermite_weights(tau, h)
                pw[p, 0] = w00
                pw[p, 1] = w10
                pw[p, 2] = w01
                pw[p, 3] = w11
        if bad >= 0 and first_eval >= 0:
            p = first_eval
            _yd_all(pkind[p], ring_x, ring_dx, psa[p], psb[p], ptau[p], pw[p], dx_end, dx_spec,
                    last_x)
            stats[S_STATUS] = STATUS_SINGULAR
            stats[S_FAIL_STEP] = pka[p] + ptau[p]
            stats[S_FAIL_NODE] = bad
            stats[S_SAVED] = ptr
            return
        spec_now = hermite and step + 1 == kspec
        sv0 = float(step - K) - frac
        # (also while the law reads the initial history; with the zero history input it
        # is 0 there, and smooth)
        loc_now = loc_on and (sv0 >= 0.0 or not zero_hist)
        if _LOCATE and loc_now and not codes_ready:  # (_LOCATE: see MEMBER_LOOPS)
            _init_codes(sv0, ring_x, ring_dx, R, hermite, dx_end, kspec, dx_spec, h, indptr,
                        indices, cp, ccode, sigma, use_sat, ecode, ocode)
            codes_ready = True
        # one evaluation of the law, at a grid time (Euler, Heun; d on the grid): the
        # dispatch-free block
        pg = -1
        ngrid = 0
        nother = 0
        for p in range(npts):
            if pkind[p] == _GRID:
                pg = p
                ngrid += 1
            elif pkind[p] != _CARRY and pkind[p] != _ZERO:
                nother += 1
        grid1 = ngrid == 1 and nother == 0
        sag = psa[pg] if grid1 else 0
        # RK4's usual step, d on the grid: carried, Hermite, grid (the dispatch-free block)
        hg = (npts == 3 and pkind[0] == _CARRY and pkind[1] == _HRING and pkind[2] == _GRID
              and carry_pt == 2)
        hg_loc = hg and loc_now and pdet == 2 and pmid == 1
        # the stencil copies are called with the step's shape as literal constants (Euler,
        # Heun, RK4; the switch): with these as run-time values their node loop stayed
        # ~2.5x slower (see "Stencil runs")
        st_shape = 0
        if st_on and not loc_now and not spec_now and not hermite:
            if grid1 and npts == 1 and pg == 0 and carry_pt == -1 and ns == 1:
                st_shape = 1
            elif grid1 and npts == 2 and pg == 1 and carry_pt == 1 and ns == 2:
                st_shape = 2
        elif st_on and not loc_now and not spec_now and hg and rk4_classic:
            st_shape = 4
        # a step tile: this step and the next ones of the same shape, up to ntile, which
        # each block advances in turn (see "Step tiles")
        # the scalars of the block calls in tuples (see "Calls of at most 30 arguments")
        stp = (h, blowup, spec_now)
        hw1 = (pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3]) if npts > 1 else (0.0, 0.0, 0.0, 0.0)
        nt = 1
        if ntile > 1 and st_shape == 4:
            nt = _tile_slots(step, min(ntile, nsteps - step), K, frac, zero_hist, hermite, kspec,
                             pt_c, ptau[1], R, tsl)
        for tid in nb.prange(nthr):
            # thread tid's blocks, each in its own scratch; the results are stored in the
            # loop body itself: numba's parfor analysis then sees the writes to ``part``
            # (stored by the callee, they were read stale); each dispatch-free block twice:
            # the copy with the family codes as constants for the paper's plant with
            # quadratic costs, and the general one (see the module docstring)
            for blk in range(tid * nblk // nthr, (tid + 1) * nblk // nthr):
                blo = blk * bsz
                bhi = min(n, blo + bsz)
                if _HG_BLOCKS and nt > 1:
                    # the tile's steps, one after the other for this block; the point-0
                    # effort sum of a step is the previous one's point-2 sum (_hg_runs)
                    e2p = _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry,
                                        st_scr[tid])
                    for j in range(nt):
                        if use_sat:
                            r0, r1, r2, r3 = _hg_runs(
                                blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u, cb, ring_x,
                                ring_dx, carry, dx_spec, tsl[j, 0], tsl[j, 1], tsl[j, 2], tsl[j, 3],
                                pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3], tsl[j, 4], stage_pt, 4, A,
                                bw, h, blowup, False, indptr, indices, weights, pp, pcode, cp,
                                ccode, theta, eps, k0, sigma, True, fam1, st_scr[tid], e2p, tw)
                        else:
                            r0, r1, r2, r3 = _hg_runs(
                                blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u, cb, ring_x,
                                ring_dx, carry, dx_spec, tsl[j, 0], tsl[j, 1], tsl[j, 2], tsl[j, 3],
                                pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3], tsl[j, 4], stage_pt, 4, A,
                                bw, h, blowup, False, indptr, indices, weights, pp, pcode, cp,
                                ccode, theta, eps, k0, sigma, False, fam1, st_scr[tid], e2p, tw)
                        e2p = r2
                        part[j, blk, 0] = r0
                        part[j, blk, 1] = r1
                        part[j, blk, 2] = r2
                        part[j, blk, 3] = r3
                        part[j, blk, 4] = 0.0  # (no located corners in tiles)
                    continue
                if _EULER_RUNS and st_shape == 1 and use_sat:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 1, pkind, 0, sag, stage_pt, -1, 1, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, True, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _EULER_RUNS and st_shape == 1:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 1, pkind, 0, sag, stage_pt, -1, 1, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, False, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _HEUN_RUNS and st_shape == 2 and use_sat:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 2, pkind, 1, sag, stage_pt, 1, 2, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, True, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _HEUN_RUNS and st_shape == 2:
                    r0, r1, r2, r3 = _grid_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u,
                                                ca_u, cb, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                False, 2, pkind, 1, sag, stage_pt, 1, 2, A, bw, h,
                                                blowup, False, indptr, indices, weights, pp, pcode,
                                                cp, ccode, theta, eps, k0, sigma, False, fam1,
                                                st_scr[tid])
                    r4 = 0.0
                elif _GRID_BLOCKS and grid1 and not loc_now and fam00:
                    r0, r1, r2, r3 = _block_grid(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                 hermite, npts, pkind, pg, sag, stage_pt, carry_pt,
                                                 ns, A, bw, stp, indptr, indices, weights, pp,
                                                 pcode, cp, ccode, law, fam1, (0.0, 0.0, 0.0))
                    r4 = 0.0
                elif _GRID_BLOCKS and grid1 and not loc_now:
                    r0, r1, r2, r3 = _block_grid(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                                 hermite, npts, pkind, pg, sag, stage_pt, carry_pt,
                                                 ns, A, bw, stp, indptr, indices, weights, pp,
                                                 pcode, cp, ccode, law, (), (0.0, 0.0, 0.0))
                    r4 = 0.0
                elif _HG_BLOCKS and st_shape == 4 and use_sat:
                    e2p = _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry,
                                        st_scr[tid])
                    r0, r1, r2, r3 = _hg_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u,
                                              cb, ring_x, ring_dx, carry, dx_spec, s0, s1, psa[1],
                                              psb[1], pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3],
                                              psa[2], stage_pt, 4, A, bw, h, blowup, False, indptr,
                                              indices, weights, pp, pcode, cp, ccode, theta, eps,
                                              k0, sigma, True, fam1, st_scr[tid], e2p, tw)
                    r4 = 0.0
                elif _HG_BLOCKS and st_shape == 4:
                    e2p = _carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry,
                                        st_scr[tid])
                    r0, r1, r2, r3 = _hg_runs(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, pc_u, ca_u,
                                              cb, ring_x, ring_dx, carry, dx_spec, s0, s1, psa[1],
                                              psb[1], pw[1, 0], pw[1, 1], pw[1, 2], pw[1, 3],
                                              psa[2], stage_pt, 4, A, bw, h, blowup, False, indptr,
                                              indices, weights, pp, pcode, cp, ccode, theta, eps,
                                              k0, sigma, False, fam1, st_scr[tid], e2p, tw)
                    r4 = 0.0
                elif _HG_BLOCKS and hg and not loc_now and fam00:
                    r0, r1, r2, r3 = _block_hg(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                               psa[1], psb[1], hw1, psa[2], stage_pt, ns, A, bw,
                                               stp, indptr, indices, weights, pp, pcode, cp,
                                               ccode, law, fam1, (0.0, 0.0, 0.0))
                    r4 = 0.0
                elif _HG_BLOCKS and hg and not loc_now:
                    r0, r1, r2, r3 = _block_hg(blo, bhi, ring_x, ring_dx, carry, dx_spec, s0, s1,
                                               psa[1], psb[1], hw1, psa[2], stage_pt, ns, A, bw,
                                               stp, indptr, indices, weights, pp, pcode, cp,
                                               ccode, law, (), (0.0, 0.0, 0.0))
                    r4 = 0.0
                elif _LOCATE and _HG_BLOCKS and hg_loc and fam00:
                    r0, r1, r2, r3, r4 = _block_locate_hg(
                        (blk, bsz, n, s0, s1), ring_x, ring_dx, carry, dx_spec, dx_end, psa[1],
                        psb[1], hw1, psa[2], stage_pt, ns, A, bw, stp, indptr, indices, weights,
                        pp, pcode, cp, ccode, law, (sv0, R, kspec), cs, ecode, ocode, scratch,
                        fam1)
                elif _LOCATE and _HG_BLOCKS and hg_loc:
                    r0, r1, r2, r3, r4 = _block_locate_hg(
                        (blk, bsz, n, s0, s1), ring_x, ring_dx, carry, dx_spec, dx_end, psa[1],
                        psb[1], hw1, psa[2], stage_pt, ns, A, bw, stp, indptr, indices, weights,
                        pp, pcode, cp, ccode, law, (sv0, R, kspec), cs, ecode, ocode, scratch,
                        ())
                elif _LOCATE and loc_now:
                    r0, r1, r2, r3, r4 = _block_locate(
                        (blk, bsz, n, s0, s1), ring_x, ring_dx, carry, dx_spec, dx_end,
                        (hermite, npts, carry_pt, ns, pdet, pmid), pkind, psa, psb, ptau, pw,
                        stage_pt, A, bw, stp, indptr, indices, weights, pp, pcode, cp, ccode, law,
                        (sv0, R, kspec), cs, ecode, ocode, scratch)
                else:
                    r0, r1, r2, r3 = _block((blk, bsz, n), ring_x, ring_dx, carry, dx_spec, dx_end,
                                            s0, s1, hermite, npts, pkind, psa, psb, ptau, pw,
                                            stage_pt, carry_pt, ns, A, bw, stp, indptr, indices,
                                            weights, pp, pcode, cp, ccode, law)
                    r4 = 0.0
                part[0, blk, 0] = r0
                part[0, blk, 1] = r1
                part[0, blk, 2] = r2
                part[0, blk, 3] = r3
                part[0, blk, 4] = r4
        # the tile's steps in order (one step outside tiles): every slot they wrote is
        # still in the ring (nt < R)
        for jt in range(nt):
            stq = step + jt
            s0 = _slot(stq, R)
            s1 = _slot(stq + 1, R)
            # control effort, stage by stage as the general kernel adds it (points shared)
            e0 = part[jt, 0, 0]
            e1 = part[jt, 0, 1]
            e2 = part[jt, 0, 2]
            nbad = part[jt, 0, 3]
            ext = part[jt, 0, 4]
            for blk in range(1, nblk):
                e0 += part[jt, blk, 0]
                e1 += part[jt, blk, 1]
                e2 += part[jt, blk, 2]
                nbad += part[jt, blk, 3]
                ext += part[jt, blk, 4]
            for j in range(ns):
                pt = stage_pt[j]
                eff = e0 if pt == 0 else (e1 if pt == 1 else e2)
                stats[S_EFFORT] += h * bw[j] * eff
            if ext != 0.0:
                stats[S_EFFORT] += ext
            if nbad > 0.0:
                stats[S_STATUS] = STATUS_DIVERGED
                stats[S_FAIL_STEP] = stq + 1
                for i in range(n):
                    last_x[i] = ring_x[s0, i]
                stats[S_LAST_STEP] = stq
                stats[S_SAVED] = ptr
                return
            if carry_stage >= 0:
                have_carry = not carry_invalid
            if ptr < nsave and save_steps[ptr] == stq + 1:
                for i in nb.prange(n):
                    out_x[ptr, i] = ring_x[s1, i]
                ptr += 1
            if stq + 1 >= win_start:
                _window_pass(ring_x[s1], cp, ccode, xstar, win_min, win_max, win_mean_sum, stats)
        step += nt
    s1 = _slot(nsteps, R)
    for i in range(n):
        last_x[i] = ring_x[s1, i]
    stats[S_LAST_STEP] = nsteps
    stats[S_SAVED] = ptr


# The compiled member loops (see sidt._members), keyed (mode, locate, method name):
# ``members`` loops run serially over their node blocks, members on threads; ``nodes``
# loops run one member at a time with the block loop on numba's threads (one parallel
# region a step).  Each loop holds only the blocks its method and kink mode use (the
# constants above): measured cold on a 2-core Zen 3 VM (benchmarks/bench_compile.py), the
# RK4 loop without located kinks compiles in ~35 s, where one loop with every block took
# ~250 s (in both locate variants).
def _member_loop(mode: str, locate: bool, method: str) -> Any:
    """The member loop for ``mode``, located kinks or not, and the method ``method``."""
    name = f"_member_fast_{mode}{'_locate' if locate else ''}_{method}"
    rk4 = method == "rk4"
    return compiled_variant(_member_fast, name, parallel=mode == "nodes", _LOCATE=locate,
                            _GRID_BLOCKS=not rk4, _EULER_RUNS=method == "euler",
                            _HEUN_RUNS=method == "heun", _HG_BLOCKS=rk4)


#: (mode, locate, method) -> compiled loop; each compiles on first use, for one signature
MEMBER_LOOPS = {(mode, locate, method): _member_loop(mode, locate, method)
                for mode in ("members", "nodes") for locate in (False, True)
                for method in FAST_METHODS}


def run_batch_fast(loop, threads, nthr, tile, hist_x, hist_dx, dx_end, indptr, indices, weights,
                   st_off, st_ptr, st_lo, st_hi, pp, cost_p, ctrl_p, g_min, A, bw, cs, pt_c,
                   pt_first, stage_pt, carry_stage, hermite, h, nsteps, K, frac, zero_hist, pdet,
                   save_steps, win_start, blowup, xstar, out_x, last_x, win_min, win_max,
                   win_mean_sum, stats) -> float:
    """Advance every member with the compiled member ``loop`` (:data:`MEMBER_LOOPS`), on up
    to ``threads`` threads (:func:`sidt._members.run_members`); ``nthr``: the threads a
    node-parallel ``loop`` splits each member's node blocks over (1 for a members loop);
    ``tile``: the most steps of a step tile (see "Step tiles"; 1 for none).

    Batch-leading arrays: ``hist_x, hist_dx`` (B, H, n), ``dx_end`` (B, n), ``cost_p``
    (B, n, P), ``ctrl_p`` (B, C), ``K, frac`` (B,), ``xstar`` (B, 1), ``out_x`` (S, B, n)
    with each ``out_x[:, b]`` C-contiguous, ``last_x`` (B, n), ``win_min, win_max``
    (B, n, 1), ``win_mean_sum`` (B, 1), ``stats`` (B, N_STATS).  Each member writes only
    its own slices: results do not depend on the number of threads.  Returns the seconds
    spent compiling ``loop`` (or loading it from the cache) before the first member ran."""
    def member(b: int) -> tuple:
        return (hist_x[b], hist_dx[b], dx_end[b], indptr, indices, weights, st_off, st_ptr,
                st_lo, st_hi, nthr, tile, pp, cost_p[b], ctrl_p[b], g_min, A, bw, cs, pt_c,
                pt_first, stage_pt, carry_stage, hermite, h, nsteps, K[b], frac[b], zero_hist,
                pdet,
                save_steps, win_start, blowup, xstar[b], out_x[:, b], last_x[b], win_min[b],
                win_max[b], win_mean_sum[b], stats[b])

    return run_members(loop, member, hist_x.shape[0], threads)


# ------------------------------------------------------------- Python side


def ring_slots(K: int, hermite: bool, tile: int | None = None) -> int:
    """Slots of the fused kernel's ring for a delay of ``K`` steps: K + 3, and for RK4
    (``hermite``) the ``min(tile, K - 1) - 1`` more that its step tiles may need ("Step
    tiles"; ``tile`` defaults to :data:`TILE_STEPS`).  For RK4 an upper bound, which
    :func:`sidt.simulate.memory_estimate` uses: the ring has these slots where the RK4
    stencil copy may run in tiles (stencil runs, the paper's plant with quadratic costs of
    uniform coefficients, the classic tableau, the delay on the grid, no located kinks),
    else K + 3."""
    tile = TILE_STEPS if tile is None else tile
    return K + 2 + (max(1, min(tile, K - 1)) if hermite else 1)

def supports(problems: Sequence[Any], method: Any, splits: Sequence[tuple[int, float]],
             use_tab: np.ndarray, hetero: np.ndarray, ctrl_p: np.ndarray) -> str | None:
    """Why the fused kernel cannot run this batch, or None when it can.

    Parameters
    ----------
    problems : sequence of Problem
        The batch (sharing network, plant and cost family).
    method : type
        The Runge-Kutta class (:mod:`sidt.integrators`).
    splits : sequence of (int, float)
        ``(K, frac)`` per member, ``d = (K + frac) dt``.
    use_tab, hetero : numpy.ndarray of bool
        Per member: a delay model's table is used; per-node / per-edge delays are used.
    ctrl_p : numpy.ndarray, shape (B, C)
        Controller parameter vectors (``ctrl_p[:, 0]`` is the controller code).

    Returns
    -------
    str or None
    """
    first = problems[0]
    if not (first.plant.builtin and first.costs.builtin):
        return "the plant or the costs are user callables (the fused step has built-in families only)"
    if first.dim != 1:
        return f"the state dimension is m = {first.dim} (the fused step has m = 1 only)"
    if method.name not in FAST_METHODS:
        return f"method {method.name!r} is not one of {', '.join(FAST_METHODS)}"
    pcode = float(first.plant.params[0, 0])
    if pcode not in _PLANT_CODES or np.any(first.plant.params[:, 0] != pcode):
        return f"plant family code {pcode:g} is not implemented by the fused step"
    for p in problems:
        cc = p.costs.params[:, 0]
        if float(cc[0]) not in _COST_CODES or np.any(cc != cc[0]):
            return f"cost family code {float(cc[0]):g} is not implemented by the fused step"
    for p in problems:
        if p.controller.law is not SIDT_LAW:
            return (f"the controller {p.controller.name!r} does not run the SIDT law (the fused "
                    "step implements sidt and gradient-consensus)")
    if np.any(use_tab):
        return "a delay model (time-varying delay) is used"
    if np.any(hetero):
        return "per-node / per-edge delays are used"
    kmin = 2 if method.hermite() else 1
    for k, _ in splits:
        if k < kmin:
            return (f"the delay is {k} step(s) of dt; the fused step needs d >= {kmin} dt"
                    + (" for rk4" if kmin == 2 else " (d = 0 runs on the general kernel)"))
    return None


def method_points(method: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The distinct delayed times of a step (``c`` values, first stage of each), the point
    of each stage, and the stage whose feedback is carried to the next step (-1: none)."""
    cs = np.asarray(method.c, float)
    pts: list[float] = []
    first: list[int] = []
    stage_pt = np.empty(cs.size, np.int64)
    for j, c in enumerate(cs):
        if c not in pts:
            pts.append(float(c))
            first.append(j)
        stage_pt[j] = pts.index(c)
    carry = -1
    for j, c in enumerate(cs):
        if c == 1.0:
            carry = j
    return np.array(pts), np.array(first, np.int64), stage_pt, carry


def run(entry: str, hist_x: np.ndarray, hist_dx: np.ndarray, dx_end: np.ndarray, network: Any,
        plant_p: np.ndarray, cost_p: np.ndarray, ctrl_p: np.ndarray, g_min: float, method: Any,
        h: float, nsteps: int, K: np.ndarray, frac: np.ndarray, zero_hist: bool,
        save_steps: np.ndarray, win_start: int, blowup: float, xstar: np.ndarray,
        out_x: np.ndarray, last_x: np.ndarray, win_min: np.ndarray, win_max: np.ndarray,
        win_mean_sum: np.ndarray, stats: np.ndarray, locate: bool = False) -> float:
    """Run the fused kernel on arrays shaped as :func:`sidt.simulate.simulate_batch` builds
    them for the general kernel (with ``m = 1``); outputs are written in place.  Returns the
    seconds spent compiling (or loading) the member loop before the run.

    ``entry`` is ``"members"`` (members in parallel) or ``"nodes"`` (node blocks in parallel).
    ``locate``: split each node's step at the corners of its input (``kinks="locate"``).
    """
    pt_c, pt_first, stage_pt, carry_stage = method_points(method)
    pdet = -1
    if locate:
        # the corners are detected at the end of the delayed interval (c = 1): a method
        # without a stage there (Euler) gets that point, as a pseudo-stage ns whose value is
        # carried to the next step's c = 0 (the same delayed time): still one evaluation
        # of the law per step
        if 1.0 not in pt_c:
            ns = len(stage_pt)
            pt_c = np.append(pt_c, 1.0)
            pt_first = np.append(pt_first, ns)
            stage_pt = np.append(stage_pt, len(pt_c) - 1)
            carry_stage = ns
        pdet = int(np.flatnonzero(pt_c == 1.0)[0])
    if len(pt_c) > 3 or np.asarray(method.c).size > 4:
        raise ValueError("the fused step has at most 4 stages and 3 distinct delayed times")
    loop = MEMBER_LOOPS["nodes" if entry == "nodes" else "members", bool(locate), method.name]
    # members on threads, or one member at a time with its node blocks on numba's threads
    threads, nthr = (1, nb.get_num_threads()) if entry == "nodes" else (nb.get_num_threads(), 1)
    st_off, st_ptr, st_lo, st_hi = stencil_runs(network.indptr, network.indices,
                                                network.weights,
                                                int(block_size.py_func(network.n)))
    return run_batch_fast(loop, threads, nthr, TILE_STEPS, hist_x[..., 0], hist_dx[..., 0],
                          dx_end[..., 0], network.indptr, network.indices, network.weights,
                          st_off, st_ptr, st_lo, st_hi, plant_p, cost_p, ctrl_p, float(g_min),
                          np.ascontiguousarray(method.A, float), np.asarray(method.b, float),
                          np.asarray(method.c, float), pt_c, pt_first, stage_pt,
                          int(carry_stage), bool(method.hermite()), float(h), int(nsteps),
                          np.asarray(K, np.int64), np.asarray(frac, float), bool(zero_hist),
                          pdet, save_steps, int(win_start), float(blowup), xstar,
                          out_x[..., 0], last_x[..., 0], win_min, win_max, win_mean_sum,
                          stats)


assert N_STATS == 10  # the stats layout this module writes (sidt.kernel)

"""A fused, scalar compiled step for the common case: built-in models, SIDT law, constant delay.

The general kernel (:mod:`sidt.engine.general`) runs a step as array passes over the nodes through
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
runs a loop of :data:`MEMBER_LOOPS` per member on Python threads (:mod:`sidt.engine.members`):
``members`` loops are serial, ``nodes`` loops split the blocks over numba's threads in
contiguous ranges, one parallel region per step (or tile). Loops are built with constants
numba prunes (``_LOCATE``, ``_GRID_BLOCKS``, ``_EULER_RUNS``, ``_HEUN_RUNS``,
``_HG_BLOCKS``): each compiles only its run's paths. :mod:`sidt.engine.lockstep` reuses the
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
take the CSR block in RK4 (:func:`_rk4_runs_csr`). Its source (:func:`_block_hg_st_ops`) has
four compiled copies, none inlined: with and without contraction (below), each also with
the plant coefficient the constant 1.0 (multiplications by it drop out, exactly).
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
runs in sixteen lanes (:func:`sidt.engine.vector_sum.lane_sums16`): the same bits for every thread
count, the general kernel's to rounding (tested to 1e-12); one-block networks sum in node
order, the general kernel's sum exactly. (2) The ring RK4 copy's shared edge terms are exact
(antisymmetric to the last bit) but an exactly zero law value may be -0.0 for +0.0
(:func:`_mirror_term`; they compare equal). (3) Fused multiply-adds, below. (4) Located
kinks, below.

**Fused multiply-adds.**  For ``n > ONE_BLOCK_MAX`` RK4 runs of pattern ``offs = (-1, 1)``
(rings, or any CSR with those rows) take :func:`_block_hg_st_fma`, the same source
(:func:`_block_hg_st_ops`) compiled with ``fastmath={"contract"}`` (contraction only: no
reassociation, no NaN or infinity assumptions) and adding node i's edge terms as ``(v_i +
g_{i,i+1}) - g_{i-1,i}`` (``_REASSOC``). States, saves, effort and metrics then agree to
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

**Scope** (:func:`supports`): built-in plant and cost families, the SIDT law
(``SIDT_LAW``: sidt and gradient-consensus), a constant delay ``d >= dt`` (``K >= 2`` for RK4), no
delay model, no per-node / per-edge delays, ``m = 1``, Euler, Heun or RK4, either kink mode.
States in R^m for m = 2 .. 4 run on :mod:`sidt.engine.fused.vector` (its own scope, the
general kernel's bits).  Anything else runs on the general kernel.
"""

from __future__ import annotations

# every name of the submodules, the private ones too (the tests call the blocks directly)
from .common import (ONE_BLOCK_MAX, BLOCK, BIG_BLOCK, BIG_BLOCK_MIN, TILE_STEPS, FAST_METHODS,
                     _PLANT_CODES, _COST_CODES, _ZERO, _CARRY, _GRID, _LIN, _HRING, _HEND, _HSPEC,
                     _J, block_size, _fam_codes, classic_rk4, _stage_coeffs, _rk_combine,
                     _rk4_classic, point_kind, _interp_val)  # noqa: F401
from .csr import (_block, _block_grid, _block_hg, _hg_point, _hg_points)  # noqa: F401
from .stencil import (STENCIL_DEGREES, STENCIL_MIN_RUN, _ST_PW, _ST_CW, _SR_YV, _SR_VG, _SR_EV,
                      _SR_UV, ST_ROWS, EFFORT_LANES, _lane_sum, _sum_efforts, _block_grid_st,
                      _mirror_term, _block_hg_st, _block_hg_st_fma,
                      _block_hg_st_1, _block_hg_st_fma_1, _block_hg_st_ops, _block_hg_st4,
                      _hg_scratch)  # noqa: F401
from .stencil_runs import (_grid_runs, _rk4_runs_csr, _carry_effort, _hg_runs,
                           stencil_runs)  # noqa: F401
from .locate import (MAX_NODE_KINKS, _TH, _KS, _US, _PEND, SCRATCH, _reader, _dweights,
                     _init_codes, _pend, _detect, _split_node)  # noqa: F401
from .locate_blocks import (_block_locate, _block_locate_hg)  # noqa: F401
from .steps import (_window_pass, _yd_all, _tile_slots)  # noqa: F401
from .driver import (_LOCATE, _GRID_BLOCKS, _EULER_RUNS, _HEUN_RUNS, _HG_BLOCKS, _member_fast,
                     _member_loop, MEMBER_LOOPS, run_batch_fast)  # noqa: F401
from .api import (ring_slots, supports, method_points, member_loop, run)  # noqa: F401

__all__ = ["BIG_BLOCK", "BIG_BLOCK_MIN", "BLOCK", "ONE_BLOCK_MAX", "block_size", "classic_rk4",
           "FAST_METHODS", "STENCIL_DEGREES", "STENCIL_MIN_RUN", "supports",
           "method_points", "point_kind", "member_loop", "run", "run_batch_fast", "MEMBER_LOOPS",
           "stencil_runs", "ring_slots", "TILE_STEPS"]

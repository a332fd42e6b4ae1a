"""The fused kernel's stencil copies (``sidt.engine.fused``, "Stencil runs").

Nodes whose CSR row is ``i + off`` (the inside of a ring, a 2k-regular ring, a 2-D grid)
run in vectorised copies of the dispatch-free blocks.  The copies perform the CSR blocks'
operations in the same order, so every run must stay *equal* to the general kernel's
(states, metrics and, for networks of at most ``ONE_BLOCK_MAX`` nodes, the control effort:
the stencil copies store the effort terms and add them after the loop, in node order; on
larger networks in sixteen interleaved lanes, so the effort agrees to rounding there).
One exception: on networks of several blocks the ring's RK4 copy is compiled with fused
multiply-adds and adds each node's two edge terms in another order, so its runs agree with
the general kernel to rounding; its build as written is compared with the CSR block bit for
bit, on the same buffers.
"""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.engine import fused as KF

import functools

from .test_kernel_fast import assert_close, assert_same, host_has_fma


def _runs(net: sidt.Network):
    return KF.stencil_runs(net.indptr, net.indices, net.weights, int(KF.block_size(net.n)))


def test_stencil_runs_of_rings_grids_and_other_graphs():
    off, ptr, lo, hi = _runs(sidt.topologies.ring(1000))
    assert off.tolist() == [-1, 1] and ptr.tolist() == [0, 1]
    assert (lo.tolist(), hi.tolist()) == ([1], [999])  # nodes 0 and 999 wrap around
    # a 2k-ring (k = 2) of several blocks: the runs are cut at the block boundaries
    n = 5000
    off, ptr, lo, hi = _runs(sidt.topologies.ring(n, k=2))
    bsz = KF.block_size(n)
    nblk = -(-n // bsz)
    assert nblk == 6
    assert off.tolist() == [-2, -1, 1, 2] and ptr.tolist() == list(range(nblk + 1))
    assert lo.tolist() == [2] + [b * bsz for b in range(1, nblk)]
    assert hi.tolist() == [b * bsz for b in range(1, nblk)] + [n - 2]
    # a grid's interior, row by row (the border nodes have degree 3 and take the CSR block)
    off, ptr, lo, hi = _runs(sidt.topologies.grid2d(12, 80))
    assert off.tolist() == [-80, -1, 1, 80]
    assert lo.tolist() == [r * 80 + 1 for r in range(1, 11)]
    assert hi.tolist() == [r * 80 + 79 for r in range(1, 11)]
    # a torus with an even number of rows: node n // 2 sits in the wrapping column 0, so the
    # pattern is the candidate's that fits most nodes (rows 1 .. 4 but their wrapping ends)
    off, ptr, lo, hi = _runs(sidt.topologies.grid2d(6, 70, periodic=True))
    assert off.tolist() == [-70, -1, 1, 70]
    assert lo.tolist() == [r * 70 + 1 for r in range(1, 5)]
    assert hi.tolist() == [r * 70 + 69 for r in range(1, 5)]
    # a chord splits the ring's run; runs shorter than STENCIL_MIN_RUN are left out
    ring = sidt.topologies.ring(600)
    adj = ring.adjacency().tolil()
    adj[0, 300] = adj[300, 0] = 1.0
    adj[100, 100 + KF.STENCIL_MIN_RUN // 2] = adj[100 + KF.STENCIL_MIN_RUN // 2, 100] = 1.0
    off, ptr, lo, hi = _runs(sidt.Network.from_adjacency(adj.tocsr()))
    assert off.tolist() == [-1, 1]
    assert lo.tolist() == [1, 100 + KF.STENCIL_MIN_RUN // 2 + 1, 301]
    assert hi.tolist() == [100, 300, 599]
    # no pattern: a random graph, a small network
    for net in (sidt.topologies.erdos_renyi(500, 0.02, seed=1), sidt.topologies.ring(40)):
        off, ptr, lo, hi = _runs(net)
        assert off.size == 0 and lo.size == 0 and not ptr.any()


def test_stencil_nodes_need_mirrored_weights_and_a_symmetric_pattern():
    """RK4's stencil copy computes each edge's consensus term once, for both of its ends,
    so a stencil node's weights must equal the mirrored ones exactly.  A network built with
    ``validate=False`` may break that: the nodes at such an edge leave the runs (and take
    the CSR blocks, with the general kernel's bits)."""
    ring = sidt.topologies.ring(300)
    w = ring.weights.copy()
    e = int(ring.indptr[150]) + 1  # node 150's entry for node 151
    assert ring.indices[e] == 151
    w[e] = 2.0
    net = sidt.Network.from_csr(ring.indptr, ring.indices, w, validate=False)
    off, ptr, lo, hi = _runs(net)
    assert off.tolist() == [-1, 1]
    assert (lo.tolist(), hi.tolist()) == ([1, 152], [150, 299])
    for method in ("rk4", "heun"):
        p = _problem(net, method, "sat")
        assert_same(sidt.simulate(p, kernel="general", save_every=5),
                    sidt.simulate(p, kernel="fast", save_every=5))
    # a pattern that is not symmetric: no runs
    n = 400
    rows = [sorted({(i - 1) % n, (i + 3) % n}) for i in range(n)]
    indptr = np.arange(0, 2 * n + 1, 2)
    one_way = sidt.Network.from_csr(indptr, np.array(rows).ravel(), np.ones(2 * n),
                                    validate=False)
    assert _runs(one_way)[2].size == 0


def test_two_slot_patterns_other_than_a_ring():
    """A circulant graph i ~ i +- 2 has the two-slot pattern (-2, 2).  Euler and Heun take
    its stencil runs; RK4's ring copy carries the edge to i - 1 from node i - 1, so RK4
    takes the CSR blocks there.  Either way the general kernel's results, bit for bit."""
    n = 301  # (odd: i ~ i +- 2 is connected)
    net = _circulant(n, 2)
    off, ptr, lo, hi = _runs(net)
    assert off.tolist() == [-2, 2] and (lo.tolist(), hi.tolist()) == ([2], [n - 2])
    for method in ("euler", "heun", "rk4"):
        for switch in ("sat", "sign"):
            p = _problem(net, method, switch)
            assert_same(sidt.simulate(p, kernel="general", save_every=5),
                        sidt.simulate(p, kernel="fast", save_every=5))


def _problem(net, method, switch, a=1.0, coefficient=1.0):
    n = net.n
    rng = np.random.default_rng(7)
    x0 = np.resize(np.array([-5.0, -2.5, 0.0, 2.5, 5.0]), n) + rng.uniform(-0.1, 0.1, n)
    law = sidt.SIDT(eps=4.0, switch=switch, sigma=0.3)
    return sidt.Problem(net, sidt.plants.paper(n, coefficient),
                        sidt.costs.quadratic_scalar(n, a, rng.uniform(1, 5, n)), law,
                        delay=0.01, history=x0, t_end=0.08, final_window=0.02,
                        solver=sidt.SolverOptions(method, 1e-3, 0.08))


@pytest.mark.parametrize("method", ["euler", "heun", "rk4"])
@pytest.mark.parametrize("switch", ["sign", "sat"])
def test_stencil_runs_equal_the_general_kernel(method, switch):
    nets = [sidt.topologies.ring(300), sidt.topologies.ring(300, k=2, weight=0.7),
            sidt.topologies.grid2d(12, 80)]
    for net in nets:
        assert _runs(net)[2].size > 0  # the stencil path is taken
        p = _problem(net, method, switch)
        gen = sidt.simulate(p, kernel="general", save_every=5)
        fast = sidt.simulate(p, kernel="fast", save_every=5)
        assert_same(gen, fast)  # n <= ONE_BLOCK_MAX: the effort too, bit for bit
        assert sidt.simulate(p, kernel="fast", parallel="nodes", save_every=5).states.tobytes() \
            == fast.states.tobytes()


def test_stencil_needs_uniform_weight_and_coefficient():
    """The stencil copies read the cost's quadratic weight and the plant's coefficient as
    scalars: with either varying per node the run takes the CSR blocks, with equal results."""
    net = sidt.topologies.ring(300)
    a = np.random.default_rng(2).uniform(0.5, 2.0, 300)
    for p in (_problem(net, "rk4", "sat", a=a), _problem(net, "euler", "sign", a=a)):
        assert_same(sidt.simulate(p, kernel="general", save_every=5),
                    sidt.simulate(p, kernel="fast", save_every=5))


def _lane_reference(v: np.ndarray) -> float:
    """The lane sum as documented (lane l takes the q with q mod 16 = l, in order of q, the
    lanes combined pairwise), written out in Python floats."""
    lanes = [0.0] * KF.EFFORT_LANES
    for q in range(v.size):
        lanes[q % KF.EFFORT_LANES] += float(v[q])
    while len(lanes) > 1:
        lanes = [lanes[k] + lanes[k + 1] for k in range(0, len(lanes), 2)]
    return lanes[0]


@pytest.mark.parametrize("m", [5, 16, 64, 1021, 1024, 1039])
def test_effort_sums_in_node_order_or_lanes(m):
    """A stencil run's effort terms: in node order for a network of one block (the general
    kernel's sum, bit for bit), in sixteen interleaved lanes for networks of several blocks
    (the fused kernel's own order, documented; close to the exact sum).  The lengths take
    every tail of the vector loop (m mod 16 = 5, 0, 13, 15)."""
    import math

    rng = np.random.default_rng(m)
    ev = np.exp(rng.uniform(-20, 20, (3, m)))  # magnitudes far apart: the order shows
    start = (0.25, 1.5, -3.0)
    for npts in (1, 2, 3):
        got = KF._sum_efforts(ev, m, npts, False, *start)
        lanes = KF._sum_efforts(ev, m, npts, True, *start)
        for p in range(3):
            if p >= npts:
                assert got[p] == start[p] and lanes[p] == start[p]
                continue
            ordered = start[p]
            for q in range(m):
                ordered += float(ev[p, q])
            assert got[p] == ordered
            assert lanes[p] == start[p] + _lane_reference(ev[p])
            assert lanes[p] == pytest.approx(math.fsum([start[p], *ev[p]]), rel=1e-14)
    # the two orders do differ on such data (so the checks above can tell them apart)
    if m >= 64:
        assert KF._sum_efforts(ev, m, 3, False, 0.0, 0.0, 0.0) != \
            KF._sum_efforts(ev, m, 3, True, 0.0, 0.0, 0.0)


def _circulant(n: int, o: int) -> sidt.Network:
    rows = [sorted({(i - o) % n, (i + o) % n}) for i in range(n)]
    return sidt.Network.from_csr(np.arange(0, 2 * n + 1, 2), np.array(rows).ravel(),
                                 np.ones(2 * n))


def _effort_chain(v: np.ndarray, lo: int, hi: int, runs, lanes: bool) -> float:
    """The documented order of a block's point sum: its CSR nodes one by one, each stencil
    run's terms by :func:`_lane_reference` (several blocks) or one by one, in node order."""
    e = 0.0
    a = lo
    for ra, rb in runs:
        for i in range(a, ra):
            e += float(v[i]) * float(v[i])
        if lanes:
            e += _lane_reference(v[ra:rb] * v[ra:rb])
        else:
            for i in range(ra, rb):
                e += float(v[i]) * float(v[i])
        a = rb
    for i in range(a, hi):
        e += float(v[i]) * float(v[i])
    return e


def _theta_slot1(net, theta: float) -> np.ndarray:
    """The member loop's compact copy for the ring's RK4 copy: theta times the weight of each
    node's CSR slot 1 (0 for rows of fewer entries)."""
    tw = np.zeros(net.n)
    long = np.diff(net.indptr) >= 2
    tw[long] = theta * net.weights[net.indptr[:-1][long] + 1]
    return tw


@functools.cache
def _reordered_uncontracted():
    """The contracted copy's operations (the edge terms' sum reordered) compiled without
    the contract flag: what :func:`sidt.engine.fused._block_hg_st_fma` computes on a CPU
    without FMA instructions."""
    from sidt.engine.members import compiled_variant

    return compiled_variant(KF._block_hg_st_ops, "_block_hg_st_reordered", _REASSOC=True)


def _random_rk4_step(n: int, seed: int):
    """Random contents of an RK4 ring (7 slots: ``s0, s1, ha, hb, sg`` = 0 .. 4) and carry,
    the paper's plant (coefficient 1) with costs x^2 + cb x as parameter rows, the classic
    tableau and Hermite weights: the arguments of a block called directly."""
    rng = np.random.default_rng(seed)
    R = 7
    bufs = (rng.uniform(-2.0, 2.0, (R, n)), rng.uniform(-3.0, 3.0, (R, n)),
            rng.uniform(-40.0, 40.0, n))
    cb = rng.uniform(1.0, 5.0, n)
    pp = np.column_stack([np.zeros(n), np.ones(n)])
    cp = np.column_stack([np.zeros(n), np.ones(n), np.zeros(n), cb])
    from sidt.integrators import RK4
    _, _, stage_pt, _ = KF.method_points(RK4)
    tableau = (np.ascontiguousarray(RK4.A, float), np.asarray(RK4.b, float), stage_pt,
               (0.5, 1.25e-4, 0.5, -1.25e-4))
    return bufs, cb, pp, cp, tableau


@pytest.mark.parametrize("case", ["ring", "ring-blocks", "2k-ring-blocks", "circulant-blocks"])
def test_point0_effort_is_the_previous_steps_point2_sum(case):
    """RK4's stencil steps do not square and add the carried feedback (point 0) again: the
    member loop hands :func:`sidt.engine.fused._hg_runs` the block's point-2 sum of the step
    before (inside a step tile) or :func:`sidt.engine.fused._carry_effort`'s sum of the carry
    (one step at a time, a tile's first step).  Both must be the same bits.  Called directly
    on random ring contents: each block's step returns the ``e0`` it was given and a point-2
    sum equal to ``_carry_effort`` of the carry it leaves, and both follow the documented
    order (CSR nodes one by one, runs in lanes on networks of several blocks; the
    circulant's runs take the CSR block in RK4).  (The effort of a whole run cannot show
    this: a last-bit difference per step is far below the ulp of the integral.)"""
    big = KF.ONE_BLOCK_MAX + 900
    net = {"ring": lambda: sidt.topologies.ring(300),
           "ring-blocks": lambda: sidt.topologies.ring(big),
           "2k-ring-blocks": lambda: sidt.topologies.ring(big, k=2, weight=0.7),
           "circulant-blocks": lambda: _circulant(big | 1, 2)}[case]()
    n = net.n
    bsz = int(KF.block_size(n))
    nblk = -(-n // bsz)
    assert (nblk > 1) == (case != "ring")
    st_off, st_ptr, st_lo, st_hi = _runs(net)
    assert st_lo.size > 0
    csr_runs = KF._rk4_runs_csr(st_off)  # (the circulant's runs take the CSR block in RK4)
    assert csr_runs == (case == "circulant-blocks")
    (ring_x, ring_dx, carry), cb, pp, cp, (A, bw, stage_pt, w) = _random_rk4_step(n, 5)
    scr = np.zeros((KF.ST_ROWS, bsz + 1 + int(np.abs(st_off).sum())))
    for blk in range(nblk):
        lo, hi = blk * bsz, min(n, blk * bsz + bsz)
        runs = [(int(st_lo[r]), int(st_hi[r])) for r in range(st_ptr[blk], st_ptr[blk + 1])]
        before = KF._carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry, scr)
        assert before == _effort_chain(carry, lo, hi, [] if csr_runs else runs, nblk > 1)
        e0, e1, e2, nbad = KF._hg_runs(
            blk, bsz, n, st_off, st_ptr, st_lo, st_hi, 1.0, 1.0, cb, ring_x, ring_dx, carry,
            np.zeros(1), 0, 1, 2, 3, *w, 4, stage_pt, 4, A, bw, 1e-3, 1e6, False, net.indptr,
            net.indices, net.weights, pp, 0.0, cp, 0.0, 0.1, 11.0, 0.1, 0.05, True, (0,), scr,
            before, _theta_slot1(net, 0.1))
        assert e0 == before and nbad == 0.0
        after = KF._carry_effort(blk, bsz, n, st_off, st_ptr, st_lo, st_hi, carry, scr)
        assert e2 == after
        assert after == _effort_chain(carry, lo, hi, [] if csr_runs else runs, nblk > 1)
        assert after != before  # (the step did write the carry)
    # the two orders differ on such data, so the checks above can tell them apart
    lo, hi = 0, bsz
    runs = [(int(st_lo[r]), int(st_hi[r])) for r in range(st_ptr[0], st_ptr[1])]
    if nblk > 1 and not csr_runs:
        assert _effort_chain(carry, lo, hi, runs, True) != _effort_chain(carry, lo, hi, runs, False)


@pytest.mark.parametrize("use_sat", [True, False])
@pytest.mark.parametrize("pc", [1.0, 0.7])
def test_ring_rk4_copy_is_the_csr_block_contracted_or_not(use_sat, pc):
    """The ring's RK4 stencil copy comes compiled twice from one source: as written
    (:func:`_block_hg_st`, networks of one block) and with multiply-adds contracted
    (:func:`_block_hg_st_fma`, networks of several blocks).  Called directly on the same
    random ring contents as the CSR block :func:`_block_hg`: the uncontracted copy gives the
    CSR block's states, derivatives, carried feedback and effort sums bit for bit (its
    operations, in their order); the contracted one the same to rounding, and, on a CPU with
    FMA instructions, not the bits of the same reordered operations compiled without the
    flag (the flag does act).  Both for the plant coefficient 1 (each wrapper's own inlined
    copy, its multiplications by the coefficient dropped) and another, on a ring of random
    edge weights (the compact copy of theta a_{i, i+1})."""
    n = 700
    rng = np.random.default_rng(5)
    net = sidt.Network.from_edges(n, [(i, (i + 1) % n) for i in range(n)],
                                  weights=rng.uniform(0.5, 2.0, n))
    lo, hi = 1, n - 1  # (nodes 0 and n - 1 wrap around: the runs leave them out)
    start, cb, pp, cp, (A, bw, stage_pt, w) = _random_rk4_step(n, 11)
    pp[:, 1] = pc
    theta, eps, k0, sigma = 0.1, 11.0, 0.1, 0.05
    out = {}
    for name in ("csr", "csr-points", "exact", "fma", "reordered"):
        ring_x, ring_dx, carry = (a.copy() for a in start)
        dx_spec = np.zeros(1)
        if name.startswith("csr"):
            # "csr-points": every node's delayed states and gradient terms computed first
            # (_hg_points), which the edge slots then read: the same bits
            pre = name == "csr-points"
            yv = np.empty((n, 4)) if pre else ring_x[:0]
            if pre:
                KF._hg_points(0, n, ring_x, ring_dx, 2, 3, w, 4, cp, 0.0, k0, (0,), 0.0, yv)
            _, e1, e2, nbad = KF._block_hg(
                lo, hi, ring_x, ring_dx, carry, dx_spec, 0, 1, 2, 3, w, 4, stage_pt, 4, A, bw,
                (1e-3, 1e6, False), net.indptr, net.indices, net.weights, pp, 0.0, cp, 0.0,
                (theta, eps, k0, sigma, use_sat), (0,), (0.0, 0.0, 0.0), yv, pre)
        else:
            block = {"exact": KF._block_hg_st, "fma": KF._block_hg_st_fma,
                     "reordered": _reordered_uncontracted()}[name]
            scr = np.zeros((KF.ST_ROWS, n + 3))
            _, e1, e2, nbad = block(
                lo, hi, ring_x, ring_dx, carry, dx_spec, (0, 1, 2, 3, 4), w, stage_pt, 4, A, bw,
                (1e-3, 1e6), False, net.indptr, net.weights, _theta_slot1(net, theta),
                (pc, 1.0, theta, eps, k0, sigma), cb, use_sat, (0.0, 0.0, 0.0), False, (-1, 1),
                scr)
        assert nbad == 0.0
        out[name] = (ring_x[1], ring_dx[0], carry, np.array([e1, e2]))
    for name in ("csr-points", "exact"):
        for a, b in zip(out["csr"], out[name]):
            np.testing.assert_array_equal(a, b, err_msg=name)
    for name in ("fma", "reordered"):
        differs = False
        for a, b in zip(out["csr"], out[name]):
            np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-13 * np.abs(a).max())
            differs |= not np.array_equal(a, b)
        assert differs  # (the reordered sum changes the bits)
    # the contract flag acts where the CPU has FMA instructions
    same = all(np.array_equal(a, b) for a, b in zip(out["reordered"], out["fma"]))
    assert same != host_has_fma()
    assert not np.array_equal(out["csr"][0], start[0][1])  # (the step did write)


@pytest.mark.parametrize("switch", ["sat", "sign"])
@pytest.mark.parametrize("coefficient", [1.0, 0.7])
def test_weighted_ring_of_several_blocks_through_the_member_loop(coefficient, switch):
    """The ring's RK4 copy as the member loop calls it, on a ring of several blocks with
    random edge weights: the loop's compact copy of theta a_{i, i+1} (``tw``) and each plant
    coefficient's inlined copy (1, and another) give the general kernel's states and metrics
    to rounding, and not bit for bit (so the ring's copy ran, not the CSR loops);
    node-parallel runs equal serial ones bit for bit."""
    n = KF.ONE_BLOCK_MAX + 900
    rng = np.random.default_rng(3)
    net = sidt.Network.from_edges(n, [(i, (i + 1) % n) for i in range(n)],
                                  weights=rng.uniform(0.5, 2.0, n))
    assert _runs(net)[2].size > 0
    p = _problem(net, "rk4", switch, coefficient=coefficient)
    gen = sidt.simulate(p, kernel="general", save_every=5)
    fast = sidt.simulate(p, kernel="fast", save_every=5)
    assert_close(gen, fast, rtol=1e-12)
    assert not np.array_equal(gen.states, fast.states)
    assert_same(fast, sidt.simulate(p, kernel="fast", parallel="nodes", save_every=5))


@pytest.mark.parametrize("method", ["euler", "heun", "rk4"])
def test_stencil_runs_of_several_blocks_agree_with_the_general_kernel(method):
    """Networks of several blocks, where the runs are cut at the block boundaries and add
    their effort terms in lanes: a 2k-ring (k = 2, D = 4) and a grid (runs row by row):
    the general kernel's states bit for bit, its effort to rounding; threads = serial."""
    for net in (sidt.topologies.ring(KF.ONE_BLOCK_MAX + 900, k=2, weight=0.7),
                sidt.topologies.grid2d(70, 80)):
        assert net.n > KF.ONE_BLOCK_MAX and _runs(net)[2].size > 0
        p = _problem(net, method, "sat")
        gen = sidt.simulate(p, kernel="general", save_every=5)
        fast = sidt.simulate(p, kernel="fast", save_every=5)
        assert_same(gen, fast, effort_rtol=1e-12)
        assert_same(fast, sidt.simulate(p, kernel="fast", parallel="nodes", save_every=5))


@pytest.mark.parametrize("switch", ["sat", "sign"])
def test_rings_of_several_blocks_and_the_contracted_rk4_copy(switch):
    """A ring of several blocks: Euler and Heun give the general kernel's states bit for
    bit; RK4 takes the contracted copy (:func:`sidt.engine.fused._block_hg_st_fma`, "Fused
    multiply-adds"), whose states agree with it to rounding and are not its bits (its
    reordered sum; on a CPU with FMA instructions its fused pairs too).  Node-parallel runs equal serial ones bit for bit, and
    so does a batch member its single run."""
    net = sidt.topologies.ring(KF.ONE_BLOCK_MAX + 900)
    assert _runs(net)[2].size > 0
    for method in ("euler", "heun", "rk4"):
        p = _problem(net, method, switch)
        gen = sidt.simulate(p, kernel="general", save_every=5)
        fast = sidt.simulate(p, kernel="fast", save_every=5)
        if method == "rk4":
            assert_close(gen, fast, rtol=1e-12)
            assert not np.array_equal(gen.states, fast.states)  # (the contracted copy ran)
        else:
            assert_same(gen, fast, effort_rtol=1e-12)
        assert_same(fast, sidt.simulate(p, kernel="fast", parallel="nodes", save_every=5))
    q = p.with_(history=np.asarray(p.history.value)[::-1].copy())
    batch = sidt.simulate_batch([p, q], kernel="fast", save_every=5)
    assert_same(batch[0], fast)
    assert_same(batch[1], sidt.simulate(q, kernel="fast", save_every=5))


def test_rk4_stencil_copy_is_taken_for_the_classic_tableau_only():
    """The RK4 stencil copy writes out the classic tableau's zeros and stage points, so the
    member loop takes it only when :func:`sidt.engine.fused.classic_rk4` holds.  Its results
    equal the CSR block's, so the equality tests alone could not tell if it were never
    taken: RK4 must pass the check, and a changed tableau or stage point must not."""
    from sidt.integrators import Euler, Heun, RK4

    A = np.ascontiguousarray(RK4.A, float)
    _, _, stage_pt, _ = KF.method_points(RK4)
    assert KF.classic_rk4(4, A, stage_pt)
    for i, j in ((2, 0), (3, 0), (3, 1)):
        changed = A.copy()
        changed[i, j] = 0.25
        assert not KF.classic_rk4(4, changed, stage_pt), (i, j)
    for i, j in ((1, 0), (2, 1), (3, 2)):
        changed = A.copy()
        changed[i, j] = 0.0
        assert not KF.classic_rk4(4, changed, stage_pt), (i, j)
    points = stage_pt.copy()
    points[2] = 2
    assert not KF.classic_rk4(4, A, points)
    for method in (Euler, Heun):
        _, _, sp, _ = KF.method_points(method)
        assert not KF.classic_rk4(len(method.c), np.ascontiguousarray(method.A, float), sp)


def _tile_runs(monkeypatch, p, tiles=(1, 2, 3, 8, 50), **kw):
    """``p`` run with each ``sidt.engine.fused.TILE_STEPS`` in ``tiles`` (1: no tiles)."""
    out = []
    for tile in tiles:
        monkeypatch.setattr(KF.api, "TILE_STEPS", tile)  # (run reads it there)
        out.append(sidt.simulate(p, kernel="fast", method="rk4", throw=False, **kw))
    return out


@pytest.mark.parametrize("switch", ["sat", "sign"])
@pytest.mark.parametrize("history_input", ["feedback", "zero"])
def test_step_tiles_equal_one_step_at_a_time(monkeypatch, switch, history_input):
    """RK4 stencil steps run in step tiles: each node block advances up to
    ``TILE_STEPS`` steps before the next block starts ("Step tiles"), which changes no
    operation of any node, only the order in which blocks and steps are taken.  Every
    result must equal one step at a time, bit for bit: saves inside tiles (every step and
    every third), the final window's metrics over many tiles, the effort (summed step by
    step after each tile); with zero history input the tiles stop at the step where the
    stored derivative switches (t = d); d = 3 dt caps the tiles at 2 steps, and d off the
    grid (the c = 1/2 point on it) takes no tiles."""
    for net, delay in ((sidt.topologies.ring(300), 0.01), (sidt.topologies.grid2d(12, 80), 0.01),
                       (sidt.topologies.ring(300), 0.003), (sidt.topologies.ring(300), 0.0105)):
        p = _problem(net, "rk4", switch).with_(delay=delay, history_input=history_input,
                                               final_window=0.05)
        for save_every in (1, 3):
            runs = _tile_runs(monkeypatch, p, save_every=save_every)
            assert runs[0].success
            for r in runs[1:]:
                assert_same(runs[0], r)
    # several blocks (their effort terms summed in lanes, per block and step), threads;
    # tile 50 takes the cap K - 1 = 9, where a tile step reads what other blocks wrote
    # just before the tile.  A tile's steps take their point-0 effort sum from the step
    # before, one step at a time computes it from the carried feedback (_carry_effort):
    # the two must agree bit for bit, with two edge slots and with four
    for net in (sidt.topologies.ring(KF.ONE_BLOCK_MAX + 900),
                sidt.topologies.ring(KF.ONE_BLOCK_MAX + 900, k=2, weight=0.7)):
        p = _problem(net, "rk4", "sat")
        ref = _tile_runs(monkeypatch, p, tiles=(1,), save_every=5)[0]
        for par in ("serial", "nodes"):
            for r in _tile_runs(monkeypatch, p, tiles=(4, 8, 50), save_every=5, parallel=par):
                assert_same(ref, r)


def test_step_tiles_stop_at_a_divergence(monkeypatch):
    """A run that blows up inside a tile: the blocks have run on to the tile's end, but the
    steps are then taken in order and the first diverged one ends the run, as without
    tiles (status, failure time, last state, the saves before it, the metrics)."""
    # d = 0.2 is past this ring's delay margin: it blows up at t = 0.559, inside a tile of
    # 3, 7 or 8 steps (tiles restart at step K = 200: step K - 1 reads the history's end
    # derivative and takes no tile)
    p = _problem(sidt.topologies.ring(300), "rk4", "sat").with_(
        delay=0.2, t_end=1.0, final_window=0.1, solver=sidt.SolverOptions("rk4", 1e-3, 1.0))
    runs = _tile_runs(monkeypatch, p, tiles=(1, 3, 7, 8), save_every=7)
    assert runs[0].status == sidt.Status.DIVERGED and runs[0].t_fail == pytest.approx(0.559)
    for r in runs[1:]:
        assert_same(runs[0], r)
    # several blocks, on one thread and on two
    p = _problem(sidt.topologies.ring(KF.ONE_BLOCK_MAX + 900), "rk4", "sat").with_(
        delay=0.2, t_end=1.0, final_window=0.1, solver=sidt.SolverOptions("rk4", 1e-3, 1.0))
    ref = _tile_runs(monkeypatch, p, tiles=(1,), save_every=7)[0]
    assert ref.status == sidt.Status.DIVERGED
    for par in ("serial", "nodes"):
        for r in _tile_runs(monkeypatch, p, tiles=(7, 8), save_every=7, parallel=par):
            assert_same(ref, r)


def test_tile_slots_and_ring_slots():
    """A tile's steps and slots (:func:`sidt.engine.fused._tile_slots`): as many steps as
    asked in the steady state, the slots of ``point_kind``; with zero history input from
    step K on, and none at step 2K - 1 (its Hermite point ends at the derivative switched
    at t = d); and the ring's slots for them."""
    K, R = 10, KF.ring_slots(10, True, tile=8)
    assert R == 10 + 2 + 8 and KF.ring_slots(10, False, tile=8) == 13
    assert KF.ring_slots(3, True, tile=8) == 3 + 2 + 2 and KF.ring_slots(1, True, tile=8) == 4
    pt_c = np.array([0.0, 0.5, 1.0])
    tsl = np.zeros((8, 5), dtype=np.int64)
    nt = KF._tile_slots(40, 8, K, 0.0, False, True, -(K + 5), pt_c, 0.5, R, tsl)
    assert nt == 8
    for j in range(8):
        q = 40 + j
        assert tsl[j].tolist() == [q % R, (q + 1) % R, (q - K) % R, (q - K + 1) % R,
                                   (q - K + 1) % R]
    assert KF._tile_slots(40, 3, K, 0.0, False, True, -(K + 5), pt_c, 0.5, R, tsl) == 3
    # zero history input, d on the grid: the law reads the ring from step K on, and the
    # Hermite point's right end is the switched derivative (stored at t = d) at step
    # 2K - 1, which is no tile step: a tile from step 2K - 4 has 3 steps
    for start, nt in ((K, 8), (2 * K - 4, 3), (2 * K - 1 + 1, 8)):
        assert KF._tile_slots(start, 8, K, 0.0, True, True, K, pt_c, 0.5, R, tsl) == nt
    # before step K the grid point is zero input: a tile would end after its first step
    assert KF._tile_slots(K - 3, 8, K, 0.0, True, True, K, pt_c, 0.5, R, tsl) == 1

"""The fused kernel (``kernel="fast"``, :mod:`sidt.engine.fused`) against the general one.

Tolerance: none.  The fused step performs the general kernel's floating-point operations
per node in the same order, so states, times, final states, status, failure times and all
metrics must be *equal* (``np.array_equal``; NaN padding compared as equal).  The
documented exceptions, on networks larger than ``sidt.engine.fused.ONE_BLOCK_MAX`` nodes: the
control effort (summed block by block), checked to 1e-12 relative there; and RK4 on rings,
whose stencil copy there is compiled with fused multiply-adds (``kernel_fast``, "Fused
multiply-adds"): states and metrics checked to 1e-12 (:func:`assert_close`).
Small t_end keeps the file fast; both kernels load from the numba cache after the first run.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import sidt
from sidt.engine import fused as KF, general as K

METHODS = ("euler", "heun", "rk4")


def paper(**kw) -> sidt.Problem:
    base = sidt.scenarios.load("paper-convex", t_end=1.0, final_window=0.2)
    return base.with_(**kw)


def ring_problem(n: int, plant=None, costs=None, controller=None, delay=0.01,
                 t_end=0.3) -> sidt.Problem:
    c = np.random.default_rng(0).uniform(1, 5, n)
    x0 = np.resize(np.array([-5.0, -2.5, 0.0, 2.5, 5.0]), n)
    p = sidt.Problem(sidt.topologies.ring(n), plant or sidt.plants.paper(n),
                     costs or sidt.costs.quadratic_scalar(n, 1.0, c),
                     controller or sidt.SIDT(eps=4.0), delay=delay, history=x0, t_end=t_end,
                     final_window=0.05)
    return p


def assert_same(a: sidt.Result, b: sidt.Result, effort_rtol: float = 0.0) -> None:
    assert a.status == b.status
    assert a.t_fail == b.t_fail
    assert a.last_time == b.last_time
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.last_state, b.last_state)
    assert a.metrics.keys() == b.metrics.keys()
    for key, va in a.metrics.items():
        vb = b.metrics[key]
        if va is None or vb is None:
            assert va is None and vb is None, key
        elif key == "control_effort" and effort_rtol:
            assert vb == pytest.approx(va, rel=effort_rtol, abs=0.0), key
        else:
            np.testing.assert_array_equal(np.asarray(va), np.asarray(vb), err_msg=key)


def assert_close(a: sidt.Result, b: sidt.Result, rtol: float) -> None:
    """:func:`assert_same` to rounding: the same status and times, states and every numeric
    metric within ``rtol`` (relative to the largest state, for the states)."""
    assert a.status == b.status and a.t_fail == b.t_fail and a.last_time == b.last_time
    np.testing.assert_array_equal(a.times, b.times)
    scale = np.abs(a.states).max()
    np.testing.assert_allclose(b.states, a.states, rtol=rtol, atol=rtol * scale)
    assert a.metrics.keys() == b.metrics.keys()
    for key, va in a.metrics.items():
        vb = b.metrics[key]
        if va is None or vb is None or isinstance(va, str):
            assert va == vb, key
        else:
            np.testing.assert_allclose(np.asarray(vb, float), np.asarray(va, float), rtol=rtol,
                                       atol=rtol * scale, err_msg=key)


@functools.cache
def host_has_fma() -> bool:
    """Whether numba's target contracts ``a * b + c`` into a fused multiply-add, so that the
    fused kernel's contracted copy (``kernel_fast._block_hg_st_fma``) rounds otherwise than
    its operations compiled without the flag:
    found by doing it (with a = 1 + 2^-30, b = 1 - 2^-30, c = -1 the product rounds to 1,
    and only the fused form keeps -2^-60), which holds for any CPU and ``NUMBA_CPU_NAME``."""
    import numba

    @numba.njit(fastmath={"contract"})
    def mul_add(a, b, c):  # pragma: no cover - compiled
        return a * b + c

    return mul_add(1.0 + 2.0 ** -30, 1.0 - 2.0 ** -30, -1.0) != 0.0


def both(problems, **kw):
    gen = sidt.simulate_batch(problems, kernel="general", throw=False, **kw)
    fast = sidt.simulate_batch(problems, kernel="fast", throw=False, **kw)
    return gen, fast


# d = 0.01: on the grid (K = 10); 0.0105: frac = 1/2 (the c = 1/2 stage on the grid);
# 0.0123: frac = 0.3 (every stage between grid points)
@pytest.mark.parametrize("delay", [0.01, 0.0105, 0.0123])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("history_input", ["feedback", "zero"])
def test_single_runs_equal_general(method, delay, history_input):
    probs = [paper(delay=delay, switch=sw, history_input=history_input, sigma=0.05)
             for sw in ("sign", "sat")]
    gen, fast = both(probs, method=method, save_every=7)
    for a, b in zip(gen, fast):
        assert a.status is sidt.Status.SUCCESS
        assert_same(a, b)


@pytest.mark.parametrize("method", METHODS)
def test_histories_and_gradient_consensus(method):
    n = 5
    x0 = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
    fn = sidt.History.from_function(lambda s: (x0 * np.cos(3.0 * s)).reshape(n, 1))
    ts = np.linspace(-0.02, 0.0, 9)
    samples = sidt.History.from_samples(ts, np.array([x0 * (1.0 + t) for t in ts]).reshape(9, n, 1))
    gc = sidt.controllers.GradientConsensus(theta=0.2, k0=0.3)
    probs = [paper(delay=0.012, history=fn), paper(delay=0.012, history=samples),
             paper(delay=0.012, history=fn, history_input="zero")]
    for p in probs:
        gen, fast = both([p], method=method, save_every=5)
        assert_same(gen[0], fast[0])
    gen, fast = both([paper(delay=0.012).with_(controller=gc)], method=method)
    assert_same(gen[0], fast[0])


@pytest.mark.parametrize("method", METHODS)
def test_batch_with_diverging_member_and_different_gains(method):
    c = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    probs = [paper(delay=0.02, theta=0.3, eps=9.0, k0=0.2),
             paper(delay=0.6, history=[-5, -2.5, 0, 2.5, 5.0]),            # diverges
             paper(delay=0.02, switch="sat", sigma=0.2, history=[1, -1, 2, -2, 0.0]),
             paper(delay=0.0123).with_(costs=sidt.costs.quadratic_scalar(5, 2.0, c, 1.0))]
    gen, fast = both(probs, method=method, save_every=10)
    assert [r.status.value for r in fast] == ["success", "diverged", "success", "success"]
    nodes = sidt.simulate_batch(probs, method=method, kernel="fast", parallel="nodes",
                                save_every=10)
    for a, b, c in zip(gen, fast, nodes):
        assert_same(a, b)
        assert_same(b, c)


@pytest.mark.parametrize("history_input", ["feedback", "zero"])
@pytest.mark.parametrize("method", METHODS)
def test_singular_gain_member(method, history_input):
    n = 5
    ok = paper(delay=0.02, history_input=history_input).with_(plant=sidt.plants.linear(n, -0.5, 2.0))
    bad = ok.with_(plant=sidt.plants.linear(n, -0.5, [2.0, 1.0, 1e-12, 1.0, 1e-12]))
    # (the gains are the plant's, which a batch shares: the whole batch is singular)
    for probs in ([ok], [bad, bad.with_(history=[1.0, 2.0, 3.0, 4.0, 5.0])]):
        gen, fast = both(probs, method=method, save_every=3)
        for a, b in zip(gen, fast):
            assert_same(a, b)
    assert fast[1].status is sidt.Status.SINGULAR_GAIN
    with pytest.raises(sidt.SimulationError):
        sidt.simulate(bad, method=method, kernel="fast")


@pytest.mark.parametrize("method", METHODS)
def test_other_families(method):
    n = 12
    rng = np.random.default_rng(3)
    cases = [
        ring_problem(n, plant=sidt.plants.single_integrator(n),
                     costs=sidt.costs.table2(n, 2.0, rng.uniform(-2, 2, n))),
        ring_problem(n, plant=sidt.plants.linear(n, rng.uniform(-1, 0, n), rng.uniform(0.5, 2, n)),
                     costs=sidt.costs.quadratic(n, np.array([[3.0]]), rng.uniform(-1, 1, (n, 1)))),
        ring_problem(n, controller=sidt.SIDT(eps=4.0, switch="sat", sigma=0.3), delay=0.0104),
    ]
    for p in cases:
        gen, fast = both([p], method=method, save_every=4)
        assert_same(gen[0], fast[0])


def test_block_sizes_are_even_and_equal():
    """Above ONE_BLOCK_MAX a network is an even number of blocks of at most BLOCK (BIG_BLOCK
    from BIG_BLOCK_MIN on) nodes, all of one size but a last one shorter by less than one
    node per block: two threads, which take contiguous halves of the blocks, get equal
    shares of the nodes."""
    for n in (KF.ONE_BLOCK_MAX + 1, 5157, 10_000, 10_240, 99_999, KF.BIG_BLOCK_MIN - 1,
              KF.BIG_BLOCK_MIN, 10**6, 10**7 + 3):
        bsz = KF.block_size(n)
        nblk = -(-n // bsz)
        most = KF.BIG_BLOCK if n >= KF.BIG_BLOCK_MIN else KF.BLOCK
        last = n - (nblk - 1) * bsz
        assert bsz <= most and nblk % 2 == 0 and bsz - nblk < last <= bsz, n
        half = (nblk // 2) * bsz
        assert abs(half - (n - half)) < nblk, n  # the two threads' shares
    assert KF.block_size(10_000) == 1000 and KF.block_size(KF.ONE_BLOCK_MAX) == KF.ONE_BLOCK_MAX


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_threads_and_blocks_equal_serial(method):
    n = KF.ONE_BLOCK_MAX + KF.BLOCK + 37  # six blocks of 860 nodes, the last of 857
    assert -(-n // KF.block_size(n)) == 6 and KF.block_size(KF.ONE_BLOCK_MAX) == KF.ONE_BLOCK_MAX
    p = ring_problem(n, t_end=0.05)
    serial = sidt.simulate(p, method=method, kernel="fast", parallel="serial", save_every=10)
    for mode in ("nodes", "members", "auto"):
        assert_same(serial, sidt.simulate(p, method=method, kernel="fast", parallel=mode,
                                          save_every=10))
    gen = sidt.simulate(p, method=method, kernel="general", parallel="serial", save_every=10)
    if method == "rk4":  # a ring of several blocks: the contracted copy (kernel_fast, FMA)
        assert_close(gen, serial, rtol=1e-12)
    else:
        assert_same(gen, serial, effort_rtol=1e-12)  # effort summed per block
    # members in parallel == one at a time
    probs = [paper(delay=0.02, history=np.random.default_rng(i).uniform(-5, 5, 5))
             for i in range(7)]
    batch = sidt.simulate_batch(probs, method=method, kernel="fast", parallel="members")
    one = sidt.simulate_batch(probs, method=method, kernel="fast", parallel="serial")
    for a, b in zip(batch, one):
        assert_same(a, b)


def test_scope_and_dispatch():
    p = paper(delay=0.02)
    assert KF.supports([p], sidt.integrators.get_method("rk4"), [(20, 0.0)], np.array([False]),
                       np.array([False]), np.array([p.controller.params()])) is None
    with pytest.raises(sidt.ConfigError, match="kernel must be"):
        sidt.simulate(p, kernel="gpu")
    # outside the scope: "fast" says why, "auto" runs the general kernel
    for q, method, why in [(paper(delay=0.0), "euler", "d >= 1 dt"),
                           (paper(delay=0.001), "rk4", "d >= 2 dt"),
                           (p.with_(controller=sidt.controllers.ZeroGradientSum()), "euler",
                            "does not run the SIDT law")]:  # (m > 1: test_kernel_vector.py)
        with pytest.raises(sidt.ConfigError, match=why):
            sidt.simulate(q, method=method, kernel="fast")
        a = sidt.simulate(q, method=method, kernel="auto", throw=False)
        b = sidt.simulate(q, method=method, kernel="general", throw=False)
        assert_same(a, b)


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_located_kinks_threads_blocks_and_batches_equal_serial(method):
    """kinks = "locate": each node splits its own step, so the node blocks on threads, the
    members in parallel and one member at a time give the same bits."""
    n = KF.ONE_BLOCK_MAX + KF.BLOCK + 37
    p = ring_problem(n, controller=sidt.SIDT(eps=4.0, switch="sat", sigma=0.3), delay=0.0104,
                     t_end=0.3).with_(kinks="locate")
    serial = sidt.simulate(p, method=method, kernel="fast", parallel="serial", save_every=10)
    for mode in ("nodes", "members"):
        assert_same(serial, sidt.simulate(p, method=method, kernel="fast", parallel=mode,
                                          save_every=10))
    step = sidt.simulate(p, method=method, kernel="fast", kinks="step", save_every=10)
    assert np.abs(step.states - serial.states).max() > 0.0  # corners were located and split
    probs = [paper(delay=0.02, switch="sat", sigma=0.05, kinks="locate",
                   history=np.random.default_rng(i).uniform(-5, 5, 5)) for i in range(5)]
    batch = sidt.simulate_batch(probs, method=method, kernel="fast", parallel="members")
    for a, q in zip(batch, probs):
        assert_same(a, sidt.simulate(q, method=method, kernel="fast", parallel="serial"))


def test_member_loops_compile_once_per_variant_without_literals():
    """Each member loop (mode x locate) compiles for one signature, whatever the batch size
    (each member's save block is contiguous, for B = 1 as for B > 1), and takes no literal
    (a literal-typed entry would be re-dispatched on every call from Python, a fixed
    ~3-10 ms per ``simulate``)."""
    import numba as nb

    p = paper(delay=0.03, t_end=0.1, final_window=0.05)
    q = paper(delay=0.03, t_end=0.1, final_window=0.05, history=np.linspace(-1, 1, 5))
    for kinks in ("step", "locate"):
        for parallel in ("members", "nodes"):
            assert sidt.simulate(p, method="rk4", kernel="fast", kinks=kinks,
                                 parallel=parallel).success
            assert all(r.success for r in sidt.simulate_batch(
                [p, q, p], method="rk4", kernel="fast", kinks=kinks, parallel=parallel))
            loop = KF.MEMBER_LOOPS[parallel, kinks == "locate", "rk4"]
            assert len(loop.signatures) == 1, (parallel, kinks, loop.signatures)
            assert not any(isinstance(t, nb.types.Literal) for t in loop.signatures[0])
    # the general kernel's loop too (d = 0 runs only there)
    p0, q0 = p.with_(delay=0.0), q.with_(delay=0.0)
    assert sidt.simulate(p0).success
    assert all(r.success for r in sidt.simulate_batch([p0, q0, p0]))
    loop = K.kernel_for(p0.plant, p0.costs, "_run_member_plain", law=p0.controller.law)
    assert len(loop.signatures) == 1, loop.signatures


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_big_blocks_threads_equal_serial(method):
    """Networks of at least BIG_BLOCK_MIN nodes take BIG_BLOCK-node blocks (a block's fixed
    cost is amortised over more nodes): the threads still give the serial bits, and the
    general kernel's states (its effort to rounding; RK4's states too, see
    :func:`assert_close`)."""
    n = KF.BIG_BLOCK_MIN + 11
    assert KF.block_size(n) > KF.BLOCK >= KF.block_size(n - 12)
    p = ring_problem(n, t_end=0.05)
    serial = sidt.simulate(p, method=method, kernel="fast", parallel="serial", save_every=10)
    assert_same(serial, sidt.simulate(p, method=method, kernel="fast", parallel="nodes",
                                      save_every=10))
    # (the general kernel serial: its node-parallel copy would be compiled for this test alone)
    gen = sidt.simulate(p, method=method, kernel="general", parallel="serial", save_every=10)
    if method == "rk4":  # the ring's contracted RK4 copy (kernel_fast, "Fused multiply-adds")
        assert_close(gen, serial, rtol=1e-12)
    else:
        assert_same(gen, serial, effort_rtol=1e-12)

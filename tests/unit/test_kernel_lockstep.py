"""The lock-step batch kernel (``kernel="lockstep"``, :mod:`sidt.engine.lockstep`).

Tolerance: none.  Each member's arithmetic is the fused kernel's, so every result of a
lock-step batch must equal (bit for bit) the same member run alone on the general kernel
(and hence the fused one): states, times, status, failure times and every metric.
"""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.engine import lockstep as KL

from .test_kernel_fast import assert_same, paper

METHODS = ("euler", "heun", "rk4")


def _members(delay, switch, history_input, count=KL.MIN_BATCH + 3):
    """Members differing in history, gains, sigma and cost parameters; one diverges."""
    rng = np.random.default_rng(1)
    out = []
    for b in range(count):
        c = rng.uniform(1.0, 5.0, 5)
        p = paper(delay=delay, switch=switch, history_input=history_input,
                  sigma=float(rng.uniform(0.02, 0.3)), theta=float(rng.uniform(0.05, 0.3)),
                  eps=float(rng.uniform(8.0, 12.0)), k0=float(rng.uniform(0.05, 0.2)),
                  history=rng.uniform(-5, 5, 5))
        out.append(p.with_(costs=sidt.costs.quadratic_scalar(5, 1.0, c)))
    out[2] = out[2].with_(history=[5e3, -5e3, 5e3, -5e3, 5e3])  # diverges within a few steps
    return out


@pytest.mark.parametrize("delay", [0.01, 0.0123])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("switch,history_input", [("sign", "feedback"), ("sat", "zero")])
def test_lockstep_batch_equals_single_runs(method, delay, switch, history_input):
    probs = _members(delay, switch, history_input)
    lock = sidt.simulate_batch(probs, method=method, kernel="lockstep", save_every=7,
                               throw=False)
    assert lock[2].status is sidt.Status.DIVERGED
    assert sum(r.success for r in lock) == len(probs) - 1
    for r, p in zip(lock, probs):
        assert_same(r, sidt.simulate(p, method=method, kernel="general", save_every=7,
                                     throw=False))


def test_chunks_threads_and_other_families_equal_single_runs():
    """One thread and two; nonconvex costs, a linear plant with gains, save_times; the
    batch is in the lock-step kernel's scope (``supports``)."""
    n = 5
    base = paper(delay=0.0105).with_(plant=sidt.plants.linear(n, -0.5, [1.5, 2.0, 1.0, 0.7, 1.2]),
                                     costs=sidt.scenarios.load("paper-nonconvex").costs)
    probs = [base.with_(history=np.random.default_rng(i).uniform(-3, 3, n))
             for i in range(KL.MIN_BATCH + 2)]
    ts = np.round(np.arange(0.0, 1.0001, 0.05), 6)
    ref = [sidt.simulate(p, method="rk4", kernel="general", save_times=ts) for p in probs]
    for mode in ("members", "serial"):
        got = sidt.simulate_batch(probs, method="rk4", kernel="lockstep", parallel=mode,
                                  save_times=ts)
        for a, b in zip(ref, got):
            assert_same(a, b)
    assert KL.supports(probs, [(10, 0.5)] * len(probs),
                       np.stack([p.controller.params() for p in probs]), False) is None


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("switch", ["sign", "sat"])
def test_general_quadratic_costs_weighted_ring_equal_single_runs(method, switch):
    """The third cost family (``costs.quadratic``: its own branch of the law's gradient and
    of the final window's cost) on a weighted 6-ring (each node's two edge slots read
    other nodes' rows, with weights other than 1), members differing in the linear terms,
    one diverging; the final window covers the last half of the run."""
    n = 6
    rng = np.random.default_rng(3)
    w = rng.uniform(0.5, 2.0, n)
    net = sidt.Network.from_edges(n, [(i, (i + 1) % n, w[i]) for i in range(n)])
    probs = [sidt.Problem(net, sidt.plants.paper(n),
                          sidt.costs.quadratic(n, [[2.0]], rng.uniform(-2, 2, (n, 1))),
                          sidt.SIDT(switch=switch, sigma=0.1), delay=0.01,
                          history=rng.uniform(-3, 3, n), t_end=0.6, final_window=0.3)
             for _ in range(KL.MIN_BATCH + 1)]
    probs[4] = probs[4].with_(history=[5e3, -5e3, 5e3, -5e3, 5e3, -5e3])
    got = sidt.simulate_batch(probs, method=method, kernel="lockstep", save_every=3, throw=False)
    assert got[4].status is sidt.Status.DIVERGED
    assert sum(r.success for r in got) == len(probs) - 1  # (the window metrics are checked)
    for r, p in zip(got, probs):
        assert_same(r, sidt.simulate(p, method=method, kernel="general", save_every=3,
                                     throw=False))


def test_small_chunks_equal_single_runs(monkeypatch):
    """Chunks of 3 members, the last one short (11 members)."""
    probs = _members(0.01, "sat", "feedback")
    orig = KL.run
    monkeypatch.setattr(KL, "run", lambda *a, **k: orig(*a, **{**k, "chunk": 3}))
    got = sidt.simulate_batch(probs, method="heun", kernel="lockstep", save_every=5,
                              throw=False)
    for r, p in zip(got, probs):
        assert_same(r, sidt.simulate(p, method="heun", kernel="fast", save_every=5,
                                     throw=False))


def test_scope():
    p = paper(delay=0.02)
    few = [p] * (KL.MIN_BATCH - 1)
    mixed = [p] * KL.MIN_BATCH + [paper(delay=0.03)]
    switches = [p] * KL.MIN_BATCH + [paper(delay=0.02, switch="sat")]
    for probs, why in [(few, "fewer than"), (mixed, "delays differ"),
                       (switches, "switches differ")]:
        with pytest.raises(sidt.ConfigError, match=why):
            sidt.simulate_batch(probs, kernel="lockstep")
        # auto runs them on the fused kernel, with the same results
        a = sidt.simulate_batch(probs, kernel="auto")
        b = sidt.simulate_batch(probs, kernel="fast")
        for x, y in zip(a, b):
            assert_same(x, y)
    with pytest.raises(sidt.ConfigError, match="locate"):
        sidt.simulate_batch([p] * KL.MIN_BATCH, kernel="lockstep", kinks="locate")
    # members of two cost families (simulate_batch rejects such a batch before; the kernel's
    # own scope says so too, since a chunk runs one family)
    q = p.with_(costs=sidt.costs.quadratic(5, [[2.0]], np.arange(1.0, 6.0).reshape(5, 1)))
    fams = [p] * KL.MIN_BATCH + [q]
    ctrl = np.stack([m.controller.params() for m in fams])
    assert "cost families differ" in KL.supports(fams, [(20, 0.0)] * len(fams), ctrl, False)
    assert KL.supports([p] * KL.MIN_BATCH, [(20, 0.0)] * KL.MIN_BATCH, ctrl[:-1], False) is None
    with pytest.raises(sidt.ConfigError, match="d >= 2 dt"):
        sidt.simulate_batch([paper(delay=0.0)] * KL.MIN_BATCH, kernel="lockstep")

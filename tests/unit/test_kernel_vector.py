"""The fast kernel's loop for states in R^m (sidt.engine.fused.vector) against the general
kernel: the same bits for every step shape, switch, model kind, batch and thread mode; the
same singular-gain and divergence reports; its scope."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.batch_setup import batch_kernel
from sidt.engine import select
from sidt.engine.fused import vector

from .test_kernel_fast import assert_same

N = 12


@pytest.fixture(scope="module")
def net():
    return sidt.topologies.random_geometric(N, radius=0.5, seed=11)


@pytest.fixture(scope="module")
def expr2():
    """An m = 2 expression plant whose gain depends on the state, and non-quadratic costs."""
    c = np.linspace(-1.0, 2.0, N)
    plant = sidt.plants.expression(N, f=["a*x[0]**2 - x[1]", "sin(x[0]) + a*x[1]**2"],
                                   g="2 + cos(x[0])", params={"a": 0.1})
    costs = sidt.costs.expression(N, phi="(x[0] - c)**2 + (x[1] + c)**2 + 0.5*sin(x[0] - x[1])**2",
                                  dim=2, params={"c": c})
    return plant, costs


def _history(m: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (N, m))


def _problem(net, plant, costs, switch="sat", delay=0.01, history_input="zero", seed=0, **kw):
    law = (sidt.SIDT(theta=0.3, eps=1.5, k0=0.8, switch="sat", sigma=0.4) if switch == "sat"
           else sidt.SIDT(theta=0.3, eps=1.5, k0=0.8, switch="sign"))
    return sidt.Problem(net, plant, costs, law, delay=delay, history=_history(costs.dim, seed),
                        t_end=1.5, final_window=0.5, history_input=history_input, **kw)


@pytest.mark.parametrize("switch", ["sat", "sign"])
@pytest.mark.parametrize("method, delay, history_input", [
    ("rk4", 0.01, "zero"),        # the delay on the grid; u switches on at t = d
    ("rk4", 0.0105, "feedback"),  # off the grid: Hermite reads between grid points
    ("euler", 0.01, "zero"),
    ("heun", 0.0137, "feedback"),
    ("rk4", 0.002, "zero"),       # K = 2, the shortest delay the Hermite reads allow
])
def test_expression_model_same_bits_as_general(net, expr2, switch, method, delay,
                                               history_input):
    p = _problem(net, *expr2, switch=switch, delay=delay, history_input=history_input)
    assert batch_kernel([p], method=method, dt=1e-3) == "fast"
    fast = sidt.simulate(p, method=method, dt=1e-3, kernel="fast")
    assert fast.status is sidt.Status.SUCCESS
    assert_same(sidt.simulate(p, method=method, dt=1e-3, kernel="general"), fast)


@pytest.mark.parametrize("m", [2, 3, 4])
def test_builtin_families_in_every_dimension(net, m):
    """The built-in families (the paper's plant, Table II costs) for m = 2, 3, 4: one loop
    variant per dimension, each the general kernel's bits."""
    c = np.random.default_rng(m).uniform(-1.0, 1.0, (N, m))
    p = _problem(net, sidt.plants.paper(N, 0.05), sidt.costs.table2(N, 1.0, c, dim=m))
    assert_same(sidt.simulate(p, kernel="general"), sidt.simulate(p, kernel="fast"))


def test_batches_and_thread_modes(net, expr2):
    """Members with other delays, gains and histories, in parallel, serially and one at a
    time with the node loops on threads: every member the general kernel's bits."""
    base = _problem(net, *expr2)
    probs = [base.with_(delay=d, history=_history(2, seed=s))
             for d, s in ((0.01, 1), (0.015, 2), (0.0123, 3))]
    probs.append(base.with_(controller=sidt.SIDT(theta=0.1, eps=0.5, k0=1.2, switch="sat",
                                                  sigma=0.2)))
    ref = [sidt.simulate(p, kernel="general") for p in probs]
    for parallel in ("members", "serial", "nodes"):
        got = sidt.simulate_batch(probs, kernel="fast", parallel=parallel)
        for a, b in zip(ref, got):
            assert_same(a, b)


def test_singular_gain_and_divergence_reported_as_general(net):
    """A gain that reaches g_min at a delayed state, and a blow-up: the same status, time,
    node and kept trajectory as the general kernel (one plant for both, one compile)."""
    costs = sidt.costs.expression(N, phi="(x[0] + 1)**2 + x[1]**2", dim=2)
    # |g| <= g_min once x_0 < -0.2, on the way from 0 to the optimum at -1
    plant = sidt.plants.expression(N, f=["x[0]**2", "x[1]**2"], g="1 + 0.5*sin(x[0])",
                                   g_min=0.9)
    p = _problem(net, plant, costs).with_(history=np.zeros((N, 2)))
    a = sidt.simulate(p, kernel="general", throw=False)
    b = sidt.simulate(p, kernel="fast", throw=False)
    assert a.status is sidt.Status.SINGULAR_GAIN
    assert_same(a, b)
    # (x' = x^2 from 3 blows up at t = 1/3, before the input arrives at t = d)
    p = _problem(net, plant, costs, delay=0.4).with_(history=np.full((N, 2), 3.0))
    a = sidt.simulate(p, kernel="general", blowup=1e6)
    b = sidt.simulate(p, kernel="fast", blowup=1e6)
    assert a.status is sidt.Status.DIVERGED and a.t_fail is not None
    assert_same(a, b)


def test_scope(net, expr2):
    """What the loop does not run: "fast" says why, "auto" runs the general kernel."""
    plant, costs = expr2
    p = _problem(net, plant, costs)
    m5 = _problem(net, sidt.plants.paper(N), sidt.costs.table2(N, 1.0, np.zeros((N, 5)), dim=5))
    custom = p.with_(plant=sidt.plants.custom(N, 2, f=lambda x, q: -x, g=lambda x, q: 1.0))
    cases = [(m5, {}, "m <= 4"), (custom, {}, "Python callables"),
             (p, {"kinks": "locate"}, "kinks = 'locate'"),
             (p.with_(controller=sidt.controllers.ZeroGradientSum()), {}, "SIDT law"),
             (p.with_(delay=0.0015), {}, "d >= 2 dt")]
    for q, opts, why in cases:
        with pytest.raises(sidt.ConfigError, match=why):
            sidt.simulate(q, kernel="fast", **opts)
        assert batch_kernel([q], **opts) == "general"


def test_memory_estimate_counts_the_vector_loops_ring():
    est = select.memory_estimate(1, 1000, 2, 10, True, 1, 0, kernel="fast")
    assert est["delay_buffer"] == 13 * 1000 * 2 * 8 * 2   # (K + 3) slots, states and derivatives
    assert select.ring_slots(10, True, "fast", 2) == 13
    assert vector.MAX_DIM == 4 and set(vector.VECTOR_LOOPS) == {
        (mode, m) for mode in ("members", "nodes") for m in (2, 3, 4)}

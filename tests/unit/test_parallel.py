"""Parallel equals serial: member-parallel batches, node-parallel loops, one thread."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import sidt


def ring_problem(n: int, delay: float = 0.02, switch: str = "sign") -> sidt.Problem:
    i = np.arange(n)
    adj = sp.csr_matrix((np.ones(2 * n), (np.r_[i, (i + 1) % n], np.r_[(i + 1) % n, i])), shape=(n, n))
    c = np.random.default_rng(0).uniform(1, 5, n)
    x0 = np.tile([-1.0, -0.5, 0.0, 0.5, 1.0], n // 5 + 1)[:n]
    return sidt.Problem(sidt.Network.from_adjacency(adj), sidt.plants.paper(n),
                        sidt.costs.quadratic_scalar(n, 1.0, c), sidt.SIDT(eps=4.0, switch=switch),
                        delay=delay, history=x0, t_end=0.5, final_window=0.1)


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_node_parallel_equals_serial_bitwise(method):
    p = ring_problem(300)
    ref = sidt.simulate(p, method=method, parallel="serial")
    for mode in ("nodes", "members", "auto"):
        r = sidt.simulate(p, method=method, parallel=mode)
        np.testing.assert_array_equal(r.states, ref.states)
        assert r.summary()["consensus_error"] == ref.summary()["consensus_error"]


def test_batch_members_equal_single_runs_bitwise():
    base = sidt.scenarios.load("paper-convex", t_end=5.0, final_window=1.0)
    probs = [base.with_(delay=d, history=h, switch=s, sigma=sg)
             for d, h, s, sg in [(0.01, [-5, -2.5, 0, 2.5, 5], "sign", 0.05),
                                 (0.05, [1, 1, 1, 1, 1.0], "sat", 0.1),
                                 (0.6, [-5, -2.5, 0, 2.5, 5], "sign", 0.05),   # diverges
                                 (0.0, [2, 2, -2, -2, 0], "sat", 0.01)]]
    batch = sidt.simulate_batch(probs)
    serial = sidt.simulate_batch(probs, parallel="serial")
    for p, rb, rs in zip(probs, batch, serial):
        r1 = sidt.simulate(p)
        assert rb.status == r1.status == rs.status
        np.testing.assert_array_equal(rb.states, r1.states)
        np.testing.assert_array_equal(rs.states, r1.states)
        assert rb.summary()["final_spread"] == r1.summary()["final_spread"]
    assert [r.status.value for r in batch] == ["success", "success", "diverged", "success"]


def test_batch_validation():
    a = sidt.scenarios.load("paper-convex")
    b = sidt.scenarios.load("paper-nonconvex")
    with pytest.raises(sidt.ConfigError, match="differs from problems\\[0\\].t_end"):
        sidt.simulate_batch([a, a.with_(t_end=30.0)])
    with pytest.raises(sidt.ConfigError, match="another network"):
        sidt.simulate_batch([a, ring_problem(5)])
    with pytest.raises(sidt.ConfigError, match="parallel must be"):
        sidt.simulate(a, parallel="gpu")
    with pytest.raises(sidt.ConfigError, match="costs of another family or shape"):
        sidt.simulate_batch([a, b])
    # quadratic with m = 1 has quadratic-scalar's row shape and the same hook: told by name
    # (the lock-step kernel runs one family per chunk and gave such a member wrong states)
    q = sidt.costs.quadratic(5, [[2.0]], np.arange(1.0, 6.0).reshape(5, 1))
    with pytest.raises(sidt.ConfigError, match="costs of another family or shape"):
        sidt.simulate_batch([a] * 8 + [a.with_(costs=q)])
    with pytest.raises(sidt.ConfigError, match="costs.Q must have shape"):
        sidt.costs.quadratic(5, 2.0)
    # same family, other parameters: allowed, each member against its own optimum
    short = a.with_(t_end=20.0, final_window=1.0)
    other = short.with_(costs=sidt.costs.quadratic_scalar(5, 2.0, [1, 2, 3, 4, 5]))
    r1, r2 = sidt.simulate_batch([short, other])
    assert r1.summary()["x_star"] == pytest.approx([-1.5])
    assert r2.summary()["x_star"] == pytest.approx([-0.75])


def test_memory_estimate_and_early_failure(monkeypatch):
    import importlib

    sim_mod = importlib.import_module("sidt.simulate")
    select_mod = importlib.import_module("sidt.engine.select")

    est = sim_mod.memory_estimate(B=2, n=1000, m=1, k_delay=50, hermite=True, n_hist=1, n_saved=11,
                                  threads=2)
    assert est["delay_buffer"] == (50 + 3) * 2 * 1000 * 8 * 2
    assert est["total"] == sum(v for k, v in est.items() if k != "total")
    # a member holds its ring only while it runs: threads (lock step: 64-member chunks per
    # thread) bound the rings alive at once, not the batch size
    kw = dict(n=1000, m=1, k_delay=50, hermite=True, n_hist=1, n_saved=11)
    ring = (50 + 3) * 1000 * 8 * 2
    assert sim_mod.memory_estimate(B=1000, threads=2, **kw)["delay_buffer"] == 2 * ring
    assert sim_mod.memory_estimate(B=1000, threads=2, kernel="lockstep", **kw)["delay_buffer"] == 128 * ring
    assert sim_mod.memory_estimate(B=1000, threads=2, mode="nodes", **kw)["delay_buffer"] == ring
    assert (sim_mod.memory_estimate(B=1, kernel="fast", **kw)["work"]
            < sim_mod.memory_estimate(B=1, kernel="general", **kw)["work"])
    # the fused kernel's RK4 ring keeps its step tiles' slots too (Euler and Heun do not)
    from sidt.engine import fused as KF

    assert KF.ring_slots(50, True) == 50 + 2 + KF.TILE_STEPS
    assert sim_mod.memory_estimate(B=1, kernel="fast", **kw)["delay_buffer"] == \
        KF.ring_slots(50, True) * 1000 * 8 * 2
    assert sim_mod.memory_estimate(B=1, kernel="fast", **dict(kw, hermite=False))[
        "delay_buffer"] == (50 + 3) * 1000 * 8
    # a batch whose rings would not fit all at once still runs when the ones alive fit
    base = sidt.scenarios.load("paper-convex", delay=0.05, t_end=1.0, final_window=0.5)
    batch = [base.with_(history=np.linspace(-4, 4, 5) + 0.01 * b) for b in range(40)]
    kw = dict(B=40, n=5, m=1, k_delay=50, hermite=True, n_hist=1, n_saved=2)
    all_alive = sim_mod.memory_estimate(threads=40, kernel="fast", **kw)["total"]
    monkeypatch.setattr(select_mod, "available_memory", lambda: all_alive)
    assert sim_mod.memory_estimate(threads=40, kernel="general", **kw)["total"] > 0.9 * all_alive
    rs = sidt.simulate_batch(batch, kernel="fast", save_every=1000)
    assert all(r.success for r in rs)
    monkeypatch.setattr(select_mod, "available_memory", lambda: 2_000)
    p = sidt.scenarios.load("paper-convex", delay=0.05)
    with pytest.raises(sidt.ConfigError, match=r"needs about .*delay buffer .* x 2 for rk4.* available; use a larger dt"):
        sidt.simulate(p, save_every=60_000)  # (two saves: their time index fits)


def test_large_configs_are_digested():
    p = ring_problem(20_005)
    cfg = p.to_dict()
    assert cfg["network"]["n_edges"] == 20_005 and len(cfg["network"]["sha256"]) == 64
    assert cfg["history"]["value"]["length"] == 20_005
    small = sidt.scenarios.load("paper-convex").to_dict()
    assert small["network"]["edges"][0] == [0, 1, 1.0]


def test_batch_to_xarray_dims_and_divergence_marking():
    base = sidt.scenarios.load("paper-convex", t_end=2.0, final_window=1.0)
    rs = sidt.simulate_batch([base.with_(delay=0.01), base.with_(delay=0.6)])
    ds = sidt.batch_to_xarray(rs)
    assert ds["x"].dims == ("time", "run", "node", "dim")
    assert ds.sizes["run"] == 2 and ds.sizes["node"] == 5
    assert list(ds["status"].values) == ["success", "diverged"]
    np.testing.assert_array_equal(ds["x"].isel(run=0).values, rs[0].states)
    after = ds["x"].isel(run=1).sel(time=slice(float(ds["t_fail"][1]), None))
    assert after.size > 0 and bool(after.isnull().all())
    before = ds["x"].isel(run=1).sel(time=slice(None, float(ds["last_time"][1])))
    assert bool(before.notnull().all())

"""Result statuses (diverged, singular gain), exports, and save_every / save_times."""

import json
import math

import numpy as np
import pytest
import xarray as xr

import sidt
from sidt import Status
from tests.user_model import user_costs, user_plant


@pytest.fixture(scope="module")
def short():
    return sidt.scenarios.load("paper-convex", delay=0.03, t_end=1.0, final_window=0.5)


# ------------------------------------------------------------------ divergence
@pytest.fixture(scope="module")
def diverged():
    # x' = x^2 + u(t - 0.5): the delayed feedback cannot stop the finite-time blow-up
    problem = sidt.scenarios.load("paper-convex", delay=0.5)
    return problem, sidt.simulate(problem), sidt.simulate(problem, save_every=1)


def test_divergence_status_and_times(diverged):
    _, res, res_all = diverged
    for r in (res, res_all):
        assert r.status is Status.DIVERGED and not r.success
        assert r.t_fail is not None and 0.0 < r.t_fail < 60.0
        assert r.last_time == pytest.approx(r.t_fail - 1e-3)
        assert "diverged at t =" in r.message
        assert np.all(np.isfinite(r.states)) and np.all(np.abs(r.states) <= 1e6)
        assert np.all(np.isfinite(r.last_state)) and np.max(np.abs(r.last_state)) <= 1e6
        assert r.times[-1] <= r.last_time + 1e-12
        assert r.states.shape == (r.times.size, 5, 1)
    assert res.t_fail == res_all.t_fail
    # the trajectory always ends exactly at the last finite state (appended if off the
    # save grid)
    for r in (res, res_all):
        assert r.times[-1] == pytest.approx(r.last_time)
        np.testing.assert_array_equal(r.states[-1], r.last_state)
    # the state really was on its way out: large just before the failure
    assert np.max(np.abs(res_all.last_state)) > 1e2
    np.testing.assert_array_equal(res.states[:-1], res_all.states[::10][: res.times.size - 1])


def test_divergence_summary_metrics_none(diverged):
    _, res, _ = diverged
    s = res.summary()
    assert s["status"] == "diverged"
    assert s["t_fail"] == res.t_fail
    for key in ("final_mean", "consensus_error", "final_spread", "optimality_gap",
                "ultimate_bound", "cost_gap"):
        assert s[key] is None
    assert s["x_star"] == [-1.5]
    json.dumps(s)  # serialisable


def test_blowup_threshold(diverged):
    problem, res, _ = diverged
    low = sidt.simulate(problem, blowup=50.0, save_every=1)
    assert low.status is Status.DIVERGED
    assert low.t_fail < res.t_fail
    assert np.max(np.abs(low.states)) <= 50.0
    assert "1e+06" not in low.message and "50" in low.message


def test_far_history_diverges(short):
    # a small delay but a far history: x^2 overwhelms the delayed cancellation
    res = sidt.simulate(short.with_(history=[1e3, 0, 0, 0, 0]))
    assert res.status is Status.DIVERGED
    assert res.t_fail < 0.03 + 1e-3 * 10


def test_success_keeps_final_step(short):
    res = sidt.simulate(short)
    assert res.status is Status.SUCCESS and res.t_fail is None
    assert res.last_time == 1.0 and res.times[-1] == pytest.approx(1.0)
    np.testing.assert_array_equal(res.states[-1], res.last_state)


# ------------------------------------------------------------------ singular gain
# the shared user-callable plant (tests/user_model.py: one kernel compile for all tests)
@pytest.fixture(scope="module")
def singular():
    # f = 0, g(x) = x: crosses zero at x = 0, which violates Assumption 1
    plant = user_plant(np.tile([0.0, 0.0, 1.0], (2, 1)), g_min=0.05)
    net = sidt.Network.from_edges(2, [(0, 1)])
    # phi = x^2 + 2x (x* = -1), k0 = 0.5, identical nodes: x' = -(x + 1) at d = 0,
    # x(t) = -1 + 2 exp(-t), which reaches |x| = g_min = 0.05 at t = ln(2 / 1.05)
    return sidt.Problem(net, plant, user_costs(np.tile([2.0, 0.0], (2, 1))),
                        controller=sidt.SIDT(k0=0.5), history=[1.0, 1.0], t_end=2.0,
                        final_window=1.0)


def test_singular_gain_raises(singular):
    with pytest.raises(sidt.SimulationError, match="Assumption 1") as info:
        sidt.simulate(singular)
    assert "g_min = 0.05" in str(info.value)
    assert isinstance(info.value, sidt.SidtError)


def test_singular_gain_status_without_throw(singular):
    res = sidt.simulate(singular, throw=False, save_every=1)
    assert res.status is Status.SINGULAR_GAIN and not res.success
    assert "Assumption 1" in res.message
    t_hit = math.log(2 / 1.05)
    assert res.t_fail == pytest.approx(t_hit, abs=2e-3)
    assert res.times[-1] <= res.t_fail
    assert np.all(np.isfinite(res.states))
    assert np.all(np.abs(res.last_state) <= 0.05 + 1e-3)
    # the trajectory up to the stop is the exact one
    np.testing.assert_allclose(res.states[:, 0, 0], -1 + 2 * np.exp(-res.times), atol=1e-10)
    s = res.summary()
    assert s["status"] == "singular_gain" and s["final_mean"] is None


def test_singular_gain_at_t0(singular):
    res = sidt.simulate(singular.with_(history=[0.0, 1.0]), throw=False)
    assert res.status is Status.SINGULAR_GAIN
    assert res.t_fail == 0.0
    assert "at node 0" in res.message


# ------------------------------------------------------------------ exports
def test_to_xarray(short):
    res = sidt.simulate(short)
    ds = res.to_xarray()
    assert ds["x"].dims == ("time", "node", "dim")
    assert ds["x"].shape == (res.times.size, 5, 1)
    np.testing.assert_array_equal(ds["time"].values, res.times)
    np.testing.assert_array_equal(ds["node"].values, np.arange(5))
    np.testing.assert_array_equal(ds["x"].values, res.states)
    assert ds.attrs["status"] == "success"
    assert ds.attrs["message"] == res.message
    cfg = json.loads(ds.attrs["config"])
    summ = json.loads(ds.attrs["summary"])
    assert cfg["delay"] == {"value": 0.03} and cfg["name"] == "paper-convex"
    assert cfg["simulation"]["method"] == "rk4"
    assert summ["x_star"] == [-1.5] and summ["status"] == "success"
    assert summ["optimality_gap"] == pytest.approx(res.summary()["optimality_gap"])


def test_netcdf_round_trip(short, tmp_path):
    res = sidt.simulate(short)
    path = tmp_path / "run.nc"
    res.to_netcdf(str(path))
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["x"].values, res.states)
        np.testing.assert_array_equal(ds["time"].values, res.times)
        assert ds["x"].dims == ("time", "node", "dim")
        assert ds.attrs["status"] == "success"
        assert json.loads(ds.attrs["summary"])["delay"] == 0.03
        assert json.loads(ds.attrs["config"]) == json.loads(res.to_xarray().attrs["config"])


def test_netcdf_diverged_round_trip(diverged, tmp_path):
    _, res, _ = diverged
    path = tmp_path / "div.nc"
    res.to_netcdf(str(path))
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds.attrs["status"] == "diverged"
        assert json.loads(ds.attrs["summary"])["final_mean"] is None
        np.testing.assert_array_equal(ds["x"].values, res.states)


# ------------------------------------------------------------------ saving
def test_default_save_grid(short):
    res = sidt.simulate(short)
    np.testing.assert_allclose(res.times, np.arange(101) * 0.01, atol=1e-12)


def test_save_every_keeps_final_step(short):
    full = sidt.simulate(short, save_every=1)
    assert full.times.size == 1001
    res = sidt.simulate(short, save_every=7)
    steps = list(range(0, 1001, 7)) + [1000]
    np.testing.assert_allclose(res.times, np.array(steps) * 1e-3, atol=1e-12)
    np.testing.assert_array_equal(res.states, full.states[steps])


def test_save_times(short):
    full = sidt.simulate(short, save_every=1)
    res = sidt.simulate(short, save_times=[0.5, 0.1, 0.1, 1.0, 0.0])
    np.testing.assert_allclose(res.times, [0.0, 0.1, 0.5, 1.0], atol=1e-12)
    np.testing.assert_array_equal(res.states, full.states[[0, 100, 500, 1000]])
    only = sidt.simulate(short, save_times=[0.25])
    np.testing.assert_allclose(only.times, [0.25])
    np.testing.assert_array_equal(only.last_state, full.last_state)  # the run still went on


def test_save_times_off_grid_raises(short):
    with pytest.raises(sidt.ConfigError, match=r"save_times\[1\] = 0.1005 is not on the step grid"):
        sidt.simulate(short, save_times=[0.1, 0.1005])


def test_save_dt_option(short):
    res = sidt.simulate(short.with_(save_dt=0.25))
    np.testing.assert_allclose(res.times, [0.0, 0.25, 0.5, 0.75, 1.0], atol=1e-12)


# ------------------------------------------------------------------ summary metrics
@pytest.mark.parametrize("name", ["paper-convex", "paper-nonconvex"])
def test_summary_metrics_match_definitions(name):
    # recompute every final-window metric from the full (every-step) trajectory
    problem = sidt.scenarios.load(name, delay=0.02, t_end=6.0, final_window=2.0)
    res = sidt.simulate(problem, save_every=1)
    s = res.summary()
    win = res.times >= 4.0 - 1e-12
    X = res.states[win]  # (S, n, 1)
    assert X.shape[0] == 2001
    mean = X.mean(axis=1)
    x_star = problem.optimum.x_star
    assert s["final_mean"] == pytest.approx(mean.mean(axis=0), abs=1e-12)
    assert s["consensus_error"] == pytest.approx(np.max(np.linalg.norm(X - mean[:, None], axis=2)), abs=1e-12)
    assert s["final_spread"] == pytest.approx(np.max(X.max(axis=0) - X.min(axis=0)), abs=1e-12)
    assert s["optimality_gap"] == pytest.approx(np.linalg.norm(mean.mean(axis=0) - x_star), abs=1e-12)
    assert s["ultimate_bound"] == pytest.approx(np.max(np.linalg.norm(X - x_star, axis=2)), abs=1e-12)
    phi = np.array([problem.costs.values(x).sum() for x in X])
    assert s["cost_gap"] == pytest.approx(phi.mean() - problem.optimum.phi_star, abs=1e-10)
    assert s["window_start"] == 4.0 and s["final_window"] == 2.0
    assert s["delay"] == 0.02 and s["scenario"] == name and s["method"] == "rk4"
    np.testing.assert_allclose(res.global_cost()[win], phi, atol=1e-12)


# ------------------------------------------------------------------ timing
_TIMING_SCRIPT = """
import json, sidt
p = sidt.scenarios.load("paper-convex", delay=0.03, t_end=1.0, final_window=0.5)
first, again = sidt.simulate(p), sidt.simulate(p)
batch = sidt.simulate_batch([p, p])
print(json.dumps([[r.compile_time, r.wall_time] for r in (first, again, *batch)]))
"""


def test_compile_time_is_reported_apart_from_the_run():
    """The first call in a process compiles the kernel or loads it from numba's disk cache:
    ``compile_time`` reports that, ``wall_time`` only the run; a second call compiles
    nothing.  (A fresh interpreter, so that its first call is a first call.)"""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _TIMING_SCRIPT], capture_output=True,
                         text=True, check=True, timeout=600)
    (c1, w1), (c2, w2), (cb1, wb1), (cb2, wb2) = json.loads(out.stdout.strip().splitlines()[-1])
    assert c1 > 0.0 and w1 > 0.0
    assert c2 == 0.0 and w2 > 0.0
    # a batch of two shares its call's time; its loop was loaded by the first call's
    assert cb1 == cb2 and wb1 == wb2 > 0.0

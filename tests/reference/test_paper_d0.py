"""Hand-derived d = 0 behaviour of paper-convex.

With d = 0 the drift cancels and the Laplacian and sign terms sum to zero over the nodes,
so the node mean obeys d mean/dt = -(k0/n) sum_i (2 x_i + i) = -0.2 mean - 0.3, with
mean(0) = 0: mean(t) = -1.5 (1 - exp(-0.2 t)).  RK4 applied to this linear scalar ODE has a
relative error ~ (0.2 dt)^4 / 120 per step, far below 1e-10.
"""

import numpy as np
import pytest

import sidt


@pytest.fixture(scope="module")
def result():
    return sidt.simulate(sidt.scenarios.load("paper-convex"))


def test_mean_follows_closed_form(result):
    assert result.status is sidt.Status.SUCCESS
    t = result.times
    assert t[-1] == pytest.approx(60.0)
    mean = result.states[:, :, 0].mean(axis=1)
    np.testing.assert_allclose(mean, -1.5 * (1 - np.exp(-0.2 * t)), rtol=0, atol=1e-10)


def test_x_star_and_summary(result):
    problem = result.problem
    assert problem.optimum.x_star == pytest.approx([-1.5], abs=1e-12)
    assert problem.optimum.phi_star == pytest.approx(5 * 2.25 + 15 * -1.5 + 15, abs=1e-12)
    s = result.summary()
    assert s["status"] == "success"
    assert s["x_star"] == pytest.approx([-1.5], abs=1e-12)
    assert abs(s["final_mean"][0] + 1.5) < 1e-4
    # the window average of -1.5 (1 - exp(-0.2 t)) over [50, 60]
    t = np.linspace(50, 60, 10001)
    assert s["final_mean"][0] == pytest.approx(np.mean(-1.5 * (1 - np.exp(-0.2 * t))), abs=1e-7)
    assert s["consensus_error"] < 1e-2
    assert s["optimality_gap"] < 1e-4
    assert s["final_window"] == 10.0 and s["window_start"] == 50.0


def test_consensus_reached_quickly(result):
    # the sign term (eps = 11 >= 2 n) enforces consensus in finite time: the spread collapses
    # from 10 to the chattering level within a few time units
    spread = np.ptp(result.states[:, :, 0], axis=1)
    assert spread[0] == 10.0
    assert np.all(spread[result.times >= 5.0] < 1e-2)


def test_mean_identity_holds_for_other_methods():
    # the cancellation is per evaluation, so it holds for every method (Euler is exact
    # forward Euler for the mean: mean_{k+1} = mean_k + dt (-0.2 mean_k - 0.3))
    res = sidt.simulate(sidt.scenarios.load("paper-convex", method="euler", t_end=5.0,
                                            final_window=1.0), save_every=1)
    mean = res.states[:, :, 0].mean(axis=1)
    ref = np.empty_like(mean)
    ref[0] = 0.0
    for k in range(mean.size - 1):
        ref[k + 1] = ref[k] + 1e-3 * (-0.2 * ref[k] - 0.3)
    np.testing.assert_allclose(mean, ref, rtol=0, atol=1e-12)

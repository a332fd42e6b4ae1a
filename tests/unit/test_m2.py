"""m = 2: quadratic costs in R^2 converge to the closed-form optimum."""

import numpy as np
import pytest

import sidt

N, M = 4, 2


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    Q = []
    for _ in range(N):
        B = rng.standard_normal((M, M))
        Q.append(B @ B.T + 0.5 * np.eye(M))
    Q = np.array(Q)
    b = rng.standard_normal((N, M))
    x_star = -np.linalg.solve(Q.sum(axis=0), b.sum(axis=0))
    hist = rng.uniform(-3, 3, (N, M))
    net = sidt.Network.from_edges(N, [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)])
    return Q, b, x_star, hist, net


def make(data, plant, delay):
    Q, b, _, hist, net = data
    return sidt.Problem(net, plant, sidt.costs.quadratic(N, Q, b),
                        controller=sidt.SIDT(theta=0.5, eps=10.0, k0=0.1, switch="sat", sigma=0.05),
                        delay=delay, history=hist, t_end=40.0, final_window=5.0)


def test_optimum_closed_form(data):
    Q, b, x_star, *_ = data
    problem = make(data, sidt.plants.single_integrator(N), 0.0)
    opt = problem.optimum
    np.testing.assert_allclose(opt.x_star, x_star, rtol=0, atol=1e-8)
    assert opt.grad_norm < 1e-8
    phi = sum(0.5 * x_star @ Q[i] @ x_star + b[i] @ x_star for i in range(N))
    assert opt.phi_star == pytest.approx(phi, abs=1e-10)
    np.testing.assert_allclose(problem.costs.total_gradient(x_star), 0.0, atol=1e-10)


# measured optimality gaps ~ 8.3e-4 (d = 0) and 8.5e-4 (d = 0.01, paper plant): the offset is
# set by the sat boundary layer (sigma = 0.05), not by the horizon
@pytest.mark.parametrize("plant_name", ["single_integrator", "paper"])
@pytest.mark.parametrize("delay", [0.0, 0.01])
def test_converges_to_optimum(data, plant_name, delay):
    x_star = data[2]
    plant = getattr(sidt.plants, plant_name)(N)
    res = sidt.simulate(make(data, plant, delay))
    assert res.status is sidt.Status.SUCCESS
    assert res.states.shape[1:] == (N, M)
    s = res.summary()
    assert len(s["final_mean"]) == M and len(s["x_star"]) == M
    assert s["optimality_gap"] < 3e-3
    assert s["consensus_error"] < 5e-3
    np.testing.assert_allclose(res.states[-1], np.broadcast_to(x_star, (N, M)), atol=1e-2)
    # starting far away: the run really moved
    assert np.max(np.abs(res.states[0] - x_star)) > 1.0

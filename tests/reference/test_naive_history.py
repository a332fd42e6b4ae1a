""""The delay really delays": sidt's ring buffer against a naive full-history reference.

The reference is pure numpy forward Euler that keeps the whole trajectory in a Python list
and computes the input of step k with our own numpy SIDT law from x[k - K], K = d / dt
(the constant history for k - K < 0).  It also checks control_input against the same law.
"""

import numpy as np
import pytest

import sidt
from tests.helpers import PAPER_B, PAPER_LAPLACIAN, PAPER_X0, adjacency_from_laplacian, control

D = 0.03
DT = 1e-3
T_END = 2.0
GAINS = dict(theta=0.1, eps=11.0, k0=0.1)
A = adjacency_from_laplacian(PAPER_LAPLACIAN)


def paper_law(y, switch="sign", sigma=0.05):
    """u for the paper plant (f = y^2, g = 1) and costs phi_i = y^2 + i y + i."""
    return control(A, y, 2.0 * y + PAPER_B[:, None], y * y, np.ones(len(y)),
                   switch=switch, sigma=sigma, **GAINS)


def naive_euler(history_input, d=D):
    K = round(d / DT)
    steps = round(T_END / DT)
    xs = [PAPER_X0[:, None].copy()]
    for k in range(steps):
        x = xs[k]
        if k - K < 0:
            u = paper_law(xs[0]) if history_input == "feedback" else np.zeros_like(x)
        else:
            u = paper_law(xs[k - K])
        xs.append(x + DT * (x * x + 1.0 * u))
    return np.array(xs)


@pytest.fixture(scope="module")
def problem():
    return sidt.scenarios.load("paper-convex", delay=D, t_end=T_END, final_window=1.0, dt=DT,
                               method="euler", switch="sign")


@pytest.mark.parametrize("d", [D, DT, 2 * DT])  # also the smallest ring buffers, K = 1, 2
@pytest.mark.parametrize("history_input", ["feedback", "zero"])
def test_euler_matches_naive_full_history(problem, history_input, d):
    res = sidt.simulate(problem.with_(history_input=history_input, delay=d), save_every=1)
    assert res.status is sidt.Status.SUCCESS
    ref = naive_euler(history_input, d)
    assert res.states.shape == ref.shape
    err = np.max(np.abs(res.states - ref))
    assert err < 1e-9, f"max abs deviation {err:.3e}"


def test_delay_is_visible(problem):
    # the comparison above is not vacuous: the delayed run differs from the d = 0 run and
    # from the 'zero' run by far more than the tolerance
    fb = naive_euler("feedback")
    zero = naive_euler("zero")
    res0 = sidt.simulate(problem.with_(delay=0.0), save_every=1)
    assert np.max(np.abs(fb - zero)) > 1e-2
    assert np.max(np.abs(res0.states - fb)) > 1e-2


def test_zero_history_input_means_open_loop_until_d(problem):
    # with u = 0 the paper plant is x' = x^2 for t < d: check the first K steps exactly
    res = sidt.simulate(problem.with_(history_input="zero"), save_every=1)
    x = PAPER_X0[:, None].copy()
    for k in range(round(D / DT)):
        x = x + DT * x * x
        np.testing.assert_allclose(res.states[k + 1], x, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("switch", ["sign", "sat"])
def test_control_input_matches_numpy_law(problem, switch):
    rng = np.random.default_rng(1)
    prob = problem.with_(switch=switch, sigma=0.5)
    for scale in (0.1, 1.0, 5.0):  # small scale: many pairs inside the sat boundary layer
        for _ in range(10):
            y = scale * rng.standard_normal((5, 1))
            got = sidt.control_input(prob, y)
            want = paper_law(y, switch=switch, sigma=0.5)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_control_input_m2_sat_uses_euclidean_norm():
    # m = 2: sat divides by the Euclidean norm of the difference vector (not componentwise)
    rng = np.random.default_rng(2)
    n, m = 4, 2
    net = sidt.Network.from_edges(n, [(0, 1, 2.0), (1, 2, 0.5), (2, 3, 1.0), (0, 3, 3.0)])
    Adj = net.adjacency().toarray()
    a = rng.uniform(0.5, 2, n)
    b = rng.standard_normal((n, m))
    for switch in ("sign", "sat"):
        prob = sidt.Problem(net, sidt.plants.linear(n, a=0.3, b=2.0),
                            sidt.costs.quadratic_scalar(n, a=a, b=b, dim=m),
                            controller=sidt.SIDT(theta=0.7, eps=3.0, k0=0.4, switch=switch, sigma=0.8),
                            history=np.zeros((n, m)))
        for _ in range(10):
            y = 0.5 * rng.standard_normal((n, m))
            grads = 2 * a[:, None] * y + b
            want = control(Adj, y, grads, 0.3 * y, np.full(n, 2.0), theta=0.7, eps=3.0, k0=0.4,
                           switch=switch, sigma=0.8)
            np.testing.assert_allclose(sidt.control_input(prob, y), want, rtol=1e-12, atol=1e-12)

"""RK4 with a nonzero delay on the full network law against a method-of-steps solve_ivp.

To compare at high order the closed loop must be smooth: we use the sat switch with a
boundary layer wider than any neighbour difference (sigma = 8, so sat(s) = s / sigma), and
costs whose gradients never vanish on the horizon (b_i = 20 + i, so ||ueta_i|| is smooth).
The reference integrates segment by segment, [k d, (k + 1) d], with DOP853, reading the
delayed state from the previous segment's dense output (our own numpy law).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sidt
from tests.helpers import PAPER_LAPLACIAN, PAPER_X0, adjacency_from_laplacian, control

D = 0.03
T_END = 0.3  # ten delay intervals
GAINS = dict(theta=0.1, eps=11.0, k0=0.1, switch="sat", sigma=8.0)
B = 20.0 + np.arange(1.0, 6.0)
A = adjacency_from_laplacian(PAPER_LAPLACIAN)
PLANTS = {
    # name: (sidt plant, f(x), g)
    "paper": (sidt.plants.paper(5), lambda x: x * x, 1.0),
    "linear": (sidt.plants.linear(5, a=-0.7, b=2.5), lambda x: -0.7 * x, 2.5),
}


def law(y, f, g):
    return control(A, y[:, None], 2 * y[:, None] + B[:, None], f(y[:, None]), np.full(5, g),
                   **GAINS)[:, 0]


def method_of_steps(f, g, history_input):
    segs = []
    u_hist = law(PAPER_X0, f, g) if history_input == "feedback" else np.zeros(5)
    x = PAPER_X0.copy()
    nseg = round(T_END / D)
    for k in range(nseg):
        t0, t1 = k * D, (k + 1) * D
        prev = segs[-1] if segs else None

        def rhs(t, x, prev=prev):
            u = u_hist if prev is None else law(prev.sol(t - D), f, g)
            return f(x) + g * u

        sol = solve_ivp(rhs, (t0, t1), x, method="DOP853", rtol=1e-13, atol=1e-13,
                        dense_output=True)
        assert sol.success
        segs.append(sol)
        x = sol.y[:, -1]

    def evaluate(t):
        t = np.asarray(t)
        k = np.minimum((t / D).astype(int), nseg - 1)
        return np.array([segs[kk].sol(tt) for kk, tt in zip(k, t)])

    return evaluate


@pytest.fixture(scope="module")
def references():
    return {(p, h): method_of_steps(PLANTS[p][1], PLANTS[p][2], h)
            for p in PLANTS for h in ("feedback", "zero")}


def make(plant_name, history_input):
    return sidt.Problem(sidt.Network.from_laplacian(PAPER_LAPLACIAN), PLANTS[plant_name][0],
                        sidt.costs.quadratic_scalar(5, 1.0, B), controller=sidt.SIDT(**GAINS),
                        delay=D, history=PAPER_X0, history_input=history_input,
                        t_end=T_END, final_window=T_END)


def rk4_errors(plant_name, history_input, ref, method="rk4", dts=(3e-3, 1.5e-3, 7.5e-4)):
    errs = []
    for dt in dts:  # d / dt = 10, 20, 40
        res = sidt.simulate(make(plant_name, history_input), dt=dt, method=method, save_every=1)
        assert res.status is sidt.Status.SUCCESS
        errs.append(np.max(np.abs(res.states[:, :, 0] - ref(res.times))))
    return np.array(errs), np.polyfit(np.log(dts), np.log(errs), 1)[0]


# measured (paper plant): errors 4.9e-8, 3.0e-9, 1.9e-10 -> slope 4.01 (linear: 4.00)
@pytest.mark.parametrize("plant_name", list(PLANTS))
def test_rk4_delayed_matches_method_of_steps(references, plant_name):
    errs, slope = rk4_errors(plant_name, "feedback", references[(plant_name, "feedback")])
    assert errs[-1] < 1e-9, errs
    assert 3.5 < slope < 4.6, (slope, errs)


@pytest.mark.parametrize("method, order", [("rk4", 4), ("heun", 2)])
@pytest.mark.parametrize("plant_name", list(PLANTS))
def test_regression_zero_history_input_keeps_the_order(references, plant_name, method, order):
    """Regression (fixed in kernel._run_member: left limit at t = d, no carry across the
    jump, Hermite left derivative f(x(d)) there).  The bug it caught:

    With history_input="zero" the input jumps at t = d from 0 to xi(x(0)).  d = K dt is on
    the grid, so each step sees a smooth right-hand side -- except that in the step
    [d - dt, d] the stage with c = 1 (delayed time exactly 0: ka = 0, tau = 0 after the wrap)
    is given the feedback xi(x(0)) instead of the left limit u = 0.  That adds an O(dt) error
    of exactly dt * b_last * g * xi(x(0)) at t = d (b_last = 1/6 for rk4, 1/2 for heun;
    verified to all printed digits), so rk4 and heun converge with order 1 instead of 4 / 2
    (rk4 errors 3.6e-2, 1.8e-2, 8.9e-3 at dt = 3e-3, 1.5e-3, 7.5e-4 on the paper plant).
    Expected: same order as with history_input="feedback".  (Euler has no c = 1 stage and is
    unaffected; see test_naive_history.)"""
    errs, slope = rk4_errors(plant_name, "zero", references[(plant_name, "zero")], method=method)
    assert slope > order - 0.5, (slope, errs)


@pytest.mark.parametrize("method, order", [("euler", 1), ("heun", 2)])
def test_low_order_delayed_methods_converge(references, method, order):
    ref = references[("paper", "feedback")]
    errs = []
    dts = [3e-3, 1.5e-3, 7.5e-4]
    for dt in dts:
        res = sidt.simulate(make("paper", "feedback"), dt=dt, method=method, save_every=1)
        errs.append(np.max(np.abs(res.states[:, :, 0] - ref(res.times))))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(slope - order) < 0.3, (slope, errs)


def test_reference_premises(references):
    # the premises that make the closed loop smooth hold along the reference
    ref = references[("paper", "feedback")]
    t = np.linspace(0, T_END, 301)
    X = ref(t)
    diffs = np.abs(X[:, :, None] - X[:, None, :])[:, A > 0]
    assert diffs.max() < GAINS["sigma"]
    assert np.all(2 * X + B > 0)
    assert np.ptp(X[-1] - X[0]) > 0.1  # and it moved

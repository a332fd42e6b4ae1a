"""sidt RK4 against scipy's DOP853 on the delay-free paper-convex problem (sat switch).

At d = 0 the closed loop is x_i' = ubar_i(x) (the drift f cancels), which is an ODE that
solve_ivp can integrate to near machine precision.  The right-hand side below is our own
numpy implementation built from the Laplacian matrix, not sidt's compiled law.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sidt
from tests.helpers import PAPER_B, PAPER_LAPLACIAN, PAPER_X0, adjacency_from_laplacian, ubar

T_END = 5.0
# The sat law is only Lipschitz (its derivative jumps where ||x_j - x_i|| crosses sigma, and
# inside the layer the gain eps * wp / sigma is large), so fixed-step RK4 loses its order
# during the transient (t ~ 0.05-0.08, when neighbours enter the boundary layer).  Measured
# max error on the 0.01 save grid: dt = 1e-3: 2.2e-5, 2.5e-4: 1.0e-6, 1.25e-4: 2.6e-7,
# 5e-5: 3.3e-8.  We use dt = 5e-5 for a safe margin under 1e-6.
DT = 5e-5
GAINS = dict(theta=0.1, eps=11.0, k0=0.1, switch="sat", sigma=0.05)


def reference_rhs(A):
    def rhs(t, x):
        y = x.reshape(-1, 1)
        grads = 2.0 * y + PAPER_B[:, None]
        return ubar(A, y, grads, **GAINS).ravel()

    return rhs


@pytest.fixture(scope="module")
def runs():
    problem = sidt.scenarios.load("paper-convex", switch="sat", sigma=0.05, t_end=T_END,
                                  final_window=1.0, dt=DT, method="rk4")
    res = sidt.simulate(problem)
    A = adjacency_from_laplacian(PAPER_LAPLACIAN)
    ref = solve_ivp(reference_rhs(A), (0.0, T_END), PAPER_X0, method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=res.times)
    assert ref.success
    return res, ref


def test_rk4_matches_dop853(runs):
    res, ref = runs
    assert res.status is sidt.Status.SUCCESS
    assert res.times[0] == 0.0 and res.times[-1] == pytest.approx(T_END)
    err = np.max(np.abs(res.states[:, :, 0] - ref.y.T))
    assert err < 1e-6, f"max abs error vs DOP853 = {err:.3e}"


def test_reference_is_nontrivial(runs):
    # guard against a vacuous comparison: the trajectory actually moves a lot on [0, 5]
    # and the nodes get inside the sat boundary layer (so both branches of sat are used)
    res, ref = runs
    assert np.ptp(ref.y[:, 0]) > 1.0
    spread = np.ptp(ref.y[:, -1])
    assert spread < 0.05 < np.ptp(ref.y[:, 0])


def test_default_dt_accurate_after_transient():
    # at the scenario's dt = 1e-3 the kink-crossing error of the transient is damped out:
    # once the network is inside the boundary layer (smooth, contractive), agreement is tight
    problem = sidt.scenarios.load("paper-convex", switch="sat", sigma=0.05, t_end=T_END,
                                  final_window=1.0)
    res = sidt.simulate(problem)
    ref = solve_ivp(reference_rhs(adjacency_from_laplacian(PAPER_LAPLACIAN)), (0.0, T_END),
                    PAPER_X0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=res.times)
    late = res.times >= 1.0
    err_late = np.max(np.abs(res.states[late, :, 0] - ref.y.T[late]))
    err_all = np.max(np.abs(res.states[:, :, 0] - ref.y.T))
    assert err_late < 1e-8
    assert err_all < 1e-4

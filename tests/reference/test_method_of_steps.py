"""Convergence orders on the scalar DDE x' = -a x(t - tau), x = x0 on [-tau, 0].

Expressed with sidt: two nodes, single integrator, phi_i = x^2 (grad 2x), identical
histories.  The nodes stay identical, so the consensus and switch terms vanish exactly and
x' = -k0 * 2 x(t - tau): a = 2 k0.  The exact solution (method of steps) is
x(t) = x0 * sum_{k >= 0, t >= (k - 1) tau} (-a)^k (t - (k - 1) tau)^k / k!.
"""

import math

import numpy as np
import pytest

import sidt

K0 = 0.75
A_COEF = 2 * K0  # a = 1.5
X0 = 1.0
# binary step sizes, so tau / dt and t_end / dt are exact
DTS = [2.0**-k for k in range(3, 8)]  # 1/8 .. 1/128


def exact(t, a, tau, x0):
    t = np.asarray(t, float)
    out = np.zeros_like(t)
    kmax = int(np.floor(t.max() / tau)) + 2
    for k in range(kmax + 1):
        s = t - (k - 1) * tau
        out += np.where(s >= 0, (-a) ** k * np.clip(s, 0, None) ** k / math.factorial(k), 0.0)
    return x0 * out


def make_problem(tau, t_end, method, dt, switch="sign"):
    net = sidt.Network.from_edges(2, [(0, 1)])
    return sidt.Problem(
        net, sidt.plants.single_integrator(2), sidt.costs.quadratic_scalar(2, a=1.0, b=0.0),
        controller=sidt.SIDT(k0=K0, switch=switch), delay=tau, history=[X0, X0],
        t_end=t_end, final_window=t_end, solver=sidt.SolverOptions(method=method, dt=dt),
    )


def errors(tau, t_end, method, dts=DTS):
    errs = []
    for dt in dts:
        res = sidt.simulate(make_problem(tau, t_end, method, dt), save_every=1)
        assert res.status is sidt.Status.SUCCESS
        assert np.array_equal(res.states[:, 0], res.states[:, 1])  # symmetric: nodes identical
        errs.append(np.max(np.abs(res.states[:, 0, 0] - exact(res.times, A_COEF, tau, X0))))
    return np.array(errs)


def slope(dts, errs):
    return np.polyfit(np.log(dts), np.log(errs), 1)[0]


def test_exact_solution_solves_dde():
    # sanity of the reference itself: x' = -a x(t - tau) by finite differences off the
    # breaking points, and continuity at the breaking points
    tau = 1.0
    t = np.linspace(0.013, 2.987, 200)
    hh = 1e-6
    dx = (exact(t + hh, A_COEF, tau, X0) - exact(t - hh, A_COEF, tau, X0)) / (2 * hh)
    np.testing.assert_allclose(dx, -A_COEF * exact(t - tau, A_COEF, tau, X0), atol=1e-6)
    assert exact([-0.5, 0.0], A_COEF, tau, X0).tolist() == [X0, X0]


def test_symmetric_network_reduces_to_scalar_dde():
    # also with the sat switch: identical nodes, zero differences, the terms vanish exactly
    res = sidt.simulate(make_problem(1.0, 3.0, "rk4", 1 / 64, switch="sat"), save_every=1)
    err = np.max(np.abs(res.states[:, 0, 0] - exact(res.times, A_COEF, 1.0, X0)))
    assert err < 1e-8


def test_rk4_exact_for_piecewise_cubic_solution():
    # On [0, 3 tau] the exact solution is a piecewise polynomial of degree <= 3 with its
    # breaking points on the grid: RK4 (exact for cubics) with cubic Hermite interpolation of
    # the past (exact for cubics, using the history's left derivative 0 at s = 0 and the
    # solution's right derivative -a x0) must reproduce it to rounding error.  A wrong
    # derivative at the history end or a linear interpolation would show up here.
    # (tau, dt): K = tau / dt = 8, 32, and the smallest ring buffers K = 1 and K = 2
    for tau, dt in ((1.0, 1 / 8), (1.0, 1 / 32), (1 / 8, 1 / 8), (1 / 32, 1 / 64)):
        res = sidt.simulate(make_problem(tau, 3 * tau, "rk4", dt), save_every=1)
        err = np.max(np.abs(res.states[:, 0, 0] - exact(res.times, A_COEF, tau, X0)))
        assert err < 1e-13, (tau, dt, err)


# On [0, 3 tau] RK4 is exact (previous test), so the orders are measured on [0, 5 tau],
# where the solution is a degree-5 polynomial piecewise.
# Measured slopes (tau = 1, dt = 1/8 .. 1/128): euler 1.01, heun 2.00, rk4 4.00.
@pytest.mark.parametrize("method, order", [("euler", 1), ("heun", 2), ("rk4", 4)])
def test_convergence_order_tau_on_grid(method, order):
    tau = 1.0  # a multiple of every dt in DTS
    errs = errors(tau, 5 * tau, method)
    assert np.all(np.diff(errs) < 0), errs
    p = slope(DTS, errs)
    assert abs(p - order) < 0.3, f"{method}: slope {p:.3f}, errors {errs}"


# tau = 1.1 is not a multiple of any dt in DTS (tau / dt = 8.8, 17.6, 35.2, 70.4, 140.8).
# The breaking point t = tau then falls inside a step, where the integrand x(t - tau) has a
# kink (x' jumps at 0 from 0 to -a x0): one O(h^2) local error, so the global order is
# capped at 2 (see sidt.integrators).  Measured slopes: euler ~1.0, heun ~2.0, rk4 ~2.0.
@pytest.mark.parametrize("method, lo, hi", [("euler", 0.8, 1.3), ("heun", 1.7, 2.4),
                                             ("rk4", 1.7, 2.6)])
def test_convergence_order_tau_off_grid(method, lo, hi):
    tau = 1.1
    errs = errors(tau, 3.5, method)
    p = slope(DTS, errs)
    assert lo < p < hi, f"{method}: slope {p:.3f}, errors {errs}"
    assert errs[-1] < errs[0] / 2 ** (len(DTS) - 1) * 1.5  # at least first order overall


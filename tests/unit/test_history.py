"""Initial histories: constant / array / callable / samples, and their use by the solver."""

import numpy as np
import pytest

import sidt

TAU = 0.5
A_COEF = 1.5  # a = 2 k0


def scalar_dde(history, method="rk4", dt=1 / 64, t_end=TAU):
    """x' = -a x(t - tau) on two identical nodes (see tests/reference/test_method_of_steps)."""
    return sidt.Problem(sidt.Network.from_edges(2, [(0, 1)]), sidt.plants.single_integrator(2),
                        sidt.costs.quadratic_scalar(2, 1.0, 0.0), controller=sidt.SIDT(k0=A_COEF / 2),
                        delay=TAU, history=history, t_end=t_end, final_window=t_end,
                        solver=sidt.SolverOptions(method=method, dt=dt))


def exp_exact_first_interval(t):
    # history x(s) = exp(s): on [0, tau], x(t) = 1 - a (exp(t - tau) - exp(-tau))
    return 1.0 - A_COEF * (np.exp(t - TAU) - np.exp(-TAU))


def exp_hist(s):
    return np.full((2, 1), np.exp(s))


@pytest.fixture(scope="module")
def paper():
    return sidt.scenarios.load("paper-convex", delay=0.03, t_end=1.0, final_window=0.5)


def test_constant_forms_agree(paper):
    x0 = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
    ref = sidt.simulate(paper.with_(history=sidt.History.constant(x0)))
    for h in (x0, x0[:, None], x0.tolist(), lambda s: x0[:, None],
              sidt.History.from_function(lambda s: x0, derivative=lambda s: np.zeros(5)),
              sidt.History.from_samples([-1.0, 0.0], [x0, x0])):
        res = sidt.simulate(paper.with_(history=h))
        np.testing.assert_allclose(res.states, ref.states, rtol=0, atol=1e-12)


def test_scalar_history_broadcasts(paper):
    res = sidt.simulate(paper.with_(history=2.0), save_times=[0.0])
    np.testing.assert_array_equal(res.states[0], np.full((5, 1), 2.0))


@pytest.mark.parametrize("with_derivative", [True, False])
def test_function_history_rk4(with_derivative):
    deriv = exp_hist if with_derivative else None
    res = sidt.simulate(scalar_dde(sidt.History.from_function(exp_hist, deriv)), save_every=1)
    err = np.max(np.abs(res.states[:, 0, 0] - exp_exact_first_interval(res.times)))
    # Hermite interpolation of exp on h = 1/64: ~ h^4 / 384 * e^0 ~ 1.5e-10
    assert err < (1e-9 if with_derivative else 1e-7)


def test_function_history_order():
    errs = []
    dts = [1 / 8, 1 / 16, 1 / 32]
    for dt in dts:
        res = sidt.simulate(scalar_dde(sidt.History.from_function(exp_hist, exp_hist), dt=dt),
                            save_every=1)
        errs.append(np.max(np.abs(res.states[:, 0, 0] - exp_exact_first_interval(res.times))))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 3.6 < slope < 4.5, errs


def test_samples_history_spline():
    ts = np.linspace(-TAU - 0.1, 0.0, 61)
    vals = np.exp(ts)[:, None, None] * np.ones((1, 2, 1))
    res = sidt.simulate(scalar_dde(sidt.History.from_samples(ts, vals)), save_every=1)
    err = np.max(np.abs(res.states[:, 0, 0] - exp_exact_first_interval(res.times)))
    assert err < 1e-6


def test_samples_must_end_at_zero_and_increase():
    with pytest.raises(sidt.ConfigError, match="must end at s = 0"):
        sidt.History.from_samples([-1.0, -0.5], [[0, 0], [0, 0]])
    with pytest.raises(sidt.ConfigError, match="strictly increasing"):
        sidt.History.from_samples([-1.0, -1.0, 0.0], [[0, 0]] * 3)


def test_samples_too_short_raise(paper):
    h = sidt.History.from_samples([-0.01, 0.0], [np.zeros(5), np.zeros(5)])
    with pytest.raises(sidt.ConfigError, match="history samples start at s = -0.01"):
        sidt.simulate(paper.with_(history=h))


def test_regression_samples_covering_exactly_minus_d_to_0_are_accepted(paper):
    """Regression (fixed) (src/sidt/history.py, History.on_grid; called from simulate.simulate with
    count = K + 2): the grid always includes s = -(K + 1) dt, one step *before* -d, even when
    d = K dt exactly (frac = 0, where that point is never read).  So samples covering exactly
    [-d, 0] -- what History.from_samples documents -- are rejected with
    "history samples start at s = -0.03 but the delay needs them from s = -0.031".
    Expected: the run succeeds (and equals the constant history run)."""
    x0 = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
    ts = np.linspace(-0.03, 0.0, 4)
    h = sidt.History.from_samples(ts, np.tile(x0, (4, 1)))
    res = sidt.simulate(paper.with_(history=h))
    ref = sidt.simulate(paper.with_(history=x0))
    np.testing.assert_allclose(res.states, ref.states, atol=1e-12)


def test_regression_single_sample_history_at_zero_delay(paper):
    """Regression (fixed) (same cause as above): with d = 0 only x(0) is needed, but a one-sample
    history ``from_samples([0.0], [x0])`` is rejected ("... needs them from s = -0.001")."""
    x0 = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
    p0 = paper.with_(delay=0.0)
    res = sidt.simulate(p0.with_(history=sidt.History.from_samples([0.0], [x0])))
    ref = sidt.simulate(p0.with_(history=x0))
    np.testing.assert_array_equal(res.states, ref.states)

"""kinks = "locate": steps split where the SIDT law is not smooth.

The sat law has a corner where a pair crosses the boundary layer ||x_j - x_i|| = sigma; a
fixed step over it loses the method's order (RK4 falls to ~2 on the paper example).
Locating the corners in the stored past and splitting the step there restores it.  The
reference is the same scheme at a much finer step (its own error is checked against a
second fine run)."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.errors import ConfigError
from tests.user_model import paper_costs, paper_plant

TS = np.round(np.arange(0.0, 3.0001, 0.1), 6)


@pytest.fixture(scope="module")
def sat_problem():
    return sidt.scenarios.load("paper-convex", delay=0.05, switch="sat", sigma=0.05, t_end=3.0,
                               final_window=0.5)


@pytest.fixture(scope="module")
def reference(sat_problem):
    """The general kernel's global splits at a fine step (the fast kernel's per-node splits
    are judged against it, an independent implementation of the same scheme)."""
    a = sidt.simulate(sat_problem, dt=1e-4, save_times=TS, kinks="locate", kernel="general")
    b = sidt.simulate(sat_problem, dt=2e-4, save_times=TS, kinks="locate", kernel="general")
    return a.states, np.abs(a.states - b.states).max()


def _err(p, dt, kinks, ref, kernel="auto"):
    r = sidt.simulate(p, dt=dt, save_times=TS, kinks=kinks, kernel=kernel)
    return np.abs(r.states - ref).max()


@pytest.mark.parametrize("kernel", ["fast", "general"])
def test_locate_restores_rk4_accuracy_through_the_boundary_layer(sat_problem, reference, kernel):
    """Both kernels: the fast one splits each node's step at its own corners, the general
    one the whole network's step at every corner."""
    ref, ref_err = reference
    step = [_err(sat_problem, dt, "step", ref, kernel) for dt in (2e-3, 1e-3)]
    loc = [_err(sat_problem, dt, "locate", ref, kernel) for dt in (2e-3, 1e-3)]
    assert ref_err < loc[1] / 4                       # the reference is good enough to judge
    assert loc[0] < step[0] / 30 and loc[1] < step[1] / 30
    assert loc[0] / loc[1] > 4.0                      # better than second order (step: ~2-6)
    assert step[1] > 1e-4                             # the order reduction is real


@pytest.mark.parametrize("kernel", ["fast", "general"])
def test_without_kinks_locate_changes_nothing(sat_problem, kernel):
    """gradient-consensus (eps = 0) has no corner, and d = 0 has no stored interval to
    search: no step is split."""
    p = sat_problem.with_(controller=sidt.controllers.GradientConsensus())
    a = sidt.simulate(p, dt=1e-3, kinks="step", kernel=kernel)
    b = sidt.simulate(p, dt=1e-3, kinks="locate", kernel=kernel)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.metrics == b.metrics
    if kernel == "general":
        q = sat_problem.with_(delay=0.0)
        a = sidt.simulate(q, dt=1e-3, kinks="step", kernel=kernel)
        b = sidt.simulate(q, dt=1e-3, kinks="locate", kernel=kernel)
        np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize("switch,costs", [("sat", "convex"), ("sat", "nonconvex"),
                                          ("sign", "convex")])
def test_per_node_splits_agree_with_global_splits(sat_problem, switch, costs):
    """Fast (per node) and general (global) located splits integrate the same pieces of
    the law: at a fine step they agree to truncation error; the frac != 0 delay puts the
    delayed interval across two stored intervals."""
    p = sat_problem.with_(switch=switch, delay=0.0503)
    if costs == "nonconvex":
        p = p.with_(costs=sidt.scenarios.load("paper-nonconvex").costs)
    a = sidt.simulate(p, dt=5e-4, save_times=TS, kinks="locate", kernel="fast")
    b = sidt.simulate(p, dt=5e-4, save_times=TS, kinks="locate", kernel="general")
    tol = 1e-6 if switch == "sat" else 5e-2  # sign: the law chatters (switches every few steps)
    assert np.abs(a.states - b.states).max() < tol
    rel = 1e-5 if switch == "sat" else 1e-3
    assert a.metrics["control_effort"] == pytest.approx(b.metrics["control_effort"], rel=rel)


@pytest.mark.parametrize("kernel", ["fast", "general"])
@pytest.mark.parametrize("method", ["euler", "heun"])
def test_locate_with_low_order_methods_converges_to_the_same_solution(sat_problem, reference,
                                                                      method, kernel):
    ref, _ = reference
    e1 = _err(sat_problem.with_(method=method), 1e-3, "locate", ref, kernel)
    e2 = _err(sat_problem.with_(method=method), 5e-4, "locate", ref, kernel)
    order = {"euler": 1, "heun": 2}[method]
    assert e1 / e2 > 2 ** order * 0.8


def test_sign_switch_and_user_costs_run(sat_problem):
    """Sign switches are located as jumps; user-callable plants and costs go through the
    same code."""
    r = sidt.simulate(sat_problem.with_(switch="sign"), kinks="locate")
    assert r.success
    user = sat_problem.with_(plant=paper_plant(), costs=paper_costs())  # tests/user_model.py
    a = sidt.simulate(user, dt=1e-3, kinks="locate")
    b = sidt.simulate(sat_problem, dt=1e-3, kinks="locate", kernel="general")
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)


def test_kinks_option_validation_and_config(tmp_path):
    with pytest.raises(ConfigError, match="solver.kinks"):
        sidt.SolverOptions(kinks="nope")
    text = sidt.scenarios.path_of("paper-convex").read_text()
    assert "[simulation]" in text
    src = tmp_path / "k.toml"
    src.write_text(text.replace("[simulation]", "[simulation]\nkinks = \"locate\"", 1))
    assert sidt.config.load_toml(src).solver.kinks == "locate"
    p = sidt.scenarios.load("paper-convex")
    assert p.with_(kinks="locate").solver.kinks == "locate"
    q = p.with_(t_end=1.0, final_window=0.5, delay=0.03)
    assert sidt.simulate(q, kinks="locate", kernel="fast").success
    with pytest.raises(ConfigError, match="delay models"):
        sidt.simulate(q.with_(delay_model=sidt.delays.TimeVaryingDelay.periodic(0.03, 0.01, 1.0)),
                      kinks="locate")
    with pytest.raises(ConfigError, match="per-edge"):
        sidt.simulate(q.with_(delay=0.0, actuator_delays=np.full(5, 0.03)), kinks="locate")


# ------------------------------------------------- a crossing undone within one step
_S, _R = -0.055, 0.002  # the pair dips into the layer around s = _S, to depth _R
_TH_, _EPS_, _K0_, _SIG_ = 0.1, 11.0, 0.1, 0.05


def _dip(s):
    """x_1 - x_0 on the history: sigma - _R + 400 (s - _S)^2, inside the boundary layer
    only on (_S - w, _S + w), w = sqrt(_R / 400) ~ 0.0022: one grid interval of h = 0.01
    holds both crossings, and its ends (0.058) are outside."""
    return _SIG_ - _R + 400.0 * (s - _S) ** 2


def _ubar(s):
    """The SIDT law of both nodes at history time s (x_0 = 0, x_1 = _dip; costs
    x^2 + x, so grad phi_i = 2 x_i + 1 > 0)."""
    dk = _dip(s)
    nu0, nu1 = _K0_ * 1.0, _K0_ * (2.0 * dk + 1.0)
    sat = dk / max(_SIG_, abs(dk))
    u0 = _TH_ * dk + _EPS_ * (nu0 + nu1) * sat - _K0_ * 1.0
    u1 = -_TH_ * dk - _EPS_ * (nu0 + nu1) * sat - _K0_ * (2.0 * dk + 1.0)
    return np.array([u0, u1])


@pytest.mark.parametrize("kernel", ["fast", "general"])
def test_a_pair_dipping_into_the_layer_within_one_step_is_located(kernel):
    """Both crossings of the boundary layer inside one step: the signs at the delayed
    interval's ends agree, so only the midpoint sample sees them.  Single integrators (the
    paper's plant with c = 0: f = 0, g = 1, and no loop copy of its own to compile) on
    [0, d] read only the history, so x(d) = x(0) + the integral of the law: exact by
    quadrature with the crossings as breakpoints.  RK4 on x' = u(t - d) is Simpson's rule
    on each substep; with the corners located the substeps are the pieces, and the law is
    quadratic in s outside the layer (Simpson exact) and quartic inside, so the error is
    exactly Simpson's on the inner piece, (2w)^5 / 2880 * u."""
    from scipy.integrate import quad

    d, h = 0.1, 0.01
    hist = sidt.History.from_function(
        lambda s: np.array([[0.0], [_dip(s)]]),
        derivative=lambda s: np.array([[0.0], [800.0 * (s - _S)]]))
    net = sidt.Network.from_edges(2, [(0, 1)])
    p = sidt.Problem(net, sidt.plants.paper(2, coefficient=0.0),
                     sidt.costs.quadratic_scalar(2, 1.0, 1.0),
                     sidt.SIDT(theta=_TH_, eps=_EPS_, k0=_K0_, switch="sat", sigma=_SIG_),
                     delay=d, history=hist, t_end=d, final_window=d)
    w = np.sqrt(_R / 400.0)
    exact = np.array([0.0, _dip(0.0)]) + np.array(
        [quad(lambda s: _ubar(s)[k], -d, 0.0, points=[_S - w, _S + w], epsabs=1e-14,
              epsrel=1e-14, limit=200)[0] for k in range(2)])
    located = sidt.simulate(p, method="rk4", dt=h, kinks="locate", kernel=kernel)
    stepped = sidt.simulate(p, method="rk4", dt=h, kinks="step", kernel=kernel)
    # inside the layer u_0 = theta dk + eps k0 (2 + 2 dk) dk / sigma - k0, dk = _dip(s):
    # its s^4 coefficient is eps k0 2 400^2 / sigma; u_1's is minus that
    d4 = _EPS_ * _K0_ * 2.0 * 400.0 ** 2 * 24.0 / _SIG_
    simpson = np.array([1.0, -1.0]) * (2 * w) ** 5 / 2880.0 * d4  # ~1.05e-7
    err_loc = located.last_state[:, 0] - exact
    err_step = np.abs(stepped.last_state[:, 0] - exact).max()
    assert err_step > 1e-4  # the crossings stepped over (the ends' signs alone miss them)
    np.testing.assert_allclose(err_loc, simpson, rtol=1e-4, atol=1e-13)

"""Per-node actuator and per-edge communication delays."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import sidt
from tests.user_model import paper_costs, paper_plant, user_plant


@pytest.fixture(scope="module")
def base():
    return sidt.scenarios.load("paper-convex", t_end=5.0, final_window=1.0)


@pytest.mark.parametrize("method", ["euler", "heun", "rk4"])
@pytest.mark.parametrize("d", [0.03, 0.0305])
def test_equal_actuator_delays_and_no_edge_delay_are_the_input_delay(base, method, d):
    """The models coincide exactly when every d_i = d and every tau_ij = 0 (own and
    neighbour states, gradients and f all read at t - d)."""
    # kernel="general": the uniform-delay side must not run on the fast kernel here, or a
    # regression of the general kernel's input-delay path would go unseen
    a = sidt.simulate(base.with_(delay=d), method=method, kernel="general")
    b = sidt.simulate(base.with_(actuator_delays=np.full(5, d)), method=method)
    np.testing.assert_array_equal(a.states, b.states)
    for sw in ("sat",):
        a = sidt.simulate(base.with_(delay=d, switch=sw), method=method, kernel="general")
        b = sidt.simulate(base.with_(actuator_delays=np.full(5, d), switch=sw), method=method)
        np.testing.assert_array_equal(a.states, b.states)


def test_edge_delays_alone_are_not_an_input_delay(base):
    """With d_i = 0 and tau_ij = d the own state and f_i are fresh: different dynamics."""
    a = sidt.simulate(base.with_(delay=0.03))
    b = sidt.simulate(base.with_(edge_delays=0.03))
    assert b.summary()["delay"] == 0.03
    assert np.abs(a.states - b.states).max() > 1e-3


def test_neighbour_values_are_read_with_the_edge_delay(base):
    """Naive reference: Euler, 2 nodes, tau_01 = 2 dt and tau_10 = 5 dt, own states fresh;
    each step u_i uses x_i(t) and x_j(t - tau_ij) from the full history."""
    net = sidt.Network.from_edges(2, [(0, 1)])
    costs = sidt.costs.quadratic_scalar(2, 1.0, [1.0, -1.0])
    ctrl = sidt.SIDT(theta=0.5, eps=2.0, k0=0.3)
    h = 1e-3
    tau = sp.csr_matrix(np.array([[0, 2 * h], [5 * h, 0]]))
    # (single integrators: the paper's plant with c = 0, f = 0 and g = 1; no loop copy of its own)
    p = sidt.Problem(net, sidt.plants.paper(2, coefficient=0.0), costs, ctrl, edge_delays=tau,
                     history=[1.0, -0.5], t_end=0.05, final_window=0.01,
                     solver=sidt.SolverOptions(method="euler", dt=h))
    r = sidt.simulate(p, save_every=1)
    xs = [np.array([1.0, -0.5])]
    lag = {(0, 1): 2, (1, 0): 5}
    b = np.array([1.0, -1.0])
    for k in range(50):
        x = xs[-1]
        u = np.empty(2)
        for i, j in ((0, 1), (1, 0)):
            yj = xs[max(0, k - lag[(i, j)])][j]
            ui = -0.3 * (2 * x[i] + b[i])
            uj = -0.3 * (2 * yj + b[j])
            diff = yj - x[i]
            u[i] = ui + 0.5 * diff + 2.0 * (abs(ui) + abs(uj)) * np.sign(diff)
        xs.append(x + h * u)
    np.testing.assert_allclose(r.states[:, :, 0], np.array(xs), atol=1e-13)


def test_validation_and_config(base, tmp_path):
    with pytest.raises(sidt.ConfigError, match="replace the input delay"):
        base.with_(delay=0.02, actuator_delays=np.full(5, 0.01))
    with pytest.raises(sidt.ConfigError, match="one per node"):
        base.with_(actuator_delays=[0.01, 0.02])
    with pytest.raises(sidt.ConfigError, match="below dt"):
        sidt.simulate(base.with_(edge_delays=0.0005))
    src = sidt.scenarios.path_of("paper-convex").read_text()
    f = tmp_path / "h.toml"
    f.write_text(src.replace("[delay]\nvalue = 0.0",
                             "[delay]\nactuator = [0.01, 0.02, 0.03, 0.04, 0.05]\nedge = [[0, 1, 0.01]]"))
    p = sidt.scenarios.load(str(f))
    assert p.delay == pytest.approx(0.05) and p.actuator_delays[4] == 0.05   # max d_i + tau_ij
    net = p.network
    e01 = [e for e in range(net.indptr[0], net.indptr[1]) if net.indices[e] == 1][0]
    assert p.edge_delays[e01] == 0.01 and p.edge_delays.sum() == pytest.approx(0.01)
    assert sidt.simulate(p.with_(t_end=2.0, final_window=1.0)).success


def test_regression_user_plant_with_per_node_delays_uses_the_user_functions(base):
    """The per-node-delay law used to keep the built-in hooks in a user-callable kernel
    copy (it was missing from the specialised functions): a user plant equal to the
    paper's, but with a different coefficient, must change the run."""
    delays = np.array([0.01, 0.02, 0.03, 0.02, 0.01])
    builtin = sidt.simulate(base.with_(actuator_delays=delays))
    user = base.with_(costs=paper_costs(), actuator_delays=delays)
    r_same = sidt.simulate(user.with_(plant=paper_plant()))
    np.testing.assert_allclose(r_same.states, builtin.states, rtol=0, atol=1e-12)
    other = user_plant(np.tile([0.5, 1.0, 0.0], (5, 1)))
    r_other = sidt.simulate(user.with_(plant=other))
    # feedback linearisation cancels f at the delayed state only: a different f shows
    assert np.abs(r_other.states - builtin.states).max() > 1e-4


@pytest.mark.parametrize("method", ["euler", "heun", "rk4"])
def test_zero_history_input_with_equal_per_node_delays_is_the_input_delay(base, method):
    """The zero history input switches u_i on at t = d_i: a right-end stage landing on
    t = d_i takes the left limit, and Hermite reads use the left derivative there — exactly
    what the uniform-delay kernel does, so equal per-node delays reproduce it bit for bit
    (before this, RK4 fell to first order at t = d_i)."""
    a = sidt.simulate(base.with_(delay=0.03, history_input="zero"), method=method,
                      kernel="general")
    b = sidt.simulate(base.with_(actuator_delays=np.full(5, 0.03), history_input="zero"),
                      method=method)
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize("controller", [sidt.controllers.PIConsensus(alpha=0.8),
                                        sidt.controllers.ZeroGradientSum(gamma=2.0)])
@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_baselines_with_equal_per_node_delays_are_the_input_delay(base, controller, method):
    """pi-consensus (its z read with the same delays as x) and zero-gradient-sum under
    per-node delays: equal d_i and no edge delay reproduce the input-delay run bit for bit,
    and edge delays change the run."""
    p = base.with_(controller=controller)
    a = sidt.simulate(p.with_(delay=0.0305), method=method)
    b = sidt.simulate(p.with_(actuator_delays=np.full(5, 0.0305)), method=method)
    np.testing.assert_array_equal(a.states, b.states)
    c = sidt.simulate(p.with_(actuator_delays=np.full(5, 0.0305), edge_delays=0.02), method=method)
    assert np.abs(c.states - a.states).max() > 1e-6


def test_predictor_rejects_per_node_delays(base):
    with pytest.raises(sidt.ConfigError, match="sidt-predictor"):
        sidt.simulate(base.with_(controller=sidt.controllers.SIDTPredictor(),
                                 actuator_delays=np.full(5, 0.02)))

"""pi-consensus (Wang & Elia; Gharesifard & Cortes): known behaviour at d = 0 and an
independent full-history reference with the input delay."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sidt
from sidt.controllers import PIConsensus
from sidt.errors import ConfigError

B = np.arange(1.0, 6.0)  # paper-convex: phi_i = x^2 + i x + i


@pytest.fixture(scope="module")
def base():
    return sidt.scenarios.load("paper-convex", t_end=20.0, final_window=5.0)


def test_d0_matches_the_augmented_ode(base):
    """At d = 0 the feedback linearisation makes x' = v exactly, so the closed loop is the
    published single-integrator system x' = -k0 grad phi - alpha L x - L z, z' = beta L x."""
    c = PIConsensus(alpha=0.7, beta=1.3, k0=0.5)
    r = sidt.simulate(base.with_(controller=c), save_every=100)
    L = base.network.laplacian().toarray()

    def rhs(t, w):
        x, z = w[:5], w[5:]
        return np.concatenate([-0.5 * (2 * x + B) - 0.7 * L @ x - L @ z, 1.3 * L @ x])

    w0 = np.concatenate([[-5.0, -2.5, 0.0, 2.5, 5.0], np.zeros(5)])
    sol = solve_ivp(rhs, (0, 20), w0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=r.times)
    err = np.abs(sol.y[:5].T - r.states[:, :, 0]).max()
    assert err < 1e-8
    assert np.abs(sol.y[:5, -1] - sol.y[:5, 0]).max() > 1  # the states moved


def test_d0_converges_to_x_star_without_bias(base):
    """The integral state removes gradient-consensus's bias: consensus at x* = -1.5."""
    r = sidt.simulate(base.with_(controller=PIConsensus(), t_end=150.0, final_window=5.0))
    s = r.summary()
    assert s["optimality_gap"] < 1e-6 and s["consensus_error"] < 1e-4
    np.testing.assert_allclose(r.last_state.ravel(), -1.5, atol=1e-4)


def _naive_euler(base, c, d, h, nsteps):
    """Euler with the whole past stored: x_{k+1} = x_k + h (f(x_k) + g u_{k-K}),
    u from x_{k-K}, z_{k-K} (history before 0, z = 0 there), z_{k+1} = z_k + h beta L x_k."""
    K = round(d / h)
    L = base.network.laplacian().toarray()
    xs = [np.array([-5.0, -2.5, 0.0, 2.5, 5.0])]
    zs = [np.zeros(5)]
    for k in range(nsteps):
        kk = k - K
        y = xs[kk] if kk >= 0 else xs[0]
        z = zs[kk] if kk >= 0 else np.zeros(5)
        v = -c.k0 * (2 * y + B) - c.alpha * L @ y - L @ z
        u = v - y * y  # paper plant: f = x^2, g = 1
        x = xs[k]
        xs.append(x + h * (x * x + u))
        zs.append(zs[k] + h * c.beta * L @ x)
    return np.array(xs)


@pytest.mark.parametrize("d", [0.02, 0.05])
def test_delayed_euler_matches_naive_full_history(base, d):
    c = PIConsensus(alpha=1.0, beta=0.8, k0=0.3)
    p = base.with_(controller=c, delay=d, t_end=2.0, final_window=0.5)
    r = sidt.simulate(p, method="euler", dt=1e-3, save_every=1)
    ref = _naive_euler(base, c, d, 1e-3, 2000)
    np.testing.assert_allclose(r.states[:, :, 0], ref, rtol=0, atol=1e-11)


def test_rk4_interpolates_the_controller_state_off_the_grid(base):
    """d off the grid: the delayed z is read by Hermite interpolation like x.  RK4 at dt and
    dt/2 agree to fourth order (error ratio ~16, allowing for the t = d breaking point)."""
    p = base.with_(controller=PIConsensus(), delay=0.0337, t_end=3.0, final_window=0.5)
    runs = [sidt.simulate(p, method="rk4", dt=h, save_times=[3.0]).last_state for h in
            (4e-3, 2e-3, 1e-3)]
    fine = sidt.simulate(p, method="rk4", dt=2.5e-4, save_times=[3.0]).last_state
    e = [np.abs(x - fine).max() for x in runs]
    assert e[0] / e[1] > 3.5 and e[1] / e[2] > 3.5  # at least second order


def test_batched_pi_members_equal_single_runs(base):
    ps = [base.with_(controller=PIConsensus(alpha=a), delay=d) for a, d in ((1.0, 0.0),
                                                                           (0.5, 0.03), (2.0, 0.05))]
    batch = sidt.simulate_batch(ps)
    for p, rb in zip(ps, batch):
        rs = sidt.simulate(p)
        np.testing.assert_array_equal(rb.states, rs.states)


def test_by_name_config_and_validation(base, tmp_path):
    c = sidt.controllers.make("pi-consensus", alpha=2.0)
    assert c == PIConsensus(alpha=2.0) and c.to_dict()["kind"] == "pi-consensus"
    with pytest.raises(ConfigError, match="alpha"):
        PIConsensus(alpha=0.0)
    src = tmp_path / "pi.toml"
    text = sidt.scenarios.path_of("paper-convex").read_text()
    src.write_text(re.sub(r"\[controller\][^\[]*", '[controller]\nkind = "pi-consensus"\nalpha = 1.5\n\n',
                          text))
    prob = sidt.config.load_toml(src)
    assert prob.controller == PIConsensus(alpha=1.5)

"""sidt-predictor (predictor feedback): an independent full-history reference, what the
prediction buys, its order, and its validation."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.controllers import SIDTPredictor
from sidt.errors import ConfigError
from tests.helpers import PAPER_B, PAPER_X0, adjacency_from_laplacian, control


@pytest.fixture(scope="module")
def base():
    return sidt.scenarios.load("paper-convex", t_end=10.0, final_window=2.0)


def _naive_euler(base, d, h, nsteps, history_input, **gains):
    """Euler, whole past stored.  x_{k+1} = x_k + h (x_k^2 + xi_k), xi_k = law(xhat_k),
    xhat_k = Euler from x_{k-K} over K steps with the applied inputs xi_{k-K..k-1}
    (zero before t = 0); zero history input: xi_k = 0 for k < K."""
    K = round(d / h)
    A = adjacency_from_laplacian(base.network.laplacian().toarray())
    xs = [PAPER_X0.copy()]
    xi = []
    for k in range(nsteps):
        y = xs[k - K] if k >= K else PAPER_X0
        if history_input == "zero" and k < K:
            u = np.zeros(5)
        else:
            xh = y.copy()
            for l in range(K):
                s = k - K + l
                xh = xh + h * (xh * xh + (xi[s] if s >= 0 else 0.0))
            u = control(A, xh[:, None], (2 * xh + PAPER_B)[:, None], (xh * xh)[:, None],
                        np.ones(5), **gains)[:, 0]
        xi.append(u)
        x = xs[k]
        xs.append(x + h * (x * x + u))
    return np.array(xs)


@pytest.mark.parametrize("history_input", ["feedback", "zero"])
def test_euler_matches_naive_full_history(base, history_input):
    gains = dict(theta=0.1, eps=11.0, k0=0.1, switch="sat", sigma=0.5)
    p = base.with_(controller=SIDTPredictor(**gains), delay=0.02, history_input=history_input,
                   t_end=1.0, final_window=0.5)
    r = sidt.simulate(p, method="euler", dt=1e-3, save_every=1)
    ref = _naive_euler(base, 0.02, 1e-3, 1000, history_input, **gains)
    np.testing.assert_allclose(r.states[:, :, 0], ref, rtol=0, atol=1e-11)


@pytest.mark.parametrize("method", ["euler", "heun", "rk4"])
@pytest.mark.parametrize("history_input", ["feedback", "zero"])
def test_after_d_it_is_the_delay_free_loop(base, method, history_input):
    """With an exact model, xhat(t) = x(t) once t >= d: from t = d on the loop is the
    delay-free SIDT loop started at x(d), bit for bit."""
    p = base.with_(t_end=5.0, final_window=1.0)
    q = p.with_(controller=SIDTPredictor(), delay=0.05, history_input=history_input)
    r = sidt.simulate(q, method=method, save_every=10)
    i0 = int(np.searchsorted(r.times, 0.05 - 1e-12))
    assert r.times[i0] == pytest.approx(0.05)
    free = sidt.simulate(p.with_(history=r.states[i0, :, 0], t_end=5.0 - 0.05, final_window=1.0),
                         method=method, save_every=10)
    np.testing.assert_array_equal(r.states[i0:], free.states)


def test_prediction_removes_the_delay_induced_chattering(base):
    """Sign switch, d = 0.05: SIDT chatters with amplitude ~9 d; fed with the prediction it
    behaves like the delay-free law."""
    p = base.with_(t_end=30.0, final_window=5.0)
    plain = sidt.simulate(p.with_(delay=0.05)).summary()
    pred = sidt.simulate(p.with_(controller=SIDTPredictor(), delay=0.05)).summary()
    free = sidt.simulate(p).summary()
    assert plain["consensus_error"] > 0.3
    assert pred["consensus_error"] < 2 * free["consensus_error"] + 0.01
    # the mean still converges at the delay-free rate 0.2 (gap ~e^-0.2t): same as d = 0
    assert abs(pred["optimality_gap"] - free["optimality_gap"]) < 0.1 * free["optimality_gap"]


def test_validation(base):
    c = sidt.controllers.make("sidt-predictor", theta=0.2)
    assert isinstance(c, SIDTPredictor) and c.to_dict()["kind"] == "sidt-predictor"
    with pytest.raises(ConfigError, match="multiple of dt"):
        sidt.simulate(base.with_(controller=c, delay=0.0305))
    from sidt.delays import TimeVaryingDelay

    with pytest.raises(ConfigError, match="delay model"):
        sidt.simulate(base.with_(controller=c, delay_model=TimeVaryingDelay.periodic(0.03, 0.01, 1.0)))
    # at d = 0 there is nothing to predict: the SIDT law itself
    a = sidt.simulate(base.with_(controller=c))
    b = sidt.simulate(base.with_(theta=0.2))
    np.testing.assert_array_equal(a.states, b.states)

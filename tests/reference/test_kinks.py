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

TS = np.round(np.arange(0.0, 3.0001, 0.1), 6)


@pytest.fixture(scope="module")
def sat_problem():
    return sidt.scenarios.load("paper-convex", delay=0.05, switch="sat", sigma=0.05, t_end=3.0,
                               final_window=0.5)


@pytest.fixture(scope="module")
def reference(sat_problem):
    a = sidt.simulate(sat_problem, dt=1e-4, save_times=TS, kinks="locate")
    b = sidt.simulate(sat_problem, dt=2e-4, save_times=TS, kinks="locate")
    return a.states, np.abs(a.states - b.states).max()


def _err(p, dt, kinks, ref):
    r = sidt.simulate(p, dt=dt, save_times=TS, kinks=kinks)
    return np.abs(r.states - ref).max()


def test_locate_restores_rk4_accuracy_through_the_boundary_layer(sat_problem, reference):
    ref, ref_err = reference
    step = [_err(sat_problem, dt, "step", ref) for dt in (2e-3, 1e-3)]
    loc = [_err(sat_problem, dt, "locate", ref) for dt in (2e-3, 1e-3)]
    assert ref_err < loc[1] / 4                       # the reference is good enough to judge
    assert loc[0] < step[0] / 30 and loc[1] < step[1] / 30
    assert loc[0] / loc[1] > 4.0                      # better than second order (step: ~2-6)
    assert step[1] > 1e-4                             # the order reduction is real


def test_without_kinks_locate_changes_nothing(sat_problem):
    """gradient-consensus (eps = 0) has no corner: no step is split."""
    p = sat_problem.with_(controller=sidt.controllers.GradientConsensus())
    a = sidt.simulate(p, dt=1e-3, kinks="step", kernel="general")
    b = sidt.simulate(p, dt=1e-3, kinks="locate", kernel="general")
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize("method", ["euler", "heun"])
def test_locate_with_low_order_methods_converges_to_the_same_solution(sat_problem, reference,
                                                                      method):
    ref, _ = reference
    e1 = _err(sat_problem.with_(method=method), 1e-3, "locate", ref)
    e2 = _err(sat_problem.with_(method=method), 5e-4, "locate", ref)
    order = {"euler": 1, "heun": 2}[method]
    assert e1 / e2 > 2 ** order * 0.8


def test_sign_switch_and_user_costs_run(sat_problem):
    """Sign switches are located as jumps; user-callable costs go through the same code."""
    r = sidt.simulate(sat_problem.with_(switch="sign"), kinks="locate")
    assert r.success
    costs = sidt.costs.custom(5, 1, lambda x, p: x[0] ** 2 + p[0] * x[0],
                              lambda x, p: np.array([2 * x[0] + p[0]]),
                              params=np.arange(1.0, 6.0)[:, None])
    a = sidt.simulate(sat_problem.with_(costs=costs), dt=1e-3, kinks="locate")
    b = sidt.simulate(sat_problem, dt=1e-3, kinks="locate")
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
    with pytest.raises(ConfigError, match="general kernel"):
        sidt.simulate(p.with_(t_end=1.0, final_window=0.5, delay=0.03), kinks="locate", kernel="fast")

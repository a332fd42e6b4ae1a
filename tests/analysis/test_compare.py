"""Baselines at d = 0 against their known behaviour, and the comparison table."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sidt
from sidt.analysis.compare import band_time, compare
from sidt.cli import main
from sidt.controllers import GradientConsensus, ZeroGradientSum


def test_gradient_consensus_converges_to_its_known_biased_fixed_point():
    """At d = 0, x' = -theta L x - k0 grad phi(x); for phi_i = x^2 + b_i x the fixed point
    is x = -k0 (theta L + 2 k0 I)^-1 b — not consensual, so not x*."""
    p = sidt.scenarios.load("paper-convex", t_end=200.0, final_window=10.0)
    r = sidt.simulate(p.with_(controller=GradientConsensus(theta=0.1, k0=0.1)))
    L = p.network.laplacian().toarray()
    b = np.arange(1.0, 6.0)
    fixed = -0.1 * np.linalg.solve(0.1 * L + 0.2 * np.eye(5), b)
    np.testing.assert_allclose(r.last_state.ravel(), fixed, atol=1e-9)
    assert r.summary()["consensus_error"] > 0.5           # the bias the sign term removes
    assert abs(fixed.mean() + 1.5) < 1e-12                 # ... while the mean is exact


def test_zero_gradient_sum_from_local_minimisers_reaches_x_star():
    p = sidt.scenarios.load("paper-convex", t_end=60.0, final_window=10.0)
    local = -np.arange(1.0, 6.0) / 2                       # argmin of x^2 + i x
    r = sidt.simulate(p.with_(controller=ZeroGradientSum(gamma=4.0), history=local))
    s = r.summary()
    assert s["optimality_gap"] < 1e-9 and s["consensus_error"] < 1e-9
    # the invariant sum_i grad phi_i(x_i) = 0 holds along the whole trajectory
    grads = np.array([p.costs.gradients(x).sum() for x in r.states])
    assert np.max(np.abs(grads)) < 1e-9


def test_zero_gradient_sum_in_R2_uses_the_hessian():
    n = 3
    Q = [np.array([[2.0, 0.5], [0.5, 1.0]]), np.array([[1.0, 0.0], [0.0, 3.0]]), np.eye(2) * 2]
    b = np.array([[1.0, -1.0], [0.0, 2.0], [-1.0, 0.5]])
    costs = sidt.costs.quadratic(n, np.array(Q), b=b)
    net = sidt.Network.from_edges(n, [(0, 1), (1, 2)])
    local = np.array([-np.linalg.solve(Q[i], b[i]) for i in range(n)])
    p = sidt.Problem(net, sidt.plants.single_integrator(n), costs, ZeroGradientSum(gamma=2.0),
                     history=local, t_end=30.0, final_window=5.0)
    x_star = -np.linalg.solve(sum(Q), b.sum(axis=0))
    r = sidt.simulate(p)
    np.testing.assert_allclose(r.summary()["final_mean"], x_star, atol=1e-8)


def test_compare_table_and_band_time(tmp_path, capsys):
    p = sidt.scenarios.load("paper-convex", t_end=30.0, final_window=5.0)
    rows = compare(p, ["sidt", "gradient-consensus", "zero-gradient-sum"], [0.0, 0.02])
    assert [(r["controller"], r["delay"]) for r in rows] == [
        ("sidt", 0.0), ("sidt", 0.02), ("gradient-consensus", 0.0), ("gradient-consensus", 0.02),
        ("zero-gradient-sum", 0.0), ("zero-gradient-sum", 0.02)]
    by = {(r["controller"], r["delay"]): r for r in rows}
    assert by[("sidt", 0.0)]["band_time"] is not None
    assert by[("gradient-consensus", 0.0)]["band_time"] is None        # never within 5 %
    assert by[("zero-gradient-sum", 0.0)]["optimality_gap"] < 1e-6
    assert all(r["control_effort"] > 0 for r in rows)
    rc = main(["compare", "paper-convex", "--controllers", "sidt,gradient-consensus",
               "--delays", "0,0.05", "--t-end", "10", "--final-window", "2", "--out", str(tmp_path),
               "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["rows"]) == 4
    assert (tmp_path / "compare-paper-convex-band_time.png").exists()
    assert main(["compare", "paper-convex", "--controllers", "sidt,nope"]) == 2
    assert "controller kind must be one of" in capsys.readouterr().err


def test_band_time_definition():
    p = sidt.scenarios.load("paper-convex", t_end=40.0, final_window=5.0)
    r = sidt.simulate(p)
    t = band_time(r)
    err = np.max(np.abs(r.states[:, :, 0] + 1.5), axis=1)
    band = 0.05 * err[0]
    k = int(np.searchsorted(r.times, t))
    assert np.all(err[k:] <= band) and err[k - 1] > band


def test_controller_config_and_validation(tmp_path):
    src = sidt.scenarios.path_of("paper-convex").read_text()
    text = src.replace('[controller]\nkind = "sidt"\ntheta = 0.1\neps = 11.0\nk0 = 0.1\nswitch = "sign"\nsigma = 0.05',
                       '[controller]\nkind = "gradient-consensus"\ntheta = 0.2\nk0 = 0.1')
    f = tmp_path / "gc.toml"
    f.write_text(text)
    p = sidt.scenarios.load(str(f))
    assert isinstance(p.controller, GradientConsensus) and p.controller.theta == 0.2
    with pytest.raises(sidt.ConfigError, match="has no gain 'eps'"):
        p.with_(eps=3.0)
    f.write_text(text.replace("k0 = 0.1", "k0 = 0.1\nsigma = 1"))
    with pytest.raises(sidt.ConfigError, match="unknown key 'sigma' in \\[controller\\]; valid keys: k0, theta"):
        sidt.scenarios.load(str(f))


def test_compare_all_baselines_with_a_time_varying_delay(tmp_path, capsys):
    """Every controller by name; the predictor has no time-varying-delay rows to run."""
    p = sidt.scenarios.load("paper-convex", t_end=10.0, final_window=2.0)
    rows = compare(p, ["pi-consensus", "sidt-predictor"], [0.0, 0.02], time_varying_omega=2.0)
    kinds = [(r["controller"], r["delay"], r["delay_kind"], r["status"]) for r in rows]
    assert kinds == [
        ("pi-consensus", 0.0, "constant", "success"), ("pi-consensus", 0.02, "constant", "success"),
        ("pi-consensus", 0.02, "periodic", "success"),
        ("sidt-predictor", 0.0, "constant", "success"),
        ("sidt-predictor", 0.02, "constant", "success"),
        ("sidt-predictor", 0.02, "periodic", "not applicable")]
    assert rows[-1]["optimality_gap"] is None
    rc = main(["compare", "paper-convex", "--delays", "0.02", "--time-varying", "2", "--t-end", "4",
               "--final-window", "1", "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert {r["controller"] for r in out["rows"]} == set(sidt.controllers.CONTROLLERS)


def test_plot_compare_without_any_value_says_so(tmp_path):
    """A metric that no run reached (every row None) gives a figure that says so, with no
    empty-legend warning; rows with values give one line per controller."""
    import warnings

    from sidt.plots import plot_compare

    rows = [{"controller": "sidt", "delay": d, "status": "diverged", "band_time": None,
             "delay_kind": "constant"} for d in (0.1, 0.2)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = plot_compare(rows, "band_time", tmp_path / "none.png")
        assert out.exists() and out.stat().st_size > 0
        rows[0].update(status="success", band_time=3.0)
        assert plot_compare(rows, "band_time", tmp_path / "one.png").exists()

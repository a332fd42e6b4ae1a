"""Expression models work wherever a built-in does: every controller (zero-gradient-sum with
the derived Hessian), heterogeneous delays, the condition check, margins, compare, sweeps
with a parameter as an axis, scenario files and their round trip through a result.

All runs use the expression copy of the paper's convex example (tests.expression_models),
so this module compiles one kernel copy at most (none when the disk cache is warm)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sidt
from sidt.analysis import check_conditions, delay_margin
from sidt.analysis.compare import compare
from sidt.cli import main
from sidt.config import problem_from_dict
from sidt.sweep.spec import parse_sweep
from sidt.sweep.tasks import run_chunk
from tests.expression_models import expression_copy

SHORT = dict(t_end=3.0, final_window=1.0)

#: the expression copy of paper-convex as a scenario file
SCENARIO = (sidt.scenarios.path_of("paper-convex").read_text()
            .replace('[plant]\nkind = "paper"',
                     '[plant]\nkind = "expression"\nf = "c*x**2"\ng = "1"\n[plant.params]\nc = 1.0')
            .replace('kind = "quadratic-scalar"\ndim = 1\na = [1, 1, 1, 1, 1]\nb = [1, 2, 3, 4, 5]\n'
                     'c = [1, 2, 3, 4, 5]',
                     'kind = "expression"\ndim = 1\nphi = "a*x**2 + b*x + c"\n[costs.params]\n'
                     'a = 1.0\nb = [1, 2, 3, 4, 5]\nc = [1, 2, 3, 4, 5]'))


@pytest.fixture(scope="module")
def pair():
    base, expr = expression_copy("paper-convex")
    return base.with_(**SHORT), expr.with_(**SHORT)


@pytest.mark.parametrize("kind", ["sidt", "gradient-consensus", "pi-consensus",
                                  "zero-gradient-sum", "sidt-predictor"])
def test_every_controller(pair, kind):
    base, expr = pair
    ctrl = sidt.controllers.make(kind)
    kw = {"history": base.optimum.x_star[0] + np.array([-1.0, -0.5, 0.0, 0.5, 1.0])} \
        if kind == "zero-gradient-sum" else {}
    a = sidt.simulate(base.with_(controller=ctrl, delay=0.01, **kw), throw=False)
    b = sidt.simulate(expr.with_(controller=ctrl, delay=0.01, **kw), throw=False)
    assert a.status is b.status
    assert np.max(np.abs(a.states - b.states)) <= 1e-12, kind


def test_zero_gradient_sum_uses_the_derived_hessian(pair):
    base, expr = pair
    zgs = sidt.controllers.make("zero-gradient-sum")
    # ZGS starts at the local minimisers; the expression copy finds them numerically
    a = sidt.simulate(base.with_(controller=zgs, t_end=10.0, final_window=2.0))
    b = sidt.simulate(expr.with_(controller=zgs, t_end=10.0, final_window=2.0))
    np.testing.assert_allclose(b.metrics["final_mean"], a.metrics["final_mean"], atol=1e-6)


def test_heterogeneous_delays(pair):
    base, expr = pair
    act = [0.0, 0.01, 0.02, 0.01, 0.0]
    a = sidt.simulate(base.with_(actuator_delays=act, switch="sat"))
    b = sidt.simulate(expr.with_(actuator_delays=act, switch="sat"))
    assert np.max(np.abs(a.states - b.states)) <= 1e-12


def test_condition_check_uses_the_derived_derivatives(pair):
    base, expr = pair
    a, b = check_conditions(base, n_samples=64), check_conditions(expr, n_samples=64)
    assert (a.theorem1_applies, a.theorem2_applies) == (b.theorem1_applies, b.theorem2_applies)
    np.testing.assert_allclose(b.strong_convexity, 2.0, rtol=1e-12)   # the exact Hessian 2a
    np.testing.assert_allclose(b.lipschitz, a.lipschitz, rtol=1e-6)
    np.testing.assert_allclose(b.g_min_abs, a.g_min_abs)


def test_margin_and_compare(pair):
    base, expr = pair
    kw = dict(n_random=1, d_max=0.2, n_grid=4, refine=1)
    full = dict(t_end=60.0, final_window=10.0)      # the scenario's own run length
    ma = delay_margin(base.with_(**full), 1.0, **kw)
    mb = delay_margin(expr.with_(**full), 1.0, **kw)
    assert (ma.margin, ma.bracket, ma.scanned) == (mb.margin, mb.bracket, mb.scanned)
    assert ma.margin is not None and ma.n_simulations == mb.n_simulations > 0
    ra = compare(base, ["sidt", "gradient-consensus"], [0.0, 0.02])
    rb = compare(expr, ["sidt", "gradient-consensus"], [0.0, 0.02])
    for x, y in zip(ra, rb):
        assert x["controller"] == y["controller"] and x["status"] == y["status"]
        for key in ("optimality_gap", "consensus_error", "control_effort"):
            assert x[key] == pytest.approx(y[key], abs=1e-12), key


def test_scenario_file_round_trip_runs_the_same_bits(tmp_path):
    scen = tmp_path / "expr.toml"
    scen.write_text(SCENARIO)
    p = sidt.scenarios.load(scen).with_(**SHORT, delay=0.02)
    assert p.plant.name == "expression" and p.costs.name == "expression"
    again = problem_from_dict(json.loads(json.dumps(p.to_dict())))
    assert again.plant.expression.module is p.plant.expression.module
    a, b = sidt.simulate(p), sidt.simulate(again)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.config == b.config
    base = sidt.scenarios.load("paper-convex").with_(**SHORT, delay=0.02)
    np.testing.assert_array_equal(sidt.simulate(base).states, a.states)


def test_cli_run_and_rerun_from_summary(tmp_path, capsys):
    scen = tmp_path / "expr.toml"
    scen.write_text(SCENARIO)
    argv = ["--t-end", "2", "--final-window", "1", "--delay", "0.01", "--json"]
    assert main(["run", str(scen), "--out", str(tmp_path / "r1"), *argv]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(["run", str(tmp_path / "r1" / "summary.json"), "--out", str(tmp_path / "r2"),
                 "--json"]) == 0
    second = json.loads(capsys.readouterr().out)
    for key in ("final_spread", "optimality_gap", "control_effort", "final_mean", "x_star"):
        assert first[key] == second[key], key
    assert main(["check", str(scen), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["theorem1_applies"] is True


def test_sweep_over_a_cost_parameter(tmp_path):
    (tmp_path / "expr.toml").write_text(SCENARIO)
    text = ('[sweep]\nscenario = "expr.toml"\n[base]\nt_end = 2.0\nfinal_window = 1.0\n'
            '"plant.c" = 1.0\n[axes]\ncosts.a = [1.0, 2.0]\ndelay = [0.0, 0.01]\n')
    import tomllib

    plan = parse_sweep(tomllib.loads(text), text=text, path=tmp_path / "w.toml")
    assert len(plan.runs) == 4 and [a.name for f in plan.factors for a in f] == ["costs.a", "delay"]
    assert {r.params["costs.a"] for r in plan.runs} == {1.0, 2.0}
    assert all(r.params["plant.c"] == 1.0 for r in plan.runs)
    spec = {"scenario_text": plan.scenario_text, "scenario_name": plan.scenario_name,
            "scenario_digest": plan.scenario_digest}
    out = run_chunk(spec, [(r.idx, r.key, r.params) for r in plan.runs])
    base = sidt.scenarios.load("paper-convex").with_(t_end=2.0, final_window=1.0)
    for r, row in zip(plan.runs, out["rows"]):
        a = r.params["costs.a"]
        ref = sidt.simulate(base.with_(delay=r.params["delay"], costs=sidt.costs.quadratic_scalar(
            5, a, [1, 2, 3, 4, 5], [1, 2, 3, 4, 5])))
        assert row["summary"]["final_spread"] == pytest.approx(ref.metrics["final_spread"],
                                                               abs=1e-12)
        assert row["summary"]["x_star"] == pytest.approx(ref.metrics["x_star"].tolist(), abs=1e-8)
    bad = text.replace("costs.a", "costs.zz")
    with pytest.raises(sidt.ConfigError, match="'zz' is not a parameter of this model"):
        parse_sweep(tomllib.loads(bad), text=bad, path=tmp_path / "w.toml")


def test_sweep_over_a_plant_parameter_keeps_batches_to_one_plant(tmp_path):
    import tomllib

    from sidt.sweep.runner import make_chunks

    (tmp_path / "expr.toml").write_text(SCENARIO)
    text = ('[sweep]\nscenario = "expr.toml"\n[base]\nt_end = 2.0\nfinal_window = 1.0\n'
            '[axes]\n"plant.c" = [1.0, 0.5]\ndelay = [0.0, 0.01]\n')
    plan = parse_sweep(tomllib.loads(text), text=text, path=tmp_path / "w.toml")
    chunks = make_chunks(plan.runs, 32)
    assert sorted(len(c) for c in chunks) == [2, 2]
    assert all(len({r.params["plant.c"] for r in c}) == 1 for c in chunks)
    base = sidt.scenarios.load("paper-convex").with_(t_end=2.0, final_window=1.0)
    for chunk in chunks:
        out = run_chunk(plan.spec(), [(r.idx, r.key, r.params) for r in chunk])
        for r, row in zip(chunk, out["rows"]):
            # c = 0.5 and 1 are powers of two: c x^2 rounds as the built-in c * x * x
            ref = sidt.simulate(base.with_(delay=r.params["delay"],
                                           plant=sidt.plants.paper(5, r.params["plant.c"])))
            assert row["summary"]["final_spread"] == ref.metrics["final_spread"]
    mixed = [b for c in chunks for b in c][1:3]
    problems = [sidt.sweep.tasks.build_problem(plan.spec(), r.params)[0] for r in mixed]
    with pytest.raises(sidt.ConfigError, match="a batch shares one plant"):
        sidt.simulate_batch(problems)


def test_control_input(pair):
    base, expr = pair
    y = np.array([[-1.0], [0.5], [2.0], [0.0], [1.5]])
    np.testing.assert_array_equal(sidt.control_input(expr, y), sidt.control_input(base, y))

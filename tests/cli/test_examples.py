"""The shipped examples: a user's system in R^2 written as expressions, and a sweep over one
of its cost parameters (the README's "Your own system as expressions")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import sidt
from sidt.cli import main
from sidt.sweep.spec import load_sweep
from sidt.sweep.tasks import run_chunk

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def problem():
    return sidt.scenarios.load(EXAMPLES / "user-system.toml")


def test_the_user_system_is_what_it_says(problem):
    assert problem.dim == 2 and problem.n == 6
    assert problem.plant.name == problem.costs.name == "expression"
    y = np.array([[np.pi, 0.0]] * 6)
    np.testing.assert_allclose(problem.plant.gain(y), 0.5)          # g != 1, never 0
    report = sidt.analysis.check_conditions(problem, n_samples=64)
    assert report.assumption1 and report.theorem1_applies           # strongly convex costs
    assert min(report.strong_convexity) > 0.9


def test_the_user_system_converges(problem, tmp_path, capsys):
    assert main(["run", str(EXAMPLES / "user-system.toml"), "--json",
                 "--out", str(tmp_path / "r")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "success" and s["converged"], s["verdict"]
    assert s["optimality_gap"] < 0.02 and s["final_spread"] < 0.01
    np.testing.assert_allclose(s["x_star"], problem.optimum.x_star)
    np.testing.assert_allclose(s["x_star"], [0.1797, -0.1094], atol=1e-4)
    # the result reruns the same bits
    assert main(["run", str(tmp_path / "r" / "summary.json"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["final_mean"] == s["final_mean"]


def test_the_sweep_over_a_cost_parameter():
    plan = load_sweep(EXAMPLES / "user-sweep.toml")
    assert len(plan.runs) == 12 and plan.factors[0][0].name == "costs.w"
    rows = run_chunk(plan.spec(), [(r.idx, r.key, r.params) for r in plan.runs])["rows"]
    gap = {(r.params["costs.w"], r.params["delay"]): row["summary"]["optimality_gap"]
           for r, row in zip(plan.runs, rows)}
    assert all(row["status"] == "success" for row in rows)
    # a larger delay leaves a larger gap, at every weight; at d = 0.002 the coupling helps
    for w in (0.0, 0.5, 1.0, 2.0):
        assert gap[(w, 0.01)] > gap[(w, 0.002)]
    assert gap[(2.0, 0.002)] < gap[(0.5, 0.002)] < gap[(0.0, 0.002)]
    assert gap[(1.0, 0.002)] < 0.05 < gap[(0.0, 0.002)]


def test_a_gain_that_reaches_g_min_stops_the_run_as_for_the_builtins(problem):
    # g = 1 + 0.5 cos(x0) is 0.505 at x0 = 3: below a threshold g_min = 0.6
    plant = problem.plant.with_params(problem.plant.params, g_min=0.6)
    assert plant.f is problem.plant.f and plant.g_min == 0.6
    hist = np.array([[3.0, 0.0]] + [[0.0, 0.0]] * 5)
    r = sidt.simulate(problem.with_(plant=plant, history=hist, t_end=0.5, final_window=0.1),
                      throw=False)
    assert r.status is sidt.Status.SINGULAR_GAIN
    assert "g_0(x) = 0.505" in r.message and "g_min = 0.6" in r.message
    with pytest.raises(sidt.SimulationError, match="Assumption 1"):
        sidt.simulate(problem.with_(plant=plant, history=hist, t_end=0.5, final_window=0.1))

"""Problem.to_dict() is a scenario: read back, it runs the same bits."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sidt
from sidt import ConfigError
from sidt.config import problem_from_dict
from sidt.controllers import CONTROLLERS, make
from sidt.delays import SampledDelay, TimeVaryingDelay


def _reread(problem: sidt.Problem) -> sidt.Problem:
    """The problem through its scenario as JSON text (what summary.json and .nc hold)."""
    return problem_from_dict(json.loads(json.dumps(problem.to_dict())))


def _same_run(a: sidt.Problem, b: sidt.Problem, **kw) -> None:
    ra, rb = sidt.simulate(a, throw=False, **kw), sidt.simulate(b, throw=False, **kw)
    assert ra.status == rb.status
    np.testing.assert_array_equal(ra.times, rb.times)
    np.testing.assert_array_equal(ra.states, rb.states)
    assert ra.summary()["control_effort"] == rb.summary()["control_effort"]
    sa = {k: v for k, v in ra.summary().items() if k != "wall_time"}
    sb = {k: v for k, v in rb.summary().items() if k != "wall_time"}
    assert sa == sb
    assert ra.config == rb.config  # and the re-read problem describes itself the same way


def _short(name: str = "paper-convex", **kw) -> sidt.Problem:
    return sidt.scenarios.load(name).with_(t_end=0.4, final_window=0.1, **kw)


@pytest.mark.parametrize("name", sidt.scenarios.available())
def test_builtin_scenarios(name):
    p = _short(name, delay=0.03)
    q = _reread(p)
    assert q.to_dict() == p.to_dict()
    for attr in ("indptr", "indices", "weights"):
        np.testing.assert_array_equal(getattr(q.network, attr), getattr(p.network, attr))
    np.testing.assert_array_equal(q.plant.params, p.plant.params)
    np.testing.assert_array_equal(q.costs.params, p.costs.params)
    _same_run(p, q)


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_each_controller(kind):
    p = _short(delay=0.02, controller=make(kind))
    if CONTROLLERS[kind].declaration.start_at_local_minimisers:
        p = p.with_(history=[-0.5, -1.0, -1.5, -2.0, -2.5])
    q = _reread(p)
    assert q.controller == p.controller
    _same_run(p, q)


@pytest.mark.parametrize("model", [
    TimeVaryingDelay.periodic(0.02, 0.01, 3.0, 0.5),
    TimeVaryingDelay.piecewise_random(0.01, 0.03, 0.1, seed=4),
    SampledDelay(0.05, 0.01, 0.01, 2),
], ids=["periodic", "piecewise-random", "sampled"])
def test_each_delay_model(model):
    p = _short(delay_model=model)
    q = _reread(p)
    assert q.delay == p.delay and q.to_dict()["delay"] == p.to_dict()["delay"]
    _same_run(p, q)


def test_per_node_and_per_edge_delays():
    base = _short()
    rng = np.random.default_rng(1)
    p = base.with_(actuator_delays=rng.uniform(0.005, 0.02, base.n),
                   edge_delays=rng.uniform(0.0, 0.01, base.network.indices.size))
    q = _reread(p)
    np.testing.assert_array_equal(q.edge_delays, p.edge_delays)
    _same_run(p, q)


def test_sampled_history_sat_and_solver_options():
    p = _short("paper-nonconvex", delay=0.025, switch="sat", sigma=0.1, method="heun",
               dt=5e-4, history_input="zero")
    times = np.linspace(-0.025, 0.0, 6)
    p = p.with_(history=sidt.History.from_samples(times, np.outer(1 + times, np.arange(5.0))[..., None]))
    q = _reread(p)
    assert q.solver == p.solver and q.history_input == "zero"
    _same_run(p, q)


def test_result_config_is_the_run_scenario():
    p = _short(delay=0.03)
    r = sidt.simulate(p, method="euler", dt=5e-4)  # solver options given to simulate
    assert r.config["simulation"]["method"] == "euler" and r.config["simulation"]["dt"] == 5e-4
    again = sidt.simulate(problem_from_dict(json.loads(json.dumps(r.config))))
    np.testing.assert_array_equal(again.states, r.states)


def test_what_a_scenario_cannot_hold_is_refused_on_reading():
    p = _short(history=sidt.History.from_function(lambda s: np.zeros((5, 1))))
    with pytest.raises(ConfigError, match=r"\[history\]"):
        _reread(p)
    q = _short(delay_model=TimeVaryingDelay(lambda t: 0.01 + 0 * t, 0.01))
    with pytest.raises(ConfigError, match=r"\[delay\]"):
        _reread(q)


def test_sidt_run_of_a_result_file_runs_it_again(tmp_path, capsys):
    from sidt.cli import main

    out = tmp_path / "out"
    args = ["paper-convex", "--delay", "0.03", "--t-end", "0.5", "--final-window", "0.1",
            "--switch", "sat", "--json"]
    assert main(["run", *args, "--out", str(out)]) == 0
    first = json.loads(capsys.readouterr().out)
    for src in (out / "summary.json", out / "trajectory.nc"):
        again = tmp_path / src.stem
        assert main(["run", str(src), "--json", "--out", str(again)]) == 0
        second = json.loads(capsys.readouterr().out)
        assert {k: v for k, v in second.items() if k != "wall_time"} == \
            {k: v for k, v in first.items() if k != "wall_time"}
        a = sidt.scenarios.load(str(out / "summary.json"))
        b = sidt.scenarios.load(str(again / "summary.json"))
        assert a.to_dict() == b.to_dict()
    import xarray as xr

    with xr.open_dataset(out / "trajectory.nc") as d1, \
            xr.open_dataset(tmp_path / "trajectory" / "trajectory.nc") as d2:
        np.testing.assert_array_equal(d1["x"].values, d2["x"].values)


def test_reproduce_summary_picks_a_run(tmp_path):
    runs = [{"status": "success", "config": _short(delay=d).to_dict()} for d in (0.01, 0.03)]
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({"runs": runs}))
    assert sidt.scenarios.load(f"{path}#1").delay == 0.03
    with pytest.raises(ConfigError, match=r"holds 2 runs; pick one as .*#K"):
        sidt.scenarios.load(str(path))
    with pytest.raises(ConfigError, match=r"K must be one of 0 \.\. 1"):
        sidt.scenarios.load(f"{path}#5")
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(ConfigError, match="no scenario in it"):
        sidt.scenarios.load(str(tmp_path / "bad.json"))

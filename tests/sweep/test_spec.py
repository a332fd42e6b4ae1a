"""Sweep files: expansion, run keys, and validation messages (no simulation)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from sidt import ConfigError
from sidt.sweep import parse_sweep
from sidt.sweep.runner import make_chunks

from .conftest import N_RUNS, SWEEP


def parse(text: str):
    return parse_sweep(tomllib.loads(text), text=text)


HEAD = """
[sweep]
scenario = "paper-convex"
[base]
t_end = 2.0
final_window = 1.0
"""


def test_expansion_cross_and_zip(plan):
    assert len(plan.runs) == N_RUNS
    assert plan.axis_names == ["delay", "radius", "history", "k0", "eps"]
    assert plan.shape() == "5 delay x 2 radius x 8 history x 2 (k0 = eps, zipped)"
    # row-major: the last factor varies fastest; zipped axes move together
    assert [r.axes for r in plan.runs[:3]] == [
        {"delay": 0.0, "radius": 0.5, "history": 0, "k0": 0.1, "eps": 11.0},
        {"delay": 0.0, "radius": 0.5, "history": 0, "k0": 0.2, "eps": 12.0},
        {"delay": 0.0, "radius": 0.5, "history": 1, "k0": 0.1, "eps": 11.0}]
    assert {(r.axes["k0"], r.axes["eps"]) for r in plan.runs} == {(0.1, 11.0), (0.2, 12.0)}
    r = plan.runs[-1]
    assert r.params["history"] == {"kind": "ball", "radius": 2.0, "index": 7, "n_random": 4,
                                   "seed": 3}
    assert r.params["dt"] == 0.0005 and r.params["t_end"] == 2.0 and r.params["theta"] == 0.1
    assert len({r.key for r in plan.runs}) == N_RUNS


def test_twenty_delays_five_radii_fifty_histories():
    p = parse(HEAD + """
[axes]
delay = {start = 0.01, stop = 0.2, num = 20}
radius = [0.5, 1, 2, 5, 10]
history = {count = 50, seed = 0}
""")
    assert len(p.runs) == 5000
    assert p.axes[0].values[:3] == (0.01, 0.02, 0.03)          # rounded, not 0.030000000000000002
    assert p.runs[0].params["history"]["n_random"] == 46        # 4 extremes + 46 random = 50


def test_keys_depend_on_values_not_on_spelling():
    a = parse(HEAD + "[axes]\ndelay = [0.01, 0.02]\n")
    b = parse(HEAD + "[axes]\ndelay = {start = 0.01, stop = 0.02, step = 0.01}\n")
    c = parse(HEAD.replace("t_end = 2.0", "t_end = 2") + "[axes]\ndelay = [0.02, 0.01]\n")
    assert [r.key for r in a.runs] == [r.key for r in b.runs]
    assert {r.key for r in a.runs} == {r.key for r in c.runs}
    # a fixed value written in [base] or swept as a one-value axis is the same run
    d = parse(HEAD + "theta = 0.2\n[axes]\ndelay = [0.01]\n")
    e = parse(HEAD + "[axes]\ndelay = [0.01]\ntheta = [0.2]\n")
    assert d.runs[0].key == e.runs[0].key
    assert d.runs[0].key != a.runs[0].key
    assert a.sweep_id != c.sweep_id                            # plan order is part of the sweep


def test_ranges_random_log_and_seeds():
    p = parse(HEAD + """
[axes]
theta = {start = 0.01, stop = 1.0, num = 3, scale = "log"}
eps = {random = "uniform", low = 5.0, high = 15.0, count = 4, seed = 7}
""")
    assert p.axes[0].values == (0.01, 0.1, 1.0)
    want = np.random.default_rng(7).uniform(5.0, 15.0, 4)
    assert np.array_equal(p.axes[1].values, want)
    q = parse(HEAD + """
[axes]
theta = {start = 0.01, stop = 1.0, num = 3, scale = "log"}
eps = {random = "uniform", low = 5.0, high = 15.0, count = 4, seed = 7}
""")
    assert [r.key for r in p.runs] == [r.key for r in q.runs]


def test_explicit_histories_axis():
    p = parse(HEAD + "[axes]\nhistory = [[-1, -1, -1, -1, -1], [1, 2, 3, 4, 5]]\n")
    assert [r.axes["history"] for r in p.runs] == [0, 1]
    assert p.runs[1].params["history"] == {"kind": "values", "values": [1.0, 2.0, 3.0, 4.0, 5.0]}


def test_chunks_respect_batch_groups():
    p = parse(HEAD.replace("t_end = 2.0", "") + "[axes]\ndelay = [0.01, 0.02, 0.03]\n"
              "t_end = [2.0, 3.0]\n")
    chunks = make_chunks(p.runs, 2)
    for c in chunks:
        assert len({r.params["t_end"] for r in c}) == 1
    assert sorted(r.idx for c in chunks for r in c) == list(range(6))


@pytest.mark.parametrize("body, fragment", [
    ("[sweep]\nscenario = 'paper-convex'\n[axes]\ndelay = [0.01]\n[extra]\nx = 1\n",
     "unknown key 'extra' in the sweep file (top level); valid keys: axes, base, sweep, zip"),
    (HEAD + "[axes]\ndelya = [0.01]\n", "unknown key 'delya' in [axes]; valid keys: alpha, atol, beta, blowup, delay,"),
    (HEAD.replace("[sweep]", "[sweep]\nseeds = 1") + "[axes]\ndelay = [0.01]\n",
     "unknown key 'seeds' in [sweep]; valid keys: combine, name, scenario, seed, trajectory_every"),
    (HEAD + "[axes]\ndelay = {start = 0, stop = 1, nmu = 3}\n",
     "unknown key 'nmu' in [axes] delay; valid keys: num, scale, start, step, stop"),
    (HEAD + "[axes]\ndelay = []\n", "axis 'delay' is empty ([axes] delay = []); give at least one value"),
    (HEAD + "[axes]\ndelay = {start = 0, stop = 1, num = 0}\n", "axis 'delay' is empty"),
    (HEAD + "[axes]\nradius = [1]\nhistory = {count = 0}\n", "axis 'history' is empty"),
    (HEAD + "[axes]\ndelay = {random = 'uniform', low = 0, high = 0.1, count = 0}\n",
     "axis 'delay' is empty"),
    (HEAD + "[axes]\n", "the sweep has no axes"),
    (HEAD + "[[zip]]\ndelay = [0.01, 0.02, 0.03]\ntheta = [0.1, 0.2]\n",
     "[[zip]] #1: zipped axes need equal lengths, got delay: 3, theta: 2"),
    (HEAD.replace("[sweep]", "[sweep]\ncombine = 'zip'") + "[axes]\ndelay = [0.01, 0.02]\ntheta = [0.1]\n",
     "combine = \"zip\": the [axes] need equal lengths, got delay: 2, theta: 1"),
    (HEAD + "[axes]\ndelay = [0.01]\n[[zip]]\ndelay = [0.02]\ntheta = [0.1]\n",
     "axis 'delay' is given twice ([axes] and [[zip]] #1)"),
    (HEAD + "delay = 0.01\n[axes]\ndelay = [0.02]\n",
     "'delay' is both fixed in [base] and swept in [axes]; remove one of them"),
    (HEAD + "[axes]\nhistory = {count = 5}\n", "give radius too"),
    (HEAD + "[axes]\nradius = [1, 2]\n", "radius only applies to ball histories"),
    (HEAD + "[axes]\nradius = [0, 2]\nhistory = {count = 5}\n", "radius must be > 0"),
    (HEAD + "[axes]\ndelay = [0.01, 0.01]\n", "axis 'delay' has the value 0.01 twice"),
    (HEAD + "[axes]\ndelay = [0.01, -1]\n", "axis 'delay' value #1 (-1.0): delay must be a finite"),
    (HEAD + "[axes]\ndelay = [0.0001]\n", "run #0 (delay = 0.0001, dt = 0.001, t_end = 2, "
                                          "final_window = 1): dt = 0.001 is larger than the delay"),
    (HEAD + "[axes]\nswitch = ['sign', 'sta']\n", "[axes] switch[1] must be one of sign, sat"),
    (HEAD + "[axes]\nradius = [1]\nhistory = {indices = [3, 9], n_random = 2}\n",
     "index 9 needs n_random >= 6"),
    (HEAD + "[axes]\ntheta = {start = 0, stop = 1, num = 3, scale = 'log'}\n",
     "a log range needs start > 0"),
    ("[sweep]\nscenario = 'no-such'\n[axes]\ndelay = [0.01]\n", "unknown scenario 'no-such'"),
    ("[axes]\ndelay = [0.01]\n", "needs a [sweep] table"),
])
def test_validation_messages(body, fragment):
    with pytest.raises(ConfigError) as exc:
        parse(body)
    assert fragment in str(exc.value)


def test_scenario_path_relative_to_the_sweep_file(tmp_path):
    from sidt import scenarios
    from sidt.sweep import load_sweep

    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "mine.toml").write_text(scenarios.path_of("paper-convex").read_text())
    f = tmp_path / "s.toml"
    f.write_text(SWEEP.replace('scenario = "paper-convex"', 'scenario = "sc/mine.toml"'))
    p = load_sweep(f)
    assert len(p.runs) == N_RUNS
    # same content as the built-in: same runs (the key hashes the scenario's content)
    assert p.scenario_name == "paper-convex"


def test_the_error_controlled_method_and_its_tolerances_sweep():
    from sidt.sweep.axes import batch_group
    from sidt.sweep.tasks import build_problem

    p = parse(HEAD + 'method = "bs23"\n[axes]\nrtol = [1e-3, 1e-6]\ndelay = [0.01, 0.02]\n')
    assert len(p.runs) == 4
    # runs of other tolerances are other batched calls (a batch shares its solver options)
    assert len({batch_group(r.params) for r in p.runs}) == 2
    problem, _, _ = build_problem(p.spec(), p.runs[-1].params)
    assert (problem.solver.method, problem.solver.rtol) == ("bs23", p.runs[-1].params["rtol"])
    # fixed-step runs keep their keys: the tolerances are not among their parameters
    assert "rtol" not in parse(HEAD + "[axes]\ndelay = [0.01]\n").runs[0].params

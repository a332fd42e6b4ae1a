"""``--set SECTION.KEY=VALUE``: values validated like the scenario file's, unknown keys
listed, on every scenario command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sidt import scenarios
from sidt.cli import main
from sidt.errors import ConfigError
from sidt.overrides import apply_overrides, parse_assignment


def test_values_are_toml_or_bare_strings():
    assert parse_assignment("controller.eps=16") == ("controller", "eps", 16)
    assert parse_assignment("costs.c=[1,2,1,2,1]") == ("costs", "c", [1, 2, 1, 2, 1])
    assert parse_assignment("controller.switch=sat") == ("controller", "switch", "sat")
    assert parse_assignment("name=my run") == ("", "name", "my run")
    for bad in ("eps", "controller=1", "a.b.c=1", ".eps=1", "controller.eps="):
        with pytest.raises(ConfigError, match="--set"):
            parse_assignment(bad)


def test_changes_reach_the_problem():
    p = scenarios.load("paper-convex")
    q = apply_overrides(p, ["controller.eps=16", "costs.c=[1,2,1,2,1]", "delay.value=0.02",
                            "controller.switch=sat", "simulation.t_end=5",
                            "simulation.final_window=2"])
    assert q.controller.eps == 16.0 and q.controller.switch == "sat"
    assert q.delay == 0.02 and q.t_end == 5.0
    assert np.allclose(np.ravel(q.costs.spec["c"]), [1, 2, 1, 2, 1])
    assert apply_overrides(p, []) is p


def test_changing_a_kind_drops_the_keys_it_does_not_have():
    q = apply_overrides(scenarios.load("paper-convex"),
                        ["controller.kind=pi-consensus", "controller.alpha=2"])
    assert q.controller.name == "pi-consensus" and q.controller.alpha == 2.0


@pytest.mark.parametrize("assignment, message", [
    ("controller.foo=1", r"no key 'foo'; valid keys: eps, k0, kind, sigma, switch, theta"),
    ("simulation.tend=5", r"valid keys: atol, blowup, dt, final_window, kinks, method, rtol"),
    ("bogus.x=1", r"unknown section 'bogus'; valid: controller, costs"),
    ("controller.eps=-1", r"controller.eps must be >= 0"),
    ("controller.eps=big", r"eps"),
    ("costs.c=[1,2]", r"costs.c has shape \(2,\)"),
    ("controller.switch=zigzag", r"switch must be one of sign, sat"),
])
def test_bad_assignments_name_the_field(assignment, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(scenarios.load("paper-convex"), [assignment])


def test_every_scenario_command_takes_set(capsys):
    for cmd in (["run", "paper-convex", "--t-end", "1", "--final-window", "0.5"],
                ["margin", "paper-convex", "--radii", "1", "--histories", "0", "--grid", "1",
                 "--refine", "0", "--t-end", "1", "--final-window", "0.5"],
                ["bound", "paper-convex", "--delays", "0", "--t-end", "1", "--final-window", "0.5"],
                ["check", "paper-convex", "--samples", "8"],
                ["compare", "paper-convex", "--controllers", "sidt", "--delays", "0",
                 "--t-end", "1", "--final-window", "0.5"],
                ["tune", "paper-convex", "--trials", "1", "--workers", "0", "--radius", "1",
                 "--delay", "0.01", "--objective", "ultimate-bound", "--t-end", "1",
                 "--final-window", "0.5", "--histories", "0", "--held-out", "4"]):
        assert main([*cmd, "--set", "controller.foo=1"]) == 2, cmd
        assert "valid keys: eps, k0, kind" in capsys.readouterr().err
    assert main(["check", "paper-convex", "--samples", "8", "--json",
                 "--set", "controller.eps=7"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["eps"] == 7.0 and out["eps_ok"] is False

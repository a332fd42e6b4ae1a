"""The controller protocol: each controller's declaration is what every consumer reads."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import sidt
from sidt import ConfigError
from sidt.controllers import CONTROLLERS, declared_gains, gain_names, make
from sidt.controllers.base import Declaration, Gain, Law, controller
from sidt.sweep.tasks import build_problem

from ..helpers import sweep_over_controller

ALL = sorted(CONTROLLERS)


@pytest.mark.parametrize("kind", ALL)
def test_declaration_is_the_dataclass(kind):
    cls = CONTROLLERS[kind]
    decl = cls.declaration
    assert decl.name == kind == cls.name
    assert tuple(f.name for f in dataclasses.fields(cls)) == decl.gain_names
    c = cls()
    assert c.gains() == {g.name: g.default for g in decl.gains}
    p = c.params()
    assert p[0] == decl.law.code and p.size == 1 + len(decl.layout) == 6
    assert c.state_dim(3) == 3 * decl.states_per_dim
    # to_dict is the [controller] table: it builds the same controller
    d = c.to_dict()
    assert d["kind"] == kind and make(**{**d}) == c


@pytest.mark.parametrize("kind", ALL)
def test_every_gain_is_validated_naming_its_field(kind):
    cls = CONTROLLERS[kind]
    for g in cls.declaration.gains:
        bad = ["sat-ish", None] if not g.numeric else [True, "1", math.nan, math.inf, [1.0],
                                                        (g.minimum or 0.0) - 1.0]
        for v in bad:
            with pytest.raises(ConfigError, match=rf"controller\.{g.name}"):
                cls(**{g.name: v})


def test_unknown_gain_lists_the_valid_ones():
    with pytest.raises(ConfigError, match=r"controller 'pi-consensus' has no gain 'theta'; "
                                          r"valid: alpha, beta, k0"):
        make("pi-consensus", theta=1.0)
    with pytest.raises(ConfigError, match="controller kind must be one of"):
        make("nope")


def test_layout_matches_the_compiled_laws_reading():
    # the compiled laws read ctrl_p[1:6] in these positions
    assert list(sidt.SIDT(theta=0.2, eps=3, k0=0.4, switch="sat", sigma=0.1).params()) == \
        [0.0, 0.2, 3.0, 0.4, 0.1, 1.0]
    assert list(make("gradient-consensus", theta=0.2, k0=0.4).params()) == \
        [0.0, 0.2, 0.0, 0.4, 1.0, 0.0]
    assert list(make("pi-consensus", alpha=2, beta=3, k0=4).params()) == [3, 2, 3, 4, 0, 0]
    assert list(make("zero-gradient-sum", gamma=2).params()) == [2, 2, 0, 0, 0, 0]
    assert list(make("sidt-predictor", switch="sat").params()) == [4, 0.1, 11, 0.1, 0.05, 1]


def test_problem_with_reads_the_declared_gains():
    p = sidt.scenarios.load("paper-convex").with_(controller=make("pi-consensus"))
    q = p.with_(alpha=2.5, beta=0.5)
    assert (q.controller.alpha, q.controller.beta, q.controller.k0) == (2.5, 0.5, 1.0)
    with pytest.raises(ConfigError, match="no gain 'eps'"):
        p.with_(eps=3.0)
    assert set(gain_names()) >= {"theta", "eps", "k0", "switch", "sigma", "alpha", "beta", "gamma"}
    assert declared_gains()["switch"].choices == ("sign", "sat")


def test_pi_consensus_gains_are_sweep_axes(tmp_path):
    plan = sweep_over_controller(tmp_path, "paper-convex", 'kind = "pi-consensus"\nalpha = 1.0',
                                 "t_end = 1.0\nfinal_window = 0.5",
                                 "alpha = [0.5, 2.0]\nbeta = [1.0, 3.0]")
    assert plan.axis_names == ["alpha", "beta"] and len(plan.runs) == 4
    got = set()
    for r in plan.runs:
        prob, _, _ = build_problem(plan.spec(), r.params)
        assert prob.controller.name == "pi-consensus"
        got.add((prob.controller.alpha, prob.controller.beta))
    assert got == {(0.5, 1.0), (0.5, 3.0), (2.0, 1.0), (2.0, 3.0)}
    assert len({r.key for r in plan.runs}) == 4


def _problem(**kw):
    return sidt.scenarios.load("paper-convex", delay=0.02).with_(t_end=0.1, final_window=0.05, **kw)


def test_declared_delay_support_is_enforced():
    from sidt.delays import TimeVaryingDelay

    pred = make("sidt-predictor")
    with pytest.raises(ConfigError, match="'sidt-predictor' needs a constant delay"):
        sidt.simulate(_problem(controller=pred, delay_model=TimeVaryingDelay.periodic(0.02, 0.005, 1.0)))
    with pytest.raises(ConfigError, match="'sidt-predictor' does not support per-node"):
        sidt.simulate(_problem(controller=pred, delay=0.0, actuator_delays=[0.02] * 5))
    with pytest.raises(ConfigError, match="multiple of dt"):
        sidt.simulate(_problem(controller=pred, delay=0.0205))


# ------------------------------------------------------ a law no kernel implements
_TOY_LAW = Law("toy", 99.0)


@controller(Declaration("toy", _TOY_LAW, (Gain("rho", 1.0, "a gain"),), ("rho", 0, 0, 0, 0)))
class _Toy:
    """A declared controller whose law no kernel has."""


@pytest.mark.parametrize("kernel", ["auto", "general", "fast", "lockstep"])
def test_a_law_no_kernel_knows_is_refused_not_run_as_another(kernel):
    p = _problem(controller=_Toy())
    with pytest.raises(ConfigError, match="no compiled law for controller 'toy'"):
        sidt.simulate(p, kernel=kernel)


def test_a_family_no_kernel_knows_is_refused():
    p = _problem()
    rows = p.plant.params.copy()
    rows[:, 0] = 7.0  # a family code the hooks do not have (their `else` is another family)
    fake = dataclasses.replace(p.plant, params=rows)
    for kernel in ("general", "fast"):
        with pytest.raises(ConfigError, match="plant family 'paper' is not one"):
            sidt.simulate(p.with_(plant=fake), kernel=kernel)
    cost_rows = p.costs.params.copy()
    cost_rows[:, 0] = 5.0
    with pytest.raises(ConfigError, match="costs family 'quadratic-scalar' is not one"):
        sidt.simulate(p.with_(costs=dataclasses.replace(p.costs, params=cost_rows)))


def test_registering_a_gain_of_another_kind_is_refused():
    from sidt.controllers import register

    @controller(Declaration("bad", _TOY_LAW, (Gain("switch", 1.0, "numeric here"),),
                            ("switch", 0, 0, 0, 0)))
    class _Bad:
        """Declares ``switch`` as a number."""

    with pytest.raises(ConfigError, match="gain 'switch' is numeric"):
        register(_Bad)
    assert "bad" not in CONTROLLERS


def test_declaration_rejects_an_undeclared_layout_name():
    with pytest.raises(ValueError, match="undeclared gains"):
        Declaration("x", _TOY_LAW, (Gain("a", 1.0, "a"),), ("a", "b"))
    assert np.isfinite(Gain("a", 1.0, "a").check(2))

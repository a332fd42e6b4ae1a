"""The walks of docs/extending.md, each with modules of this test's own and no edit of
``src/``: a plant family and a cost family of scalar formulas, and a law that is the SIDT
law with another switch.  Each runs on every kernel that claims it (the general, fused and
lock-step kernels, composed with the new functions), bit for bit the same on each; the
families against the built-in ones they copy, and the law in a sweep with its own gain as
an axis."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

import sidt
from sidt.controllers import CONTROLLERS, register
from sidt.controllers.base import Declaration, Gain, controller
from sidt.controllers.sidt import SIDT_GAINS, SIDT_LAW, sat_scale, switch_share
from sidt.engine.lockstep import MIN_BATCH
from sidt.families.scalar import ScalarFamily
from sidt.sweep.tasks import run_chunk

from ..helpers import sweep_over_controller

_J = dict(cache=True, error_model="numpy", inline="always")


# ------------------------------------------------ families: copies of the paper's plant and
# of Table II's costs, written as a user writes a family of their own
@nb.njit(**_J)
def _square_drift(y, c, q2, q3):  # pragma: no cover - compiled
    return c * y * y


@nb.njit(**_J)
def _t2_value(y, a, c, q3):  # pragma: no cover - compiled
    e = y - c
    sn = np.sin(e)
    return e * e + a * sn * sn


@nb.njit(**_J)
def _t2_grad(y, a, c, q3):  # pragma: no cover - compiled
    e = y - c
    return 2.0 * e + a * np.sin(2.0 * e)


@nb.njit(**_J)
def _t2_hess(y, a, c, q3):  # pragma: no cover - compiled
    return 2.0 + 2.0 * a * np.cos(2.0 * (y - c))


SQUARE = ScalarFamily("square", "plant", {"drift": _square_drift}, ("c",))
TABLE2 = ScalarFamily("table2-copy", "costs", {"value": _t2_value, "grad": _t2_grad,
                                                "hess": _t2_hess}, ("a", "c"))


# ------------------------------------------------ a law: SIDT with the switch tanh(s / width)
@nb.njit(**_J)
def _inverse_width(wp, nrm, width):  # pragma: no cover - compiled
    return 1.0 / width


@nb.njit(**_J)
def _tanh_share(dk, ta, wp, c, use_sat):  # pragma: no cover - compiled
    return ta * dk + wp * np.tanh(c * dk)


TANH_LAW = SIDT_LAW.variant("sidt-tanh", {sat_scale: _inverse_width, switch_share: _tanh_share})
_THETA, _EPS, _K0 = SIDT_GAINS[:3]


@controller(Declaration("sidt-tanh", TANH_LAW,
                        (_THETA, _EPS, _K0, Gain("width", 0.1, "width of the tanh switch",
                                                 "state units", search=(1e-3, 1.0))),
                        ("theta", "eps", "k0", "width", 1.0)))
class SidtTanh:
    """SIDT with ``eps (|v_i| + |v_j|) tanh((x_j - x_i) / width)`` as its switching term."""


@pytest.fixture
def tanh_controller():
    register(SidtTanh)
    yield SidtTanh
    CONTROLLERS.pop("sidt-tanh")


def _paper(n_members=1, **kw):
    base = sidt.scenarios.load("paper-nonconvex", delay=0.03, switch="sat", sigma=0.05)
    base = base.with_(t_end=1.0, final_window=0.5, **kw)
    rng = np.random.default_rng(4)
    return [base.with_(history=rng.uniform(-3, 3, base.n)) for _ in range(n_members)]


def _run_all(problems, **opts):
    """States of every kernel that claims the batch (the lock-step one for a batch)."""
    kernels = ["general", "fast"] + (["lockstep"] if len(problems) >= MIN_BATCH else [])
    out = {}
    for kernel in kernels:
        res = sidt.simulate_batch(problems, kernel=kernel, save_every=50, **opts)
        assert all(r.status is sidt.Status.SUCCESS for r in res), kernel  # (a kernel asked for
        # by name that cannot run the batch raises a ConfigError)
        out[kernel] = np.stack([r.states for r in res])
    return out


def test_families_of_your_own_run_on_every_kernel_as_the_built_ins_they_copy():
    built = _paper(MIN_BATCH)
    first = built[0]
    plant = SQUARE.plant(first.n, {"c": first.plant.params[:, 1]})
    costs = TABLE2.costs(first.n, {"a": first.costs.params[:, 1], "c": first.costs.params[:, 2]})
    own = [p.with_(plant=plant, costs=costs) for p in built]
    ref = _run_all(built, method="rk4", dt=1e-3)
    got = _run_all(own, method="rk4", dt=1e-3)
    for kernel, states in got.items():
        np.testing.assert_array_equal(states, ref[kernel], err_msg=kernel)
        np.testing.assert_array_equal(states, got["general"], err_msg=kernel)
    # the derived quantities read the families too: the optimum and the Hessian
    assert np.allclose(own[0].optimum.x_star, first.optimum.x_star, atol=1e-8)
    zgs = sidt.controllers.make("zero-gradient-sum")
    a = sidt.simulate(first.with_(controller=zgs, delay=0.0), method="rk4", dt=1e-3)
    b = sidt.simulate(own[0].with_(controller=zgs, delay=0.0), method="rk4", dt=1e-3)
    np.testing.assert_array_equal(a.states, b.states)


def test_a_family_of_your_own_checks_its_parameters():
    with pytest.raises(sidt.ConfigError, match=r"costs.params.c: 3 values for 5 nodes"):
        TABLE2.costs(5, {"a": 1.0, "c": [1.0, 2.0, 3.0]})
    with pytest.raises(sidt.ConfigError, match=r"costs.params.a is missing"):
        TABLE2.costs(5, {"c": 1.0})
    with pytest.raises(sidt.ConfigError, match=r"unknown parameters \['b'\]"):
        SQUARE.plant(5, {"c": 1.0, "b": 2.0})
    with pytest.raises(sidt.ConfigError, match="the formula 'grad' is missing"):
        ScalarFamily("half", "costs", {"value": _t2_value})
    with pytest.raises(sidt.ConfigError, match="numba-compiled"):
        ScalarFamily("py", "plant", {"drift": lambda y, a, b, c: y})
    plant = SQUARE.plant(5, {"c": 2.0})
    assert np.array_equal(plant.with_params({"c": 3.0}).params[:, 1], np.full(5, 3.0))


def test_a_law_variant_runs_on_every_kernel_and_sweeps_its_own_gain(tanh_controller,
                                                                        tmp_path):
    ctrl = tanh_controller(theta=0.5, eps=2.0, k0=0.5, width=0.2)
    probs = [p.with_(controller=ctrl) for p in _paper(MIN_BATCH)]
    got = _run_all(probs, method="rk4", dt=1e-3)
    for kernel, states in got.items():
        np.testing.assert_array_equal(states, got["general"], err_msg=kernel)
    sidt_states = _run_all(_paper(MIN_BATCH), method="rk4", dt=1e-3)["general"]
    assert not np.allclose(got["general"], sidt_states)  # (another law indeed)
    # the variant's switch is odd, so its terms are antisymmetric (the ring's RK4 copy
    # mirrors each edge's term to its other end)
    s = np.linspace(-3, 3, 61)
    assert np.array_equal(_tanh_share(-s, 0.7, 1.3, 5.0, True), -_tanh_share(s, 0.7, 1.3, 5.0, True))

    plan = sweep_over_controller(tmp_path, "paper-nonconvex",
                                 'kind = "sidt-tanh"\ntheta = 0.5\neps = 2.0\nk0 = 0.5',
                                 't_end = 1.0\nfinal_window = 0.5\ndt = 1e-3\nmethod = "rk4"',
                                 "width = [0.05, 0.2, 0.8]")
    assert plan.axis_names == ["width"] and len(plan.runs) == 3
    out = run_chunk(plan.spec(), [(r.idx, r.key, r.params) for r in plan.runs])
    assert [row["status"] for row in out["rows"]] == ["success"] * 3
    # each run its own width: three different runs
    assert len({row["summary"]["control_effort"] for row in out["rows"]}) == 3


def test_expression_models_run_on_the_scalar_kernels_as_the_built_ins_they_copy():
    """An expression model with m = 1 and at most three parameters is a family of scalar
    formulas: the fused and lock-step kernels run it, with the built-in families' bits for
    a copy of them (the formulas as the built-ins write them)."""
    built = _paper(MIN_BATCH)
    first = built[0]
    n = first.n
    plant = sidt.plants.expression(n, f="c*x*x", params={"c": first.plant.params[:, 1]})
    costs = sidt.costs.expression(n, phi="(x - c)**2 + a*sin(x - c)**2",
                                  grad="2.0*(x - c) + a*sin(2.0*(x - c))",
                                  params={"a": first.costs.params[:, 1],
                                          "c": first.costs.params[:, 2]})
    assert plant.family is not None and costs.family is not None
    own = [p.with_(plant=plant, costs=costs) for p in built]
    for kernel in ("fast", "lockstep"):
        ref = sidt.simulate_batch(built, kernel=kernel, method="rk4", dt=1e-3, save_every=50)
        got = sidt.simulate_batch(own, kernel=kernel, method="rk4", dt=1e-3, save_every=50)
        for a, b in zip(ref, got):
            np.testing.assert_array_equal(a.states, b.states, err_msg=kernel)
    # a gain that depends on the state: the general kernel, refused by the scalar ones
    moving = sidt.plants.expression(n, f="c*x*x", g="2 + cos(x)", params={"c": 1.0})
    with pytest.raises(sidt.ConfigError, match="input gain depends on the state"):
        sidt.simulate(first.with_(plant=moving), kernel="fast")

"""The built-in families: one formula each, the same bits through every path the kernels take."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sidt
from sidt import _model_hooks as hooks
from sidt.families import COSTS, PLANTS
from sidt.families import dispatch as D

finite = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)


def _plant_rows(name: str, c: float, b: float, n: int) -> np.ndarray:
    if name == "paper":
        return sidt.plants.paper(n, c).params
    if name == "single-integrator":
        return sidt.plants.single_integrator(n).params
    return sidt.plants.linear(n, c, b if b != 0 else 1.0).params


def _cost_rows(name: str, a: float, b: float, c: float, n: int) -> np.ndarray:
    if name == "quadratic-scalar":
        return sidt.costs.quadratic_scalar(n, a, b, c).params
    if name == "table2":
        return sidt.costs.table2(n, a, b).params
    return sidt.costs.quadratic(n, [[abs(a) + 0.1]], b, c).params


@settings(max_examples=60, deadline=None)
@given(y=st.lists(finite, min_size=3, max_size=3), c=finite, b=finite)
def test_plant_scalar_dispatch_is_the_array_hook(y, c, b):
    x = np.array(y)[:, None]
    for name, fam in PLANTS.items():
        rows = _plant_rows(name, c, b, 3)
        assert rows[0, 0] == fam.code
        out = np.empty_like(x)
        hooks.plant_f(x, rows, out)
        q = np.zeros((3, 4))
        q[:, :rows.shape[1]] = rows  # (the scalar kernels read 0.0 past a row's end)
        scalar = np.array([D.drift(fam.code, q[i, 1], q[i, 2], q[i, 3], x[i, 0])
                           for i in range(3)])
        assert np.array_equal(out[:, 0], scalar), name
        gains = np.empty(3)
        hooks.plant_g(x, rows, gains)
        assert np.array_equal(gains, [D.gain(fam.code, q[i, 1], q[i, 2], q[i, 3])
                                      for i in range(3)]), name


@settings(max_examples=60, deadline=None)
@given(y=st.lists(finite, min_size=3, max_size=3), a=finite, b=finite, c=finite)
def test_cost_scalar_dispatch_is_the_array_hook(y, a, b, c):
    x = np.array(y)[:, None]
    for name, fam in COSTS.items():
        rows = _cost_rows(name, a, b, c, 3)
        assert rows[0, 0] == fam.code
        p = np.zeros((3, 4))
        p[:, :rows.shape[1]] = rows
        val, grad, hess = np.empty(3), np.empty_like(x), np.empty((1, 1))
        hooks.cost_values(x, rows, val)
        hooks.cost_grad(x, rows, grad)
        for i in range(3):
            args = (fam.code, x[i, 0], p[i, 1], p[i, 2], p[i, 3])
            assert D.cost_value(*args) == val[i] or np.isnan(val[i]), name
            assert D.cost_grad(*args) == grad[i, 0], name
            hooks.cost_hess_row(x, i, rows, hess)
            assert D.cost_hess(*args) == hess[0, 0], name


@pytest.mark.parametrize("m", [1, 2])
def test_one_family_hook_copies_are_the_dispatching_hooks(m):
    """The hooks copied for one family (what the general kernel's loops are composed with)
    give the dispatching hooks' bits for that family."""
    rng = np.random.default_rng(7 + m)
    x = rng.normal(0.0, 3.0, (4, m))
    for name in PLANTS:
        rows = _plant_rows(name, 0.7, -1.3, 4)
        copies = hooks.for_families(name, None)
        assert set(copies) == {hooks.plant_f, hooks.plant_g}
        for hook, shape in ((hooks.plant_f, x.shape), (hooks.plant_g, (4,))):
            want, got = np.empty(shape), np.empty(shape)
            hook(x, rows, want)
            copies[hook](x, rows, got)
            assert np.array_equal(want, got), (name, hook)
    made = {"quadratic-scalar": lambda: sidt.costs.quadratic_scalar(4, 1.5, 0.4, -2.0, dim=m),
            "table2": lambda: sidt.costs.table2(4, 0.4, [0.1, 0.2, 0.3, 0.4], dim=m),
            "quadratic": lambda: sidt.costs.quadratic(4, np.eye(m) * 1.5, 0.4, -2.0)}
    assert set(made) == set(COSTS)
    for name, make in made.items():
        rows = make().params
        copies = hooks.for_families(None, name)
        assert set(copies) == {hooks.cost_values, hooks.cost_grad, hooks.cost_hess_row}
        for hook, shape in ((hooks.cost_values, (4,)), (hooks.cost_grad, x.shape)):
            want, got = np.empty(shape), np.empty(shape)
            hook(x, rows, want)
            copies[hook](x, rows, got)
            assert np.array_equal(want, got), (name, hook)
        want, got = np.empty((m, m)), np.empty((m, m))
        hooks.cost_hess_row(x, 2, rows, want)
        copies[hooks.cost_hess_row](x, 2, rows, got)
        assert np.array_equal(want, got), name
    assert hooks.for_families("paper", "table2") is hooks.for_families("paper", "table2")


def test_an_unknown_code_gives_nan_not_another_family():
    x = np.ones((2, 1))
    rows = np.full((2, 4), 9.0)
    out = np.zeros((2, 1))
    for hook in (hooks.plant_f, hooks.cost_grad):
        hook(x, rows, out)
        assert np.isnan(out).all()
    val = np.zeros(2)
    hooks.cost_values(x, rows, val)
    assert np.isnan(val).all()
    # (the scalar dispatch's last branch is the last family: such a code never reaches it)
    p = sidt.scenarios.load("paper-convex", t_end=0.1, final_window=0.05)
    fake = dataclasses.replace(p.costs, params=np.full_like(p.costs.params, 9.0))
    with pytest.raises(sidt.ConfigError, match="costs family 'quadratic-scalar' is not one"):
        sidt.simulate(p.with_(costs=fake), kernel="fast")


@pytest.mark.parametrize("m", [1, 2, 3])
def test_componentwise_families_in_rm(m):
    rng = np.random.default_rng(m)
    x = rng.normal(size=(4, m))
    a = rng.uniform(0.5, 2.0, 4)
    b = rng.normal(size=(4, m))
    c = rng.normal(size=4)
    qs = sidt.costs.quadratic_scalar(4, a, b, c, dim=m)
    t2 = sidt.costs.table2(4, a, b, dim=m)
    val, grad = np.empty(4), np.empty((4, m))
    hooks.cost_values(x, qs.params, val)
    hooks.cost_grad(x, qs.params, grad)
    np.testing.assert_allclose(val, (a[:, None] * x * x + b * x).sum(1) + c, rtol=1e-14)
    np.testing.assert_allclose(grad, 2 * a[:, None] * x + b, rtol=1e-14)
    hooks.cost_values(x, t2.params, val)
    hooks.cost_grad(x, t2.params, grad)
    e = x - b
    np.testing.assert_allclose(val, (e * e + a[:, None] * np.sin(e) ** 2).sum(1), rtol=1e-13)
    np.testing.assert_allclose(grad, 2 * e + a[:, None] * np.sin(2 * e), rtol=1e-13)

"""Expression models: derived derivatives, the generated module and its interface, parameters
(broadcast, swapped without recompiling, checked), Assumption 1 on a constant gain.  These
tests call the generated functions only (no simulation kernel is compiled)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import sidt
from sidt.errors import ConfigError

PHI2 = "(x[0] - c)**2 + 0.5*(x[1] + c)**2 + w*log(cosh(x[0] - x[1]))"


@pytest.fixture(scope="module")
def costs2():
    return sidt.costs.expression(3, phi=PHI2, dim=2, params={"c": [-1.0, 0.0, 2.0], "w": 0.5})


def _fd_grad(costs, i, z, h=1e-6):
    return np.array([(costs.node_value(i, z + h * e) - costs.node_value(i, z - h * e)) / (2 * h)
                     for e in np.eye(z.size)])


def test_derived_gradient_and_hessian_match_finite_differences(costs2):
    rng = np.random.default_rng(0)
    for i in range(3):
        for z in rng.uniform(-2, 2, size=(5, 2)):
            np.testing.assert_allclose(costs2.node_gradient(i, z), _fd_grad(costs2, i, z),
                                       rtol=1e-7, atol=1e-7)
            H = costs2.node_hessian(i, z)
            fd = np.column_stack([(costs2.node_gradient(i, z + 1e-6 * e)
                                   - costs2.node_gradient(i, z - 1e-6 * e)) / 2e-6
                                  for e in np.eye(2)])
            np.testing.assert_allclose(H, fd, rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(H, H.T, atol=1e-12)
    # the closed form: phi_0 at its own minimiser region
    c, w = -1.0, 0.5
    z = np.array([0.3, -0.7])
    expected = (z[0] - c) ** 2 + 0.5 * (z[1] + c) ** 2 + w * np.log(np.cosh(z[0] - z[1]))
    assert costs2.node_value(0, z) == pytest.approx(expected, rel=1e-14)


def test_the_interface_for_the_fast_kernels(costs2):
    info = costs2.expression
    assert info.param_names == ("c", "w")
    assert info.dim == 2 and not info.has_scalar_forms
    assert info.path.is_file() and info.source_hash in info.path.name
    assert info.module.SOURCE_HASH == info.source_hash
    assert costs2.params.shape == (3, 2) and np.all(costs2.params[:, 1] == 0.5)
    x0, x1 = sp.Symbol("x[0]", real=True), sp.Symbol("x[1]", real=True)
    assert sp.simplify(info.exprs["grad"][1] - sp.diff(info.exprs["phi"], x1)) == 0
    assert info.exprs["hess"][0][1] == info.exprs["hess"][1][0]
    assert x0 in info.exprs["phi"].free_symbols
    for name in ("phi_row", "grad_row", "hess_row", "cost_values", "cost_grad", "cost_hess_row"):
        assert hasattr(info.module, name)
    assert not hasattr(info.module, "value_s")


def test_scalar_forms_agree_with_the_row_functions():
    plant = sidt.plants.expression(4, f="a*x**2 - sin(x) + b", g="1 + 0.5*cos(x)",
                                   params={"a": [1, 2, 3, 4], "b": 0.25})
    costs = sidt.costs.expression(4, phi="(x - c)**2 + d*sin(x - c)**2 + e0*x",
                                  params={"c": [1, 2, 1, 2], "d": 2.0, "e0": 0.1})
    pm, cm = plant.expression.module, costs.expression.module
    assert plant.expression.has_scalar_forms and costs.expression.has_scalar_forms
    for y in np.linspace(-3, 3, 13):
        for i in range(4):
            p, q = plant.params[i], costs.params[i]
            row = np.array([y])
            assert pm.drift_s(y, p[0], p[1], 0.0) == pm.f_row(row, p)[0]
            assert pm.gain_s(y, p[0], p[1], 0.0) == pm.g_row(row, p)
            assert cm.value_s(y, q[0], q[1], q[2]) == cm.phi_row(row, q)
            assert cm.grad_s(y, q[0], q[1], q[2]) == cm.grad_row(row, q)[0]
            assert cm.hess_s(y, q[0], q[1], q[2]) == cm.hess_row(row, q)[0, 0]
            # the row functions are the hooks' formulas, node by node
            assert plant.drift(np.full((4, 1), y))[i, 0] == pm.f_row(row, p)[0]
            assert costs.gradients(np.full((4, 1), y))[i, 0] == cm.grad_row(row, q)[0]
    # more than three parameters: no scalar forms
    many = sidt.costs.expression(2, phi="a*x**2 + b*x + c + d", params=dict(a=1, b=2, c=3, d=4))
    assert not many.expression.has_scalar_forms and not hasattr(many.expression.module, "value_s")


def test_a_model_compiles_once_and_loads_from_the_cache():
    a = sidt.costs.expression(2, phi="x**4 + q*x", params={"q": 1.0})
    b = sidt.costs.expression(7, phi="x**4 + q*x", params={"q": [1, 2, 3, 4, 5, 6, 7]})
    assert a.expression.module is b.expression.module and a.value is b.value
    other = sidt.costs.expression(2, phi="x**4 + q*x + 1", params={"q": 1.0})
    assert other.expression.source_hash != a.expression.source_hash


def test_params_broadcast_and_with_params_keeps_the_compiled_code():
    plant = sidt.plants.expression(3, f="a*x - b", g="g0", params={"a": 2.0, "b": [1, 2, 3],
                                                                    "g0": 1.0})
    assert plant.params.tolist() == [[2, 1, 1], [2, 2, 1], [2, 3, 1]]
    assert plant.spec == {"kind": "expression", "f": "a*x - b", "g": "g0",
                          "params": {"a": 2.0, "b": [1.0, 2.0, 3.0], "g0": 1.0}}
    new = plant.with_params({"a": [1, 2, 3]})
    assert new.f is plant.f and new.g is plant.g and new.expression is plant.expression
    assert new.params[:, 0].tolist() == [1, 2, 3] and new.params[:, 1].tolist() == [1, 2, 3]
    assert new.spec["params"]["a"] == [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(new.drift(np.ones((3, 1))).ravel(), [0.0, 0.0, 0.0])
    rows = new.with_params(np.array([[5.0, 0.0, 1.0]] * 3))     # a matrix, as for custom
    assert rows.spec["params"] == {"a": 5.0, "b": 0.0, "g0": 1.0}
    bigger = plant.with_params({"b": [0, 0, 0, 0, 0]}, n=5)
    assert bigger.n == 5 and bigger.params[:, 0].tolist() == [2.0] * 5
    for make, fragment in [
        (lambda: plant.with_params({"z": 1}), "plant.params: 'z' is not a parameter of this "
                                              "model (declared: a, b, g0)"),
        (lambda: plant.with_params({"a": [1, 2]}), "plant.params.a must be a number or 3"),
        (lambda: plant.with_params(np.ones((3, 2))), "must have 3 column(s)"),
        (lambda: plant.with_params({"a": 1}, n=4), "plant.params.b differs between nodes"),
        (lambda: plant.with_params({"g0": [1, 0, 1]}), "plant.g is 0 at node 1"),
    ]:
        with pytest.raises(ConfigError) as info:
            make()
        assert fragment in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_a_constant_zero_gain_is_refused_as_for_the_builtins():
    with pytest.raises(ConfigError, match=r"plant.g is 0 at node 2 .*Assumption 1"):
        sidt.plants.expression(3, f="x", g="b", params={"b": [1, -1, 0]})
    with pytest.raises(ConfigError, match="plant.g is 1e-12"):
        sidt.plants.expression(2, f="x", g="1e-12")
    assert not sidt.plants.expression(2, f="x", g="2*b", params={"b": 1}).expression.gain_uses_state
    # a gain that depends on the state is checked where the controller divides by it
    p = sidt.plants.expression(2, f="x", g="x", g_min=0.1)
    assert p.expression.gain_uses_state
    assert p.g_min == 0.1 and p.gain(np.array([[0.0], [2.0]])).tolist() == [0.0, 2.0]


def test_problem_dimension_must_match():
    net = sidt.Network.from_laplacian([[1, -1], [-1, 1]])
    plant = sidt.plants.expression(2, f=["x[1]", "-x[0]"])
    costs = sidt.costs.expression(2, phi="x**2")
    with pytest.raises(ConfigError, match=r"plant.f has 2 component\(s\) but the state has m = 1"):
        sidt.Problem(network=net, plant=plant, costs=costs, controller=sidt.SIDT())


def test_with_params_changes_the_optimum():
    net = sidt.Network.from_laplacian([[1, -1], [-1, 1]])
    costs = sidt.costs.expression(2, phi="(x - c)**2 + 0.5*sin(x - c)**2", params={"c": [1, 3]})
    p = sidt.Problem(network=net, plant=sidt.plants.single_integrator(2), costs=costs,
                     controller=sidt.SIDT(eps=5.0))
    assert p.optimum.x_star[0] == pytest.approx(2.0, abs=1e-8)
    q = p.with_(**{"costs.c": [2, 4]})
    assert q.optimum.x_star[0] == pytest.approx(3.0, abs=1e-8)
    with pytest.raises(ConfigError, match="only expression models have named parameters"):
        p.with_(**{"plant.a": 1.0})


def test_a_given_gradient_in_r2_and_its_derived_hessian():
    c = sidt.costs.expression(2, phi="x[0]**2 + x[0]*x[1] + 2*x[1]**2", dim=2,
                              grad=["2*x[0] + x[1]", "x[0] + 4*x[1]"])
    z = np.array([0.5, -1.5])
    assert c.node_gradient(0, z).tolist() == [2 * 0.5 - 1.5, 0.5 - 6.0]
    np.testing.assert_array_equal(c.node_hessian(1, z), [[2.0, 1.0], [1.0, 4.0]])
    assert c.spec["grad"] == ["2*x[0] + x[1]", "x[0] + 4*x[1]"]
    assert c.expression.trees["grad"][1].kind == "binop"


def test_constant_exponents_compile_as_written():
    p = sidt.plants.expression(1, f="x**-2 + x**(1/2) + 2**-1")
    assert p.drift(np.array([[4.0]]))[0, 0] == 1 / 16 + 2 + 0.5
    src = p.expression.path.read_text()
    assert "(s0 ** (-2))" in src and "(s0 ** (1.0 / 2.0))" in src and "(2.0 ** (-1))" in src

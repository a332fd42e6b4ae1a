"""The consensus optimum x* = argmin_z sum_i phi_i(z) against closed forms / brute force."""

import re

import numpy as np
import pytest
from scipy import optimize

import sidt
from sidt.analysis import find_optimum


def test_quadratic_scalar_closed_form_m1():
    a = np.array([1.0, 0.5, 2.0, 3.0])
    b = np.array([1.0, -2.0, 4.0, 0.5])
    c = np.array([1.0, 2.0, 3.0, 4.0])
    costs = sidt.costs.quadratic_scalar(4, a, b, c)
    opt = find_optimum(costs)
    z = -b.sum() / (2 * a.sum())
    assert opt.x_star == pytest.approx([z], abs=1e-10)
    assert opt.phi_star == pytest.approx(a.sum() * z * z + b.sum() * z + c.sum(), abs=1e-10)
    assert opt.grad_norm < 1e-8
    assert len(opt.minima) == 1


def test_paper_convex_optimum():
    opt = sidt.scenarios.load("paper-convex").optimum
    assert opt.x_star == pytest.approx([-1.5], abs=1e-12)
    assert opt.phi_star == pytest.approx(3.75, abs=1e-12)


def test_quadratic_scalar_closed_form_m2():
    rng = np.random.default_rng(3)
    n, m = 5, 2
    a = rng.uniform(0.2, 2.0, n)
    b = rng.standard_normal((n, m))
    opt = find_optimum(sidt.costs.quadratic_scalar(n, a, b, dim=m))
    np.testing.assert_allclose(opt.x_star, -b.sum(axis=0) / (2 * a.sum()), atol=1e-8)


@pytest.mark.parametrize("m", [2, 3])
def test_quadratic_matrix_closed_form(m):
    rng = np.random.default_rng(m)
    n = 4
    Q = np.array([(lambda B: B @ B.T + 0.1 * np.eye(m))(rng.standard_normal((m, m))) for _ in range(n)])
    b = 3 * rng.standard_normal((n, m))
    c = rng.standard_normal(n)
    costs = sidt.costs.quadratic(n, Q, b, c)
    opt = find_optimum(costs)
    x = -np.linalg.solve(Q.sum(axis=0), b.sum(axis=0))
    np.testing.assert_allclose(opt.x_star, x, atol=1e-8)
    phi = sum(0.5 * x @ Q[i] @ x + b[i] @ x + c[i] for i in range(n))
    assert opt.phi_star == pytest.approx(phi, abs=1e-9)
    # the Costs accessors agree with the formula
    X = rng.standard_normal((n, m))
    np.testing.assert_allclose(costs.gradients(X), np.einsum("ikl,il->ik", Q, X) + b, atol=1e-12)
    np.testing.assert_allclose(costs.values(X),
                               0.5 * np.einsum("ik,ikl,il->i", X, Q, X) + (b * X).sum(1) + c, atol=1e-12)


def test_table2_paper_nonconvex():
    problem = sidt.scenarios.load("paper-nonconvex")
    opt = problem.optimum
    c = np.array([1.0, 2.0, 1.0, 2.0, 1.0])
    assert opt.x_star[0] == pytest.approx(1.37294, abs=1e-5)
    z = opt.x_star[0]
    grad = np.sum(2 * (z - c) + 2 * np.sin(2 * (z - c)))  # d/dz of (z-c)^2 + 2 sin^2(z-c)
    assert abs(grad) < 1e-9
    zs = np.linspace(-10, 10, 400001)
    Phi = ((zs[:, None] - c) ** 2 + 2 * np.sin(zs[:, None] - c) ** 2).sum(1)
    assert abs(zs[Phi.argmin()] - z) < 1e-4
    assert opt.phi_star == pytest.approx(Phi.min(), abs=1e-8)


def test_regression_paper_nonconvex_description_states_x_star():
    """Regression (fixed) (src/sidt/scenarios/paper-nonconvex.toml, `description`): it says
    "Exact optimum x* = 1.3773", but the exact optimum is x* = 1.37294 (1.3773 looks like the
    decimals of phi* = 3.37737).  Fails until the description is corrected."""
    problem = sidt.scenarios.load("paper-nonconvex")
    stated = float(re.search(r"x\* = ([0-9.]+)", problem.description).group(1))
    assert stated == pytest.approx(problem.optimum.x_star[0], abs=1e-4)


# Table II family with a = 2 (curvature in [-2, 6]) and centres chosen so that Phi has two
# local minima per component with different values (checked below), the global one NOT the
# one nearest the mean of the centres.
C0 = np.array([0.0, 3.0, 0.4, 3.3])
C1 = 3.3 - C0  # mirrored: the global minimiser of component 1 is on the other side


def phi_component(z, c):
    z = np.asarray(z, float)[..., None]
    return ((z - c) ** 2 + 2.0 * np.sin(z - c) ** 2).sum(-1)


def brute_force_1d(c):
    zs = np.linspace(-5, 10, 300001)
    v = phi_component(zs, c)
    k = np.flatnonzero((v[1:-1] < v[:-2]) & (v[1:-1] < v[2:])) + 1
    mins = [optimize.minimize_scalar(lambda t: float(phi_component(t, c)),
                                     bounds=(zs[j - 1], zs[j + 1]), method="bounded",
                                     options={"xatol": 1e-12}).x for j in k]
    return np.array(mins), zs[v.argmin()]


def test_table2_multiple_minima_m1():
    mins, zbest = brute_force_1d(C0)
    assert mins.size == 2  # the test premise: two local minima
    vals = phi_component(mins, C0)
    assert abs(vals[0] - vals[1]) > 1e-2
    opt = find_optimum(sidt.costs.table2(4, 2.0, C0))
    assert opt.x_star[0] == pytest.approx(mins[np.argmin(vals)], abs=1e-6)
    assert opt.x_star[0] == pytest.approx(zbest, abs=1e-4)
    assert len(opt.minima) == 2
    assert opt.minima[1][0] == pytest.approx(mins[np.argmax(vals)], abs=1e-6)
    assert len(opt.stationary) == 3  # two minima and the maximum between them


def test_table2_multistart_m2_finds_global_minimum():
    # m = 2 uses the BFGS multi-start: four local minima, one global
    costs = sidt.costs.table2(4, 2.0, np.column_stack([C0, C1]), dim=2)
    opt = find_optimum(costs)
    # brute force on a dense 2-D grid (Phi is separable, but we do not rely on it here)
    g = np.linspace(-2, 5, 1401)
    P = phi_component(g, C0)[:, None] + phi_component(g, C1)[None, :]
    i, j = np.unravel_index(P.argmin(), P.shape)
    z_grid = np.array([g[i], g[j]])
    assert np.linalg.norm(opt.x_star - z_grid) < 1e-2
    ref = optimize.minimize(lambda z: phi_component(z[0], C0) + phi_component(z[1], C1), z_grid,
                            method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14}).x
    np.testing.assert_allclose(opt.x_star, ref, atol=1e-6)
    assert opt.phi_star == pytest.approx(P.min(), abs=1e-4)
    assert opt.phi_star <= P.min() + 1e-12
    assert len(opt.minima) == 4
    np.testing.assert_allclose(costs.total_gradient(opt.x_star), 0.0, atol=1e-8)


def test_overflowing_or_constant_costs_are_one_line_errors_not_a_scan_per_grid_point():
    # Phi = 3e308 + ... overflows to inf at every grid point; a flat Phi is minimal
    # everywhere: each was a refinement per grid point (minutes) before it was an error
    with pytest.raises(sidt.ConfigError, match="not finite anywhere"):
        find_optimum(sidt.costs.quadratic_scalar(3, 1.0, [1.0, 2.0, 3.0], 1e308))
    with pytest.raises(sidt.ConfigError, match="constant on the search box"):
        find_optimum(sidt.costs.quadratic_scalar(3, 0.0, 0.0, 1.0))


def _flat_bottom(x, p):
    return abs(x[0] - p[0]) + abs(x[0] - p[0] - 1.0)


def _flat_bottom_grad(x, p):
    return np.array([np.sign(x[0] - p[0]) + np.sign(x[0] - p[0] - 1.0)])


def test_a_plateau_of_minimisers_is_one_minimum_inside_it():
    costs = sidt.costs.custom(2, 1, _flat_bottom, _flat_bottom_grad, params=[[0.0], [0.0]])
    opt = find_optimum(costs)
    assert 0.0 <= opt.x_star[0] <= 1.0
    assert opt.phi_star == pytest.approx(2.0, abs=1e-12)
    assert len(opt.minima) == 1

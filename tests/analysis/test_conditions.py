"""Condition checks on cost families with known constants, and the bound scan."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.analysis import bound_scan, check_conditions


def test_quadratic_constants_are_exact():
    problem = sidt.scenarios.load("paper-convex")   # phi_i = x^2 + i x + i: L = m = mu = 2
    rep = check_conditions(problem, 3.0)
    assert rep.eps_ok and rep.assumption1 and rep.assumption3 and rep.assumption4
    assert np.allclose(rep.lipschitz, 2.0, rtol=1e-6)
    assert np.allclose(rep.strong_convexity, 2.0, rtol=1e-6)
    assert np.allclose(rep.pl_constant, 2.0, rtol=1e-4)   # PL constant of a x^2 is 2a
    assert rep.theorem1_applies and rep.theorem2_applies
    assert rep.all_stationary_global and rep.notes == []


def test_matrix_quadratic_constants_in_R2():
    n = 3
    Q = np.array([[4.0, 1.0], [1.0, 2.0]])
    costs = sidt.costs.quadratic(n, Q, b=[[1, 0], [0, 1], [1, 1]])
    net = sidt.Network.from_edges(n, [(0, 1), (1, 2)])
    problem = sidt.Problem(net, sidt.plants.single_integrator(n), costs, sidt.SIDT(eps=6),
                           history=np.zeros((n, 2)))
    rep = check_conditions(problem, 2.0, n_samples=64)
    eig = np.linalg.eigvalsh(Q)
    assert np.allclose(rep.lipschitz, eig.max(), rtol=1e-6)
    assert np.allclose(rep.strong_convexity, eig.min(), rtol=1e-6)
    assert rep.theorem1_applies


def test_table2_family_curvature_range_is_minus2_to_6():
    problem = sidt.scenarios.load("paper-nonconvex")
    rep = check_conditions(problem, 6.0, n_samples=2048)
    assert min(rep.strong_convexity) == pytest.approx(-2.0, abs=1e-3)
    assert max(rep.lipschitz) == pytest.approx(6.0, abs=1e-3)
    assert not rep.assumption3 and rep.assumption4
    assert not rep.theorem1_applies and rep.theorem2_applies
    assert any("Assumption 3 fails" in note for note in rep.notes)
    assert 0.1 < min(rep.pl_constant) < 2.0
    assert rep.all_stationary_global and len(rep.stationary_points) == 1


def test_failing_conditions_are_reported():
    problem = sidt.scenarios.load("paper-convex", eps=4.0)
    rep = check_conditions(problem, 1.0, n_samples=32)
    assert not rep.eps_ok and rep.eps_required == 10
    assert not rep.theorem1_applies and not rep.theorem2_applies
    assert any("eps = 4 < 2n = 10" in note for note in rep.notes)
    assert any("Neither theorem applies" in note for note in rep.notes)
    # an input gain below g_min violates Assumption 1
    weak = problem.with_(plant=sidt.plants.linear(5, 0.0, 1e-12), eps=11.0)
    rep = check_conditions(weak, 1.0, n_samples=32)
    assert not rep.assumption1 and not rep.theorem1_applies


def test_bound_scan_residual_grows_with_delay():
    problem = sidt.scenarios.load("paper-convex", t_end=30.0, final_window=5.0)
    rows = bound_scan(problem, [0.0, 0.01, 0.03, 0.05])
    spreads = [r["final_spread"] for r in rows]
    assert spreads == sorted(spreads) and spreads[-1] > 10 * spreads[0]
    sat = bound_scan(problem, [0.02], sigmas=[0.05, 0.5], switch="sat")
    assert [r["sigma"] for r in sat] == [0.05, 0.5] and all(r["switch"] == "sat" for r in sat)
    assert sat[1]["final_spread"] < sat[0]["final_spread"]

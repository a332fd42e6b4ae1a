"""An expression copy of the paper's plant and costs gives the built-in results: the same
bits on the general kernel with the sat law (several delays) and at d = 0 (sign law), RK4,
both paper examples; and the optimum search finds the same x*."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from tests.expression_models import expression_copy

TOL = 1e-12


@pytest.mark.parametrize("name", ["paper-convex", "paper-nonconvex"])
def test_same_numbers_sat_and_d0(name):
    base, expr = expression_copy(name)
    assert base.solver.method == "rk4"
    cases = [("sat", d) for d in (0.0, 0.01, 0.03, 0.05)] + [("sign", 0.0)]
    for switch in ("sat", "sign"):
        delays = [d for s, d in cases if s == switch]
        rb = sidt.simulate_batch([base.with_(delay=d, switch=switch, sigma=0.05) for d in delays])
        re_ = sidt.simulate_batch([expr.with_(delay=d, switch=switch, sigma=0.05) for d in delays])
        for d, a, b in zip(delays, rb, re_):
            assert a.status is b.status is sidt.Status.SUCCESS, (switch, d)
            np.testing.assert_array_equal(a.times, b.times)
            assert np.max(np.abs(a.states - b.states)) <= TOL, (switch, d)
            for key in ("final_spread", "optimality_gap", "ultimate_bound", "consensus_error",
                        "control_effort", "cost_gap"):
                assert abs(a.metrics[key] - b.metrics[key]) <= TOL * max(1.0, abs(a.metrics[key])), key
    np.testing.assert_allclose(expr.optimum.x_star, base.optimum.x_star, atol=1e-9)


def test_derived_gradient_is_close():
    """With the gradient derived by sympy (2 a sin cos, not the built-in a sin 2e) the
    formulas differ in the last bit; the trajectories stay within 1e-9."""
    base, expr = expression_copy("paper-nonconvex", grad=False)
    a = sidt.simulate(base.with_(delay=0.03, switch="sat", t_end=20.0, final_window=5.0))
    b = sidt.simulate(expr.with_(delay=0.03, switch="sat", t_end=20.0, final_window=5.0))
    assert np.max(np.abs(a.states - b.states)) < 1e-9

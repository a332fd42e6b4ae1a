"""User-callable plants and costs: new parameters reuse the compiled functions and kernel."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.errors import ConfigError
from sidt.engine.general import kernel_for, member_loop_name
from tests.user_model import paper_costs, paper_plant, user_costs, user_plant


def test_with_params_shares_the_compiled_kernel():
    a_plant, a_costs = paper_plant(5), paper_costs()
    b_plant = user_plant(np.tile([0.5, 2.0, 0.0], (3, 1)), g_min=0.1)
    b_costs = user_costs(np.tile([1.0, 0.0], (3, 1)))
    assert b_plant.f is a_plant.f and b_plant.g is a_plant.g
    assert b_costs.value is a_costs.value and b_costs.grad is a_costs.grad
    entry = member_loop_name("members", False)
    assert kernel_for(a_plant, a_costs, entry) is kernel_for(b_plant, b_costs, entry)
    assert b_plant.n == 3 and b_plant.g_min == 0.1 and a_plant.g_min == 1e-10
    x = np.array([[1.0], [2.0], [-1.0]])
    np.testing.assert_allclose(b_plant.drift(x), 0.5 * x * x)
    np.testing.assert_allclose(b_plant.gain(x), 2.0)
    np.testing.assert_allclose(b_costs.gradients(x), 2 * x + 1.0)
    # a 1-D row is shared by all nodes
    np.testing.assert_array_equal(a_plant.with_params([2.0, 1.0, 0.0]).params[:, 0], 2.0)


def test_with_params_errors_name_the_field():
    with pytest.raises(ConfigError, match="plant.params: with_params is for user-callable"):
        sidt.plants.paper(5).with_params([1.0, 1.0])
    with pytest.raises(ConfigError, match="costs.params: with_params is for user-callable"):
        sidt.costs.quadratic_scalar(5, 1.0, 1.0).with_params([1.0])
    with pytest.raises(ConfigError, match="plant.params must have 3 column"):
        paper_plant(5).with_params(np.ones((5, 2)))
    with pytest.raises(ConfigError, match="costs.params must have shape"):
        paper_costs().with_params(np.ones((4, 2)))

"""One user-callable plant and one user-callable cost, shared by every test that needs them.

Each distinct set of user functions compiles its own copy of the general kernel (about a
minute on the CI machine), so the tests share these two and vary only the parameters
(:meth:`sidt.plants.Plant.with_params`, :meth:`sidt.costs.Costs.with_params`), which
reuses the compiled kernel.

* plant: ``f(x) = p0 x^2``, ``g(x) = p1 + p2 x`` — rows ``(1, 1, 0)`` are the paper's plant;
* costs: ``phi(x) = x^2 + p0 x + p1`` — rows ``(i, i)`` are the paper's convex costs.
"""

from __future__ import annotations

import functools

import numpy as np

import sidt


def _f(x, p):
    return p[0] * x * x


def _g(x, p):
    return p[1] + p[2] * x[0]


def _value(x, p):
    return x[0] * x[0] + p[0] * x[0] + p[1]


def _grad(x, p):
    return np.array([2.0 * x[0] + p[0]])


@functools.cache
def _base() -> tuple[sidt.plants.Plant, sidt.costs.Costs]:
    plant = sidt.plants.custom(1, 1, _f, _g, params=[[1.0, 1.0, 0.0]])
    costs = sidt.costs.custom(1, 1, _value, _grad, params=[[0.0, 0.0]], convex=True)
    return plant, costs


def user_plant(rows, g_min: float = 1e-10) -> sidt.plants.Plant:
    """The shared user plant with parameter rows ``rows`` (n, 3): ``(p0, p1, p2)``."""
    rows = np.asarray(rows, dtype=float)
    return _base()[0].with_params(rows, n=rows.shape[0], g_min=g_min)


def user_costs(rows) -> sidt.costs.Costs:
    """The shared user costs with parameter rows ``rows`` (n, 2): ``(p0, p1)``."""
    rows = np.asarray(rows, dtype=float)
    return _base()[1].with_params(rows, n=rows.shape[0])


def paper_plant(n: int = 5) -> sidt.plants.Plant:
    """The paper's plant ``x' = x^2 + u`` written as user functions."""
    return user_plant(np.tile([1.0, 1.0, 0.0], (n, 1)))


def paper_costs() -> sidt.costs.Costs:
    """The paper's convex costs ``x^2 + i x + i`` (i = 1..5) written as user functions."""
    i = np.arange(1.0, 6.0)
    return user_costs(np.column_stack([i, i]))

"""Expression copies of the paper's models, shared by the expression-model tests (one set of
hooks per model, so each test module compiles its kernel copy at most once, and later
processes load it from numba's disk cache)."""

from __future__ import annotations

import sidt

#: the paper's plant f = c x^2, g = 1
PAPER_F = "c*x**2"
#: Table I, a x^2 + b x + c
TABLE1 = "a*x**2 + b*x + c"
#: Table II, (x - c)^2 + a sin^2(x - c), and its gradient written as the built-in family has it
TABLE2 = "(x - c)**2 + a*sin(x - c)**2"
TABLE2_GRAD = "2*(x - c) + a*sin(2*(x - c))"


def paper_plant(n: int) -> sidt.plants.Plant:
    return sidt.plants.expression(n, f=PAPER_F, g="1", params={"c": 1.0})


def table1(n: int, b, c) -> sidt.costs.Costs:
    return sidt.costs.expression(n, phi=TABLE1, params={"a": 1.0, "b": b, "c": c})


def table2(n: int, a, c, grad: bool = True) -> sidt.costs.Costs:
    return sidt.costs.expression(n, phi=TABLE2, params={"a": a, "c": c},
                                 grad=TABLE2_GRAD if grad else None)


def expression_copy(name: str, *, grad: bool = True) -> tuple[sidt.Problem, sidt.Problem]:
    """The built-in scenario ``name`` (paper-convex or paper-nonconvex) and its copy with
    expression plant and costs."""
    base = sidt.scenarios.load(name)
    n = base.n
    if name == "paper-convex":
        costs = table1(n, [1, 2, 3, 4, 5], [1, 2, 3, 4, 5])
    else:
        costs = table2(n, 2.0, [1, 2, 1, 2, 1], grad=grad)
    return base, base.with_(plant=paper_plant(n), costs=costs)

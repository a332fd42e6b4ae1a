"""Sympy expressions built from checked trees, their derivatives, and their printing as code.

The trees come from :func:`sidt.expressions.safe.parse`; nothing here reads expression text.
Derivatives are taken symbolically: the gradient and Hessian of a cost, exact up to the
usual rules at kinks (``d|x|/dx = sign(x)``; a Dirac delta from differentiating a sign or
a step is dropped: it is zero almost everywhere).  Every derivative is size-checked so a
small expression with an explosive derivative is refused instead of compiled.
"""

from __future__ import annotations

import math
from typing import Sequence

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from ..errors import ConfigError
from .safe import Node

__all__ = ["build", "state_symbols", "param_symbols", "gradient", "hessian", "to_code",
           "MAX_OPS"]

#: largest expression (sympy operation count) that is compiled
MAX_OPS = 4000

_FUNCS = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log,
    "sqrt": sp.sqrt, "abs": sp.Abs, "tanh": sp.tanh, "sinh": sp.sinh, "cosh": sp.cosh,
    "arctan": sp.atan, "atan": sp.atan, "arcsin": sp.asin, "asin": sp.asin,
    "arccos": sp.acos, "acos": sp.acos, "arcsinh": sp.asinh, "asinh": sp.asinh,
}


def state_symbols(dim: int) -> tuple[sp.Symbol, ...]:
    """The state's symbols: ``x`` for m = 1, else ``x[0]`` ... ``x[m-1]`` (as named)."""
    if dim == 1:
        return (sp.Symbol("x", real=True),)
    return tuple(sp.Symbol(f"x[{k}]", real=True) for k in range(dim))


def param_symbols(names: Sequence[str]) -> tuple[sp.Symbol, ...]:
    """One real symbol per parameter name."""
    return tuple(sp.Symbol(name, real=True) for name in names)


def _number(text: str, field: str) -> sp.Expr:
    value = int(text) if text.lstrip("-").isdigit() else float(text)
    if isinstance(value, int):
        return sp.Integer(value)
    if not math.isfinite(value):
        raise ConfigError(f"{field}: the literal {text} is not a finite number")
    return sp.Float(value)


def build(tree: Node, field: str, dim: int, params: Sequence[str]) -> sp.Expr:
    """The sympy expression of a checked tree (no text is parsed or evaluated here).

    Raises ConfigError when the expression has a complex or infinite constant value in it
    (``sqrt(-1)``, ``log(0)``) or is larger than :data:`MAX_OPS` operations.
    """
    xs = state_symbols(dim)
    ps = dict(zip(params, param_symbols(params)))
    consts = {"pi": sp.pi, "e": sp.E}
    done: dict[int, sp.Expr] = {}
    stack: list[tuple[Node, bool]] = [(tree, False)]
    while stack:
        node, expanded = stack.pop()
        if node.args and not expanded:
            stack.append((node, True))
            stack.extend((a, False) for a in node.args)
            continue
        args = [done[id(a)] for a in node.args]
        if node.kind == "num":
            out = _number(str(node.value), field)
        elif node.kind == "state":
            out = xs[int(node.value)]
        elif node.kind == "param":
            out = ps[str(node.value)]
        elif node.kind == "const":
            out = consts[str(node.value)]
        elif node.kind == "neg":
            out = -args[0]
        elif node.kind == "call":
            out = _FUNCS[str(node.value)](args[0])
        else:
            a, b = args
            op = node.value
            out = a + b if op == "+" else a - b if op == "-" else a * b if op == "*" else \
                a / b if op == "/" else a ** b
        done[id(node)] = out
    expr = done[id(tree)]
    check(expr, field)
    return expr


def check(expr: sp.Expr, field: str) -> None:
    """Refuse complex or infinite constants and oversized expressions."""
    if expr.has(sp.I) or expr.has(sp.zoo) or expr.has(sp.nan) or expr.has(sp.oo):
        raise ConfigError(f"{field}: the expression has a complex or infinite constant in it "
                          f"({_short(expr)}), e.g. sqrt of a negative number or log(0)")
    ops = sp.count_ops(expr)
    if ops > MAX_OPS:
        raise ConfigError(f"{field}: the expression has {ops} operations; at most {MAX_OPS} are "
                          "compiled (a derivative may have grown: give grad yourself)")


def _short(expr: sp.Expr) -> str:
    s = str(expr)
    return s if len(s) <= 60 else s[:57] + "..."


def _diff(expr: sp.Expr, var: sp.Symbol, field: str) -> sp.Expr:
    d = sp.diff(expr, var)
    d = d.replace(lambda e: isinstance(e, sp.DiracDelta), lambda e: sp.Integer(0))
    check(d, field)
    return d


def gradient(phi: sp.Expr, dim: int, field: str) -> tuple[sp.Expr, ...]:
    """``grad phi`` by the state symbols."""
    return tuple(_diff(phi, x, f"{field} (its derivative by {x})") for x in state_symbols(dim))


def hessian(grad: Sequence[sp.Expr], dim: int, field: str) -> tuple[tuple[sp.Expr, ...], ...]:
    """The Jacobian of ``grad`` by the state symbols (the Hessian of the cost)."""
    xs = state_symbols(dim)
    return tuple(tuple(_diff(g, x, f"{field} (its second derivative)") for x in xs) for g in grad)


class _Printer(PythonCodePrinter):
    """Python code that numba compiles: floats printed exactly (``repr``), integers beyond
    2**53 as floats, ``math`` functions, no Dirac deltas."""

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": True, "strict": True})

    def _print_Float(self, expr: sp.Float) -> str:
        v = float(expr)
        if math.isinf(v):
            return "math.inf" if v > 0 else "(-math.inf)"
        return repr(v)

    def _print_Integer(self, expr: sp.Integer) -> str:
        v = int(expr)
        if abs(v) < 2 ** 53:
            return str(v)
        if abs(v) < 2 ** 1023:
            return repr(float(v))
        return "math.inf" if v > 0 else "(-math.inf)"

    def _print_Rational(self, expr: sp.Rational) -> str:
        p, q = int(expr.p), int(expr.q)
        if abs(p) < 2 ** 53 and q < 2 ** 53:
            return f"({p}/{q})"
        return repr(float(expr))


def to_code(expr: sp.Expr, names: dict[sp.Symbol, str]) -> str:
    """Python source of ``expr`` with the symbols renamed to ``names`` (local variables)."""
    local = {s: sp.Symbol(n, real=True) for s, n in names.items()}
    return _Printer().doprint(expr.xreplace(local))

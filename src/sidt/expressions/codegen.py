"""Python source for an expression model (what :mod:`sidt.expressions.cache` stores).

A model's module defines, compiled by numba (``cache=True, error_model="numpy"``):

* one scalar function per formula, ``_f0(s0, .., q0, ..)`` (states ``s``, parameters ``q``;
  inlined where called):
  a formula the user wrote is compiled from its checked tree, in the order written; a
  derived one (gradient, Hessian) from sympy's expression;
* row functions of one node, ``x`` (m,) and ``p`` (P,): ``f_row, g_row`` (plants) or
  ``phi_row, grad_row, hess_row`` (costs);
* the array hooks the kernels call (:mod:`sidt._model_hooks`): ``plant_f, plant_g`` or
  ``cost_values, cost_grad, cost_hess_row`` (the first two of each inlined into the
  kernels' loops, as the built-in hooks are, with ``prange`` node loops: they run on the
  threads of a node-parallel loop and cost no call per evaluation);
* for m = 1 and at most 3 parameters, scalar functions ``(y, q0, q1, q2) -> float``
  (``inline="always"``; unused parameters ignored): ``drift_s, gain_s`` or
  ``value_s, grad_s, hess_s``.
"""

from __future__ import annotations

from typing import Sequence

import sympy as sp

from .safe import Node
from .symbolic import param_symbols, state_symbols, to_code

__all__ = ["plant_source", "cost_source", "tree_code"]

# The decorators of the generated functions.  (Spelt in two pieces so this module, which
# holds no compiled code itself, does not count as one for the digest that names numba's
# cache of sidt's kernels, sidt._cache: changing the generator must not recompile them;
# each generated module is keyed by its own source instead.)
_DECORATOR = "@nb.nj" "it"
_JIT = _DECORATOR + '(cache=True, error_model="numpy")'
_INLINE = _DECORATOR + '(cache=True, error_model="numpy", inline="always")'


def _names(dim: int, params: Sequence[str], state: str = "s{}") -> dict[sp.Symbol, str]:
    xs, ps = state_symbols(dim), param_symbols(params)
    return {**{x: state.format(k) for k, x in enumerate(xs)},
            **{q: f"q{j}" for j, q in enumerate(ps)}}


#: the code of each whitelisted function (:data:`sidt.expressions.safe.FUNCTIONS`)
_CALLS = {"sin": "math.sin", "cos": "math.cos", "tan": "math.tan", "exp": "math.exp",
          "log": "math.log", "sqrt": "math.sqrt", "abs": "abs", "tanh": "math.tanh",
          "sinh": "math.sinh", "cosh": "math.cosh", "arctan": "math.atan", "atan": "math.atan",
          "arcsin": "math.asin", "asin": "math.asin", "arccos": "math.acos",
          "acos": "math.acos", "arcsinh": "math.asinh", "asinh": "math.asinh"}


def _literal(text: str, exponent: bool) -> str:
    """A number literal as code: a float, except an integer exponent (``x**2`` stays an
    integer power, as numba computes ``x*x`` for it)."""
    if exponent and text.lstrip("-").isdigit():
        return text
    v = float(text)
    return repr(v) if v != float("inf") else "math.inf"


def tree_code(tree: Node, params: Sequence[str], state: str = "s{}") -> str:
    """Python source of a checked tree in the order it was written (fully parenthesised,
    so the operations and their rounding are exactly those of the text).

    Given formulas are compiled from their tree, not from sympy's canonical form: a copy
    of a hand-written formula then gives its bits (``2*(x - c)`` is not ``2*x - 2*c``).
    """
    index = {name: j for j, name in enumerate(params)}
    done: dict[int, str] = {}
    stack: list[tuple[Node, bool, bool]] = [(tree, False, False)]
    while stack:
        node, expanded, exponent = stack.pop()
        if node.args and not expanded:
            stack.append((node, True, exponent))
            for k, a in enumerate(node.args):
                # (an exponent's literal stays an integer through a unary minus: x**-2)
                stack.append((a, False, (node.kind == "binop" and node.value == "**" and k == 1)
                              or (node.kind == "neg" and exponent)))
            continue
        a = [done[id(c)] for c in node.args]
        if node.kind == "num":
            out = _literal(str(node.value), exponent)
        elif node.kind == "state":
            out = state.format(node.value)
        elif node.kind == "param":
            out = f"q{index[str(node.value)]}"
        elif node.kind == "const":
            out = "math.pi" if node.value == "pi" else "math.e"
        elif node.kind == "neg":
            out = f"(-{a[0]})"
        elif node.kind == "call":
            out = f"{_CALLS[str(node.value)]}({a[0]})"
        else:
            out = f"({a[0]} {node.value} {a[1]})"
        done[id(node)] = out
    return done[id(tree)]


def _code(expr: sp.Expr | Node, dim: int, params: Sequence[str], state: str = "s{}") -> str:
    """The code of a formula: from a checked tree (a given formula) or a sympy expression
    (a derived one); the state components are named by the template ``state``."""
    if isinstance(expr, Node):
        return tree_code(expr, params, state)
    return to_code(expr, _names(dim, params, state))


def _scalar(name: str, expr: sp.Expr | Node, dim: int, params: Sequence[str]) -> list[str]:
    """A scalar function of the states ``s0, ..`` and parameters ``q0, ..``."""
    args = ", ".join([f"s{k}" for k in range(dim)] + [f"q{j}" for j in range(len(params))])
    return [_INLINE, f"def {name}({args}):", f"    return {_code(expr, dim, params)}", ""]


def _call(name: str, dim: int, nparams: int, state: str, param: str) -> str:
    """``name(state(0), .., param(0), ..)`` for templates ``state``/``param`` (``{}`` = index)."""
    args = [state.format(k) for k in range(dim)] + [param.format(j) for j in range(nparams)]
    return f"{name}({', '.join(args)})"


def _short_form(name: str, expr: sp.Expr | Node, params: Sequence[str]) -> list[str]:
    """``name(y, q0, q1, q2)`` of a scalar state with the formula's own body (inlined into a
    caller, it is the formula itself, with no call left)."""
    return [_INLINE, f"def {name}(y, q0, q1, q2):",
            f"    return {_code(expr, 1, params, state='y')}", ""]


def _header(kind: str, texts: dict[str, object], dim: int, params: Sequence[str]) -> list[str]:
    from .. import __version__

    lines = [f'"""sidt {__version__} expression {kind} (generated; do not edit).', ""]
    for k, v in texts.items():
        lines.append(f"{k}: {v!r}")
    lines += [f"dim: {dim}", f"params (columns): {list(params)!r}", '"""', "",
              "import math", "", "import numba as nb", "import numpy as np", "",
              f"DIM = {dim}", f"NPARAMS = {len(params)}", ""]
    return lines


def plant_source(f: Sequence[Node], g: Node, dim: int, params: Sequence[str],
                 texts: dict[str, object]) -> str:
    """The module source of a plant with drift components ``f`` and gain ``g`` (trees)."""
    P = len(params)
    lines = _header("plant", texts, dim, params)
    for k, fk in enumerate(f):
        lines += _scalar(f"_f{k}", fk, dim, params)
    lines += _scalar("_g", g, dim, params)
    row_s, row_p = "x[{}]", "p[{}]"
    lines += [_JIT, "def f_row(x, p):", f"    out = np.empty({dim})"]
    lines += [f"    out[{k}] = {_call(f'_f{k}', dim, P, row_s, row_p)}" for k in range(dim)]
    lines += ["    return out", "", _JIT, "def g_row(x, p):",
              f"    return {_call('_g', dim, P, row_s, row_p)}", ""]
    hs, hp = "x[i, {}]", "p[i, {}]"
    lines += [_INLINE, "def plant_f(x, p, out):", "    for i in nb.prange(x.shape[0]):"]
    lines += [f"        out[i, {k}] = {_call(f'_f{k}', dim, P, hs, hp)}" for k in range(dim)]
    lines += ["", _INLINE, "def plant_g(x, p, out):", "    for i in nb.prange(x.shape[0]):",
              f"        out[i] = {_call('_g', dim, P, hs, hp)}", ""]
    if dim == 1 and P <= 3:
        lines += _short_form("drift_s", f[0], params) + _short_form("gain_s", g, params)
    return "\n".join(lines) + "\n"


def cost_source(phi: Node, grad: Sequence[Node | sp.Expr], hess: Sequence[Sequence[sp.Expr]],
                dim: int, params: Sequence[str], texts: dict[str, object]) -> str:
    """The module source of a cost with value ``phi`` (a tree), gradient ``grad`` (given
    trees or derived sympy expressions) and Hessian ``hess`` (derived)."""
    P = len(params)
    lines = _header("costs", texts, dim, params)
    lines += _scalar("_phi", phi, dim, params)
    for k, gk in enumerate(grad):
        lines += _scalar(f"_grad{k}", gk, dim, params)
    for k in range(dim):
        for l in range(dim):
            lines += _scalar(f"_hess{k}_{l}", hess[k][l], dim, params)
    rs, rp = "x[{}]", "p[{}]"
    lines += [_JIT, "def phi_row(x, p):", f"    return {_call('_phi', dim, P, rs, rp)}", "",
              _JIT, "def grad_row(x, p):", f"    out = np.empty({dim})"]
    lines += [f"    out[{k}] = {_call(f'_grad{k}', dim, P, rs, rp)}" for k in range(dim)]
    lines += ["    return out", "", _JIT, "def hess_row(x, p):", f"    out = np.empty(({dim}, {dim}))"]
    lines += [f"    out[{k}, {l}] = {_call(f'_hess{k}_{l}', dim, P, rs, rp)}"
              for k in range(dim) for l in range(dim)]
    lines += ["    return out", ""]
    hs, hp = "x[i, {}]", "p[i, {}]"
    lines += [_INLINE, "def cost_values(x, p, out):", "    for i in nb.prange(x.shape[0]):",
              f"        out[i] = {_call('_phi', dim, P, hs, hp)}", "",
              _INLINE, "def cost_grad(x, p, out):", "    for i in nb.prange(x.shape[0]):"]
    lines += [f"        out[i, {k}] = {_call(f'_grad{k}', dim, P, hs, hp)}" for k in range(dim)]
    lines += ["", _JIT, "def cost_hess_row(x, i, p, out):"]
    lines += [f"    out[{k}, {l}] = {_call(f'_hess{k}_{l}', dim, P, hs, hp)}"
              for k in range(dim) for l in range(dim)]
    lines += [""]
    if dim == 1 and P <= 3:
        lines += (_short_form("value_s", phi, params) + _short_form("grad_s", grad[0], params)
                  + _short_form("hess_s", hess[0][0], params))
    return "\n".join(lines) + "\n"

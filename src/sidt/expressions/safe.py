"""Parse a model expression into a checked syntax tree, refusing anything outside a whitelist.

An expression is a string in Python syntax that may contain only

* number literals (integers and decimals, at most :data:`MAX_LITERAL` characters),
* the state (``x`` for a scalar state; ``x[0]``, ``x[1]``, ... for a vector state) and the
  declared parameter names,
* the constants ``pi`` and ``e``,
* ``+ - * / **``, unary ``+`` and ``-`` and parentheses,
* calls of the functions in :data:`FUNCTIONS` with one argument each.

The text is length-capped before Python's parser sees it, the parsed tree is walked without
recursion and its depth is capped, and nothing is ever evaluated: the result is a small tree
of :class:`Node` tuples from which :mod:`sidt.expressions.symbolic` builds the sympy
expression.  A power whose exponent has no state or parameter in it must have as exponent
number literals and ``pi``, ``e`` joined by ``+ - * /`` (``x**(1/3)``), of magnitude at most
:data:`MAX_EXPONENT`, and if its base has none either, that base must be such a number or
a constant (so ``9**9**9`` and ``(2**60)**60`` are refused without being computed).  Each rejection is a :class:`sidt.ConfigError` of one line naming
the field and the offending token or construct.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

from ..errors import ConfigError

__all__ = ["Node", "parse", "uses_state", "FUNCTIONS", "CONSTANTS", "MAX_LENGTH", "MAX_DEPTH",
           "MAX_EXPONENT", "MAX_LITERAL"]

#: the callable functions (one argument each); ``arctan`` and ``atan`` are the same
FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "sinh", "cosh",
             "arctan", "atan", "arcsin", "asin", "arccos", "acos", "arcsinh", "asinh")
#: the named constants
CONSTANTS = ("pi", "e")
#: longest expression text accepted (characters), checked before parsing
MAX_LENGTH = 4000
#: deepest syntax tree accepted (parentheses, operators and calls all count)
MAX_DEPTH = 60
#: largest magnitude of a constant exponent
MAX_EXPONENT = 64
#: longest number literal accepted (characters)
MAX_LITERAL = 40

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_UNARY = {ast.USub: "-", ast.UAdd: "+"}


@dataclass(frozen=True)
class Node:
    """One node of a checked expression tree.

    Parameters
    ----------
    kind : str
        ``"num"`` (``value`` the literal's text), ``"state"`` (``value`` the component
        index), ``"param"`` (``value`` the name), ``"const"`` (``value`` ``pi`` or ``e``),
        ``"binop"`` (``value`` the operator), ``"neg"`` (unary minus), ``"call"`` (``value``
        the function name).
    value : str or int
    args : tuple of Node
    """

    kind: str
    value: str | int
    args: tuple = ()


def _describe(node: ast.AST) -> str:
    """A short name of a refused construct, for the message."""
    names = {
        ast.Attribute: "attribute access", ast.Lambda: "lambda", ast.ListComp: "comprehension",
        ast.SetComp: "comprehension", ast.DictComp: "comprehension",
        ast.GeneratorExp: "comprehension", ast.JoinedStr: "f-string",
        ast.FormattedValue: "f-string", ast.Compare: "comparison", ast.BoolOp: "boolean operator",
        ast.IfExp: "conditional expression", ast.NamedExpr: "assignment expression",
        ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield", ast.Starred: "starred value",
        ast.List: "list", ast.Tuple: "tuple", ast.Dict: "dict", ast.Set: "set", ast.Slice: "slice",
    }
    for cls, name in names.items():
        if isinstance(node, cls):
            return name
    if isinstance(node, ast.Constant):
        return f"literal {ast.unparse(node)[:20]}"
    if isinstance(node, ast.BinOp):
        return f"operator {type(node.op).__name__}"
    if isinstance(node, ast.UnaryOp):
        return f"operator {type(node.op).__name__}"
    return type(node).__name__


def _state_index(node: ast.Subscript, field: str, dim: int) -> int:
    idx = node.slice
    if not (isinstance(node.value, ast.Name) and node.value.id == "x"):
        raise ConfigError(f"{field}: only the state x can be indexed (x[0] .. x[{dim - 1}])")
    if dim == 1:
        raise ConfigError(f"{field}: the state is a scalar here (m = 1): write x, not x[...]")
    if not (isinstance(idx, ast.Constant) and type(idx.value) is int):
        raise ConfigError(f"{field}: the state index must be an integer literal "
                          f"(x[0] .. x[{dim - 1}])")
    if not 0 <= idx.value < dim:
        raise ConfigError(f"{field}: state index x[{idx.value}] is out of range "
                          f"(m = {dim}: x[0] .. x[{dim - 1}])")
    return int(idx.value)


def _has_name(node: Node) -> bool:
    stack = [node]
    while stack:
        n = stack.pop()
        if n.kind in ("state", "param"):
            return True
        stack.extend(n.args)
    return False


def uses_state(tree: Node) -> bool:
    """Whether the state appears in ``tree``."""
    stack = [tree]
    while stack:
        n = stack.pop()
        if n.kind == "state":
            return True
        stack.extend(n.args)
    return False


def _constant_value(tree: Node) -> Fraction | None:
    """The value of a tree of number literals and ``pi``, ``e`` joined by ``+ - * /`` and
    unary minus (exact for literals; no powers, names or calls, so its size is bounded by
    the text's), else None."""
    done: dict[int, Fraction | None] = {}
    stack: list[tuple[Node, bool]] = [(tree, False)]
    while stack:
        node, expanded = stack.pop()
        if node.args and not expanded:
            stack.append((node, True))
            stack.extend((a, False) for a in node.args)
            continue
        vals = [done[id(a)] for a in node.args]
        if any(v is None for v in vals):
            out = None
        elif node.kind == "num":
            out = Fraction(str(node.value))
        elif node.kind == "const":
            out = Fraction(math.pi if node.value == "pi" else math.e)
        elif node.kind == "neg":
            out = -vals[0]
        elif node.kind == "binop" and node.value in "+-*/":
            a, b = vals
            out = (a + b if node.value == "+" else a - b if node.value == "-" else
                   a * b if node.value == "*" else (a / b if b != 0 else None))
        else:
            out = None
        done[id(node)] = out
    return done[id(tree)]


def parse(text: object, field: str, params: Sequence[str], dim: int) -> Node:
    """Check ``text`` and return its expression tree.

    Parameters
    ----------
    text : str
        The expression.
    field : str
        Its name in messages (``plant.f``, ``costs.phi``, ...).
    params : sequence of str
        The declared parameter names.
    dim : int
        The state dimension m (1: the state is ``x``; more: ``x[0]`` ... ``x[m-1]``).

    Returns
    -------
    Node

    Raises
    ------
    ConfigError
        Anything outside the whitelist, one line naming the field and the token.
    """
    if not isinstance(text, str):
        raise ConfigError(f"{field} must be a string (an expression), got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ConfigError(f"{field}: the expression has {len(text)} characters; at most "
                          f"{MAX_LENGTH} are accepted")
    if not text.strip():
        raise ConfigError(f"{field}: the expression is empty")
    if "\n" in text or "\r" in text or "\x00" in text:
        raise ConfigError(f"{field}: the expression must be one line (no newlines or NUL bytes)")
    # a cheap bound on nesting before the parser recurses into it
    depth = peak = 0
    for ch in text:
        if ch in "([{":
            depth += 1
            peak = max(peak, depth)
        elif ch in ")]}":
            depth -= 1
    if peak > MAX_DEPTH:
        raise ConfigError(f"{field}: the expression nests {peak} brackets deep; at most "
                          f"{MAX_DEPTH} are accepted")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except RecursionError:
        raise ConfigError(f"{field}: the expression is nested too deeply (more than "
                          f"{MAX_DEPTH} levels)") from None
    except (SyntaxError, ValueError, MemoryError) as exc:
        msg = getattr(exc, "msg", None) or str(exc) or type(exc).__name__
        raise ConfigError(f"{field}: not a valid expression ({msg.splitlines()[0][:80]})") from None
    return _convert(tree.body, field, tuple(params), dim)


def _allowed(params: tuple, dim: int) -> str:
    state = "x" if dim == 1 else f"x[0] .. x[{dim - 1}]"
    return ", ".join([state, *params])


def _convert(root: ast.AST, field: str, params: tuple, dim: int) -> Node:
    """Post-order conversion of the parsed tree with an explicit stack (no recursion)."""
    done: dict[int, Node] = {}
    stack: list[tuple[ast.AST, int, bool]] = [(root, 1, False)]
    while stack:
        node, level, expanded = stack.pop()
        if level > MAX_DEPTH:
            raise ConfigError(f"{field}: the expression is nested more than {MAX_DEPTH} levels "
                              "deep")
        children = _children(node, field, params, dim)
        if children and not expanded:
            stack.append((node, level, True))
            stack.extend((c, level + 1, False) for c in children)
            continue
        done[id(node)] = _build(node, [done[id(c)] for c in children], field, params, dim)
    return done[id(root)]


def _children(node: ast.AST, field: str, params: tuple, dim: int) -> list[ast.AST]:
    """The sub-expressions of an allowed node (refusing any other construct)."""
    if isinstance(node, ast.BinOp):
        if type(node.op) not in _BINOPS:
            sym = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.BitXor: "^",
                   ast.BitAnd: "&", ast.BitOr: "|", ast.LShift: "<<", ast.RShift: ">>"}
            raise ConfigError(f"{field}: operator '{sym.get(type(node.op), '?')}' is not allowed "
                              "(allowed: + - * / **; write x**2 for a power)")
        return [node.left, node.right]
    if isinstance(node, ast.UnaryOp):
        if type(node.op) not in _UNARY:
            raise ConfigError(f"{field}: unary operator '{ast.unparse(node)[:1]}' is not allowed "
                              "(allowed: unary - and +)")
        return [node.operand]
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name is None:
            raise ConfigError(f"{field}: {_describe(node.func)} in a call is not allowed; call "
                              f"one of {', '.join(FUNCTIONS)} by name")
        if name not in FUNCTIONS:
            raise ConfigError(f"{field}: function '{name}' is not allowed (allowed: "
                              f"{', '.join(FUNCTIONS)})")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise ConfigError(f"{field}: {name}() takes exactly one argument")
        return [node.args[0]]
    if isinstance(node, (ast.Constant, ast.Name)):
        return []
    if isinstance(node, ast.Subscript):
        _state_index(node, field, dim)
        return []
    raise ConfigError(f"{field}: {_describe(node)} is not allowed in an expression "
                      f"(allowed: numbers, {_allowed(params, dim)}, pi, e, + - * / **, and "
                      "calls of sin, cos, exp, ...)")


def _build(node: ast.AST, args: list[Node], field: str, params: tuple, dim: int) -> Node:
    if isinstance(node, ast.Constant):
        v = node.value
        if type(v) not in (int, float):
            raise ConfigError(f"{field}: {_describe(node)} is not allowed (only real number "
                              "literals)")
        src = repr(v)
        if len(src) > MAX_LITERAL:
            raise ConfigError(f"{field}: the number literal {src[:20]}... is longer than "
                              f"{MAX_LITERAL} characters")
        return Node("num", src)
    if isinstance(node, ast.Name):
        name = node.id
        if name == "x":
            if dim > 1:
                raise ConfigError(f"{field}: the state has m = {dim} components: write x[0] .. "
                                  f"x[{dim - 1}], not x")
            return Node("state", 0)
        if name in params:
            return Node("param", name)
        if name in CONSTANTS:
            return Node("const", name)
        if name in FUNCTIONS:
            raise ConfigError(f"{field}: function '{name}' must be called, as {name}(...)")
        raise ConfigError(f"{field}: name {name!r} is not a state or parameter (allowed: "
                          f"{_allowed(params, dim)})")
    if isinstance(node, ast.Subscript):
        return Node("state", _state_index(node, field, dim))
    if isinstance(node, ast.UnaryOp):
        return args[0] if isinstance(node.op, ast.UAdd) else Node("neg", "-", (args[0],))
    if isinstance(node, ast.BinOp):
        op = _BINOPS[type(node.op)]
        if op == "**" and not _has_name(args[1]):
            value = _constant_value(args[1])
            if value is None:
                raise ConfigError(f"{field}: a constant exponent must be a number (literals "
                                  f"with + - * /), got '{ast.unparse(node.right)[:40]}' (nested "
                                  "constant powers such as 9**9**9 are refused unevaluated)")
            if abs(value) > MAX_EXPONENT:
                raise ConfigError(f"{field}: the exponent {ast.unparse(node.right)[:40]} is "
                                  f"larger than {MAX_EXPONENT} in magnitude")
            if not _has_name(args[0]) and _constant_value(args[0]) is None \
                    and args[0].kind != "const":
                raise ConfigError(f"{field}: a power of a constant expression "
                                  f"('{ast.unparse(node)[:40]}') is refused unevaluated; "
                                  "write the number")
        return Node("binop", op, (args[0], args[1]))
    assert isinstance(node, ast.Call)
    return Node("call", node.func.id, (args[0],))

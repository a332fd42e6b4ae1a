"""Expression strings are parsed against a whitelist: hostile text fails fast, in one line,
with nothing executed (no sympy, no numba: these tests compile nothing)."""

from __future__ import annotations

import ast
import builtins
import time
from pathlib import Path

import pytest

import sidt
from sidt.errors import ConfigError
from sidt.expressions import safe, symbolic

SENTINEL = "sidt-expr-hostile-sentinel"

# (expression, fragment the one-line message must contain)
HOSTILE = [
    ("__import__('os').system('touch /tmp/" + SENTINEL + "')", "attribute access"),
    ("__import__('os')", "function '__import__' is not allowed"),
    ("os", "name 'os' is not a state or parameter (allowed: x, a)"),
    ("x.__class__", "attribute access"),
    ("x.__class__.__bases__[0].__subclasses__()", "attribute access"),
    ("().__class__", "attribute access"),
    ("__builtins__", "name '__builtins__'"),
    ("__name__", "name '__name__'"),
    ("(lambda: 1)()", "lambda"),
    ("lambda x: x", "lambda"),
    ("[x for x in range(9)]", "comprehension"),
    ("sum(i for i in range(10**9))", "function 'sum'"),
    ("{x: 1 for x in 'ab'}", "comprehension"),
    ("import os", "not a valid expression"),
    ("exec('1')", "function 'exec'"),
    ("eval('x')", "function 'eval'"),
    ("open('/etc/passwd')", "function 'open'"),
    ("getattr(x, 'real')", "function 'getattr'"),
    ("globals()", "function 'globals'"),
    ("np.sin(x)", "attribute access"),
    ("math.sin(x)", "attribute access"),
    ("f'{x}'", "f-string"),
    ("'abc'", "literal"),
    ("b'x'", "literal"),
    ("1j * x", "literal"),
    ("True + x", "literal"),
    ("None", "literal"),
    ("9**9**9", "constant exponent"),
    ("x**(9**9**9)", "constant exponent"),
    ("(2**60)**60", "power of a constant expression"),
    ("x**1000", "larger than"),
    ("x**(8*9)", "larger than"),
    ("x**(1/0)", "constant exponent"),
    ("x**sin(1)", "constant exponent"),
    ("(" * 100_000 + "x" + ")" * 100_000, "characters"),
    ("(" * 200 + "x" + ")" * 200, "nests"),
    ("-" * 3000 + "x", "nested too deeply"),
    ("x + " * 250_000 + "x", "characters"),
    ("x" * 1_000_000, "characters"),
    ("x if x > 0 else 0", "conditional expression"),
    ("x > 0", "comparison"),
    ("x and 1", "boolean operator"),
    ("(y := 3)", "assignment expression"),
    ("x // 2", "operator '//'"),
    ("x % 2", "operator '%'"),
    ("x @ x", "operator '@'"),
    ("x ^ 2", "operator '^'"),
    ("~x", "unary operator"),
    ("[x, x]", "list"),
    ("(x, x)", "tuple"),
    ("x[0]", "scalar here"),
    ("sin(x, x)", "exactly one argument"),
    ("sin(x=1)", "exactly one argument"),
    ("sin(*x)", "exactly one argument"),
    ("sin", "must be called"),
    ("sin(x)(x)", "in a call is not allowed"),
    ("x; import os", "not a valid expression"),
    ("x\nimport os", "one line"),
    ("", "empty"),
    ("   ", "empty"),
    ("1" * 50, "longer than"),
    ("1e999 * x", "not a finite number"),
    ("sqrt(-1)", "complex or infinite"),
    ("log(0)", "complex or infinite"),
    ("await x", "await is not allowed"),
    ("yield x", "not a valid expression"),
]


def _check(text: str) -> None:
    tree = safe.parse(text, "plant.f", ("a",), 1)
    symbolic.build(tree, "plant.f", 1, ("a",))


@pytest.mark.parametrize("text,fragment", HOSTILE, ids=[f"h{k}" for k in range(len(HOSTILE))])
def test_hostile_expression_fails_fast_in_one_line(text, fragment, monkeypatch):
    called = []
    for name in ("eval", "exec", "compile", "__import__"):
        real = getattr(builtins, name)

        def spy(*args, _real=real, _name=name, **kwargs):
            # sympy imports and executes its own modules lazily; what must never happen is
            # source text being evaluated or compiled to code (ast.parse compiles to a tree
            # only), or a module the expression names being imported
            flags = args[3] if len(args) > 3 else kwargs.get("flags", 0)
            if _name == "__import__":
                if str(args[0]).split(".")[0] in text:
                    called.append(f"import {args[0]}")
            elif isinstance(args[0], str) and not (_name == "compile"
                                                   and flags & ast.PyCF_ONLY_AST):
                called.append(_name)
            return _real(*args, **kwargs)

        monkeypatch.setattr(builtins, name, spy)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        _check(text)
    took = time.perf_counter() - t0
    monkeypatch.undo()
    msg = str(info.value)
    assert took < 1.0, took
    assert "\n" not in msg and len(msg) < 400, msg
    assert msg.startswith("plant.f"), msg
    assert fragment in msg, msg
    assert called == [], called
    assert not Path("/tmp", SENTINEL).exists()


def test_enough_hostile_strings():
    assert len(HOSTILE) >= 30


@pytest.mark.parametrize("text", [
    "a*x**2 - sin(x)", "1 + 0.5*cos(x)", "-x", "+x", "x**-2", "e**x", "pi*x", "arctan(x)/2",
    "abs(x) + sqrt(x**2 + 1) + tanh(x) + sinh(x) + cosh(x) + exp(-x) + log(1 + x**2) + tan(x)",
    "2**10 * x", "(-2)**3", "x**(a + 1)", "x**0.5", "x**(1/3)", "x**-(2*3)", "(1/2)**(-3)", "x**pi", "pi**2",
])
def test_whitelisted_expressions_parse(text):
    _check(text)


def test_vector_state_and_messages():
    tree = safe.parse("x[0]*x[1] - a", "costs.phi", ("a",), 2)
    expr = symbolic.build(tree, "costs.phi", 2, ("a",))
    assert {str(s) for s in expr.free_symbols} == {"x[0]", "x[1]", "a"}
    with pytest.raises(ConfigError, match=r"costs.phi: state index x\[2\] is out of range"):
        safe.parse("x[2]", "costs.phi", (), 2)
    with pytest.raises(ConfigError, match=r"write x\[0\] .. x\[1\], not x"):
        safe.parse("x", "costs.phi", (), 2)
    with pytest.raises(ConfigError, match="integer literal"):
        safe.parse("x[a]", "costs.phi", ("a",), 2)
    with pytest.raises(ConfigError, match="only the state x can be indexed"):
        safe.parse("a[0]", "costs.phi", ("a",), 2)


def test_model_level_errors_are_one_line():
    cases = [
        (lambda: sidt.plants.expression(3, f="b*x"), "plant.f: name 'b' is not a state or "
                                                     "parameter (allowed: x)"),
        (lambda: sidt.plants.expression(3, f="a*x", params={"a": [1, 2]}),
         "plant.params.a must be a number or 3 numbers"),
        (lambda: sidt.plants.expression(3, f="a*x", params={"a": [[1, 2, 3]]}),
         "plant.params.a must be a number or 3 numbers"),
        (lambda: sidt.plants.expression(3, f="a*x", params={"a": "one"}), "plant.params.a"),
        (lambda: sidt.plants.expression(3, f="a*x", params={"a": float("nan")}), "plant.params.a"),
        (lambda: sidt.plants.expression(3, f=["x", "x"], dim=3), "plant.f has 2 expression(s)"),
        (lambda: sidt.plants.expression(3, f=[], dim=3), "empty list"),
        (lambda: sidt.plants.expression(3, f=["x[0]", 5]), "plant.f[1] must be a string"),
        (lambda: sidt.plants.expression(3, f=3.0), "plant.f must be a string"),
        (lambda: sidt.plants.expression(3, f="x", params={"x": 1}), "not a usable parameter name"),
        (lambda: sidt.plants.expression(3, f="x", params={"sin": 1}), "not a usable parameter"),
        (lambda: sidt.plants.expression(3, f="x", params={"__class__": 1}), "not a usable"),
        (lambda: sidt.plants.expression(3, f="x", params=[1, 2]), "plant.params must be a table"),
        (lambda: sidt.costs.expression(3, phi="x**2", grad=["x", "x"]),
         "costs.grad has 2 expression(s) but the state has m = 1"),
        (lambda: sidt.costs.expression(3, phi="x[0]**2", dim=0), "costs.dim"),
        (lambda: sidt.costs.expression(3, phi="os.system('ls')"), "costs.phi: attribute access"),
    ]
    for make, fragment in cases:
        with pytest.raises(ConfigError) as info:
            make()
        msg = str(info.value)
        assert "\n" not in msg and fragment in msg, (fragment, msg)

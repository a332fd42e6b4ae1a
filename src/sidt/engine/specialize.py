"""Compile copies of numba functions with some of their globals replaced.

The kernels reach the model through global hook names so that the built-in kernel can be
cached on disk (numba does not cache functions that take other functions as arguments).
For user models we copy the Python functions behind the dispatchers, give them globals in
which the hooks are the user's functions and every copied function sees the other copies,
and compile them.

Which copies numba caches on disk depends on where the hooks come from:

* every hook from a generated expression module (:mod:`sidt.expressions.codegen`) or a
  built-in hook: the copies are named after the modules' source hashes (numba keys its
  cache on a function's name and file, never on its globals, so each hook set needs its
  own names) and compiled with ``cache=True``: a later process loads them;
* any hook from a plain Python callable (:func:`sidt.plants.custom`,
  :func:`sidt.costs.custom`): nothing identifies the callable across processes, so the
  copies are compiled in every process; one line on stderr says what that costs.

A generated costs module also brings the Hessian hook ``cost_hess_row`` that laws such as
zero-gradient-sum need; it is bound whenever the costs' other hooks come from that module.
Copies are memoised per process on the identity of the hooks.
"""

from __future__ import annotations

import hashlib
import sys
import types
from typing import Any, Sequence

import numba as nb

__all__ = ["specialize", "hook_key", "UNCACHED_NOTICE"]

_MEMO: dict[tuple, Any] = {}
_TOLD: set[tuple] = set()

#: the line printed before a kernel copy for Python callables compiles
UNCACHED_NOTICE = ("sidt: compiling the simulation kernel for user-callable plant/costs; this "
                   "takes 30-40 s in every new process (sidt.plants.expression and "
                   "sidt.costs.expression are compiled once and cached on disk) ...")


def _module_of(hook: Any) -> Any:
    py = getattr(hook, "py_func", None)
    return sys.modules.get(py.__module__) if py is not None else None


def _generated(hook: Any) -> Any:
    """The generated expression module ``hook`` belongs to, else None."""
    mod = _module_of(hook)
    if mod is not None and mod.__name__.startswith("sidt_expr_") and \
            getattr(mod, "SOURCE_HASH", None) is not None:
        return mod
    return None


def _companions(hooks: dict[str, Any]) -> dict[str, Any]:
    """``hooks`` plus the Hessian hook of generated costs whose value hook is bound."""
    out = dict(hooks)
    mod = _generated(hooks.get("cost_values"))
    if mod is not None and hasattr(mod, "cost_hess_row"):
        out.setdefault("cost_hess_row", mod.cost_hess_row)
    return out


def hook_key(hooks: dict[str, Any]) -> str | None:
    """A name suffix that identifies ``hooks`` across processes, or None when some hook is
    a plain Python callable (not from a generated module nor sidt's built-in hooks)."""
    from .. import _model_hooks

    parts = []
    for name in sorted(hooks):
        hook = hooks[name]
        mod = _generated(hook)
        if mod is not None:
            parts.append(f"{name}={mod.SOURCE_HASH}")
        elif _module_of(hook) is _model_hooks and getattr(_model_hooks, name, None) is hook:
            parts.append(f"{name}=builtin")
        else:
            return None
    return hashlib.sha256(";".join(parts).encode()).hexdigest()[:16]


def _tell_uncached(key: tuple) -> None:
    """Print :data:`UNCACHED_NOTICE` once per hook set and process."""
    if key in _TOLD:
        return
    _TOLD.add(key)
    print(UNCACHED_NOTICE, file=sys.stderr, flush=True)


def specialize(functions: Sequence[Any], hooks: dict[str, Any], entry: str) -> Any:
    """Copy ``functions`` (numba dispatchers) with ``hooks`` substituted; return ``entry``.

    Parameters
    ----------
    functions : sequence of numba dispatchers
        Every function whose body (directly or through another listed function) calls a hook.
    hooks : dict
        Global name -> compiled function to bind in the copies.
    entry : str
        Name of the function to return.
    """
    hooks = _companions(hooks)
    key = (tuple(id(f) for f in functions), tuple(sorted((k, id(v)) for k, v in hooks.items())), entry)
    if key in _MEMO:
        return _MEMO[key][0]
    suffix = hook_key(hooks)
    if suffix is None:
        _tell_uncached(key[1])
    namespaces = []
    copies: dict[str, Any] = {}
    for disp in functions:
        py = disp.py_func
        ns = dict(py.__globals__)
        namespaces.append(ns)
        code = py.__code__
        name = py.__name__
        if suffix is not None:
            # numba's disk cache is keyed on the function's name and file: one name per set
            new = f"{name}__h{suffix}"
            code = code.replace(co_name=new, co_qualname=new)
        fn = types.FunctionType(code, ns, code.co_name, py.__defaults__, py.__closure__)
        fn.__qualname__ = code.co_name
        fn.__module__ = py.__module__
        opts = disp.targetoptions
        copies[name] = nb.njit(fn, cache=suffix is not None,
                               parallel=bool(opts.get("parallel", False)),
                               nogil=bool(opts.get("nogil", False)),
                               error_model=opts.get("error_model", "python"))
    for ns in namespaces:
        ns.update(hooks)
        ns.update(copies)
    # keep the hook objects alive with the memo entry (the key holds their ids)
    _MEMO[key] = (copies[entry], tuple(hooks.values()), tuple(functions))
    return copies[entry]

"""Compile copies of numba functions with some of their globals replaced.

The kernels reach the model through global hook names so that the built-in kernel can be
cached on disk (numba does not cache functions that take other functions as arguments).
For user callables we copy the Python functions behind the dispatchers, give them globals
in which the hooks are the user's functions and every copied function sees the other
copies, and compile them (uncached).  Copies are memoised per process on the identity of
the hooks.
"""

from __future__ import annotations

import types
from typing import Any, Sequence

import numba as nb

__all__ = ["specialize"]

_MEMO: dict[tuple, Any] = {}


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
    key = (tuple(id(f) for f in functions), tuple(sorted((k, id(v)) for k, v in hooks.items())), entry)
    if key in _MEMO:
        return _MEMO[key][0]
    namespaces = []
    copies: dict[str, Any] = {}
    for disp in functions:
        py = disp.py_func
        ns = dict(py.__globals__)
        namespaces.append(ns)
        fn = types.FunctionType(py.__code__, ns, py.__name__, py.__defaults__, py.__closure__)
        opts = disp.targetoptions
        copies[py.__name__] = nb.njit(fn, parallel=bool(opts.get("parallel", False)),
                                      nogil=bool(opts.get("nogil", False)),
                                      error_model=opts.get("error_model", "python"))
    for ns in namespaces:
        ns.update(hooks)
        ns.update(copies)
    # keep the hook objects alive with the memo entry (the key holds their ids)
    _MEMO[key] = (copies[entry], tuple(hooks.values()), tuple(functions))
    return copies[entry]

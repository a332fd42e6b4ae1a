"""Every global name a compiled function reads exists in its module.

numba resolves a compiled function's globals only when it compiles it, so a helper that a
refactoring forgot to import fails minutes later, in the first run of that loop variant;
this finds it at once for every compiled function in sidt.
"""

from __future__ import annotations

import builtins
import dis
import importlib
import pkgutil

import sidt


def _modules():
    for info in pkgutil.walk_packages(sidt.__path__, "sidt."):
        yield importlib.import_module(info.name)


def test_compiled_functions_globals_resolve():
    missing = []
    count = 0
    for mod in _modules():
        names = vars(mod)
        for name, obj in list(names.items()):
            py = getattr(obj, "py_func", None)
            if py is None or py.__module__ != mod.__name__:
                continue
            count += 1
            for ins in dis.get_instructions(py):
                if ins.opname == "LOAD_GLOBAL" and ins.argval not in names \
                        and not hasattr(builtins, ins.argval):
                    missing.append(f"{mod.__name__}.{name}: {ins.argval}")
    assert count > 50
    assert not missing, missing

"""Kernel loops composed with other model or law functions, at build time.

Every loop reaches the model (a plant's drift, a cost's gradient, ...) and the law's terms
through compiled functions it names as module-level globals, for example
:func:`sidt.families.dispatch.cost_grad` or :func:`sidt.controllers.sidt.switch_share`.
:func:`compose` builds a copy of a loop in which some of those functions are others: it
copies the loop and every compiled function it calls (directly or through others) that
reaches a replaced function, gives each copy globals in which the replaced functions are
the new ones and the copied callees are the copies, and compiles them.  Functions the
replacement does not reach are shared, not copied.

The functions are matched by identity, not by name: a loop that imports ``cost_grad as
_grad_val`` is composed as one that calls it ``cost_grad``.  numba inlines small functions
(``inline="always"``), so a composed loop compiles to the code the loop would have with
the new formulas written into it.

Each copy is named ``<name>__<tag>`` and cached on disk by numba like the built-in loops
(:mod:`sidt._cache`).  numba checks only the loop's own source file for staleness, so
``tag`` must change whenever a replacement's code changes: :func:`code_tag` digests the
replacements' Python source, which the families and laws use.  Copies are memoised per
process on ``(loop, tag)``.
"""

from __future__ import annotations

import hashlib
import inspect
import types
from typing import Any, Mapping

import numba as nb
from numba.core.registry import CPUDispatcher

__all__ = ["compose", "code_tag", "reaches", "for_models", "composed_models", "kernel_rows",
           "scalar_models_reason", "own_families", "is_compiled"]

_MEMO: dict[tuple[int, str], Any] = {}


def _code_names(code: types.CodeType) -> set[str]:
    """The global names a code object and the code objects nested in it read."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def _callees(disp: Any) -> dict[str, Any]:
    """The compiled functions ``disp``'s Python function names as globals, by name."""
    py = disp.py_func
    glb = py.__globals__
    return {name: glb[name] for name in _code_names(py.__code__)
            if isinstance(glb.get(name), CPUDispatcher)}


def reaches(disp: Any, targets: Mapping[int, Any], _memo: dict[int, bool] | None = None) -> bool:
    """Whether compiled function ``disp`` calls one of ``targets`` (by ``id``), directly or
    through other compiled functions."""
    memo = {} if _memo is None else _memo
    key = id(disp)
    if key in targets:
        return True
    if key not in memo:
        memo[key] = False  # (a cycle reaches nothing new)
        memo[key] = any(reaches(c, targets, memo) for c in _callees(disp).values())
    return memo[key]


def code_tag(*functions: Any) -> str:
    """A short digest of the Python source of ``functions`` (numba dispatchers or plain
    functions) and of the names they read: the tag of a composition with them."""
    h = hashlib.sha256()
    for fn in functions:
        py = getattr(fn, "py_func", fn)
        try:
            src = inspect.getsource(py)
        except (OSError, TypeError):
            src = py.__code__.co_code.hex() + repr(py.__code__.co_consts)
        h.update(py.__qualname__.encode())
        h.update(src.encode())
        for name, callee in sorted(_callees(fn).items()) if hasattr(fn, "py_func") else ():
            h.update(name.encode())
            h.update(code_tag(callee).encode())
    return h.hexdigest()[:12]


def compose(loop: Any, replace: Mapping[Any, Any], tag: str) -> Any:
    """A copy of compiled function ``loop`` in which the compiled functions ``replace``
    names are their values, at every depth of its calls.

    Parameters
    ----------
    loop : numba dispatcher
        The loop (or any compiled function) to compose.
    replace : mapping
        Compiled function (the object a loop names) -> the compiled function to call
        instead, with the same arguments.
    tag : str
        A name for this replacement, part of every copy's name and numba cache entry:
        it must identify the replacements' code (:func:`code_tag`).

    Returns
    -------
    numba dispatcher
        ``loop`` itself when it reaches none of the replaced functions.
    """
    targets = {id(k): v for k, v in replace.items()}
    reach: dict[int, bool] = {}

    def copy(disp: Any) -> Any:
        if id(disp) in targets:
            return targets[id(disp)]
        if not reaches(disp, targets, reach):
            return disp
        key = (id(disp), tag)
        if key not in _MEMO:
            py = disp.py_func
            glb = dict(py.__globals__)
            for name, callee in _callees(disp).items():
                glb[name] = copy(callee)
            name = f"{py.__name__}__{tag}"
            fn = types.FunctionType(py.__code__.replace(co_name=name, co_qualname=name), glb,
                                    name, py.__defaults__, py.__closure__)
            fn.__qualname__ = name
            fn.__module__ = py.__module__
            opts = {k: v for k, v in disp.targetoptions.items()
                    if k not in ("nopython", "cache")}
            # (the originals stay alive with the copy: the key holds their ids)
            _MEMO[key] = (nb.njit(fn, cache=True, **opts), disp)
        return _MEMO[key][0]

    return copy(loop)


def composed_models(plant: Any, costs: Any) -> bool:
    """Whether the kernels run ``plant`` and ``costs`` composed with their families'
    formulas: one of them is a family of scalar formulas and the other one is too, or
    built in (a family beside Python callables runs on the callables' kernel copy)."""
    models = (plant, costs)
    if all(getattr(m, "family", None) is None for m in models):
        return False
    return all(m.builtin or getattr(m, "family", None) is not None for m in models)


def kernel_rows(model: Any, composed: bool) -> Any:
    """The parameter rows the kernels read for ``model``: its own, or, for a family whose
    model keeps its parameters without the code column (expression models), those with
    it, as the composed loops read them (:mod:`sidt.families.scalar`)."""
    fam = getattr(model, "family", None)
    if not composed or fam is None or not fam.bare_rows:
        return model.params
    import numpy as np

    from ..families.scalar import MAX_PARAMS, USER_CODE

    rows = np.zeros((model.params.shape[0], 1 + MAX_PARAMS))
    rows[:, 0] = USER_CODE
    rows[:, 1:1 + model.params.shape[1]] = model.params
    return rows


def for_models(loop: Any, plant: Any, costs: Any, law: Any = None,
               hooks: Mapping[Any, Any] | None = None, hooks_tag: str = "",
               leaves: Mapping[Any, Any] | None = None) -> Any:
    """``loop`` composed with the formulas of ``plant``'s and ``costs``' own families
    (:class:`sidt.families.scalar.ScalarFamily`, where :func:`composed_models`), the terms
    of a law variant (:meth:`sidt.controllers.base.Law.variant`), and two more layers of
    replacements (compiled function -> the one to call instead), both named by
    ``hooks_tag`` in the copies' names:

    * ``leaves``, called as they are (the general kernel's hooks for one built-in family,
      :func:`sidt._model_hooks.for_families`);
    * ``hooks``, themselves composed with everything above (the general kernel's law
      hooks, :func:`sidt.controllers._dispatch.hooks_for`).

    Returns ``loop`` itself when there is nothing to replace."""
    composed = composed_models(plant, costs)
    pf = plant.family if composed else None
    cf = costs.family if composed else None
    terms = dict(law.terms) if law is not None and law.base is not None else {}
    if pf is None and cf is None and not terms and not hooks and not leaves:
        return loop
    parts = [hooks_tag] if (hooks or leaves) else []
    replace = dict(terms)
    if pf is not None or cf is not None:
        from ..families.scalar import composition_tag, replacements

        parts.append(composition_tag(pf, cf))
        replace.update(replacements(pf, cf))
    if terms:
        parts.append(f"l{law.tag}")
    tag = "_".join(parts)
    replace.update(leaves or {})
    for old, new in (hooks or {}).items():
        replace[old] = compose(new, replace, tag) if replace else new
    return compose(loop, replace, tag)


def scalar_models_reason(plant: Any, costs: Any) -> str | None:
    """Why the scalar kernels (fused, lock-step) cannot run ``plant`` and ``costs``, or None:
    they run the built-in families and families of your own whose input gain does not
    depend on the state."""
    if not (plant.builtin and costs.builtin) and not composed_models(plant, costs):
        return ("the plant or the costs are user callables (the scalar kernels take built-in "
                "families and families of scalar formulas: sidt.families.scalar, and "
                "expression models with m = 1 and at most 3 parameters)")
    fam = getattr(plant, "family", None)
    if fam is not None and fam.state_gain:
        return ("the plant's input gain depends on the state (the scalar kernels take gains "
                "that do not)")
    return None


def own_families(plant: Any, costs: Any) -> bool:
    """Whether ``plant`` or ``costs`` is a family of scalar formulas of your own (an
    expression model, :mod:`sidt.families.scalar`) that the kernels' loops are composed
    with: copies compiled for that model, not once per install."""
    return composed_models(plant, costs) and any(
        not m.builtin and getattr(m, "family", None) is not None for m in (plant, costs))


def is_compiled(disp: Any) -> bool:
    """Whether compiled function ``disp`` is ready without compiling: it has a signature
    in this process, or numba's disk cache holds one for this machine (its cache index,
    read without loading anything)."""
    if disp.overloads:
        return True
    try:  # (numba's cache internals: where they differ, the answer is "not ready")
        index = disp._cache._cache_file._load_index()
        magic = disp.targetctx.codegen().magic_tuple()
        return any(key[1] == magic for key in index)
    except Exception:  # noqa: BLE001
        return False

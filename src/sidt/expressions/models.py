"""Plants and costs from expression strings: checked, differentiated, compiled and cached.

sympy is imported only to derive and generate a model the cache does not hold yet.

:func:`plant` and :func:`costs` build the :class:`sidt.plants.Plant` and
:class:`sidt.costs.Costs` objects of :func:`sidt.plants.expression` and
:func:`sidt.costs.expression`; :func:`with_values` swaps parameter values on either without
recompiling.  Each object carries an :class:`Expression` with the generated module.
"""

from __future__ import annotations

import functools
import keyword
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .. import checks
from .._serial import MAX_LISTED, digest
from ..errors import ConfigError
from . import cache, safe

__all__ = ["Expression", "plant", "costs", "with_values", "MAX_PARAMS"]

#: most parameters one model may declare
MAX_PARAMS = 32
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}\Z")
_RESERVED = {"x", *safe.FUNCTIONS, *safe.CONSTANTS}


@dataclass(frozen=True, eq=False)
class Expression:
    """The compiled form of an expression model (what the kernels are built from).

    Parameters
    ----------
    module : module
        The generated module (see :mod:`sidt.expressions.codegen` for what it defines).
    path : pathlib.Path
        Its file in sidt's cache.
    source_hash : str
        The hash that names it (of its source and sidt's version).
    param_names : tuple of str
        The parameters in column order of the model's parameter matrix (with none, the
        matrix has one unused column of zeros).
    dim : int
        The state dimension m.
    texts : dict
        The strings the model was given, by field.
    trees : dict
        Their checked syntax trees (:class:`sidt.expressions.safe.Node`), by field (a
        tuple for ``f`` and a given ``grad``).

    Attributes
    ----------
    exprs : dict
        The sympy expressions, in the state symbols (``x`` or ``x[k]``) and parameter
        names: ``f`` (tuple of m) and ``g`` for plants; ``phi``, ``grad`` (tuple of m)
        and ``hess`` (m tuples of m) for costs.  Built on first use when the module came
        from the cache (a process that only runs a cached model never imports sympy).
    """

    module: ModuleType
    path: Path
    source_hash: str
    param_names: tuple
    dim: int
    texts: dict
    trees: dict
    derive: Callable[[], dict] = field(repr=False)

    @functools.cached_property
    def exprs(self) -> dict:
        """The sympy expressions (see the class docstring)."""
        return self.derive()

    @property
    def has_scalar_forms(self) -> bool:
        """Whether the module defines the scalar forms ``(y, q0, q1, q2)``."""
        return self.dim == 1 and len(self.param_names) <= 3

    @property
    def gain_uses_state(self) -> bool:
        """For a plant: whether its gain ``g`` depends on the state (False: a constant per
        node, checked against ``g_min`` when the plant is built)."""
        return "g" in self.trees and safe.uses_state(self.trees["g"])


def _compiled(request: dict, derive: Callable[[], dict],
              source: Callable[[dict], str]) -> tuple[tuple, dict | None]:
    """The generated module of ``request``: from the cache's index, or derived (which also
    checks the expressions), generated, written and recorded.  Returns ``((module, path,
    hash), exprs or None)``."""
    key = cache.request_key(request)
    found = cache.lookup(key)
    if found is not None:
        return found, None
    exprs = derive()
    made = cache.load_module(source(exprs))
    cache.remember(key, made[2])
    return made, exprs


def _expression(made: tuple, exprs: dict | None, **fields: Any) -> Expression:
    info = Expression(*made, **fields)
    if exprs is not None:
        info.__dict__["exprs"] = exprs     # (the cached_property's slot)
    return info


def _param_names(params: Any, where: str) -> tuple[str, ...]:
    if params is None:
        return ()
    if not isinstance(params, Mapping):
        raise ConfigError(f"{where} must be a table of name = value (one number or one per "
                          f"node), got {checks.short(params)}")
    if len(params) > MAX_PARAMS:
        raise ConfigError(f"{where} declares {len(params)} parameters; at most {MAX_PARAMS}")
    for name in params:
        if not isinstance(name, str) or not _NAME.match(name) or keyword.iskeyword(name) \
                or name in _RESERVED:
            raise ConfigError(f"{where}: {checks.short(name)} is not a usable parameter name "
                              "(a letter, then letters, digits or _, at most 32; not x, a "
                              "function or pi/e)")
    return tuple(params)


def _param_matrix(params: Mapping | None, names: Sequence[str], n: int, where: str) -> np.ndarray:
    if not names:
        return np.zeros((n, 1))
    cols = []
    for name in names:
        arr = checks.real_array(params[name], f"{where}.{name}", finite=True)
        if arr.ndim > 1 or arr.size not in (1, n):
            raise ConfigError(f"{where}.{name} must be a number or {n} numbers (one per node), "
                              f"got shape {arr.shape}")
        cols.append(np.broadcast_to(arr.reshape(-1), (n,)))
    return np.ascontiguousarray(np.column_stack(cols), dtype=float)


def _spec_params(names: Sequence[str], matrix: np.ndarray) -> dict:
    """Parameter values for a model's spec: a number when all nodes share it, the list,
    or beyond ``MAX_LISTED`` nodes its length and digest."""
    out: dict[str, Any] = {}
    for j, name in enumerate(names):
        col = matrix[:, j]
        if np.all(col == col[0]):
            out[name] = float(col[0])
        elif col.size > MAX_LISTED:
            out[name] = {"length": int(col.size), "sha256": digest(col)}
        else:
            out[name] = col.tolist()
    return out


def _strings(value: Any, field: str, dim: int | None, dim_field: str) -> list:
    """``f`` / ``grad``: a string for m = 1, else a list of m strings; returns the list."""
    if isinstance(value, str):
        items = [value]
    elif isinstance(value, (list, tuple)):
        items = list(value)
        if not items:
            raise ConfigError(f"{field} is an empty list; give one expression per state component")
    else:
        raise ConfigError(f"{field} must be a string or a list of strings, got "
                          f"{checks.short(value)}")
    if dim is not None and len(items) != dim:
        raise ConfigError(f"{field} has {len(items)} expression(s) but the state has m = {dim} "
                          f"components ({dim_field}); give one per component")
    for k, s in enumerate(items):
        if not isinstance(s, str):
            raise ConfigError(f"{field}[{k}] must be a string, got {checks.short(s)}")
    return items


def plant(n: Any, f: Any, g: Any = "1", params: Mapping | None = None, dim: int | None = None,
          g_min: float = 1e-10):
    """A :class:`sidt.plants.Plant` from expressions (see :func:`sidt.plants.expression`)."""
    from ..plants import Plant

    n = checks.integer(n, "n", minimum=1)
    if dim is not None:
        dim = checks.integer(dim, "plant.dim", minimum=1)
    g_min = checks.real(g_min, "plant.g_min", minimum=0.0)
    names = _param_names(params, "plant.params")
    items = _strings(f, "plant.f", dim, "costs.dim")
    m = len(items)  # (a one-element list is m = 1, as a string)
    fields = [f"plant.f[{k}]" if m > 1 else "plant.f" for k in range(m)]
    ft = tuple(safe.parse(s, fld, names, m) for s, fld in zip(items, fields))
    gt = safe.parse(g, "plant.g", names, m)
    texts = {"f": items if m > 1 else items[0], "g": g}
    matrix = _param_matrix(params, names, n, "plant.params")

    def derive() -> dict:
        from . import symbolic

        return {"f": tuple(symbolic.build(t, fld, m, names) for t, fld in zip(ft, fields)),
                "g": symbolic.build(gt, "plant.g", m, names)}

    def source(exprs: dict) -> str:
        from . import codegen

        return codegen.plant_source(ft, gt, m, names, texts)

    made, exprs = _compiled({"kind": "plant", "texts": texts, "params": list(names), "dim": m},
                            derive, source)
    info = _expression(made, exprs, param_names=names, dim=m, texts=texts,
                       trees={"f": ft, "g": gt}, derive=derive)
    module = info.module
    spec = {"kind": "expression", **texts, "params": _spec_params(names, matrix)}
    obj = Plant("expression", module.plant_f, module.plant_g, matrix, g_min=g_min, spec=spec,
                builtin=False, expression=info, family=_family(info, "plant"))
    _check_constant_gain(obj)
    return obj


def _family(info: Expression, role: str) -> Any:
    """The model as a family of scalar formulas (:class:`sidt.families.scalar.ScalarFamily`:
    every kernel composes its loops with them) where the module has the scalar forms
    (m = 1, at most 3 parameters); else None (the general kernel's copy for the hooks)."""
    if not info.has_scalar_forms:
        return None
    from ..families.scalar import ScalarFamily

    m = info.module
    formulas = ({"drift": m.drift_s, "gain": m.gain_s} if role == "plant" else
                {"value": m.value_s, "grad": m.grad_s, "hess": m.hess_s})
    return ScalarFamily("expression", role, formulas, info.param_names,
                        gain_uses_state=role == "plant" and info.gain_uses_state,
                        tag=info.source_hash, bare_rows=True)


def _check_constant_gain(obj: Any) -> None:
    """A gain without the state in it is checked on every node now (Assumption 1), as the
    built-in linear plant's ``b``."""
    info = obj.expression
    if info.gain_uses_state:
        return  # the kernels check |g| > g_min where they divide by it
    gains = obj.gain(np.zeros((obj.n, info.dim)))
    bad = np.flatnonzero(~(np.abs(gains) > obj.g_min))
    if bad.size:
        i = int(bad[0])
        raise ConfigError(f"plant.g is {gains[i]:.3g} at node {i} (|g| <= g_min = {obj.g_min:g}): "
                          "the input gain must be nonzero (Assumption 1)")


def costs(n: Any, phi: Any, dim: Any = 1, params: Mapping | None = None, grad: Any = None,
          convex: bool | None = None):
    """A :class:`sidt.costs.Costs` from expressions (see :func:`sidt.costs.expression`)."""
    from ..costs import Costs

    n = checks.integer(n, "n", minimum=1)
    m = checks.integer(dim, "costs.dim", minimum=1)
    names = _param_names(params, "costs.params")
    pt = safe.parse(phi, "costs.phi", names, m)
    texts: dict[str, Any] = {"phi": phi}
    trees: dict[str, Any] = {"phi": pt}
    gfields: list[str] = []
    if grad is not None:
        items = _strings(grad, "costs.grad", m, "costs.dim")
        gfields = [f"costs.grad[{k}]" if m > 1 else "costs.grad" for k in range(m)]
        trees["grad"] = tuple(safe.parse(s, fld, names, m) for s, fld in zip(items, gfields))
        texts["grad"] = items if m > 1 else items[0]
    matrix = _param_matrix(params, names, n, "costs.params")

    def derive() -> dict:
        from . import symbolic

        pe = symbolic.build(pt, "costs.phi", m, names)
        if grad is None:
            ge = symbolic.gradient(pe, m, "costs.phi")
        else:
            ge = tuple(symbolic.build(t, fld, m, names) for t, fld in zip(trees["grad"], gfields))
        he = symbolic.hessian(ge, m, "costs.grad" if grad is not None else "costs.phi")
        return {"phi": pe, "grad": ge, "hess": he}

    def source(exprs: dict) -> str:
        from . import codegen

        return codegen.cost_source(pt, trees.get("grad", exprs["grad"]), exprs["hess"], m,
                                   names, texts)

    made, exprs = _compiled({"kind": "costs", "texts": texts, "params": list(names), "dim": m},
                            derive, source)
    info = _expression(made, exprs, param_names=names, dim=m, texts=texts, trees=trees,
                       derive=derive)
    module = info.module
    spec = {"kind": "expression", **texts, "params": _spec_params(names, matrix)}
    return Costs("expression", module.cost_values, module.cost_grad, matrix, m, convex, spec,
                 builtin=False, expression=info, family=_family(info, "costs"))


def with_values(obj: Any, values: Mapping, where: str, n: int | None = None) -> Any:
    """A copy of the expression model ``obj`` with some parameters given new values
    (``{name: number or one per node}``), on the same compiled code; ``n`` changes the
    node count (every parameter not given is then broadcast from a shared value)."""
    info = obj.expression
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where} must be a table of name = value, got {checks.short(values)}")
    unknown = [k for k in values if k not in info.param_names]
    if unknown:
        raise ConfigError(f"{where}: {checks.short(unknown[0])} is not a parameter of this model "
                          f"(declared: {', '.join(info.param_names) or 'none'})")
    n_new = obj.n if n is None else checks.integer(n, "n", minimum=1)
    merged: dict[str, Any] = {}
    for j, name in enumerate(info.param_names):
        if name in values:
            merged[name] = values[name]
            continue
        col = obj.params[:, j]
        if n_new != obj.n and not np.all(col == col[0]):
            raise ConfigError(f"{where}.{name} differs between nodes: give it for the {n_new} "
                              "nodes too")
        merged[name] = col if n_new == obj.n else col[0]
    matrix = _param_matrix(merged, info.param_names, n_new, where)
    spec = {**obj.spec, "params": _spec_params(info.param_names, matrix)}
    new = replace(obj, params=matrix, spec=spec)
    if "g" in info.trees:
        _check_constant_gain(new)
    return new

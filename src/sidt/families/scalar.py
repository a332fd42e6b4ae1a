"""Plant and cost families of your own, given by compiled scalar formulas.

A :class:`ScalarFamily` is a family written as numba-compiled functions of one state
component ``y`` and the node's parameters ``q1, q2, q3`` (unused ones ignored)::

    plant:  drift(y, q1, q2, q3) -> f_k          gain(y, q1, q2, q3) -> g   (optional: g = 1)
    costs:  value(y, q1, q2, q3) -> phi share    grad(y, q1, q2, q3) -> d phi / d y
            hess(y, q1, q2, q3) -> d^2 phi / d y^2                         (optional)

applied componentwise: ``f_k(x) = drift(x_k, q)``, ``phi(x) = sum_k value(x_k, q)``,
``grad_k = grad(x_k, q)``, a diagonal Hessian.  The input gain depends on the state only
for m = 1 (``g(x) = gain(x_0, q)``; for m > 1 it must not be given).

Every kernel composes its loops with the formulas (:mod:`sidt.engine.compose`): the
general kernel's array hooks and the fused and lock-step kernels' scalar evaluations call
them in place of the built-in families' dispatch, so a family of your own runs on every
kernel that runs the built-in ones, at their speed and bit for bit the same on each.  The
composed loops are cached on disk, keyed by a digest of the formulas' source.

A family's parameter rows are ``(USER_CODE, q1, q2, q3)`` (zeros where it has fewer).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numba as nb
import numpy as np

from .. import _model_hooks as hooks
from ..errors import ConfigError
from . import dispatch
from .base import Family

__all__ = ["ScalarFamily", "USER_CODE", "MAX_PARAMS", "replacements"]

#: the code in column 0 of a family of your own's parameter rows: no built-in has it, so
#: no loop specialised for a built-in family (the ring's stencil copies for the paper's
#: plant with quadratic costs) is ever taken for it
USER_CODE = -1.0
#: parameters per node a scalar family takes
MAX_PARAMS = 3

_ROLES = {"plant": ("drift", "gain"), "costs": ("value", "grad", "hess")}
_REQUIRED = {"plant": ("drift",), "costs": ("value", "grad")}

_J = dict(cache=True, error_model="numpy", inline="always")


# ---------------------------------------------------------------- placeholders
# The templates below call these; a family's composition replaces them with its formulas.
@nb.njit(**_J)
def _drift(y, q1, q2, q3):  # pragma: no cover - compiled
    return np.nan


@nb.njit(**_J)
def _gain(y, q1, q2, q3):  # pragma: no cover - compiled
    return 1.0


@nb.njit(**_J)
def _value(y, q1, q2, q3):  # pragma: no cover - compiled
    return np.nan


@nb.njit(**_J)
def _grad(y, q1, q2, q3):  # pragma: no cover - compiled
    return np.nan


@nb.njit(**_J)
def _hess(y, q1, q2, q3):  # pragma: no cover - compiled
    return np.nan


# ---------------------------------------------------------------- the scalar dispatch
# the signatures of sidt.families.dispatch (the fused and lock-step kernels' evaluations)
@nb.njit(**_J)
def scalar_drift(pcode, c1, c2, c3, y):  # pragma: no cover - compiled
    """:func:`sidt.families.dispatch.drift` of the family."""
    return _drift(y, c1, c2, c3)


@nb.njit(**_J)
def scalar_gain(pcode, c1, c2, c3):  # pragma: no cover - compiled
    """:func:`sidt.families.dispatch.gain` of the family, whose gain does not depend on the
    state (:attr:`ScalarFamily.gain_uses_state`)."""
    return _gain(0.0, c1, c2, c3)


@nb.njit(**_J)
def scalar_cost_value(ccode, y, p1, p2, p3):  # pragma: no cover - compiled
    """:func:`sidt.families.dispatch.cost_value` of the family (a sum of one component, as
    :func:`rows_value` adds it)."""
    s = 0.0
    s += _value(y, p1, p2, p3)
    return s


@nb.njit(**_J)
def scalar_cost_grad(ccode, y, p1, p2, p3):  # pragma: no cover - compiled
    """:func:`sidt.families.dispatch.cost_grad` of the family."""
    return _grad(y, p1, p2, p3)


@nb.njit(**_J)
def scalar_cost_hess(ccode, y, p1, p2, p3):  # pragma: no cover - compiled
    """:func:`sidt.families.dispatch.cost_hess` of the family."""
    return _hess(y, p1, p2, p3)


# ---------------------------------------------------------------- the array hooks
# the signatures of sidt._model_hooks (the general kernel)
@nb.njit(**_J)
def rows_f(x, p, out):  # pragma: no cover - compiled
    """:func:`sidt._model_hooks.plant_f` of the family."""
    n, m = x.shape
    for i in nb.prange(n):
        for k in range(m):
            out[i, k] = _drift(x[i, k], p[i, 1], p[i, 2], p[i, 3])


@nb.njit(**_J)
def rows_g(x, p, out):  # pragma: no cover - compiled
    """:func:`sidt._model_hooks.plant_g` of the family (of the first component)."""
    for i in nb.prange(x.shape[0]):
        out[i] = _gain(x[i, 0], p[i, 1], p[i, 2], p[i, 3])


@nb.njit(**_J)
def rows_value(x, p, out):  # pragma: no cover - compiled
    """:func:`sidt._model_hooks.cost_values` of the family."""
    n, m = x.shape
    for i in nb.prange(n):
        s = 0.0
        for k in range(m):
            s += _value(x[i, k], p[i, 1], p[i, 2], p[i, 3])
        out[i] = s


@nb.njit(**_J)
def rows_grad(x, p, out):  # pragma: no cover - compiled
    """:func:`sidt._model_hooks.cost_grad` of the family."""
    n, m = x.shape
    for i in nb.prange(n):
        for k in range(m):
            out[i, k] = _grad(x[i, k], p[i, 1], p[i, 2], p[i, 3])


@nb.njit(**_J)
def hess_row(x, i, p, out):  # pragma: no cover - compiled
    """:func:`sidt._model_hooks.cost_hess_row` of the family (diagonal)."""
    m = x.shape[1]
    for k in range(m):
        for l in range(m):
            out[k, l] = 0.0
        out[k, k] = _hess(x[i, k], p[i, 1], p[i, 2], p[i, 3])


@dataclass(frozen=True, eq=False)
class ScalarFamily:
    """A plant or cost family given by compiled scalar formulas (module docstring).

    Parameters
    ----------
    name : str
        The family's name (results and scenario files show it).
    role : {"plant", "costs"}
        What it models.
    formulas : mapping
        ``"drift"`` (and ``"gain"``) for a plant; ``"value"``, ``"grad"`` (and ``"hess"``)
        for costs: numba-compiled functions ``(y, q1, q2, q3) -> float``.
    params : sequence of str
        The names of ``q1, q2, q3`` in order (at most :data:`MAX_PARAMS`).
    gain_uses_state : bool
        Whether the plant's ``gain`` formula reads ``y`` (the general kernel runs such a
        plant; the fused and lock-step kernels take gains that do not depend on the state).
    tag : str, optional
        An identifier of the formulas' code (the composed kernels' cache key); by default
        a digest of their source (:func:`sidt.engine.compose.code_tag`).
    bare_rows : bool
        The models of this family keep their parameters without the code column (the
        expression models, :mod:`sidt.expressions`): the kernels read them with it
        (:func:`sidt.engine.compose.kernel_rows`).
    """

    name: str
    role: str
    formulas: Mapping[str, Any]
    params: tuple = ()
    gain_uses_state: bool = True
    tag: str = ""
    bare_rows: bool = False
    family: Family = field(init=False)

    def __post_init__(self) -> None:
        if self.role not in _ROLES:
            raise ConfigError(f"family role must be 'plant' or 'costs', got {self.role!r}")
        where = f"{self.role} family {self.name!r}"
        unknown = sorted(set(self.formulas) - set(_ROLES[self.role]))
        if unknown:
            raise ConfigError(f"{where}: unknown formulas {unknown} (a {self.role} family "
                              f"takes {', '.join(_ROLES[self.role])})")
        for need in _REQUIRED[self.role]:
            if need not in self.formulas:
                raise ConfigError(f"{where}: the formula {need!r} is missing")
        for key, fn in self.formulas.items():
            if not hasattr(fn, "py_func"):
                raise ConfigError(f"{where}: formula {key!r} must be a numba-compiled function "
                                  "(decorate it with @numba.njit)")
        params = tuple(str(p) for p in self.params)
        if len(params) > MAX_PARAMS:
            raise ConfigError(f"{where}: at most {MAX_PARAMS} parameters per node, got "
                              f"{len(params)}")
        object.__setattr__(self, "params", params)
        if not self.tag:
            from ..engine.compose import code_tag

            object.__setattr__(self, "tag", code_tag(*(self.formulas[k] for k in
                                                       sorted(self.formulas))))
        object.__setattr__(self, "family", Family(
            self.name, self.role, USER_CODE, ", ".join(params),
            hessian="hess" in self.formulas or self.role == "plant"))

    @property
    def state_gain(self) -> bool:
        """Whether the plant's input gain depends on the state."""
        return "gain" in self.formulas and self.gain_uses_state

    def plant(self, n: int, params: Any = None, g_min: float = 1e-10) -> Any:
        """A :class:`sidt.plants.Plant` of ``n`` nodes of this plant family.

        ``params``: a mapping of parameter name to one value or ``n`` values, or an array
        (n, P) / (P,) in the order of :attr:`params`."""
        from ..plants import Plant

        if self.role != "plant":
            raise ConfigError(f"{self.name!r} is a {self.role} family, not a plant family")
        rows = self.rows(n, params, "plant.params")
        plant = Plant(self.name, *(replacements(self, None)[k] for k in
                                   (hooks.plant_f, hooks.plant_g)),
                      rows, g_min=float(g_min), spec={"kind": "family", "name": self.name},
                      builtin=False, family=self)
        return plant

    def costs(self, n: int, params: Any = None, dim: int = 1, convex: bool | None = None) -> Any:
        """A :class:`sidt.costs.Costs` of ``n`` nodes of this cost family on R^dim
        (``params`` as for :meth:`plant`)."""
        from ..costs import Costs

        if self.role != "costs":
            raise ConfigError(f"{self.name!r} is a {self.role} family, not a cost family")
        rows = self.rows(n, params, "costs.params")
        rep = replacements(None, self)
        return Costs(self.name, rep[hooks.cost_values], rep[hooks.cost_grad], rows, int(dim),
                     convex=convex, spec={"kind": "family", "name": self.name}, builtin=False,
                     family=self)

    def rows(self, n: int, values: Any, field_name: str) -> np.ndarray:
        """The parameter rows ``(USER_CODE, q1, q2, q3)`` of ``n`` nodes from ``values``:
        a mapping of parameter name to a scalar or n values, or an array (n, P) / (P,)."""
        P = len(self.params)
        out = np.zeros((n, 1 + MAX_PARAMS))
        out[:, 0] = USER_CODE
        if values is None:
            values = {}
        if isinstance(values, Mapping):
            unknown = sorted(set(values) - set(self.params))
            if unknown:
                raise ConfigError(f"{field_name}: unknown parameters {unknown} (the family "
                                  f"{self.name!r} takes {', '.join(self.params) or 'none'})")
            for k, name in enumerate(self.params):
                if name not in values:
                    raise ConfigError(f"{field_name}.{name} is missing (one value, or one "
                                      "per node)")
                col = np.asarray(values[name], dtype=float)
                if col.ndim == 0:
                    col = np.full(n, float(col))
                if col.shape != (n,):
                    raise ConfigError(f"{field_name}.{name}: {col.size} values for {n} nodes "
                                      "(give one value, or one per node)")
                out[:, 1 + k] = col
        else:
            arr = np.asarray(values, dtype=float)
            if arr.ndim == 1:
                arr = np.broadcast_to(arr, (n, arr.size))
            if arr.ndim != 2 or arr.shape != (n, P):
                raise ConfigError(f"{field_name}: shape {np.shape(values)}, expected ({n}, {P}) "
                                  f"or ({P},)")
            out[:, 1:1 + P] = arr
        if not np.all(np.isfinite(out)):
            raise ConfigError(f"{field_name}: parameters must be finite numbers")
        return out


def _composed(template: Any, fam: ScalarFamily, names: Mapping[str, Any]) -> Any:
    from ..engine.compose import compose

    return compose(template, {names[k]: fam.formulas[k] for k in names if k in fam.formulas},
                   f"{fam.role}_{fam.tag}")


def replacements(plant: ScalarFamily | None, costs: ScalarFamily | None) -> dict[Any, Any]:
    """The compiled functions to compose the kernels with for ``plant`` and ``costs``
    (either may be None: a built-in family), keyed by the functions they replace."""
    out: dict[Any, Any] = {}
    if plant is not None:
        names = {"drift": _drift, "gain": _gain}
        for orig, template in ((dispatch.drift, scalar_drift), (dispatch.gain, scalar_gain),
                               (hooks.plant_f, rows_f), (hooks.plant_g, rows_g)):
            out[orig] = _composed(template, plant, names)
    if costs is not None:
        names = {"value": _value, "grad": _grad, "hess": _hess}
        for orig, template in ((dispatch.cost_value, scalar_cost_value),
                               (dispatch.cost_grad, scalar_cost_grad),
                               (dispatch.cost_hess, scalar_cost_hess),
                               (hooks.cost_values, rows_value), (hooks.cost_grad, rows_grad),
                               (hooks.cost_hess_row, hess_row)):
            out[orig] = _composed(template, costs, names)
    return out


def composition_tag(plant: ScalarFamily | None, costs: ScalarFamily | None) -> str:
    """The tag of the kernels composed with :func:`replacements` of these families."""
    return "_".join(f"{f.role[0]}{f.tag}" for f in (plant, costs) if f is not None)

"""Local costs ``phi_i`` with value and gradient.

A :class:`Costs` object bundles two compiled functions and per-node parameters:

``value(x, p, out)``
    writes ``phi_i(x_i)`` for every row of the state array ``x`` (n, m) into ``out`` (n,);
``grad(x, p, out)``
    writes ``grad phi_i(x_i)`` into the rows of ``out`` (n, m)

(the hook form of :mod:`sidt._model_hooks`; user functions are written per node).

Built-in families (all vectorised over the state dimension ``m``):

* :func:`quadratic_scalar` — the paper's Table I, ``a_i ||x||^2 + b_i . x + c_i``;
* :func:`table2` — the paper's Table II, ``||x - c_i||^2 + a_i sum_k sin^2(x_k - c_ik)``
  (curvature in ``[2 - 2a, 2 + 2a]`` per component: nonconvex for ``a > 1``, but P-L);
* :func:`quadratic` — ``1/2 x^T Q_i x + b_i . x + c_i`` with a symmetric matrix ``Q_i``;
* :func:`custom` — your own ``value(x, p)`` and ``grad(x, p) -> array``, compiled with numba;
* :func:`expression` — ``phi`` as an expression string with named parameters; its gradient
  and Hessian are derived symbolically (:mod:`sidt.expressions`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable

import numba as nb
import numpy as np

from ._compile import (as_param_matrix, check_compiles, jit_user_function, rows_to_hook,
                       scalars_to_hook, with_user_params)
from ._model_hooks import COST_CODES, cost_grad, cost_values
from . import checks
from ._serial import MAX_LISTED, digest
from .errors import ConfigError

__all__ = ["Costs", "quadratic_scalar", "table2", "quadratic", "custom", "expression"]


# Built-in parameter rows start with the family code; see sidt._model_hooks.
KIND_QUADRATIC_SCALAR = COST_CODES["quadratic-scalar"]
KIND_TABLE2 = COST_CODES["table2"]
KIND_QUADRATIC = COST_CODES["quadratic"]

@dataclass(frozen=True, eq=False)
class Costs:
    """Compiled local costs of all nodes.

    Parameters
    ----------
    name : str
        Family name.
    value, grad : numba dispatcher
        Hook-form ``value(x, p, out)`` and ``grad(x, p, out)`` (all nodes).
    params : numpy.ndarray, shape (n, P)
        Per-node parameter rows.
    dim : int
        State dimension ``m`` the costs are defined on.
    convex : bool or None
        Whether every ``phi_i`` is known to be (strongly) convex; ``None`` if unknown.
    spec : dict
        Serialisable description.
    builtin : bool
        True for built-in families (cached kernel), False for user callables.
    family : sidt.families.scalar.ScalarFamily or None
        A family of your own given by scalar formulas (every kernel is composed with it).
    expression : sidt.expressions.Expression or None
        For :func:`expression` costs: the generated module (with the Hessian hook
        ``cost_hess_row``), its hash, the parameter names in column order and the sympy
        expressions of ``phi``, its gradient and Hessian.
    """

    name: str
    value: Any
    grad: Any
    params: np.ndarray
    dim: int
    convex: bool | None = None
    spec: dict = field(default_factory=dict)
    builtin: bool = True
    family: Any = None
    expression: Any = None

    @property
    def n(self) -> int:
        """Number of nodes."""
        return int(self.params.shape[0])

    def with_params(self, params: Any, n: int | None = None) -> "Costs":
        """These custom costs' compiled ``value`` and ``grad`` with other parameter rows,
        shape (n, P) (or (P,), shared) with the current ``P``, or for :func:`expression`
        costs ``{name: value}`` for some parameters; ``n`` defaults to the current node
        count.  No recompilation (:func:`sidt._compile.with_user_params`)."""
        if self.expression is not None:
            from .expressions.models import with_values
            from .plants import _as_named

            return with_values(self, _as_named(self, params, n, "costs.params"), "costs.params", n)
        return with_user_params(self, params, n, "costs.params")

    def node_hessian(self, i: int, z: np.ndarray) -> np.ndarray:
        """The Hessian of ``phi_i`` at ``z`` (m, m), for built-in and expression costs
        (user callables have none: ConfigError)."""
        z = np.asarray(z, float).reshape(1, -1)
        out = np.empty((self.dim, self.dim))
        if self.expression is not None:
            self.expression.module.cost_hess_row(z, 0, self.params[i:i + 1], out)
        elif self.builtin:
            from ._model_hooks import cost_hess_row

            cost_hess_row(z, 0, np.ascontiguousarray(self.params[i:i + 1]), out)
        else:
            raise ConfigError("user-callable costs have no Hessian; use sidt.costs.expression "
                              "or a built-in family")
        return out

    def values(self, x: np.ndarray) -> np.ndarray:
        """``phi_i(x_i)`` for all nodes; ``x`` has shape (n, m)."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty(self.n)
        self.value(x, self.params, out)
        return out

    def gradients(self, x: np.ndarray) -> np.ndarray:
        """``grad phi_i(x_i)`` for all nodes, shape (n, m)."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty((self.n, self.dim))
        self.grad(x, self.params, out)
        return out

    def node_value(self, i: int, z: np.ndarray) -> float:
        """``phi_i(z)`` for one node."""
        out = np.empty(1)
        self.value(np.asarray(z, float).reshape(1, -1), self.params[i:i + 1], out)
        return float(out[0])

    def node_gradient(self, i: int, z: np.ndarray) -> np.ndarray:
        """``grad phi_i(z)`` for one node."""
        out = np.empty((1, self.dim))
        self.grad(np.asarray(z, float).reshape(1, -1), self.params[i:i + 1], out)
        return out[0]

    def total(self, z: np.ndarray) -> float:
        """``Phi`` at consensus: ``sum_i phi_i(z)`` for a common point ``z`` (shape (m,))."""
        z = np.asarray(z, dtype=float)
        if self.builtin:
            return float(_for_family(_sum_value, self.name)(z, self.params))
        return float(sum(self.node_value(i, z) for i in range(self.n)))

    def total_gradient(self, z: np.ndarray) -> np.ndarray:
        """``sum_i grad phi_i(z)`` for a common point ``z``."""
        z = np.asarray(z, dtype=float)
        out = np.zeros(self.dim)
        if self.builtin:
            _for_family(_sum_grad, self.name)(z, self.params, out)
            return out
        for i in range(self.n):
            out += self.node_gradient(i, z)
        return out


@functools.lru_cache(maxsize=None)
def _for_family(fn: Any, name: str) -> Any:
    """``fn`` composed with the cost hooks of built-in family ``name`` alone (it compiles
    that family's formulas only; memoised, cached on disk)."""
    from ._model_hooks import for_families
    from .engine.compose import compose

    return compose(fn, for_families(None, name), name.replace("-", "_"))


@nb.njit(cache=True, error_model="numpy")
def _rows_of(z, n):  # pragma: no cover - compiled
    """``n`` rows equal to ``z``, filled element by element (a row assignment compiles
    numba's shape-error formatting, ~2 s of a cold run)."""
    m = z.shape[0]
    x = np.empty((n, m))
    for i in range(n):
        for k in range(m):
            x[i, k] = z[k]
    return x


@nb.njit(cache=True, error_model="numpy")
def _sum_value(z, params):  # pragma: no cover - compiled
    n = params.shape[0]
    x = _rows_of(z, n)
    vals = np.empty(n)
    cost_values(x, params, vals)
    s = 0.0
    for i in range(n):
        s += vals[i]
    return s


@nb.njit(cache=True, error_model="numpy")
def _sum_grad(z, params, out):  # pragma: no cover - compiled
    n = params.shape[0]
    x = _rows_of(z, n)
    tmp = np.empty((n, z.shape[0]))
    cost_grad(x, params, tmp)
    for i in range(n):
        for k in range(out.shape[0]):
            out[k] += tmp[i, k]


def _per_node(values: Any, n: int, dim: int, field_name: str, per_dim: bool) -> np.ndarray:
    """Broadcast a scalar / per-node / per-node-per-dim parameter to (n, dim) or (n,)."""
    arr = checks.real_array(values, f"costs.{field_name}", finite=True)
    target = (n, dim) if per_dim else (n,)
    if per_dim and arr.ndim == 1:
        if arr.size == n and (dim == 1 or arr.size != dim):
            arr = arr[:, None]  # one value per node, shared by the components
        elif arr.size == dim:
            arr = arr[None, :]  # one vector shared by all nodes
    try:
        return np.broadcast_to(arr, target).astype(float)
    except ValueError:
        raise ConfigError(
            f"costs.{field_name} has shape {arr.shape}; expected a scalar, one value per node "
            f"({n},)" + (f" or ({n}, {dim})" if per_dim else "")
        ) from None


def _spec_values(arr: np.ndarray) -> Any:
    """Per-node parameters for ``Costs.spec``: the list, or for more than
    ``sidt._serial.MAX_LISTED`` nodes directly the ``{"length", "sha256"}`` that
    ``Problem.to_dict`` would replace the list by (a Python list of 10^6 floats costs
    ~32 MB, of 10^6 one-element lists ~90 MB, for nothing at that size)."""
    arr = np.asarray(arr, dtype=float)
    if arr.shape[0] > MAX_LISTED:
        return {"length": int(arr.shape[0]), "sha256": digest(arr)}
    return arr.tolist()


def _sizes(n: Any, dim: Any) -> tuple[int, Any]:
    """``n`` (>= 1) and ``dim`` (>= 1, or None) checked as integers."""
    n = checks.integer(n, "n", minimum=1)
    dim = None if dim is None else checks.integer(dim, "costs.dim", minimum=1)
    # a few (n, dim) float arrays per cost family and in every run
    checks.fits(8 * 8.0 * n * (dim or 1), f"costs of {n} nodes in dimension {dim or 1}",
                "check n and costs.dim")
    return n, dim


def quadratic_scalar(n: int, a: Any, b: Any, c: Any = 0.0, dim: int = 1) -> Costs:
    """The paper's Table I family ``phi_i(x) = a_i ||x||^2 + b_i . x + c_i``.

    ``a_i > 0`` makes ``phi_i`` strongly convex with modulus ``2 a_i``.
    """
    n, dim = _sizes(n, dim)
    a_ = _per_node(a, n, dim, "a", False)
    b_ = _per_node(b, n, dim, "b", True)
    c_ = _per_node(c, n, dim, "c", False)
    params = np.column_stack([np.full(n, KIND_QUADRATIC_SCALAR), a_, c_, b_])
    spec = {"kind": "quadratic-scalar", "a": _spec_values(a_), "b": _spec_values(b_),
            "c": _spec_values(c_)}
    return Costs("quadratic-scalar", cost_values, cost_grad, params, dim, bool(np.all(a_ > 0)), spec)


def table2(n: int, a: Any, c: Any, dim: int = 1) -> Costs:
    """The paper's Table II family ``phi_i(x) = ||x - c_i||^2 + a_i sum_k sin^2(x_k - c_ik)``.

    Each component has curvature ``2 + 2 a_i cos(2 (x_k - c_ik))``, so the family is convex
    for ``a_i <= 1`` and nonconvex (but Polyak-Lojasiewicz) for larger ``a_i``; the paper
    uses ``a_i = 2`` (curvature in ``[-2, 6]``).
    """
    n, dim = _sizes(n, dim)
    a_ = _per_node(a, n, dim, "a", False)
    c_ = _per_node(c, n, dim, "c", True)
    params = np.column_stack([np.full(n, KIND_TABLE2), a_, c_])
    spec = {"kind": "table2", "a": _spec_values(a_), "c": _spec_values(c_)}
    return Costs("table2", cost_values, cost_grad, params, dim, bool(np.all(a_ < 1)), spec)


def quadratic(n: int, Q: Any, b: Any = 0.0, c: Any = 0.0, dim: int | None = None) -> Costs:
    """``phi_i(x) = 1/2 x^T Q_i x + b_i . x + c_i`` in R^m.

    Parameters
    ----------
    Q : array_like, shape (m, m) or (n, m, m)
        Symmetric matrices (one shared, or one per node).
    b : array_like, shape (m,), (n, m) or scalar
    c : array_like, scalar or (n,)
    """
    n, dim = _sizes(n, dim)
    Q_ = checks.real_array(Q, "costs.Q", finite=True)
    if Q_.ndim not in (2, 3):
        raise ConfigError(f"costs.Q must have shape (m, m) or (n, m, m), got {Q_.shape} "
                          "(for m = 1 write [[q]])")
    m = Q_.shape[-1] if dim is None else dim
    if Q_.ndim == 2:
        Q_ = np.broadcast_to(Q_, (n, m, m))
    if Q_.shape != (n, m, m):
        raise ConfigError(f"costs.Q must have shape ({m}, {m}) or ({n}, {m}, {m}), got {Q_.shape}")
    if not np.allclose(Q_, np.swapaxes(Q_, 1, 2)):
        raise ConfigError("costs.Q must be symmetric (Q[i] == Q[i].T for every node)")
    b_arr = checks.real_array(b, "costs.b", finite=True)
    try:
        b_ = np.broadcast_to(b_arr, (n, m)) if b_arr.ndim != 1 or b_arr.size == m else None
    except ValueError:
        b_ = None
    if b_ is None:
        raise ConfigError(f"costs.b must have shape ({m},) or ({n}, {m})")
    c_ = _per_node(c, n, m, "c", False)
    params = np.column_stack([np.full(n, KIND_QUADRATIC), c_, b_, Q_.reshape(n, m * m)])
    eig = np.linalg.eigvalsh(Q_)
    spec = {"kind": "quadratic", "Q": _spec_values(Q_), "b": _spec_values(b_), "c": _spec_values(c_)}
    return Costs("quadratic", cost_values, cost_grad, params, m, bool(np.all(eig > 0)), spec)


def custom(
    n: int,
    dim: int,
    value: Callable[[np.ndarray, np.ndarray], float],
    grad: Callable[[np.ndarray, np.ndarray], np.ndarray],
    params: Any = None,
    convex: bool | None = None,
) -> Costs:
    """Costs from your own functions ``value(x, p) -> float`` and ``grad(x, p) -> (m,)``.

    ``p`` is node i's row of ``params`` (shape (n, P), or (P,) shared).  Both functions must
    be compilable by numba in nopython mode.
    """
    p = as_param_matrix(params, n, "costs.params")
    vj = jit_user_function(value, "costs.value")
    gj = jit_user_function(grad, "costs.grad")
    x0 = np.ones(dim)
    v = check_compiles(vj, (x0, p[0]), "costs.value")
    if np.ndim(v) != 0:
        raise ConfigError(f"costs.value must return a scalar, got shape {np.shape(v)}")
    gv = np.asarray(check_compiles(gj, (x0, p[0]), "costs.grad"), dtype=float)
    if gv.shape != (dim,):
        raise ConfigError(f"costs.grad must return an array of shape ({dim},), got {gv.shape}")
    return Costs("custom", scalars_to_hook(vj), rows_to_hook(gj), p, dim, convex, {"kind": "custom"}, builtin=False)


def expression(n: int, phi: Any, dim: int = 1, params: Any = None, grad: Any = None,
               convex: bool | None = None) -> Costs:
    """Costs written as an expression of the state and named parameters.

    Parameters
    ----------
    n : int
        Number of nodes.
    phi : str
        The local cost: in ``x`` for m = 1, in ``x[0]`` ... ``x[m-1]`` for m > 1.
    dim : int
        The state dimension m.
    params : dict, optional
        ``{name: value}``: a number shared by all nodes or one number per node.
    grad : str or list of str, optional
        The gradient (m expressions) instead of the derived one; the Hessian is derived
        from it.
    convex : bool, optional
        Whether every ``phi_i`` is known to be strongly convex.

    The gradient and Hessian are derived with sympy from the checked expression (see
    :func:`sidt.plants.expression` for what an expression may contain); the generated code
    is compiled once and cached on disk.

    Examples
    --------
    >>> c = expression(2, "(x - c)**2 + 2*sin(x - c)**2", params={"c": [1, 2]})
    >>> c.gradients(np.array([[1.0], [2.0]])).ravel().tolist()
    [0.0, 0.0]
    """
    from .expressions.models import costs as _costs

    return _costs(n, phi, dim, params, grad, convex)

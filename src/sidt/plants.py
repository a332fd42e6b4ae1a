"""Node dynamics ``x_i' = f_i(x_i) + g_i(x_i) u_i(t - d)``.

A :class:`Plant` bundles two compiled functions and their per-node parameters:

``f(x, p, out)``
    writes the drifts ``f_i(x_i)`` into the rows of ``out`` (n, m);
``g(x, p, out)``
    writes the scalar input gains ``g_i(x_i)`` into ``out`` (n,),

for the state array ``x`` (n, m) and parameter matrix ``p = params`` (see
:mod:`sidt._model_hooks`).  User functions are written per node, ``f(x_i, p_i)``.  Built-ins:

* :func:`paper` — the paper's examples, ``f(x) = x**2`` componentwise, ``g = 1``;
* :func:`single_integrator` — ``f = 0``, ``g = 1``;
* :func:`linear` — ``f(x) = a_i x``, ``g = b_i`` (constant);
* :func:`custom` — your own ``f(x, p) -> array`` and ``g(x, p) -> float``, compiled with numba;
* :func:`expression` — ``f`` and ``g`` as expression strings with named parameters (checked
  against a whitelist, compiled once and cached on disk; :mod:`sidt.expressions`).

Assumption 1 of the paper requires ``|g_i|`` bounded away from zero; the simulator stops with
a :class:`sidt.SimulationError` when ``|g_i(x)| <= g_min`` at a state where the controller
needs ``1/g_i``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numba as nb
import numpy as np

from ._compile import (as_param_matrix, check_compiles, jit_user_function, rows_to_hook,
                       scalars_to_hook, with_user_params)
from ._model_hooks import PLANT_CODES, plant_f, plant_g
from . import checks
from .errors import ConfigError

__all__ = ["Plant", "paper", "single_integrator", "linear", "custom", "expression"]


# Built-in parameter rows start with the plant code; see sidt._model_hooks.
KIND_PAPER = PLANT_CODES["paper"]
KIND_SINGLE_INTEGRATOR = PLANT_CODES["single-integrator"]
KIND_LINEAR = PLANT_CODES["linear"]


@dataclass(frozen=True, eq=False)
class Plant:
    """Compiled node dynamics with per-node parameters.

    Parameters
    ----------
    name : str
        Short identifier (``"paper"``, ``"single-integrator"``, ``"linear"``, ``"custom"``).
    f, g : numba dispatcher
        Hook-form drift ``f(x, p, out)`` and gains ``g(x, p, out)`` (all nodes).
    params : numpy.ndarray, shape (n, P)
        Row ``i`` is passed as ``p`` for node ``i``.
    g_min : float
        The controller refuses ``|g| <= g_min`` (Assumption 1); default 1e-10.
    spec : dict
        Serialisable description (for configs and results).
    builtin : bool
        True for the built-in families (parameter rows start with the family code and the
        cached kernel runs them); False for user callables (a kernel copy is compiled).
    family : sidt.families.scalar.ScalarFamily or None
        A family of your own given by scalar formulas (every kernel is composed with it).
    expression : sidt.expressions.Expression or None
        For :func:`expression` plants: the generated module, its hash, the parameter names
        in column order and the sympy expressions.
    """

    name: str
    f: Any
    g: Any
    params: np.ndarray
    g_min: float = 1e-10
    spec: dict = field(default_factory=dict)
    builtin: bool = True
    family: Any = None
    expression: Any = None

    @property
    def n(self) -> int:
        """Number of nodes the parameters describe."""
        return int(self.params.shape[0])

    def with_params(self, params: Any, n: int | None = None, g_min: float | None = None) -> "Plant":
        """This custom plant's compiled ``f`` and ``g`` with other parameter rows.

        ``params`` has shape (n, P) (or (P,), shared) with the current ``P``; for an
        :func:`expression` plant it may also be ``{name: value}`` (a number, or one per
        node) for some of its parameters.  ``n`` defaults to the current node count and
        ``g_min`` to the current threshold.  The copy runs on the kernel already compiled
        for these functions (see :func:`sidt._compile.with_user_params`).
        """
        g_min = self.g_min if g_min is None else checks.real(g_min, "plant.g_min", minimum=0.0)
        if self.expression is not None:
            from .expressions.models import with_values

            return with_values(replace(self, g_min=g_min), _as_named(self, params, n, "plant.params"),
                               "plant.params", n)
        return with_user_params(self, params, n, "plant.params", g_min=g_min)

    def drift(self, x: np.ndarray) -> np.ndarray:
        """Evaluate ``f_i(x_i)`` for all nodes; ``x`` has shape (n, m)."""
        x = np.asarray(x, dtype=float)
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty_like(x)
        self.f(x, self.params, out)
        return out

    def gain(self, x: np.ndarray) -> np.ndarray:
        """Evaluate ``g_i(x_i)`` for all nodes; returns shape (n,)."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty(x.shape[0])
        self.g(x, self.params, out)
        return out


def _as_named(model: Any, params: Any, n: int | None, where: str) -> Any:
    """Expression-model parameters as ``{name: values}``: a mapping as given, a matrix
    (n, P) or row (P,) split into its columns by the model's parameter names."""
    from collections.abc import Mapping

    if isinstance(params, Mapping):
        return params
    names = model.expression.param_names
    rows = as_param_matrix(params, model.n if n is None else n, where)
    if rows.shape[1] != model.params.shape[1]:
        raise ConfigError(f"{where} must have {model.params.shape[1]} column(s) per node "
                          f"({', '.join(names) or 'no parameters'}), got {rows.shape[1]}")
    return {name: rows[:, j] for j, name in enumerate(names)}


def paper(n: int, coefficient: float = 1.0) -> Plant:
    """The paper's plant ``x_i' = c x_i**2 + u_i(t - d)`` (componentwise, ``c = 1``)."""
    n = checks.integer(n, "n", minimum=1)
    coefficient = checks.real(coefficient, "plant.coefficient")
    params = np.array([[KIND_PAPER, coefficient]] * n)
    return Plant("paper", plant_f, plant_g, params, spec={"kind": "paper", "coefficient": coefficient})


def _per_node(values: Any, n: int, field: str) -> np.ndarray:
    """A scalar or one finite value per node, as an (n,) array."""
    arr = checks.real_array(values, field, finite=True)
    if arr.ndim > 1 or arr.size not in (1, n):
        raise ConfigError(f"{field} must be a number or {n} numbers (one per node), got shape "
                          f"{arr.shape}")
    return np.broadcast_to(arr.reshape(-1), (n,))


def single_integrator(n: int) -> Plant:
    """``x_i' = u_i(t - d)``."""
    return Plant("single-integrator", plant_f, plant_g, np.full((n, 1), KIND_SINGLE_INTEGRATOR), spec={"kind": "single-integrator"})


def linear(n: int, a: Any = 0.0, b: Any = 1.0) -> Plant:
    """``x_i' = a_i x_i + b_i u_i(t - d)`` with scalars ``a_i`` and ``b_i != 0`` per node."""
    n = checks.integer(n, "n", minimum=1)
    a_arr = _per_node(a, n, "plant.a")
    b_arr = _per_node(b, n, "plant.b")
    if np.any(b_arr == 0):
        i = int(np.flatnonzero(b_arr == 0)[0])
        raise ConfigError(f"plant.b[{i}] is 0: the input gain must be nonzero (Assumption 1)")
    params = np.column_stack([np.full(n, KIND_LINEAR), a_arr, b_arr])
    spec = {"kind": "linear", "a": a_arr.tolist(), "b": b_arr.tolist()}
    return Plant("linear", plant_f, plant_g, params, spec=spec)


def custom(
    n: int,
    dim: int,
    f: Callable[[np.ndarray, np.ndarray], np.ndarray],
    g: Callable[[np.ndarray, np.ndarray], float],
    params: Any = None,
    g_min: float = 1e-10,
) -> Plant:
    """A plant from your own functions.

    Parameters
    ----------
    n, dim : int
        Number of nodes and state dimension ``m``.
    f : callable ``f(x, p) -> array of shape (m,)``
        Drift of one node; ``x`` is its state, ``p`` its parameter row.
    g : callable ``g(x, p) -> float``
        Scalar input gain of one node (must stay away from zero).
    params : array_like, shape (n, P) or (P,), optional
        Per-node parameters (a 1-D array is shared by all nodes).
    g_min : float
        Threshold under which ``|g|`` counts as zero.

    Both functions must be compilable by numba in nopython mode (plain numpy arithmetic is).
    """
    p = as_param_matrix(params, n, "plant.params")
    x0 = np.ones(dim)
    fj = jit_user_function(f, "plant.f")
    gj = jit_user_function(g, "plant.g")
    val = np.asarray(check_compiles(fj, (x0, p[0]), "plant.f"), dtype=float)
    if val.shape != (dim,):
        raise ConfigError(f"plant.f must return an array of shape ({dim},), got shape {val.shape}")
    gv = check_compiles(gj, (x0, p[0]), "plant.g")
    if np.ndim(gv) != 0:
        raise ConfigError(f"plant.g must return a scalar (g is scalar in the paper), got shape {np.shape(gv)}")
    return Plant("custom", rows_to_hook(fj), scalars_to_hook(gj), p, g_min=g_min, spec={"kind": "custom"}, builtin=False)


def expression(n: int, f: Any, g: Any = "1", params: Any = None, dim: int | None = None,
               g_min: float = 1e-10) -> Plant:
    """A plant written as expressions of the state and named parameters.

    Parameters
    ----------
    n : int
        Number of nodes.
    f : str or list of str
        The drift: for a scalar state (m = 1) one expression in ``x``; for m > 1 a list of
        m expressions in ``x[0]`` ... ``x[m-1]``.
    g : str
        The scalar input gain (default ``"1"``); it must stay away from zero.
    params : dict, optional
        ``{name: value}``: a number shared by all nodes or one number per node.  Only these
        names (and ``pi``, ``e``) may appear in the expressions.
    dim : int, optional
        The state dimension m, if you want the length of ``f`` checked against it.
    g_min : float
        Threshold under which ``|g|`` counts as zero (Assumption 1).

    An expression may use number literals, the state, the parameters, ``+ - * / **``,
    parentheses and ``sin cos tan exp log sqrt abs tanh sinh cosh arctan arcsin arccos
    arcsinh`` (:mod:`sidt.expressions.safe`); anything else is refused with a one-line
    :class:`ConfigError`.  The code is generated once, compiled by numba and cached under
    sidt's cache directory, so a later process loads it without compiling.

    Examples
    --------
    >>> p = expression(3, f="a*x**2 - sin(x)", g="1 + 0.5*cos(x)", params={"a": [1, 2, 1]})
    >>> p.drift(np.zeros((3, 1))).ravel().tolist()
    [0.0, 0.0, 0.0]
    """
    from .expressions.models import plant as _plant

    return _plant(n, f, g, params, dim, g_min)

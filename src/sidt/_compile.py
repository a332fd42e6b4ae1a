"""Helpers to turn user callables into the in-place compiled form the kernels call."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Callable

import numba as nb
import numpy as np

from .errors import ConfigError

__all__ = ["jit_user_function", "rows_to_hook", "scalars_to_hook", "check_compiles",
           "as_param_matrix"]


def jit_user_function(fn: Callable[..., Any], field: str) -> Any:
    """Compile ``fn`` with numba (nopython mode), or raise a ConfigError naming ``field``."""
    if isinstance(fn, nb.core.registry.CPUDispatcher):
        return fn
    if not callable(fn):
        raise ConfigError(f"{field} must be a callable, got {type(fn).__name__}")
    return nb.njit(fn)


def rows_to_hook(fn: Any) -> Any:
    """Wrap a compiled row function ``fn(x_i, p_i) -> array (m,)`` as the hook form
    ``hook(x, p, out)`` filling every row of ``out`` (n, m)."""

    @nb.njit
    def hook(x, p, out):  # pragma: no cover - compiled
        for i in range(x.shape[0]):
            r = fn(x[i], p[i])
            for k in range(out.shape[1]):
                out[i, k] = r[k]

    return hook


def scalars_to_hook(fn: Any) -> Any:
    """Wrap a compiled row function ``fn(x_i, p_i) -> float`` as ``hook(x, p, out)``
    filling ``out`` (n,)."""

    @nb.njit
    def hook(x, p, out):  # pragma: no cover - compiled
        for i in range(x.shape[0]):
            out[i] = fn(x[i], p[i])

    return hook


def check_compiles(fn: Any, args: tuple, field: str) -> Any:
    """Call the compiled ``fn`` once so compilation errors surface as ConfigError here."""
    try:
        return fn(*args)
    except nb.core.errors.TypingError as exc:
        first = str(exc).strip().splitlines()[0]
        raise ConfigError(
            f"{field} could not be compiled by numba ({first}); write it with numpy "
            "operations numba supports in nopython mode"
        ) from None


def as_param_matrix(params: Any, n: int, field: str) -> np.ndarray:
    """Normalise per-node parameters to a float array of shape (n, P) (P >= 1)."""
    if params is None:
        return np.zeros((n, 1))
    arr = np.asarray(params, dtype=float)
    if arr.ndim == 1:
        arr = np.broadcast_to(arr, (n, arr.size)).copy() if arr.size != n else arr.reshape(n, 1)
    if arr.ndim != 2 or arr.shape[0] != n:
        raise ConfigError(f"{field} must have shape (n, P) with n = {n} rows, got {arr.shape}")
    if arr.shape[1] == 0:
        arr = np.zeros((n, 1))
    return np.ascontiguousarray(arr)



def with_user_params(obj: Any, params: Any, n: int | None, field: str, **changes: Any) -> Any:
    """A copy of the user-callable plant or costs ``obj`` with new parameter rows.

    The rows have shape (n, P) with the same number of columns ``P`` as before (the
    compiled functions index the row); the compiled functions are shared, so the copy
    runs on the kernel already compiled for them.  Built-in families refuse (their rows
    start with a family code; their constructors are cheap and share one kernel)."""
    if obj.builtin:
        raise ConfigError(f"{field}: with_params is for user-callable (custom) {field.split('.')[0]}; "
                          f"build the built-in {obj.name!r} family again instead")
    if getattr(obj, "family", None) is not None:  # a scalar family: named or ordered values
        return replace(obj, params=obj.family.rows(obj.n if n is None else n, params, field),
                       **changes)
    rows = as_param_matrix(params, obj.n if n is None else n, field)
    if rows.shape[1] != obj.params.shape[1]:
        raise ConfigError(f"{field} must have {obj.params.shape[1]} column(s) per node, as the "
                          f"functions were given, got {rows.shape[1]}")
    return replace(obj, params=rows, **changes)

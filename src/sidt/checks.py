"""Type and range checks of user values, shared by the configuration boundary (TOML, the
command line) and the Python constructors.

Each check raises :class:`sidt.ConfigError` naming the field, so no bare ``TypeError`` or
``ValueError`` from ``float()``/``numpy`` reaches the user; booleans are never numbers.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Sequence

import numpy as np

from .errors import ConfigError

__all__ = ["real", "integer", "text", "real_array", "short", "fits"]


def fits(n_bytes: float, what: str, fix: str) -> None:
    """Refuse, before allocating, ``n_bytes`` for ``what`` when that exceeds half the memory
    available now (the message gives both sizes readably and says ``fix``)."""
    from .engine.select import available_memory, fmt_bytes as _fmt_bytes

    avail = available_memory()
    if avail is not None and n_bytes > 0.5 * avail:
        raise ConfigError(f"{what} needs about {_fmt_bytes(n_bytes)}, more than the "
                          f"{_fmt_bytes(avail)} available; {fix}")


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a message stays one readable line)."""
    r = repr(value)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, Real) and not isinstance(v, (bool, np.bool_))


def real(v: Any, field: str, *, finite: bool = True, minimum: float | None = None,
         positive: bool = False) -> float:
    """``v`` as a float, checked.

    Parameters
    ----------
    v : Any
        The value given.
    field : str
        Its name, used in the message.
    finite : bool
        Reject NaN and infinities (default).
    minimum : float, optional
        Smallest allowed value.
    positive : bool
        Require ``v > 0``.
    """
    if not _is_number(v):
        raise ConfigError(f"{field} must be a number, got {short(v)}")
    try:
        f = float(v)
    except OverflowError:
        raise ConfigError(f"{field} = {short(v)} is too large for a float") from None
    if finite and not math.isfinite(f):
        raise ConfigError(f"{field} must be a finite number, got {short(v)}")
    if positive and not f > 0:
        raise ConfigError(f"{field} must be > 0, got {f:g}")
    if minimum is not None and not f >= minimum:
        raise ConfigError(f"{field} must be >= {minimum:g}, got {f:g}")
    return f


def integer(v: Any, field: str, *, minimum: int | None = None) -> int:
    """``v`` as an int (integral floats such as ``3.0`` accepted), checked against ``minimum``."""
    if isinstance(v, Integral) and not isinstance(v, (bool, np.bool_)):
        i = int(v)
    elif _is_number(v) and math.isfinite(float(v)) and float(v) == int(v):
        i = int(v)
    else:
        raise ConfigError(f"{field} must be an integer, got {short(v)}")
    if minimum is not None and i < minimum:
        raise ConfigError(f"{field} must be an integer >= {minimum}, got {i}")
    return i


def text(v: Any, field: str, choices: Sequence[str] | None = None) -> str:
    """``v`` as a string, one of ``choices`` if given."""
    if not isinstance(v, str):
        raise ConfigError(f"{field} must be a string, got {short(v)}")
    if choices is not None and v not in choices:
        raise ConfigError(f"{field} must be one of {', '.join(choices)}; got {short(v)}")
    return v


def real_array(v: Any, field: str, *, finite: bool = False, ndim: int | None = None) -> np.ndarray:
    """``v`` (a number or nested lists / an array of numbers) as a float array.

    Strings, booleans, tables and ragged lists are refused with the field's name."""
    if isinstance(v, np.ndarray):
        arr = v
    else:
        try:
            arr = np.asarray(v)
        except (TypeError, ValueError):
            raise ConfigError(f"{field} must be a number or a (rectangular) array of numbers, "
                              f"got {short(v)}") from None
    if arr.dtype.kind not in "iuf":
        raise ConfigError(f"{field} must be a number or a (rectangular) array of numbers, "
                          f"got {short(v)}")
    arr = arr.astype(float, copy=False)
    if ndim is not None and arr.ndim != ndim:
        raise ConfigError(f"{field} must be {ndim}-dimensional, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ConfigError(f"{field} contains non-finite values: {short(v)}")
    return arr

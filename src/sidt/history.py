"""Initial histories ``x(s), s in [-d, 0]`` (the paper's initial function of Definition 2).

A history is one of

* a constant state (shape (n, m), or (n,) when m = 1): ``x(s) = x0`` for all s <= 0;
* a function ``phi(s) -> array (n, m)`` of the (non-positive) time, optionally with its
  derivative (otherwise differentiated numerically with second-order backward differences);
* samples ``(times, values)`` covering ``[-d, 0]``, interpolated by a cubic spline.

The simulator needs the history only on its grid ``s = -j h`` (values, and derivatives for
cubic Hermite interpolation); :meth:`History.on_grid` provides them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from . import checks
from .errors import ConfigError

__all__ = ["History", "as_history"]


def _as_state(value: Any, n: int, m: int, field: str) -> np.ndarray:
    arr = checks.real_array(value, field)
    if arr.ndim == 0:
        arr = np.full((n, m), float(arr))
    elif arr.shape == (n,) and m == 1:
        arr = arr.reshape(n, 1)
    elif arr.shape == (m,) and n != m:
        arr = np.broadcast_to(arr, (n, m)).copy()
    if arr.shape != (n, m):
        raise ConfigError(
            f"{field} must have shape ({n}, {m})" + (f" or ({n},)" if m == 1 else "")
            + f" (one state per node), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{field} contains non-finite values")
    return arr


@dataclass(frozen=True, eq=False)
class History:
    """An initial history on ``[-d, 0]``.

    Use the constructors :meth:`constant`, :meth:`from_function` and :meth:`from_samples`.
    """

    kind: str
    value: np.ndarray | None = None
    fn: Callable[[float], Any] | None = None
    derivative: Callable[[float], Any] | None = None
    times: np.ndarray | None = None
    samples: np.ndarray | None = None

    @classmethod
    def constant(cls, value: Any) -> "History":
        """``x(s) = value`` for every ``s <= 0``."""
        return cls("constant", value=checks.real_array(value, "history value", finite=True))

    @classmethod
    def from_function(cls, fn: Callable[[float], Any],
                      derivative: Callable[[float], Any] | None = None) -> "History":
        """``x(s) = fn(s)``; ``derivative(s)`` is used for Hermite interpolation if given."""
        if not callable(fn):
            raise ConfigError("history function must be callable as fn(s) -> array (n, m)")
        return cls("function", fn=fn, derivative=derivative)

    @classmethod
    def from_samples(cls, times: Any, values: Any) -> "History":
        """Samples ``values[k] = x(times[k])`` (times increasing, covering ``[-d, 0]``)."""
        t = checks.real_array(times, "history times", finite=True)
        v = checks.real_array(values, "history values", finite=True)
        if t.ndim != 1 or t.size < 1 or v.shape[0] != t.size:
            raise ConfigError("history samples need 1-D times and values with len(values) == len(times)")
        if np.any(np.diff(t) <= 0):
            raise ConfigError("history sample times must be strictly increasing")
        if abs(t[-1]) > 1e-12:
            raise ConfigError(f"history samples must end at s = 0 (last time is {t[-1]:g})")
        return cls("samples", times=t, samples=v)

    # ------------------------------------------------------------------ evaluation
    def initial_state(self, n: int, m: int) -> np.ndarray:
        """``x(0)``, shape (n, m)."""
        return self.on_grid(n, m, 1.0, 1)[0][-1]

    def on_grid(self, n: int, m: int, h: float, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Values and derivatives at ``s = -(count-1) h, ..., -h, 0``.

        Returns
        -------
        x : ndarray (count, n, m)
        dx : ndarray (count, n, m)
            Derivatives (zero for a constant history).
        dx_end : ndarray (n, m)
            Left derivative at ``s = 0``.
        """
        s = -h * np.arange(count - 1, -1, -1, dtype=float)
        if self.kind == "constant":
            x = _as_state(self.value, n, m, "history")
            xs = np.broadcast_to(x, (count, n, m)).copy()
            return xs, np.zeros_like(xs), np.zeros((n, m))
        if self.kind == "function":
            xs = np.stack([_as_state(self.fn(float(t)), n, m, f"history({t + 0.0:g})") for t in s])
            if self.derivative is not None:
                dxs = np.stack([_as_state(self.derivative(float(t)), n, m, "history derivative")
                                for t in s])
            else:
                dl = 1e-5 * max(1.0, h)
                f = lambda t: _as_state(self.fn(float(t)), n, m, "history")  # noqa: E731
                dxs = np.stack([(3 * f(t) - 4 * f(t - dl) + f(t - 2 * dl)) / (2 * dl) for t in s])
            return xs, dxs, dxs[-1].copy()
        # samples
        t = self.times
        v = self.samples
        vals = np.stack([_as_state(row, n, m, "history sample") for row in v])
        if t.size == 1:  # one sample: a constant history
            xs = np.broadcast_to(vals[0], (count, n, m)).copy()
            return xs, np.zeros_like(xs), np.zeros((n, m))
        # the oldest grid point s[0] = -(K+1) h lies up to one step before -d; the spline
        # extrapolates there (only read when d is not a multiple of h)
        need = s[1] if count > 1 else s[0]
        if t[0] > need + 1e-9 * max(1.0, abs(need)):
            raise ConfigError(
                f"history samples start at s = {t[0]:g} but the delay needs them from s = "
                f"{need:g}; add samples back to -delay"
            )
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(t, vals, axis=0)
        return spline(s), spline(s, 1), spline(0.0, 1)


def as_history(obj: Any) -> History:
    """Interpret ``obj`` as a History: a History, a callable, or a constant array."""
    if isinstance(obj, History):
        return obj
    if callable(obj):
        return History.from_function(obj)
    return History.constant(obj)

"""Delay models beyond one constant input delay.

Every model says, for each time t, at which time ``s(t)`` the state was sampled that the
input applied at t was computed from: ``u(t) = xi(x(s(t)))`` for all nodes at once (the
whole network sees one delayed time, as in the paper's input delay).

* :class:`ConstantDelay` — ``s(t) = t - d`` (what ``Problem(delay=d)`` means);
* :class:`TimeVaryingDelay` — ``s(t) = t - d(t)`` with ``0 < d(t) <= d_max``: a callable,
  :meth:`TimeVaryingDelay.periodic` (``d0 + a sin(w t + phase)``) or
  :meth:`TimeVaryingDelay.piecewise_random` (seeded, piecewise constant);
* :class:`SampledDelay` — sampled data with zero-order hold: the controller output is
  computed at sampling instants ``t_k = k T`` (plus seeded jitter in ``[0, jitter]``) and
  held; the input delay applies to the sample, so ``s(t) = sigma(t - d)`` with ``sigma(tau)``
  the latest sampling instant ``<= tau`` ("the most recent available sample").

The simulator tabulates ``s`` at every stage time (the left limit at the end of a step,
the right value at its start, so a jump of ``s`` — a new sample — falls between steps) and
reads the past by interpolation; the compiled loop is the same.  The ring buffer is sized
by ``d_max``.  Every model needs ``t - s(t) >= dt`` (the past must be known when it is
read); otherwise a ConfigError names the offending time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real
from typing import Any, Callable

import numpy as np

from . import checks
from .errors import ConfigError

__all__ = ["DelayModel", "ConstantDelay", "TimeVaryingDelay", "SampledDelay"]

_EPS = 1e-9  # relative offset for left limits


class DelayModel:
    """Base class: ``delayed_time(t, left)`` and ``d_max``."""

    d_max: float

    def delayed_time(self, t: np.ndarray, left: bool) -> np.ndarray:  # pragma: no cover
        """``s(t)`` (``left``: the left limit ``s(t^-)``)."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:  # pragma: no cover
        """Serialisable description."""
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantDelay(DelayModel):
    """``s(t) = t - value``."""

    value: float

    def __post_init__(self) -> None:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, Real) or not (np.isfinite(v) and v >= 0):
            raise ConfigError(f"delay must be a finite number >= 0, got {v!r}")

    @property
    def d_max(self) -> float:  # type: ignore[override]
        return float(self.value)

    def delayed_time(self, t: np.ndarray, left: bool) -> np.ndarray:
        return np.asarray(t, float) - self.value

    def describe(self) -> dict[str, Any]:
        return {"kind": "constant", "value": self.value}


@dataclass(frozen=True, eq=False)
class TimeVaryingDelay(DelayModel):
    """``s(t) = t - d(t)``.

    Parameters
    ----------
    fn : callable
        ``d(t)`` for a numpy array of times (vectorised), values in ``[0, d_max]``.
    d_max : float
        Upper bound of ``d`` (sizes the ring buffer; checked on the grid).
    spec : dict
        Description for configs and results.
    """

    fn: Callable[[np.ndarray], np.ndarray]
    d_max: float
    spec: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ConfigError("delay.fn must be callable as d(t) -> array")
        checks.real(self.d_max, "delay.d_max", positive=True)

    @classmethod
    def periodic(cls, d0: float, amplitude: float, omega: float, phase: float = 0.0) -> "TimeVaryingDelay":
        """``d(t) = d0 + amplitude sin(omega t + phase)`` (needs ``d0 >= |amplitude|``)."""
        d0, amplitude, omega, phase = (checks.real(v, f"delay {k}") for k, v in (
            ("d0", d0), ("amplitude", amplitude), ("omega", omega), ("phase", phase)))
        if d0 - abs(amplitude) < 0:
            raise ConfigError(f"delay d0 = {d0:g} < |amplitude| = {abs(amplitude):g}: d(t) would be negative")
        return cls(lambda t: d0 + amplitude * np.sin(omega * np.asarray(t, float) + phase),
                   d0 + abs(amplitude),
                   {"kind": "periodic", "d0": d0, "amplitude": amplitude, "omega": omega, "phase": phase})

    @classmethod
    def piecewise_random(cls, d_min: float, d_max: float, hold: float, seed: int = 0,
                         horizon: float = 1e4) -> "TimeVaryingDelay":
        """Seeded piecewise-constant ``d(t)``: a new value uniform in ``[d_min, d_max]`` after
        exponentially distributed holding times of mean ``hold``."""
        d_min, d_max, hold = (checks.real(v, f"delay {k}") for k, v in (
            ("d_min", d_min), ("d_max", d_max), ("hold", hold)))
        seed = checks.integer(seed, "delay seed", minimum=0)
        if not (0 <= d_min <= d_max) or hold <= 0:
            raise ConfigError("piecewise_random needs 0 <= d_min <= d_max and hold > 0")
        rng = np.random.default_rng(seed)
        count = horizon / hold * 2 + 16
        checks.fits(8 * 3 * count, f"a piecewise-random delay holding {hold:g} on average over "
                    f"{horizon:g} s ({count:.3g} switches)", "make hold longer")
        count = int(count)
        switches = np.cumsum(rng.exponential(hold, size=count))
        values = rng.uniform(d_min, d_max, size=count + 1)

        def fn(t):
            return values[np.searchsorted(switches, np.asarray(t, float), side="right")]

        return cls(fn, d_max, {"kind": "piecewise-random", "d_min": d_min, "d_max": d_max,
                               "hold": hold, "seed": seed})

    def delayed_time(self, t: np.ndarray, left: bool) -> np.ndarray:
        t = np.asarray(t, float)
        tt = t - _EPS * np.maximum(1.0, np.abs(t)) if left else t
        return t - np.asarray(self.fn(tt), float)

    def describe(self) -> dict[str, Any]:
        return {**(self.spec or {"kind": "time-varying", "fn": repr(self.fn)}), "d_max": self.d_max}


@dataclass(frozen=True)
class SampledDelay(DelayModel):
    """Sampled data with zero-order hold and input delay ``delay``.

    Parameters
    ----------
    period : float
        Sampling period T > 0.
    delay : float
        Delay applied to the sample (>= 0).
    jitter : float
        Each instant ``k T`` is moved later by a seeded uniform amount in ``[0, jitter]``
        (``jitter < T`` keeps the instants ordered).
    seed : int
        Seed of the jitter.
    """

    period: float
    delay: float = 0.0
    jitter: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for key in ("period", "delay", "jitter"):
            checks.real(getattr(self, key), f"sampled delay's {key}")
        checks.integer(self.seed, "sampled delay's seed", minimum=0)
        if not (self.period > 0):
            raise ConfigError(f"sampling period must be > 0, got {self.period!r}")
        if not (self.delay >= 0):
            raise ConfigError(f"sampled delay must be >= 0, got {self.delay!r}")
        if not (0 <= self.jitter < self.period):
            raise ConfigError(f"jitter must be in [0, period), got {self.jitter!r}")

    @property
    def d_max(self) -> float:  # type: ignore[override]
        return self.delay + self.period + self.jitter

    def instants(self, t_end: float) -> np.ndarray:
        """The sampling instants up to ``t_end`` (negative-time ones included: the history
        is sampled too)."""
        k0 = -int(np.ceil((self.d_max + self.period) / self.period)) - 1
        checks.fits(8 * 4 * (t_end / self.period - k0), f"sampling every {self.period:g} s "
                    f"up to t = {t_end:g}", "make the sampling period longer")
        k = np.arange(k0, int(np.ceil(t_end / self.period)) + 2)
        jit = np.random.default_rng(self.seed).uniform(0.0, self.jitter, size=k.size) \
            if self.jitter > 0 else np.zeros(k.size)
        return k * self.period + jit

    def delayed_time(self, t: np.ndarray, left: bool) -> np.ndarray:
        t = np.asarray(t, float)
        inst = self.instants(float(t.max(initial=0.0)) + self.period)
        tau = t - self.delay
        if left:
            tau = tau - _EPS * np.maximum(1.0, np.abs(tau))
        idx = np.searchsorted(inst, tau + 1e-12 * np.maximum(1.0, np.abs(tau)), side="right") - 1
        return inst[idx]

    def describe(self) -> dict[str, Any]:
        return {"kind": "sampled", "period": self.period, "delay": self.delay,
                "jitter": self.jitter, "seed": self.seed, "d_max": self.d_max}


def delay_table(model: DelayModel, nsteps: int, h: float, cs: np.ndarray) -> np.ndarray:
    """``s(t_k + c_j h) / h`` for every step k and stage j (left limit for c_j > 0).

    Raises ConfigError, before allocating, when the table (a few arrays of ``nsteps`` x
    stages floats) would not fit in the available memory."""
    checks.fits(6 * 8.0 * nsteps * max(1, cs.size),   # the table and its temporaries
                f"a time-varying delay over {nsteps:.3g} steps of dt = {h:g} (its delay table)",
                "shorten t_end or enlarge dt")
    base = np.arange(nsteps, dtype=float)[:, None] * h
    out = np.empty((nsteps, cs.size))
    for j, c in enumerate(cs):
        out[:, j] = model.delayed_time(base[:, 0] + c * h, left=c > 0) / h
    # snap values within 1e-9 steps of the grid onto it (on-grid reads need no interpolation)
    near = np.rint(out)
    snap = np.abs(out - near) < 1e-7
    out[snap] = near[snap]
    # and fractions within 1e-9 of a dyadic rational (e.g. the RK4 midpoint) onto it, so a
    # constant d(t) reproduces the constant-delay path bit for bit
    fl = np.floor(out)
    dy = np.rint((out - fl) * 2.0 ** 20) / 2.0 ** 20
    close = np.abs(out - fl - dy) < 1e-9
    out[close] = fl[close] + dy[close]
    lag = np.arange(nsteps)[:, None] + cs[None, :] - out
    bad = np.argwhere(lag < cs[None, :] - 1e-9)  # need s <= t_k (the start of the step)
    if bad.size:
        k, j = bad[0]
        raise ConfigError(
            f"the delay model reads the past at t = {out[k, j] * h:.6g} from stage time "
            f"{(k + cs[j]) * h:.6g}: its delay {lag[k, j] * h:.3g} is below dt = {h:g}; "
            "use dt <= the smallest delay"
        )
    return out


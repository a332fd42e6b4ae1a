"""The practical-convergence verdict of one run.

A run *converges practically* when it stayed bounded (status ``success``) and, over its
final window, both

* ``consensus_error <= tol.consensus`` (max over the window of max_i ||x_i - mean||),
* ``optimality_gap <= tol.optimality`` (||time-averaged mean - x*||), and
* ``ultimate_bound <= tol.ultimate`` (max over the window of max_i ||x_i - x*||; this
  catches a slowly growing oscillation whose time average still sits at x*).

Otherwise the verdict says which test failed and carries the measured ultimate bound
``max over the window of max_i ||x_i - x*||`` (the paper's limsup).  The tolerances are
explicit parameters with the documented defaults of :class:`Tolerances`; sidt never
chooses them per case.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from numbers import Real
from typing import Any

from ..errors import ConfigError
from ..results import Result

__all__ = ["Tolerances", "Verdict", "verdict"]


@dataclass(frozen=True)
class Tolerances:
    """Thresholds of the practical-convergence verdict.

    Parameters
    ----------
    consensus : float
        Bound on the final-window consensus error (default 0.5: the paper's examples at their
        largest delays chatter with amplitude about 0.45-0.58).
    optimality : float
        Bound on ``||final mean - x*||`` (default 0.05).
    ultimate : float
        Bound on the final-window ultimate bound ``max_i ||x_i - x*||`` (default 1.0).
    """

    consensus: float = 0.5
    optimality: float = 0.05
    ultimate: float = 1.0

    def __post_init__(self) -> None:
        for k in ("consensus", "optimality", "ultimate"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, Real) or not (v > 0):
                raise ConfigError(f"tolerance {k} must be > 0 (a number), got {v!r}")

    def to_dict(self) -> dict[str, float]:
        """As a dict."""
        return asdict(self)


@dataclass(frozen=True)
class Verdict:
    """Outcome of :func:`verdict`."""

    converged: bool
    reason: str
    status: str
    consensus_error: float | None
    optimality_gap: float | None
    ultimate_bound: float | None
    t_fail: float | None

    def to_dict(self) -> dict[str, Any]:
        """As a dict."""
        return asdict(self)


def verdict(result: Result, tol: Tolerances = Tolerances()) -> Verdict:
    """Judge one run against ``tol`` (see the module docstring)."""
    m = result.metrics
    ce, gap, ub = m.get("consensus_error"), m.get("optimality_gap"), m.get("ultimate_bound")
    if not result.success:
        return Verdict(False, f"{result.status.value}: {result.message}", result.status.value,
                       None, None, None, result.t_fail)
    reasons = []
    if ce > tol.consensus:
        reasons.append(f"consensus error {ce:.4g} > {tol.consensus:.4g}")
    if gap > tol.optimality:
        reasons.append(f"optimality gap {gap:.4g} > {tol.optimality:.4g}")
    if ub > tol.ultimate:
        reasons.append(f"ultimate bound {ub:.4g} > {tol.ultimate:.4g}")
    ok = not reasons
    reason = "converged practically" if ok else "; ".join(reasons)
    return Verdict(ok, reason, result.status.value, ce, gap, ub, None)

"""The ultimate bound against delay (and boundary-layer width).

For each delay (and each sigma, for the sat variant) one run from the scenario's own initial
history; the final-window metrics are the measured residual: spread (chattering size),
consensus error, optimality gap and ultimate bound ``max_i ||x_i - x*||``.  The paper
predicts a residual that grows with d (and is O(sigma) for sat); this measures it.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

from .. import checks
from ..errors import ConfigError
from ..problem import Problem
from ..simulate import simulate_batch

__all__ = ["bound_scan"]

_KEYS = ("final_spread", "consensus_error", "optimality_gap", "ultimate_bound", "cost_gap")


def bound_scan(problem: Problem, delays: Sequence[float], *, sigmas: Sequence[float] | None = None,
               switch: str | None = None, dt: float | None = None,
               method: str | None = None,
               on_batch: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Final-window metrics for every delay (x every sigma); one batched call per sigma
    (``on_batch(description)`` is called before each, for progress displays).

    Returns one row per run: ``delay, sigma, switch, status, final_spread, consensus_error,
    optimality_gap, ultimate_bound, cost_gap, t_fail``.
    """
    delays = [checks.real(d, f"delays[{k}]", minimum=0.0) for k, d in enumerate(delays)]
    rows = []
    solver = {k: v for k, v in {"dt": dt, "method": method}.items() if v is not None}
    sw = switch or problem.controller.switch
    if sigmas and sw != "sat":
        raise ConfigError(f"sigmas set the boundary layer of the sat law, but the law here is "
                          f"{sw!r}: pass switch='sat' (or no sigmas)")
    for sigma in (sigmas if sigmas else [problem.controller.sigma]):
        probs = [problem.with_(delay=float(d), switch=sw, sigma=float(sigma)) for d in delays]
        if on_batch is not None:
            on_batch(f"{len(probs)} delays" + (f", sigma = {sigma:.4g}" if sw == "sat" else ""))
        for d, r in zip(delays, simulate_batch(probs, **solver, throw=False)):
            s = r.summary()
            rows.append({"delay": float(d), "sigma": float(sigma), "switch": sw,
                         "status": s["status"], **{k: s[k] for k in _KEYS}, "t_fail": s["t_fail"]})
    return rows

"""Compare controllers on the same problem, plants and delays.

For each controller and delay one run; the table reports status, optimality gap, consensus
error, ultimate bound, the time to enter the 5 % band and the control effort.  Controllers
are built by name (:data:`sidt.controllers.CONTROLLERS`) with their default gains unless
given; ``zero-gradient-sum`` starts from the local minimisers (its invariant needs it), all
others from the scenario's history.  ``sidt-predictor`` needs a constant delay that is a
multiple of dt: its time-varying-delay rows have status ``not applicable``.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from .. import checks
from ..controllers import make
from ..problem import Problem
from ..simulate import simulate_batch

__all__ = ["compare", "band_time", "METRICS"]

METRICS = ("optimality_gap", "consensus_error", "ultimate_bound", "band_time", "control_effort")


def band_time(result: Any, fraction: float = 0.05) -> float | None:
    """First saved time after which ``max_i ||x_i - x*|| <= fraction * max_i ||x_i(0) - x*||``
    holds at every later saved sample (``None`` if it never settles, or the run failed)."""
    if not result.success or result.states.shape[0] == 0:
        return None
    xs = np.asarray(result.metrics["x_star"], float)
    err = np.max(np.linalg.norm(result.states - xs, axis=2), axis=1)
    band = fraction * max(err[0], 1e-300)
    outside = np.flatnonzero(err > band)
    if outside.size == 0:
        return float(result.times[0])
    if outside[-1] == err.size - 1:
        return None
    return float(result.times[outside[-1] + 1])


def _local_minimisers(problem: Problem) -> np.ndarray:
    from scipy import optimize

    costs = problem.costs
    out = np.empty((problem.n, problem.dim))
    for i in range(problem.n):
        r = optimize.minimize(lambda z: costs.node_value(i, z), problem.optimum.x_star,
                              jac=lambda z: costs.node_gradient(i, z), method="BFGS",
                              options={"gtol": 1e-12})
        out[i] = r.x
    return out


def compare(problem: Problem, controllers: Sequence[str], delays: Sequence[float], *,
            gains: dict[str, dict] | None = None, band: float = 0.05,
            time_varying_omega: float | None = None,
            on_batch: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """One row per (controller, delay): ``controller, delay, delay_kind, status`` and
    :data:`METRICS`.

    With ``time_varying_omega`` every nonzero delay d is also run as the time-varying delay
    of the same maximum ``d(t) = 3d/4 + d/4 sin(omega t)`` (range [d/2, d]) (``delay_kind = "periodic"``).
    Runs of one controller are one batched call; ``on_batch(name)`` is called before each
    (progress displays).
    """
    from ..delays import TimeVaryingDelay

    delays = [checks.real(d, f"delays[{k}]", minimum=0.0) for k, d in enumerate(delays)]
    gains = gains or {}
    cases: list[tuple[float, str, Any]] = [(float(d), "constant", None) for d in delays]
    if time_varying_omega is not None:
        cases += [(float(d), "periodic", TimeVaryingDelay.periodic(0.75 * d, 0.25 * d, time_varying_omega))
                  for d in delays if d > 0]
    rows = []
    for name in controllers:
        ctrl = make(name, **gains.get(name, {}))
        base = problem.with_(controller=ctrl)
        if ctrl.declaration.start_at_local_minimisers:
            base = base.with_(history=_local_minimisers(problem))
        # a law that needs a constant delay (the predictor) skips the delay models
        ok = [ctrl.declaration.delay_models or model is None for _, _, model in cases]
        probs = [base.with_(delay=d) if model is None else base.with_(delay_model=model)
                 for (d, _, model), run in zip(cases, ok) if run]
        if on_batch is not None:
            on_batch(name)
        results = iter(simulate_batch(probs, throw=False) if probs else [])
        for (d, kind, _), run in zip(cases, ok):
            if not run:
                rows.append({"controller": name, "delay": float(d), "delay_kind": kind,
                             "status": "not applicable", **{k: None for k in METRICS},
                             "t_fail": None})
                continue
            r = next(results)
            s = r.summary()
            rows.append({"controller": name, "delay": float(d), "delay_kind": kind,
                         "status": s["status"],
                         "optimality_gap": s["optimality_gap"],
                         "consensus_error": s["consensus_error"],
                         "ultimate_bound": s["ultimate_bound"],
                         "band_time": band_time(r, band),
                         "control_effort": s["control_effort"] if r.success else None,
                         "t_fail": s["t_fail"]})
    return rows

"""Empirical delay margins ``d_bar(r)``: the largest delay that every tested history in
``B_r(x*)`` tolerates.

The response is not monotone in d in general, so the search does not bisect blindly:

1. **scan** a grid ``0, dd, 2 dd, ..., d_max`` upward and stop at the first delay at which
   some tested history fails the practical-convergence verdict;
2. **refine** inside the bracket ``(last passing grid delay, first failing grid delay)`` by
   bisection (delays rounded to multiples of dt), keeping the failing history;
3. report the margin (largest delay such that every tested delay up to it passed), the
   bracket, the failing history and its reason, and how many simulations it took.

All histories of one delay run as one batched call (:func:`sidt.simulate_batch`).
The result is an *empirical* margin: it holds for the tested histories, grid and tolerances,
and is only as sharp as the bracket it reports.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .. import checks
from ..errors import ConfigError
from ..problem import Problem
from ..simulate import simulate_batch
from .ensembles import LabelledHistory, ball_histories
from .verdict import Tolerances, verdict

__all__ = ["MarginResult", "delay_margin", "margin_table"]


@dataclass(frozen=True)
class MarginResult:
    """Outcome of :func:`delay_margin` for one radius.

    Attributes
    ----------
    radius : float
    margin : float or None
        Largest delay d such that every tested d' <= d (grid and refinement) and every tested
        history converged practically; ``None`` if even d = 0 fails.
    bracket : (float or None, float or None)
        (margin, smallest failing delay found); the true margin of the tested ensemble lies
        in between.  The upper end is ``None`` when nothing failed up to ``d_max``.
    failing_history, failing_reason : str or None
        Label of the history that failed at the upper bracket end and why.
    n_histories, n_simulations : int
    scanned : list of dict
        ``{"delay", "passed", "n_failed"}`` for every delay evaluated, in order.
    wall_time : float
    tolerances : dict
    """

    radius: float
    margin: float | None
    bracket: tuple
    failing_history: str | None
    failing_reason: str | None
    n_histories: int
    n_simulations: int
    scanned: list = field(default_factory=list)
    wall_time: float = 0.0
    tolerances: dict = field(default_factory=dict)
    node_steps: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        d = asdict(self)
        d["bracket"] = list(self.bracket)
        return d


def _evaluate(problem: Problem, histories: Sequence[LabelledHistory], d: float, tol: Tolerances,
              solver: dict) -> tuple[bool, int, str | None, str | None, int]:
    probs = [problem.with_(delay=float(d), history=h.history) for h in histories]
    results = simulate_batch(probs, **solver, throw=False)
    failed = [(h.label, v.reason) for h, r in zip(histories, results)
              if not (v := verdict(r, tol)).converged]
    steps = sum(int(round(r.last_time / (solver.get("dt") or problem.solver.dt))) * problem.n
                for r in results)
    if failed:
        return False, len(failed), failed[0][0], failed[0][1], steps
    return True, 0, None, None, steps


def delay_margin(problem: Problem, radius: float, *, histories: Sequence[LabelledHistory] | None = None,
                 n_random: int = 16, seed: int = 0, d_max: float = 0.5, n_grid: int = 25,
                 refine: int = 6, tol: Tolerances = Tolerances(), dt: float | None = None,
                 method: str | None = None,
                 on_batch: Callable[[str], None] | None = None) -> MarginResult:
    """Measure the empirical delay margin of ``problem`` for initial radius ``radius``.

    Parameters
    ----------
    problem : Problem
        The scenario (its delay and history are replaced).
    radius : float
        Radius r of the initial ball ``B_r(x*)``.
    histories : sequence of LabelledHistory, optional
        The ensemble; default :func:`ball_histories` (4 extremes + ``n_random`` seeded).
    n_random, seed : int
        Size and seed of the random part of the default ensemble.
    d_max : float
        Upper end of the scan (default 0.5).
    n_grid : int
        Number of scan intervals on ``[0, d_max]`` (default 25).
    refine : int
        Bisection steps inside the first failing bracket (default 6).
    tol : Tolerances
        Practical-convergence tolerances.
    dt, method : optional
        Solver overrides.
    on_batch : callable, optional
        Called with a short description (``"d = 0.12"``) before each batched evaluation
        (progress display).
    """
    t0 = time.perf_counter()
    note = on_batch or (lambda _text: None)
    h = float(dt if dt is not None else problem.solver.dt)
    radius = checks.real(radius, "radius", positive=True)
    d_max = checks.real(d_max, "d_max", positive=True)
    n_grid = checks.integer(n_grid, "n_grid", minimum=1)
    refine = checks.integer(refine, "refine", minimum=0)
    checks.fits(200.0 * n_grid, f"a delay scan of {n_grid} intervals", "use a smaller n_grid")
    if histories is None:
        histories = ball_histories(problem.optimum.x_star, problem.n, radius, n_random=n_random,
                                   seed=seed)
    histories = list(histories)
    if not histories:
        raise ConfigError("the history ensemble is empty")
    solver = {k: v for k, v in {"dt": dt, "method": method}.items() if v is not None}
    grid = np.unique([float(f"{v:.12g}") for v in
                      np.round(np.linspace(0.0, d_max, n_grid + 1) / h) * h])
    grid = grid[(grid == 0) | (grid >= h)]
    scanned: list[dict[str, Any]] = []
    nsim = 0
    nsteps = 0
    last_ok: float | None = None
    fail_d: float | None = None
    fail_label = fail_reason = None
    for d in grid:
        note(f"scan d = {d:.4g}")
        ok, nfail, label, reason, steps = _evaluate(problem, histories, d, tol, solver)
        nsim += len(histories)
        nsteps += steps
        scanned.append({"delay": float(d), "passed": ok, "n_failed": nfail})
        if not ok:
            fail_d, fail_label, fail_reason = float(d), label, reason
            break
        last_ok = float(d)
    if fail_d is not None and last_ok is not None:
        lo, hi = last_ok, fail_d
        for _ in range(refine):
            mid = float(f"{round((lo + hi) / 2 / h) * h:.12g}")
            if mid <= lo + 1e-12 or mid >= hi - 1e-12:
                break
            note(f"bisect d = {mid:.4g}")
            ok, nfail, label, reason, steps = _evaluate(problem, histories, mid, tol, solver)
            nsim += len(histories)
            nsteps += steps
            scanned.append({"delay": float(mid), "passed": ok, "n_failed": nfail})
            if ok:
                lo = mid
            else:
                hi, fail_label, fail_reason = mid, label, reason
        last_ok, fail_d = lo, hi
    return MarginResult(
        radius=float(radius), margin=last_ok, bracket=(last_ok, fail_d),
        failing_history=fail_label, failing_reason=fail_reason, n_histories=len(histories),
        n_simulations=nsim, scanned=scanned, wall_time=time.perf_counter() - t0,
        tolerances=tol.to_dict(), node_steps=nsteps,
    )


def margin_table(problem: Problem, radii: Sequence[float], **kwargs: Any) -> list[MarginResult]:
    """:func:`delay_margin` for each radius (same keyword arguments)."""
    return [delay_margin(problem, r, **kwargs) for r in radii]

"""What a tuning measures for one gain set on one ensemble of histories.

* ``margin``: the empirical delay margin :func:`sidt.analysis.delay_margin` at each radius
  (the worst over the radii counts; maximised);
* ``ultimate-bound`` / ``consensus-error``: the largest final-window ultimate bound /
  consensus error over the ensemble at the target delay (minimised), subject to practical
  convergence of every history;
* ``effort``: the mean over the ensemble of ``int_0^T sum_i ||u_i||^2 dt`` at the target
  delay (minimised).

The ensemble at one delay runs as one batched simulation (:func:`sidt.simulate_batch`).
A trial is *pruned* (stopped early and marked hopeless) when it cannot be feasible or
cannot beat the best margin found so far: some history fails at ``gate + dt`` (then its
margin is at most ``gate``), at d = 0, or, for the other objectives, at the target delay;
and once the best margin reaches the end of the scan ``d_max`` (nothing can beat it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Sequence

from ..analysis.ensembles import LabelledHistory, ball_histories
from ..analysis.margin import delay_margin
from ..analysis.verdict import Tolerances, verdict
from ..errors import ConfigError
from ..problem import Problem
from ..simulate import simulate_batch

__all__ = ["OBJECTIVES", "Settings", "ensembles", "measure", "objective_values"]

#: objective -> (direction, what it reads from a measurement)
OBJECTIVES = {
    "margin": ("maximize", "margin"),
    "ultimate-bound": ("minimize", "ultimate_bound"),
    "consensus-error": ("minimize", "consensus_error"),
    "effort": ("minimize", "effort"),
}
_AT_DELAY = ("ultimate-bound", "consensus-error", "effort")


@dataclass(frozen=True)
class Settings:
    """What every measurement of one tuning shares (JSON-able; stored with the study).

    Parameters
    ----------
    objectives : tuple of str
        One or two of :data:`OBJECTIVES` (``effort`` only as the second).
    radii : tuple of float
        Radii of the history balls ``B_r(x*)``.
    delay : float
        Target delay of ``ultimate-bound``, ``consensus-error`` and ``effort``.
    tolerances : dict
        :class:`sidt.analysis.Tolerances` fields.
    histories, seed : int
        Random histories per radius of the tuning ensemble (plus the 4 extreme patterns)
        and their seed.
    held_out, held_out_seed : int
        Histories per radius of the held-out ensemble (4 extremes included; at least 4x
        the tuning ensemble) and their seed (different from ``seed``).
    d_max, n_grid, refine : float, int, int
        The margin's delay scan (:func:`sidt.analysis.delay_margin`).
    """

    objectives: tuple[str, ...] = ("margin",)
    radii: tuple[float, ...] = (5.0,)
    delay: float = 0.0
    tolerances: dict = None  # type: ignore[assignment]
    histories: int = 4
    seed: int = 0
    held_out: int = 32
    held_out_seed: int = 1
    d_max: float = 0.5
    n_grid: int = 25
    refine: int = 6

    def __post_init__(self) -> None:
        object.__setattr__(self, "objectives", tuple(self.objectives))
        object.__setattr__(self, "radii", tuple(float(r) for r in self.radii))
        object.__setattr__(self, "tolerances", Tolerances(**(self.tolerances or {})).to_dict())
        obj = self.objectives
        bad = [o for o in obj if o not in OBJECTIVES]
        if bad:
            raise ConfigError(f"--objective: unknown objective {bad[0]!r}; valid: "
                              f"{', '.join(OBJECTIVES)} (two as PRIMARY,effort)")
        if not 1 <= len(obj) <= 2 or len(set(obj)) != len(obj):
            raise ConfigError(f"--objective takes one objective or two different ones, got "
                              f"{','.join(obj)}")
        if obj[0] == "effort" or (len(obj) == 2 and obj[1] != "effort"):
            raise ConfigError("--objective: effort is a secondary objective: give "
                              "margin,effort, ultimate-bound,effort or consensus-error,effort")
        if not self.radii or not all(r > 0 and math.isfinite(r) for r in self.radii):
            raise ConfigError(f"--radius must be one or more numbers > 0, got {list(self.radii)}")
        if not (self.delay >= 0 and math.isfinite(self.delay)):
            raise ConfigError(f"--delay must be >= 0, got {self.delay}")
        if self.held_out < 4 * (4 + self.histories):
            raise ConfigError(f"--held-out {self.held_out} is too small: the held-out ensemble "
                              f"must be at least 4x the tuning one (4 extremes + {self.histories} "
                              f"random = {4 + self.histories}), so at least "
                              f"{4 * (4 + self.histories)}")
        if self.held_out_seed == self.seed:
            raise ConfigError("the held-out ensemble needs a seed other than the tuning one")

    @property
    def directions(self) -> list[str]:
        """Optuna directions of the objectives."""
        return [OBJECTIVES[o][0] for o in self.objectives]

    def to_dict(self) -> dict[str, Any]:
        """As a dict (JSON)."""
        d = asdict(self)
        d["objectives"], d["radii"] = list(self.objectives), list(self.radii)
        return d


def ensembles(problem: Problem, settings: Settings, held_out: bool = False
              ) -> dict[float, list[LabelledHistory]]:
    """The tuning (or held-out) ensemble of each radius: 4 extremes + seeded random ones."""
    n_random = settings.held_out - 4 if held_out else settings.histories
    seed = settings.held_out_seed if held_out else settings.seed
    x_star = problem.optimum.x_star
    return {r: ball_histories(x_star, problem.n, r, n_random=n_random, seed=seed)
            for r in settings.radii}


def _grid_up(d: float, dt: float) -> float:
    return float(f"{math.ceil(d / dt - 1e-9) * dt:.12g}")


def _batch(problem: Problem, histories: Sequence[LabelledHistory], d: float):
    probs = [problem.with_(delay=float(d), history=h.history) for h in histories]
    return simulate_batch(probs, throw=False)


def measure(problem: Problem, settings: Settings, hists: dict[float, list[LabelledHistory]], *,
            want: Sequence[str], gate: float | None = None, prune: bool = True) -> dict[str, Any]:
    """Measure ``problem`` (its gains) on the ensembles ``hists`` (radius -> histories).

    Parameters
    ----------
    want : sequence of str
        The objectives to measure (:data:`OBJECTIVES`).
    gate : float, optional
        The best margin so far: with ``prune``, a history failing at ``gate + dt`` prunes.
    prune : bool
        Stop at the first sign that the trial is hopeless (else measure everything).

    Returns
    -------
    dict
        ``margin`` (worst over radii), ``margins`` (per radius), ``failing`` (history and
        reason at the margin), ``ultimate_bound``, ``consensus_error``, ``effort``,
        ``converged`` (every history at the target delay), ``pruned``, ``reason``,
        ``n_simulations``; a value not measured is absent.
    """
    tol = Tolerances(**settings.tolerances)
    dt = problem.solver.dt
    out: dict[str, Any] = {"pruned": False, "reason": None, "n_simulations": 0}
    everyone = [h for r in settings.radii for h in hists[r]]

    def stop(reason: str) -> dict[str, Any]:
        out.update(pruned=True, reason=reason)
        return out

    if "margin" in want:
        if gate is not None and prune:
            d = _grid_up(gate + dt, dt)
            if d > settings.d_max:
                return stop(f"the best margin so far, {gate:g}, already reaches d_max = "
                            f"{settings.d_max:g}: no trial can beat it (raise --d-max)")
            results = _batch(problem, everyone, d)
            out["n_simulations"] += len(everyone)
            bad = [(h.label, v.reason) for h, res in zip(everyone, results)
                   if not (v := verdict(res, tol)).converged]
            if bad:
                return stop(f"fails at d = {d:g} (margin <= {gate:g}, the best so far): "
                            f"{bad[0][0]}: {bad[0][1]}")
        margins, failing, worst = {}, None, math.inf
        for r in settings.radii:
            m = delay_margin(problem, r, histories=hists[r], d_max=settings.d_max,
                             n_grid=settings.n_grid, refine=settings.refine, tol=tol)
            out["n_simulations"] += m.n_simulations
            margins[r] = m.margin
            score = -math.inf if m.margin is None else m.margin
            if failing is None or score < worst:   # (the worst radius names the failure)
                worst = score
                failing = {"radius": r, "history": m.failing_history, "reason": m.failing_reason,
                           "bracket": list(m.bracket)}
        out["margins"] = {str(r): v for r, v in margins.items()}
        out["failing"] = failing
        out["margin"] = None if any(v is None for v in margins.values()) else min(margins.values())
        if out["margin"] is None and prune:
            return stop(f"fails at d = 0: {failing['history']}: {failing['reason']}")
    if any(o in want for o in _AT_DELAY):
        results = _batch(problem, everyone, settings.delay)
        out["n_simulations"] += len(everyone)
        verdicts = [verdict(res, tol) for res in results]
        bad = [(h.label, v.reason) for h, v in zip(everyone, verdicts) if not v.converged]
        out["converged"] = not bad
        ok = [res for res in results if res.success]
        out["ultimate_bound"] = max(v.ultimate_bound for v in verdicts) if len(ok) == len(
            results) else None
        out["consensus_error"] = max(v.consensus_error for v in verdicts) if len(ok) == len(
            results) else None
        out["effort"] = (sum(res.metrics["control_effort"] for res in ok) / len(ok)
                         if len(ok) == len(results) else None)
        if bad:
            out["failing_at_delay"] = {"history": bad[0][0], "reason": bad[0][1]}
            needs_all = [o for o in want if o in ("ultimate-bound", "consensus-error")]
            if prune and (needs_all or out["effort"] is None):
                return stop(f"at d = {settings.delay:g}, {bad[0][0]}: {bad[0][1]} (practical "
                            "convergence of every history is required)")
    return out


def objective_values(settings: Settings, measured: dict[str, Any]) -> list[float] | None:
    """The objectives' values of a measurement, in order (None where one is missing)."""
    vals = [measured.get(OBJECTIVES[o][1]) for o in settings.objectives]
    return None if any(v is None for v in vals) else [float(v) for v in vals]

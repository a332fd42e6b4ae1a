"""Honest verification: the tuned and the baseline gains, measured again on the tuning
ensemble and on a held-out one (another seed, at least 4x larger), with the same
tolerances, and the theorems' conditions they satisfy.

Every measurement here measures everything (margin, ultimate bound, consensus error and
effort at the target delay) without pruning.  The verdict of each objective compares the
tuned gains with the baseline on both ensembles: *confirmed* (better on both), *loses
held-out* (better on the tuning ensemble only: it was fitted to those histories), *no
better* (not better on the tuning ensemble either) or *tie*.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from ..analysis.conditions import check_conditions
from ..problem import Problem
from .measure import OBJECTIVES, Settings, ensembles, measure

__all__ = ["verify", "conditions_of", "compare_values"]

_ALL = ("margin", "ultimate-bound", "consensus-error", "effort")
_CONDITION_KEYS = ("eps", "eps_required", "eps_ok", "assumption1", "assumption2",
                   "assumption3", "assumption4", "theorem1_applies", "theorem2_applies", "notes")


def _score(value: float | None, direction: str) -> float:
    """Larger is better; a missing value (failed at d = 0, diverged) is the worst."""
    if value is None:
        return -math.inf
    return value if direction == "maximize" else -value


def compare_values(tuned: float | None, baseline: float | None, direction: str,
                   rel: float = 1e-9) -> int:
    """+1 if ``tuned`` is better than ``baseline``, -1 if worse, 0 if equal."""
    a, b = _score(tuned, direction), _score(baseline, direction)
    if a == b or (math.isfinite(a) and math.isfinite(b)
                  and abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)):
        return 0
    return 1 if a > b else -1


def conditions_of(problem: Problem, radius: float) -> dict[str, Any]:
    """The theorems' conditions for ``problem``'s gains on the region of ``radius``."""
    rep = check_conditions(problem, radius, n_samples=256).to_dict()
    return {k: rep[k] for k in _CONDITION_KEYS}


def _verdict(settings: Settings, tuned: Mapping[str, Any], base: Mapping[str, Any]) -> dict:
    out = {}
    for o in settings.objectives:
        direction, key = OBJECTIVES[o]
        on_tuning = compare_values(tuned["tuning"].get(key), base["tuning"].get(key), direction)
        held = compare_values(tuned["held_out"].get(key), base["held_out"].get(key), direction)
        if on_tuning > 0 and held > 0:
            word = "confirmed"
        elif on_tuning > 0:
            word = "loses held-out"
        elif on_tuning == 0 and held == 0:
            word = "tie"
        else:
            word = "no better"
        out[o] = {"verdict": word, "better_on_tuning": on_tuning > 0,
                  "better_held_out": held > 0}
    return out


def _row(m: dict[str, Any]) -> dict[str, Any]:
    keep = ("margin", "margins", "failing", "ultimate_bound", "consensus_error", "effort",
            "converged", "failing_at_delay", "n_simulations")
    return {k: m.get(k) for k in keep}


def verify(problem: Problem, settings: Settings, candidates: Mapping[str, Mapping[str, float]],
           baseline: Mapping[str, float]) -> dict[str, Any]:
    """Measure ``candidates`` (name -> gains) and the ``baseline`` gains on the tuning and
    held-out ensembles; returns ``{"baseline": row, "candidates": {name: row}}`` where a row
    holds ``gains``, ``tuning``, ``held_out``, ``conditions`` and (candidates) ``verdict``,
    and ``n_simulations``."""
    tuning = ensembles(problem, settings)
    held = ensembles(problem, settings, held_out=True)
    radius = max(settings.radii)
    nsim = 0

    def row(gains: Mapping[str, float]) -> dict[str, Any]:
        nonlocal nsim
        p = problem.with_(**gains)
        a = measure(p, settings, tuning, want=_ALL, prune=False)
        b = measure(p, settings, held, want=_ALL, prune=False)
        nsim += a["n_simulations"] + b["n_simulations"]
        return {"gains": dict(gains), "tuning": _row(a), "held_out": _row(b),
                "conditions": conditions_of(p, radius)}

    base = row(baseline)
    cands = {}
    for name, gains in candidates.items():
        r = row(gains)
        r["verdict"] = _verdict(settings, r, base)
        cands[name] = r
    return {"baseline": base, "candidates": cands, "n_simulations": nsim,
            "n_histories": {"tuning": len(next(iter(tuning.values()))),
                            "held_out": len(next(iter(held.values())))}}

"""Design the gains: search a controller's gains for the most delay tolerance, the smallest
residual or the least effort, and verify the winner on held-out histories.

:func:`tune` runs an Optuna study (TPE for one objective, NSGA-II for a Pareto front of
two) over the controller's declared gains (:mod:`sidt.tuning.space`), each trial measuring
its gains on a small ensemble of histories in ``B_r(x*)`` (:mod:`sidt.tuning.measure`),
in this process or on Dask (:mod:`sidt.tuning.execute`), stored in SQLite so that a killed
tuning resumes (:mod:`sidt.tuning.study`).  The best gains and the baseline (the
scenario's) are then measured again on a held-out ensemble (:mod:`sidt.tuning.verify`).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .. import checks
from ..errors import ConfigError
from ..problem import Problem

__all__ = ["TuneResult", "tune", "default_lag", "MAX_PARETO_CHECKED"]

#: Pareto-front points verified on the held-out ensemble (spread along the front)
MAX_PARETO_CHECKED = 5


@dataclass
class TuneResult:
    """What :func:`tune` found.

    Attributes
    ----------
    scenario : str
    settings, space : dict
        The objectives, radii, delay, tolerances, ensembles; the searched gains.
    best : dict or None
        The best trial (one objective) or the first Pareto point: ``slot``, ``gains``,
        ``values`` and its verification row (``tuning``, ``held_out``, ``conditions``,
        ``verdict``).
    pareto : list of dict
        Two objectives: every Pareto-optimal trial (``slot``, ``gains``, ``values``), the
        verified ones with their verification row.
    baseline : dict
        The scenario's gains and their verification row.
    trials : list of dict
        Every finished trial: ``slot``, ``state``, ``gains``, ``values``, ``reason``.
    session : dict
        This call's statistics (trials, simulations, wall time, throughput).
    n_simulations : int
        Simulations of this call (trials and verification).
    wall_time : float
    """

    scenario: str
    settings: dict
    space: dict
    best: dict | None
    pareto: list
    baseline: dict
    trials: list
    session: dict
    n_simulations: int
    wall_time: float
    store: str | None = None
    seed: int = 0
    lag: int = 1
    verification: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def default_lag(threads: int) -> int:
    """The lag of a new study run on ``threads`` worker threads: 1 for one (every trial
    sees every earlier one), else ``4 * threads``, so that a long trial holds up the
    others only once the other workers have finished three trials each meanwhile."""
    return 1 if threads <= 1 else 4 * int(threads)


def _trial_rows(store, settings) -> list[dict[str, Any]]:
    rows = []
    for t in store.stored():
        rows.append({"slot": int(t.user_attrs["slot"]), "number": t.number,
                     "state": t.state.name.lower(), "gains": dict(t.params), "values": t.values,
                     "reason": t.user_attrs.get("reason"),
                     "n_simulations": t.user_attrs.get("n_simulations"),
                     "wall_s": t.user_attrs.get("wall_s")})
    return rows


def _pareto(rows: list[dict], directions: list[str]) -> list[dict]:
    """The non-dominated complete trials (ties: the lowest slot), ordered by the first
    objective, best first."""
    sign = [1.0 if d == "maximize" else -1.0 for d in directions]
    pts = [r for r in rows if r["values"] is not None]
    keyed = [(tuple(s * v for s, v in zip(sign, r["values"])), r) for r in pts]
    front, seen = [], set()
    for k, r in keyed:
        dominated = any(all(a >= b for a, b in zip(k2, k)) and k2 != k for k2, _ in keyed)
        if not dominated and k not in seen:
            seen.add(k)
            front.append((k, r))
    front.sort(key=lambda kr: (-kr[0][0], kr[1]["slot"]))
    return [r for _, r in front]


def _spread(front: list[dict], k: int) -> list[dict]:
    if len(front) <= k:
        return list(front)
    idx = sorted({round(i * (len(front) - 1) / (k - 1)) for i in range(k)})
    return [front[i] for i in idx]


def tune(problem: Problem, *, objectives: Sequence[str] = ("margin",),
         radii: Sequence[float] = (5.0,), delay: float | None = None, trials: int = 50,
         store: str | Path | None = None, resume: bool = False, workers: int = 0,
         scheduler: str | None = None, seed: int = 0, histories: int = 4,
         held_out: int | None = None, tolerances: Mapping[str, float] | None = None,
         d_max: float = 0.5, n_grid: int = 25, refine: int = 6,
         tune_table: Mapping[str, Any] | None = None, gains: Sequence[str] | None = None,
         bounds: Mapping[str, Any] | None = None, constraints: Sequence[str] | None = None,
         population: int = 20, lag: int | None = None, verify_result: bool = True,
         on_trial: Callable[[int, dict], None] | None = None,
         on_stage: Callable[[str], None] | None = None) -> TuneResult:
    """Tune ``problem``'s controller gains.

    Parameters
    ----------
    problem : Problem
        The scenario; its controller's gains are the baseline.
    objectives : sequence of str
        ``["margin"]`` (maximise the worst delay margin over ``radii``),
        ``["ultimate-bound"]`` / ``["consensus-error"]`` (minimise it at ``delay``, every
        history converging practically), optionally with ``"effort"`` second (Pareto front).
    radii : sequence of float
        Radii of the history balls.
    delay : float, optional
        Target delay of the bound, consensus error and effort (default: the scenario's).
    trials : int
        Total number of trials of the study (a resumed study runs only the missing ones).
    store : path, optional
        SQLite file of the study (default: in memory, not resumable).
    resume : bool
        Continue the study in ``store``.
    workers : int
        0: trials one at a time in this process; K >= 1: a local Dask cluster of K
        single-threaded workers.
    scheduler : str, optional
        Address of an existing Dask scheduler (then ``workers`` must be 0).
    seed : int
        Seed of the sampler (and of the tuning ensemble); the held-out ensemble uses
        ``seed + 1``.
    histories, held_out : int
        Random histories of the tuning ensemble per radius (plus the 4 extremes); size of
        the held-out ensemble per radius (default 4x the tuning ensemble).
    tolerances : mapping, optional
        Practical-convergence tolerances (:class:`sidt.analysis.Tolerances`).
    d_max, n_grid, refine
        The margin's delay scan.
    tune_table, gains, bounds, constraints
        The search space: a ``[tune]`` table and overrides (:func:`sidt.tuning.space.build_space`).
    population : int
        NSGA-II population size.
    lag : int, optional
        A new study samples trial j from the finished trials ``<= j - lag`` (default
        :func:`default_lag` of the worker threads, so that they all stay busy); a resumed
        study keeps its own.  Equal seed and lag give equal trials, whatever the workers.
    verify_result : bool
        Measure the best gains and the baseline on the held-out ensemble.
    on_trial, on_stage : callable, optional
        Progress: called with (slot, trial outcome) after each trial, and with a short text
        at each stage.
    """
    from ..tuning import (Settings, StudyStore, build_space, run_slots, start_executor,
                          verify)
    import sidt

    t0 = time.perf_counter()
    stage = on_stage or (lambda _text: None)
    trials = checks.integer(trials, "trials", minimum=1)
    workers = checks.integer(workers, "workers", minimum=0)
    seed = checks.integer(seed, "seed", minimum=0)
    histories = checks.integer(histories, "histories", minimum=0)
    population = checks.integer(population, "population", minimum=2)
    lag = None if lag is None else checks.integer(lag, "lag", minimum=1)
    if scheduler and workers:
        raise ConfigError("--workers applies to the local cluster only; with --scheduler, start "
                          "as many 'dask worker --nthreads 1' processes as you want")
    if resume and store is None:
        raise ConfigError("--resume needs --store (the study file to continue)")
    settings = Settings(
        objectives=tuple(objectives), radii=tuple(radii),
        delay=float(problem.delay if delay is None else delay), tolerances=dict(tolerances or {}),
        histories=histories, seed=seed,
        held_out=held_out if held_out is not None else 4 * (4 + histories),
        held_out_seed=seed + 1, d_max=d_max, n_grid=n_grid, refine=refine)
    space = build_space(problem.controller, problem.n, table=tune_table, gains=gains,
                        bounds=bounds, constraints=constraints)
    base_gains = {k: float(v) for k, v in problem.controller.gains().items() if k in space.names}
    # (every trial replaces the history by the ensemble's: a history a scenario file cannot
    # hold, such as a function, does not keep the scenario from reaching the workers)
    scenario = (problem if problem.history.kind != "function" else problem.with_(
        history=np.repeat(problem.optimum.x_star[None, :], problem.n, axis=0))).to_dict()
    meta = json.loads(json.dumps({"scenario": scenario, "settings": settings.to_dict(),
                                  "space": space.to_dict(), "seed": seed,
                                  "population": population, "sidt_version": sidt.__version__}))
    stage("starting the workers" if (workers or scheduler) else "opening the study")
    executor = start_executor(workers, scheduler)
    startup = time.perf_counter() - t0
    try:
        st = StudyStore(store, meta, settings.directions, resume=resume)
        try:
            lag = int(st.study.user_attrs.get("lag", lag or default_lag(executor.threads)))
            if "lag" not in st.study.user_attrs:
                st.study.set_user_attr("lag", lag)
            task = ({"problem": problem, "settings": settings.to_dict()} if workers == 0
                    and not scheduler else
                    {"scenario": scenario, "settings": settings.to_dict(), "single_thread": True})
            stage(f"{trials - len(st.finished())} trials to run")
            stats = run_slots(st, executor, task, settings, space, n_trials=trials, lag=lag,
                              seed=seed, population=population, baseline=base_gains,
                              on_trial=on_trial)
            stats.startup_s = startup
            rows = _trial_rows(st, settings)
        finally:
            st.close()
    finally:
        executor.close()
    directions = settings.directions
    complete = [r for r in rows if r["values"] is not None]
    pareto: list[dict] = []
    best = None
    if complete:
        if len(directions) == 1:
            s = 1.0 if directions[0] == "maximize" else -1.0
            best = dict(max(complete, key=lambda r: (s * r["values"][0], -r["slot"])))
        else:
            pareto = [dict(r) for r in _pareto(complete, directions)]
            best = dict(pareto[0])
    verification: dict[str, Any] = {}
    baseline: dict[str, Any] = {"gains": base_gains}
    nsim = stats.n_simulations
    if verify_result and best is not None and not stats.interrupted:
        checked = _spread(pareto, MAX_PARETO_CHECKED) if pareto else [best]
        stage(f"verifying {len(checked)} gain set(s) and the baseline on the held-out ensemble")
        verification = verify(problem, settings,
                              {str(r["slot"]): r["gains"] for r in checked}, base_gains)
        nsim += verification["n_simulations"]
        baseline = verification["baseline"]
        for r in [best, *pareto]:
            r.update(verification["candidates"].get(str(r["slot"]), {}))
    return TuneResult(
        scenario=problem.name, settings=settings.to_dict(), space=space.to_dict(), best=best,
        pareto=pareto, baseline=baseline, trials=rows, session=stats.to_dict(),
        n_simulations=nsim, wall_time=time.perf_counter() - t0,
        store=None if store is None else str(store), seed=seed, lag=lag,
        verification={k: v for k, v in verification.items() if k != "candidates"})

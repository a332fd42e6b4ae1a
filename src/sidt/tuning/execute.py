"""Run the slots of a tuning: in this process, or on Dask (as ``sidt sweep`` does).

* ``workers = 0``: one trial at a time in this process (numba's threads run the members of
  each batch);
* ``workers = K``: a local Dask cluster of K worker processes of one thread each (one numba
  thread per task); ``scheduler = "tcp://host:8786"``: an existing cluster.

As many trials run at once as there are worker threads, and slot ``j`` starts once every
slot ``<= j - lag`` has finished (:mod:`sidt.tuning.study` samples it from exactly
those).  Each trial is one task:
it rebuilds the problem from the scenario's tables, sets the trial's gains and measures
them (:func:`sidt.tuning.measure.measure`); the client stores each trial as it finishes.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable

from .measure import Settings, ensembles, measure, objective_values
from .space import SearchSpace
from .study import StudyStore, sample_slot

__all__ = ["RunStats", "evaluate_trial", "run_slots", "start_executor"]

_CACHE: dict[str, Any] = {}


@dataclass
class RunStats:
    """What :func:`run_slots` did in this session (times in seconds)."""

    n_complete: int = 0
    n_pruned: int = 0
    failed: list = field(default_factory=list)    # (slot, error)
    n_simulations: int = 0
    startup_s: float = 0.0
    wall_s: float = 0.0
    threads: int = 1
    interrupted: bool = False

    @property
    def trials_per_s(self) -> float | None:
        n = self.n_complete + self.n_pruned
        return n / self.wall_s if self.wall_s > 0 and n else None

    def to_dict(self) -> dict[str, Any]:
        """As a dict (JSON)."""
        return {"n_complete": self.n_complete, "n_pruned": self.n_pruned,
                "n_failed": len(self.failed), "failed": [list(f) for f in self.failed],
                "n_simulations": self.n_simulations, "startup_s": self.startup_s,
                "wall_s": self.wall_s, "threads": self.threads,
                "trials_per_s": self.trials_per_s, "interrupted": self.interrupted}


def _problem_and_ensembles(task: dict):
    """The base problem and tuning ensembles of ``task`` (built once per process)."""
    if "problem" in task:       # in this process: the problem object itself
        problem = task["problem"]
        key = f"local-{id(problem)}"
    else:
        key = hashlib.sha256(json.dumps(task["scenario"], sort_keys=True).encode()).hexdigest()
        problem = None
    hit = _CACHE.get(key)
    if hit is None or hit[2] != task["settings"]:
        if problem is None:
            from ..config import problem_from_dict

            problem = problem_from_dict(task["scenario"])
        settings = Settings(**task["settings"])
        if len(_CACHE) > 8:
            _CACHE.clear()
        hit = _CACHE[key] = (problem, ensembles(problem, settings), task["settings"], settings)
    return hit[0], hit[1], hit[3]


def evaluate_trial(task: dict, params: dict[str, float], gate: float | None) -> dict[str, Any]:
    """Measure one trial's gains (what a worker runs); returns the measurement with
    ``wall_s`` and ``pid``."""
    t0 = time.perf_counter()
    if task.get("single_thread"):
        import numba

        numba.set_num_threads(1)
    problem, hists, settings = _problem_and_ensembles(task)
    out = measure(problem.with_(**params), settings, hists, want=settings.objectives, gate=gate)
    out["wall_s"] = time.perf_counter() - t0
    out["pid"] = os.getpid()
    return out


class _InProcess:
    """An executor that runs each submitted call when its result is asked for."""

    threads = 1

    def __init__(self) -> None:
        self._queue: list = []
        self._ids = itertools.count()

    def submit(self, fn: Callable, *args: Any) -> Any:
        self._queue.append((fn, args))
        return next(self._ids)

    def wait_one(self, futures: list) -> tuple[Any, Any, BaseException | None]:
        fn, args = self._queue.pop(0)
        fut = futures[0]
        try:
            return fut, fn(*args), None
        except Exception as exc:  # a failed trial is recorded, the tuning goes on
            return fut, None, exc

    def close(self) -> None:
        """Nothing to release."""


class _Dask:
    """Submit to a Dask client; wait for the first finished future."""

    def __init__(self, client, cluster) -> None:
        self.client, self.cluster = client, cluster
        self.threads = max(1, sum(client.nthreads().values()))

    def submit(self, fn: Callable, *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)

    def wait_one(self, futures: list) -> tuple[Any, Any, BaseException | None]:
        from distributed import wait

        done = wait(futures, return_when="FIRST_COMPLETED").done
        fut = min(done, key=futures.index)
        if fut.status == "finished":
            return fut, fut.result(), None
        try:
            err = fut.exception()
        except Exception as exc:  # cancelled
            err = exc
        return fut, None, err

    def close(self) -> None:
        with warnings.catch_warnings():   # (distributed's own shutdown noise)
            warnings.simplefilter("ignore")
            try:
                self.client.close()
                if self.cluster is not None:
                    self.cluster.close()
            except Exception:  # pragma: no cover - best effort at shutdown
                pass


def start_executor(workers: int, scheduler: str | None):
    """The executor: in this process (``workers == 0`` and no scheduler) or Dask."""
    if not scheduler and workers == 0:
        return _InProcess()
    from ..sweep.runner import _check_workers, _start_client

    with warnings.catch_warnings():   # (a busy dashboard port: distributed picks another)
        warnings.simplefilter("ignore", UserWarning)
        client, cluster = _start_client(scheduler, workers or 1, 1)
    try:
        _check_workers(client, None)
    except BaseException:
        _Dask(client, cluster).close()
        raise
    return _Dask(client, cluster)


def _incumbent(store: StudyStore, upto: int) -> float | None:
    """The best margin among the complete slots ``<= upto`` (the pruning gate)."""
    best = None
    for slot, t in store.finished().items():
        if slot <= upto and t.values is not None:
            best = t.values[0] if best is None else max(best, t.values[0])
    return best


def _attrs(slot: int, out: dict[str, Any]) -> dict[str, Any]:
    keep = ("n_simulations", "wall_s", "reason", "margins", "failing", "ultimate_bound",
            "consensus_error", "effort", "converged", "failing_at_delay", "margin")
    return {"slot": slot, **{k: out[k] for k in keep if k in out}}


def run_slots(store: StudyStore, executor, task: dict, settings: Settings, space: SearchSpace,
              *, n_trials: int, lag: int, seed: int, population: int,
              baseline: dict[str, float] | None,
              on_trial: Callable[[int, dict], None] | None = None) -> RunStats:
    """Run every slot ``< n_trials`` the study does not hold yet (see the module docstring)."""
    stats = RunStats(threads=executor.threads)
    done = set(store.finished())
    pending = [s for s in range(n_trials) if s not in done]
    capacity = max(1, min(lag, executor.threads))
    gated = list(settings.objectives) == ["margin"]
    flight: dict[Any, tuple[int, dict, dict]] = {}
    order: list = []
    t0 = time.perf_counter()
    i = 0
    try:
        while i < len(pending) or flight:
            while i < len(pending) and len(flight) < capacity and not any(
                    s <= pending[i] - lag for s, _, _ in flight.values()):
                j = pending[i]
                params, sys_attrs = sample_slot(store, j, lag, space, seed, settings.directions,
                                                population, baseline)
                gate = _incumbent(store, j - lag) if gated else None
                fut = executor.submit(evaluate_trial, task, params, gate)
                flight[fut] = (j, params, sys_attrs)
                order.append(fut)
                i += 1
            fut, out, err = executor.wait_one(order)
            order.remove(fut)
            j, params, sys_attrs = flight.pop(fut)
            if err is not None:
                stats.failed.append((j, f"{type(err).__name__}: {err}"))
                continue
            values = None if out["pruned"] else objective_values(settings, out)
            store.write(params, space, values, _attrs(j, out), sys_attrs)
            stats.n_simulations += int(out["n_simulations"])
            if values is None:
                stats.n_pruned += 1
            else:
                stats.n_complete += 1
            if on_trial is not None:
                on_trial(j, {"params": params, "values": values, **out})
    except KeyboardInterrupt:
        stats.interrupted = True
    finally:
        stats.wall_s = time.perf_counter() - t0
    return stats

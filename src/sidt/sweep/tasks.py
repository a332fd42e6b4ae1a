"""What a Dask worker executes: one chunk of runs = one :func:`sidt.simulate_batch` call.

A task receives the sweep's small ``spec`` (the scenario file's text, so a remote worker
needs no copy of it) and a list of runs ``(idx, key, params)``; it rebuilds each Problem
from the resolved parameters alone (ball histories are regenerated from radius, index,
n_random and seed), so a run never depends on which other runs share its chunk, on the
worker or on the machine.  It returns plain rows for the client to store.

Threads: ``simulate_batch`` runs batch members on as many threads as numba's thread count.  A sweep
already runs one task per worker thread, so each task runs its batch on one thread
(``simulate_batch(..., parallel="serial")`` and ``numba.set_num_threads(1)``) to avoid
oversubscribing the cores; results do not depend on the thread count (members are
independent).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

__all__ = ["run_chunk", "warm_up", "versions", "build_problem", "SUMMARY_PARAMS"]

#: summary keys that repeat a run parameter (already stored as parameter columns)
SUMMARY_PARAMS = ("scenario", "t_end", "delay", "delay_model", "dt", "method", "switch", "sigma",
                  "history_input", "final_window", "wall_time")

_BASE: dict[str, Any] = {}
_BALLS: dict[tuple, list] = {}


def _base_problem(spec: dict):
    key = spec["scenario_digest"]
    p = _BASE.get(key)
    if p is None:
        from .spec import problem_from_text

        p = problem_from_text(spec["scenario_text"], spec["scenario_name"])
        p.optimum  # noqa: B018 - computed once per process, kept by with_()
        _BASE[key] = p
    return p


def _ball(base, radius: float, n_random: int, seed: int) -> list:
    key = (base.name, id(base), radius, n_random, seed)
    hs = _BALLS.get(key)
    if hs is None:
        from ..analysis import ball_histories

        hs = ball_histories(base.optimum.x_star, base.n, radius, n_random=n_random, seed=seed)
        if len(_BALLS) > 256:
            _BALLS.clear()
        _BALLS[key] = hs
    return hs


def build_problem(spec: dict, params: dict):
    """The Problem of one run, from its resolved parameters. Returns (problem, label, seed)."""
    base = _base_problem(spec)
    over = {k: v for k, v in params.items() if k != "history"}
    h = params["history"]
    label, seed = "scenario", None
    if h["kind"] == "ball":
        lh = _ball(base, h["radius"], h["n_random"], h["seed"])[h["index"]]
        over["history"] = lh.history
        label, seed = lh.label, h["seed"]
    elif h["kind"] == "values":
        over["history"] = np.asarray(h["values"], float)
        label = "explicit"
    return base.with_(**over), label, seed


def _set_threads() -> None:
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # pragma: no cover - numba always present with sidt
        pass


def _serial(fn) -> dict:
    """``parallel="serial"`` where simulate_batch has that option (one thread per task)."""
    import inspect

    return {"parallel": "serial"} if "parallel" in inspect.signature(fn).parameters else {}


def _scalar_or_list(v: Any) -> Any:
    if isinstance(v, list) and len(v) == 1:
        return v[0]
    return v


def run_chunk(spec: dict, runs: list, kernel: str = "auto") -> dict:
    """Simulate ``runs`` (a list of ``(idx, key, params)``) in one batched call, on
    ``kernel`` (:func:`sidt.simulate_batch`)."""
    from ..analysis import Tolerances, verdict
    from ..simulate import simulate_batch

    t0 = time.perf_counter()
    _set_threads()
    built = [build_problem(spec, params) for _, _, params in runs]
    problems = [b[0] for b in built]
    first = problems[0]
    h = first.solver.dt
    nsteps = int(round(first.t_end / h))
    every = spec.get("trajectory_every")
    save_every = max(1, int(round(every / h))) if every else max(1, nsteps)
    results = simulate_batch(problems, save_every=save_every, throw=False, kernel=kernel,
                             **_serial(simulate_batch))
    tol = Tolerances()
    rows = []
    for (idx, key, _params), (_prob, label, seed), res in zip(runs, built, results):
        s = res.summary()
        v = verdict(res, tol)
        row = {"key": key, "idx": idx, "status": s["status"], "message": s["message"],
               "converged": int(v.converged), "verdict": v.reason, "history_label": label,
               "seed": seed, "wall_time": s["wall_time"], "summary": s}
        row["metrics"] = {k: _scalar_or_list(v) for k, v in s.items()
                          if k not in SUMMARY_PARAMS and k not in ("status", "message")}
        if every:
            row["trajectory"] = (np.ascontiguousarray(res.times, "<f8").tobytes(),
                                 np.ascontiguousarray(res.states, "<f8").tobytes(),
                                 res.states.shape)
        rows.append(row)
    compute = time.perf_counter() - t0
    worker = None
    try:
        from distributed import get_worker

        worker = get_worker().address
    except Exception:
        pass
    return {"rows": rows, "compute_s": compute, "worker": worker, "pid": os.getpid(),
            "finished_at": time.time()}


def versions() -> dict:
    """Versions that decide bit-identical results (checked on every worker)."""
    import numba

    import sidt

    return {"sidt": sidt.__version__, "numpy": np.__version__, "numba": numba.__version__}


def warm_up() -> dict:
    """Import sidt and load the compiled kernel (numba disk cache) once per worker."""
    t0 = time.perf_counter()
    import sidt

    _set_threads()
    p = sidt.scenarios.load("paper-convex", t_end=0.01, final_window=0.01, delay=0.002)
    sidt.simulate(p)
    return {"warm_s": time.perf_counter() - t0, **versions()}

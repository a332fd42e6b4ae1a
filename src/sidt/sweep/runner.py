"""Execute a sweep plan on Dask distributed and store the results as tasks complete.

* Local by default: a :class:`distributed.LocalCluster` of ``workers`` processes with
  ``threads_per_worker`` threads each (default 1), each task limited to one numba thread;
  or an existing cluster (``scheduler="tcp://host:8786"``).
* Work is chunked: a task is one batched :func:`sidt.simulate_batch` call over up to
  ``chunk_size`` runs that share what a batch must share (t_end, final_window,
  history_input, method, dt, blowup).  Runs never depend on their chunk's composition.
* The client process is the store's only writer: it commits each task's rows in one
  transaction as the task completes, so an interruption at any point loses at most the
  tasks still running, and ``resume=True`` skips every stored key.
* On a local cluster the client compiles (or loads) the kernels the tasks use before the
  workers start (:func:`compile_first`), so on a cold cache each kernel is compiled once and
  the workers load it from numba's disk cache, instead of every worker compiling it at once.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sqlite3
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable

from ..errors import ConfigError
from .spec import SweepPlan, batch_group
from .store import Store

__all__ = ["SweepStats", "run_sweep", "make_chunks", "default_chunk_size", "default_workers",
           "compile_first"]

MAX_DEFAULT_CHUNK = 32
#: a local cluster may oversubscribe the cores this many times at most
MAX_THREADS_PER_CORE = 4


@dataclass
class SweepStats:
    """What :func:`run_sweep` did (timings in seconds)."""

    sweep_id: str
    n_runs: int
    n_done_before: int
    n_pending: int
    n_completed: int = 0
    n_tasks: int = 0
    failed: list = field(default_factory=list)      # (task, n_runs, error)
    nothing_to_do: bool = False
    interrupted: bool = False
    chunk_size: int = 0
    threads: int = 0
    startup_s: float = 0.0
    wall_s: float = 0.0             # first submit -> last result stored
    compute_s: float = 0.0          # sum over tasks of the time inside the task
    store_s: float = 0.0            # sum of store write + commit times
    status_counts: dict = field(default_factory=dict)

    @property
    def n_failed_runs(self) -> int:
        return sum(f[1] for f in self.failed)

    @property
    def overhead_s(self) -> float:
        """Execution wall time not spent simulating: wall - compute / threads."""
        return self.wall_s - self.compute_s / max(1, self.threads)

    @property
    def overhead_fraction(self) -> float:
        return self.overhead_s / self.wall_s if self.wall_s > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d.update(n_failed_runs=self.n_failed_runs, overhead_s=self.overhead_s,
                 overhead_fraction=self.overhead_fraction,
                 runs_per_s=self.n_completed / self.wall_s if self.wall_s > 0 else None,
                 store_s_per_run=self.store_s / self.n_completed if self.n_completed else None,
                 overhead_s_per_task=self.overhead_s / self.n_tasks if self.n_tasks else None)
        return d


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def default_chunk_size(n_pending: int, threads: int) -> int:
    """About four tasks per worker thread, at most 32 runs per task."""
    return max(1, min(MAX_DEFAULT_CHUNK, math.ceil(n_pending / (4 * max(1, threads)))))


def make_chunks(runs: list, chunk_size: int) -> list[list]:
    """Group runs by what a batch must share (first-appearance order), then cut each group
    into chunks of at most ``chunk_size`` runs (plan order kept)."""
    groups: dict[tuple, list] = {}
    for r in runs:
        groups.setdefault(batch_group(r.params), []).append(r)
    chunks = []
    for g in groups.values():
        for i in range(0, len(g), chunk_size):
            chunks.append(g[i:i + chunk_size])
    return chunks


def _open_store(plan: SweepPlan, path, resume: bool) -> tuple[Store, set]:
    store = Store(path)
    store.lock()
    existed = not store.created
    try:
        store.open()
        if store.initialized():
            meta = store.meta()
            if meta.get("sweep_id") != plan.sweep_id:
                why = ""
                if meta.get("sidt_version") != plan.sidt_version:
                    why = (f" (it was made with sidt {meta.get('sidt_version')}, this is "
                           f"{plan.sidt_version}: run keys include the version)")
                raise ConfigError(
                    f"store {str(store.path)!r} holds another sweep ('{meta.get('name')}', "
                    f"{meta.get('n_runs')} runs){why}; choose another --store path")
            done = store.done_keys()
            if not resume:
                state = ("complete: nothing left to do" if len(done) >= len(plan.runs)
                         else f"{len(done)}/{len(plan.runs)} runs done")
                raise ConfigError(
                    f"store {str(store.path)!r} already holds this sweep ({state}); pass --resume "
                    "to continue it, or choose another --store path")
            return store, done
        tables = store.con.execute("SELECT count(*) FROM sqlite_master WHERE type='table'").fetchone()[0]
        if existed and tables and not store.con.execute(
                "SELECT name FROM sqlite_master WHERE name='runs'").fetchone():
            raise ConfigError(f"{str(store.path)!r} is an SQLite file but not a sidt sweep store; "
                              "choose another --store path")
        store.initialize(plan)
        return store, set()
    except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
        store.discard()
        raise ConfigError(f"store {str(store.path)!r} is damaged ({exc}); choose another "
                          "--store path") from None
    except BaseException:
        store.discard()
        raise


def _progress(enabled: bool, total: int, done: int):
    if not enabled:
        return None
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    prog = Progress(TextColumn("[bold]runs"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[rate]}"), TextColumn("elapsed"), TimeElapsedColumn(),
                    TextColumn("eta"), TimeRemainingColumn(),
                    console=Console(stderr=True), refresh_per_second=4, transient=False)
    tid = prog.add_task("runs", total=total, completed=done, rate="- runs/s")
    return prog, tid


def _warm_up_status(enabled: bool, text: str = "starting the Dask cluster"):
    """A live spinner on stderr while the cluster starts or the workers warm up (a context
    manager; does nothing when disabled)."""
    import contextlib

    if not enabled:
        return contextlib.nullcontext()
    from rich.console import Console

    return Console(stderr=True).status(text)


def compile_first(plan: SweepPlan, chunk: list) -> dict:
    """Run what the workers will run, briefly, in this process: their warm-up and a copy of
    ``chunk`` (a task) shortened to two steps, on the kernel the whole task runs on
    (:func:`sidt.simulate.batch_kernel`: for a model of your own ``kernel="auto"`` weighs
    the run's length).  The kernels those compile are then in numba's disk cache for the
    workers to load.  Returns the shortened task's output."""
    from ..simulate import batch_kernel
    from .tasks import build_problem, run_chunk, warm_up

    warm_up()
    spec = plan.spec()
    kernel = batch_kernel([build_problem(spec, r.params)[0] for r in chunk], parallel="serial")
    short = []
    for r in chunk:
        params = dict(r.params)
        params["t_end"] = 2 * params["dt"]
        params["final_window"] = params["dt"]
        short.append((r.idx, r.key, params))
    return run_chunk(spec, short, kernel)


def _start_client(scheduler: str | None, workers: int, threads_per_worker: int):
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except Exception as exc:  # OSError, TimeoutError, ...
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r} ({exc}); start "
                              "one with 'dask scheduler' and give its tcp://HOST:PORT") from None
        return client, None
    # workers: one numba thread per worker thread (set before the worker process starts)
    env = {"NUMBA_NUM_THREADS": str(threads_per_worker) if threads_per_worker > 1 else "1",
           "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MALLOC_TRIM_THRESHOLD_": "65536"}
    import os

    saved = {k: os.environ.get(k) for k in env}
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
        client = Client(cluster)
    finally:
        # the nanny writes the workers' environment into this process too: restore it, or
        # numba here refuses to compile later ("Cannot set NUMBA_NUM_THREADS ...")
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return client, cluster


def _check_workers(client, plan: SweepPlan, wait_s: float = 60.0) -> dict:
    from .tasks import warm_up

    try:
        client.wait_for_workers(1, timeout=wait_s)
    except Exception:
        raise ConfigError(f"no Dask worker joined the scheduler within {wait_s:g} s; start "
                          "workers with 'dask worker tcp://HOST:PORT'") from None
    try:
        info = client.run(warm_up)
    except Exception as exc:
        raise ConfigError(f"the Dask workers cannot run sidt ({type(exc).__name__}: {exc}); "
                          "install the same sidt (and numpy, numba) on every worker") from None
    from .tasks import versions

    mine = versions()
    for addr, v in info.items():
        for k in ("sidt", "numpy", "numba"):
            if v.get(k) != mine[k]:
                raise ConfigError(
                    f"worker {addr} has {k} {v.get(k)} but this client has {mine[k]}; install the "
                    "same versions everywhere (results are only bit-identical across equal "
                    "versions, and run keys include the sidt version)")
    return info


def run_sweep(plan: SweepPlan, store_path, *, scheduler: str | None = None,
              workers: int | None = None, threads_per_worker: int = 1, resume: bool = False,
              chunk_size: int | None = None, progress: bool = True,
              echo: Callable[[str], None] = print,
              on_task_done: Callable[[dict, Any], None] | None = None) -> SweepStats:
    """Run (or resume) ``plan`` into the store at ``store_path``; see the module docstring.

    ``on_task_done(info, client)`` is called after each task is stored (tests use it to
    kill workers mid-sweep)."""
    if scheduler and workers is not None:
        raise ConfigError("--workers applies to the local cluster only; with --scheduler, start "
                          "as many 'dask worker' processes as you want")
    if scheduler and threads_per_worker != 1:
        raise ConfigError("--threads-per-worker applies to the local cluster only; give "
                          "'dask worker --nthreads' instead")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    if threads_per_worker < 1:
        raise ConfigError(f"--threads-per-worker must be >= 1, got {threads_per_worker}")
    most = MAX_THREADS_PER_CORE * default_workers()
    if not scheduler and (workers or 1) * threads_per_worker > most:
        raise ConfigError(f"--workers x --threads-per-worker = {(workers or 1) * threads_per_worker}"
                          f" threads on this machine's {default_workers()} cores; at most {most} "
                          "(a larger cluster: start workers elsewhere and pass --scheduler)")
    if chunk_size is not None and chunk_size < 1:
        raise ConfigError(f"--chunk-size must be >= 1, got {chunk_size}")

    store, done = _open_store(plan, store_path, resume)
    pending = [r for r in plan.runs if r.key not in done]
    stats = SweepStats(plan.sweep_id, len(plan.runs), len(plan.runs) - len(pending), len(pending))
    try:
        if not pending:
            stats.nothing_to_do = True
            echo(f"nothing to do: all {len(plan.runs)} runs of sweep '{plan.name}' are already "
                 f"in {store.path}")
            return stats
        if done:
            echo(f"resuming: {len(done)} runs already stored, {len(pending)} to run")
        t_start = time.perf_counter()
        if not scheduler:   # the workers share this machine's cache: fill it once, here
            with _warm_up_status(progress, "compiling the kernels once for the workers (cached "
                                           "on disk; a warm cache only loads them)"):
                compile_first(plan, make_chunks(pending, chunk_size or default_chunk_size(
                    len(pending), (workers or default_workers()) * threads_per_worker))[0])
        with _warm_up_status(progress):
            client, cluster = _start_client(scheduler, workers or default_workers(),
                                            threads_per_worker)
        try:
            with _warm_up_status(progress, "warming up the workers (each compiles or loads "
                                           "the kernels)"):
                _check_workers(client, plan)
            threads = sum(client.nthreads().values())
            stats.threads = threads
            stats.startup_s = time.perf_counter() - t_start
            size = chunk_size or default_chunk_size(len(pending), threads)
            stats.chunk_size = size
            chunks = make_chunks(pending, size)
            nw = len(client.nthreads())
            where = scheduler or (f"a local cluster ({nw} worker{'s' * (nw != 1)} x "
                                  f"{threads_per_worker} thread{'s' * (threads_per_worker != 1)})")
            echo(f"{len(pending)} runs in {len(chunks)} tasks of <= {size} runs on {where}; "
                 f"{threads} worker thread{'s' * (threads != 1)} in all")
            store.start_session(scheduler=scheduler, workers=threads, chunk_size=size,
                                resume=resume, pending=len(pending))
            _execute(client, plan, store, chunks, stats, progress, on_task_done)
        finally:
            try:
                client.close()
                if cluster is not None:
                    cluster.close()
            except Exception:  # pragma: no cover - best effort at shutdown
                pass
        store.end_session(stats.n_completed, stats.n_failed_runs, stats.wall_s)
        stats.status_counts = dict(store.con.execute(
            "SELECT status, count(*) FROM runs GROUP BY status").fetchall())
        return stats
    except BaseException:
        if stats.n_completed == 0:   # a store this call created and filled with nothing
            store.discard()
        raise
    finally:
        store.close()


def _execute(client, plan: SweepPlan, store: Store, chunks: list, stats: SweepStats,
             progress: bool, on_task_done) -> None:
    from distributed import as_completed

    from .tasks import run_chunk

    spec = plan.spec()
    params_by_key = {r.key: r.params for c in chunks for r in c}
    axes_by_key = {r.key: r.axes for c in chunks for r in c}
    size_of: dict[str, int] = {}
    futures = []
    t0 = time.perf_counter()
    for c in chunks:
        key = f"sidt-sweep-{c[0].idx}-{uuid.uuid4().hex[:12]}"
        payload = [(r.idx, r.key, r.params) for r in c]
        futures.append(client.submit(run_chunk, spec, payload, key=key, pure=False))
        size_of[key] = len(c)
    bar = _progress(progress, stats.n_runs, stats.n_done_before)
    if bar is not None:
        bar[0].start()
    try:
        for fut in as_completed(futures):
            task = fut.key
            if fut.status == "finished":
                out = fut.result()
                n, secs = store.write_task(task, out, params_by_key, axes_by_key,
                                           plan.scenario_name, plan.sidt_version)
                stats.n_completed += n
                stats.n_tasks += 1
                stats.compute_s += out["compute_s"]
                stats.store_s += secs
            else:
                try:
                    err = fut.exception()
                    msg = f"{type(err).__name__}: {err}"
                except Exception as exc:  # cancelled
                    msg = f"{type(exc).__name__}: {exc}"
                stats.failed.append((task, size_of[task], msg))
            fut.release()
            if bar is not None:
                el = time.perf_counter() - t0
                rate = f"{stats.n_completed / el:.1f} runs/s" if el > 0 else "- runs/s"
                bar[0].update(bar[1], completed=stats.n_done_before + stats.n_completed, rate=rate)
            if on_task_done is not None:
                on_task_done({"task": task, "completed": stats.n_completed}, client)
    except KeyboardInterrupt:
        stats.interrupted = True
        for f in futures:
            f.cancel()
    finally:
        stats.wall_s = time.perf_counter() - t0
        if bar is not None:
            bar[0].stop()

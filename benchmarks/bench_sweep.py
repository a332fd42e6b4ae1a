"""Sweep benchmark: a full parameter sweep on Dask (LocalCluster) into the SQLite store.

Workload: the paper's 5-node convex example (``paper-convex``), t in [0, 60], RK4
dt = 1e-3, final window 10, swept over 20 delays (0.01 .. 0.2) x 5 radii (0.5, 1, 2, 5, 10)
x 50 initial histories of the ball B_r(x*) (``sidt.analysis.ball_histories``, seed 0):
5000 runs.  ``--quick``: 5 delays x 2 radii x 10 histories (100 runs).

The sweep runs twice, on a LocalCluster of 1 and of 2 single-thread worker processes, each
into a fresh store, with ``sidt.sweep.run_sweep`` (what ``sidt sweep`` calls) and the
default chunking.  Measured per run of the sweep:

* ``cluster start``: LocalCluster start + worker warm-up (import sidt, load the kernel);
* ``wall``: first task submitted -> last task's rows committed;
* ``runs/s``: runs / wall;
* ``compute``: the sum over tasks of the time inside the task (building the problems and the
  batched simulation), measured on the workers;
* ``overhead``: ``wall - compute / workers`` = everything that is not simulating (scheduling,
  transfers, the client's store writes when not overlapped, idle tail); per task and as a
  fraction of the wall time;
* ``store write``: time in ``Store.write_task`` (rows + commit with synchronous=FULL) per run.

Targets (from the issue): scheduling + store overhead < 10% of the total (the wall time of
the execution, for each worker count), and the 1- and 2-worker stores are identical.

Run ``python benchmarks/bench_sweep.py [--json PATH] [--quick] [--workers 1,2]`` or
``python benchmarks/run.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sqlite3
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_sweep.json"
TARGET_OVERHEAD = 0.10

FULL = {"delays": 20, "radii": [0.5, 1, 2, 5, 10], "histories": 50}
QUICK = {"delays": 5, "radii": [0.5, 2], "histories": 10}
SWEEP = """
[sweep]
name = "bench-sweep"
scenario = "paper-convex"
seed = 0

[base]
t_end = 60.0
final_window = 10.0
method = "rk4"
dt = 0.001

[axes]
delay = {{start = 0.01, stop = 0.2, num = {delays}}}
radius = {radii}
history = {{count = {histories}, seed = 0}}
"""

VOLATILE = ("wall_time", "task", "worker", "completed_at", "summary")


def _table(path: Path):
    con = sqlite3.connect(path)
    try:
        cols = [r[1] for r in con.execute("PRAGMA table_info(runs)") if r[1] not in VOLATILE]
        return con.execute(f"SELECT {', '.join(chr(34) + c + chr(34) for c in cols)} FROM runs "
                           "ORDER BY key").fetchall()
    finally:
        con.close()


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true", help="100 runs instead of 5000")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts (default 1,2)")
    ap.add_argument("--chunk-size", type=int, help="runs per task (default: sidt's choice)")
    ap.add_argument("--keep", type=Path, help="keep the stores in this folder")
    args, _unknown = ap.parse_known_args(argv)      # run.py passes other benchmarks' options

    t0 = time.perf_counter()
    import sidt
    from sidt.sweep import parse_sweep, run_sweep
    import_s = time.perf_counter() - t0

    import tomllib

    shape = QUICK if args.quick else FULL
    text = SWEEP.format(delays=shape["delays"], radii=json.dumps(shape["radii"]),
                        histories=shape["histories"])
    plan = parse_sweep(tomllib.loads(text), text=text)
    n_runs = len(plan.runs)
    counts = [int(w) for w in args.workers.split(",") if w.strip()]
    tmp = tempfile.TemporaryDirectory(prefix="sidt-bench-sweep-")
    folder = args.keep or Path(tmp.name)
    folder.mkdir(parents=True, exist_ok=True)

    print(f"bench_sweep: {n_runs} runs ({plan.shape()}), paper-convex, t in [0, 60], rk4 "
          f"dt = 1e-3; {os.cpu_count()} cores", flush=True)
    variants = []
    for w in counts:
        store = folder / f"sweep-{w}w.sqlite"
        for suffix in ("", "-wal", "-shm", ".lock"):
            Path(str(store) + suffix).unlink(missing_ok=True)
        t1 = time.perf_counter()
        stats = run_sweep(plan, store, workers=w, chunk_size=args.chunk_size, progress=False,
                          echo=lambda s: print("  " + s, flush=True))
        total = time.perf_counter() - t1
        d = stats.to_dict()
        con = sqlite3.connect(store)
        statuses = dict(con.execute("SELECT status, count(*) FROM runs GROUP BY status").fetchall())
        size = store.stat().st_size
        con.close()
        v = {"workers": w, "store": str(store), "total_s": total, "startup_s": stats.startup_s,
             "wall_s": stats.wall_s, "runs": stats.n_completed, "tasks": stats.n_tasks,
             "chunk_size": stats.chunk_size, "runs_per_s": d["runs_per_s"],
             "compute_s": stats.compute_s, "compute_per_run_s": stats.compute_s / max(1, stats.n_completed),
             "overhead_s": stats.overhead_s, "overhead_fraction": stats.overhead_fraction,
             "overhead_per_task_s": d["overhead_s_per_task"], "store_s": stats.store_s,
             "store_s_per_run": d["store_s_per_run"],
             "store_fraction": stats.store_s / stats.wall_s if stats.wall_s else None,
             "overhead_fraction_incl_startup": (total - stats.compute_s / max(1, stats.threads)) / total,
             "failed": stats.n_failed_runs, "statuses": statuses, "store_bytes": size}
        variants.append(v)
        print(f"  {w} worker(s): {v['runs']} runs in {v['wall_s']:.1f} s = {v['runs_per_s']:.1f} "
              f"runs/s (cluster start {v['startup_s']:.1f} s); compute {v['compute_s']:.1f} s "
              f"({1e3 * v['compute_per_run_s']:.1f} ms/run); overhead {v['overhead_s']:.2f} s = "
              f"{100 * v['overhead_fraction']:.1f}% ({1e3 * v['overhead_per_task_s']:.1f} ms/task, "
              f"{v['tasks']} tasks of <= {v['chunk_size']}); store writes "
              f"{1e3 * v['store_s_per_run']:.3f} ms/run; {statuses}", flush=True)

    identical = None
    if len(variants) >= 2:
        ref = _table(Path(variants[0]["store"]))
        identical = all(_table(Path(v["store"])) == ref for v in variants[1:]) and len(ref) == n_runs
        print(f"  stores of {', '.join(str(v['workers']) for v in variants)} workers identical "
              f"(every column but timings/worker): {identical}")
    speedup = (variants[-1]["runs_per_s"] / variants[0]["runs_per_s"]
               if len(variants) >= 2 and variants[0]["runs_per_s"] else None)

    headline = []
    for v in variants:
        w = v["workers"]
        headline += [
            [f"{w} worker(s): runs per second", v["runs_per_s"], "runs/s"],
            [f"{w} worker(s): wall time ({v['runs']} runs)", v["wall_s"], "s"],
            [f"{w} worker(s): cluster start + warm-up", v["startup_s"], "s"],
            [f"{w} worker(s): scheduling overhead per task", v["overhead_per_task_s"] * 1e3, "ms"],
            [f"{w} worker(s): overhead share of wall time", 100 * v["overhead_fraction"], "%"],
            [f"{w} worker(s): store write per run", v["store_s_per_run"] * 1e3, "ms"],
        ]
    if speedup is not None:
        headline.append([f"speedup {variants[-1]['workers']} vs {variants[0]['workers']} workers",
                         speedup, "x"])
    targets = [{"name": f"{v['workers']} worker(s): scheduling + store overhead < "
                        f"{100 * TARGET_OVERHEAD:g}% of the wall time",
                "value": v["overhead_fraction"], "threshold": TARGET_OVERHEAD,
                "pass": bool(v["overhead_fraction"] < TARGET_OVERHEAD)} for v in variants]
    targets.append({"name": "all runs stored, none failed", "value": sum(v["failed"] for v in variants),
                    "threshold": 0, "pass": all(v["runs"] == n_runs and not v["failed"]
                                                for v in variants)})
    if identical is not None:
        targets.append({"name": "1- and 2-worker stores identical", "value": int(identical),
                        "threshold": 1, "pass": bool(identical)})
    res = {
        "benchmark": "sweep",
        "workload": {"scenario": "paper-convex", "runs": n_runs, "shape": plan.shape(),
                     "t_end": 60.0, "method": "rk4", "dt": 1e-3, "quick": args.quick},
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "cpus": os.cpu_count(), "sidt": sidt.__version__},
        "import_s": import_s,
        "variants": variants,
        "speedup": speedup,
        "identical": identical,
        "headline": headline,
        "targets": targets,
    }
    for t in targets:
        print(f"  {'PASS' if t['pass'] else 'FAIL'}  {t['name']}  (measured {t['value']:.4g})")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"  wrote {args.json}")
    tmp.cleanup()
    return res


if __name__ == "__main__":
    main()

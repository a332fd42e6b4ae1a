"""Tuning benchmark: ``sidt tune`` on the paper's examples, and its parallel throughput.

Three measurements, each with :func:`sidt.analysis.tune` (what ``sidt tune`` calls):

1. ``convex-margin``: paper-convex, maximise the delay margin at r = 5 with the stability
   tolerances (consensus 5, optimality 0.5, ultimate 10), delays scanned up to 1 in 25
   steps and bisected 6 times, 100 trials (``--quick``: 20) on a
   local Dask cluster of 2 single-thread workers; then the best and the paper's gains on
   the held-out ensemble (32 histories against 8).  Target: the whole tune (cluster start,
   trials and verification) in < 10 min on the 2-core machine; reported: the held-out
   margins of the tuned and the paper gains.
2. ``nonconvex-bound``: paper-nonconvex, minimise the ultimate bound at d = 0.02 (r = 5,
   default tolerances), 100 trials (``--quick``: 20), 2 workers.  Reported: the held-out
   ultimate bounds of both gain sets.
3. ``throughput``: the convex-margin study of 40 trials (``--quick``: 12) on 1 and on 2
   single-thread Dask workers, both with lag 8 (the default of 2 workers), so that both
   run the very same trials
   (the 1-worker run just runs them one at a time) and the trial rate compares equal work.
   Target: 2 workers >= 1.6x the trials per second of 1 (wall time of the trials, cluster
   start excluded; the stores are checked to hold identical trials).  Also reported: the
   time spent inside the trials against workers x wall (how busy the workers were) and the
   load average, since other processes on a shared machine take cores away.

Run ``python benchmarks/bench_tune.py [--json PATH] [--quick] [--only NAME[,NAME]]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_tune.json"
STABILITY = {"consensus": 5.0, "optimality": 0.5, "ultimate": 10.0}
TARGET_WALL_S = 600.0
#: the margin's delay scan ends here (25 intervals): the tuned gains tolerate more than 0.5
D_MAX = 1.0
#: the lag of both throughput runs: what a 2-worker study has by default
LAG = 8
TARGET_RATIO = 1.6


def _summary(res) -> dict:
    d = res.to_dict()
    best, base = d["best"], d["baseline"]
    return {
        "trials": len(d["trials"]), "pruned": sum(t["state"] == "pruned" for t in d["trials"]),
        "session": d["session"], "n_simulations": d["n_simulations"], "wall_s": d["wall_time"],
        "best_slot": best["slot"] if best else None,
        "best_gains": best["gains"] if best else None,
        "tuned": {k: best.get(k) for k in ("tuning", "held_out", "verdict", "conditions")}
        if best else None,
        "baseline": {k: base.get(k) for k in ("gains", "tuning", "held_out", "conditions")},
    }


def convex_margin(trials: int, workers: int) -> dict:
    from sidt import scenarios
    from sidt.analysis import tune

    res = tune(scenarios.load("paper-convex"), objectives=["margin"], radii=[5.0],
               trials=trials, workers=workers, seed=0, tolerances=STABILITY, d_max=D_MAX)
    return _summary(res)


def nonconvex_bound(trials: int, workers: int) -> dict:
    from sidt import scenarios
    from sidt.analysis import tune

    res = tune(scenarios.load("paper-nonconvex"), objectives=["ultimate-bound"], radii=[5.0],
               delay=0.02, trials=trials, workers=workers, seed=0)
    return _summary(res)


def throughput(trials: int) -> dict:
    from sidt import scenarios
    from sidt.analysis import tune

    out = {}
    seqs = {}
    for w in (1, 2):
        res = tune(scenarios.load("paper-convex"), objectives=["margin"], radii=[5.0],
                   trials=trials, workers=w, lag=LAG, seed=0, tolerances=STABILITY, d_max=D_MAX,
                   verify_result=False)
        s = res.session
        busy = sum(t["wall_s"] or 0.0 for t in res.trials)
        out[f"{w}_workers"] = {"wall_s": s["wall_s"], "startup_s": s["startup_s"],
                               "trials_per_s": s["trials_per_s"],
                               "n_simulations": s["n_simulations"],
                               "trial_time_sum_s": busy, "busy_fraction": busy / (w * s["wall_s"]),
                               "load_average": os.getloadavg()}
        seqs[w] = [(t["slot"], t["gains"], t["values"]) for t in res.trials]
    out["ratio"] = out["2_workers"]["trials_per_s"] / out["1_workers"]["trials_per_s"]
    out["identical_trials"] = seqs[1] == seqs[2]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true", help="fewer trials")
    ap.add_argument("--only", default="convex-margin,nonconvex-bound,throughput",
                    help="comma-separated measurements to run")
    args = ap.parse_args()
    only = {x.strip() for x in args.only.split(",")}
    n = 20 if args.quick else 100
    res: dict = {"when": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "cpus": os.cpu_count(),
                 "platform": platform.platform(), "quick": args.quick}
    headline, targets = [], []
    if "convex-margin" in only:
        print(f"convex-margin: {n} trials on 2 workers ...", flush=True)
        r = res["convex_margin"] = convex_margin(n, 2)
        print(json.dumps({k: r[k] for k in ("best_gains", "wall_s", "trials", "pruned")}))
        tm, bm = r["tuned"]["held_out"]["margin"], r["baseline"]["held_out"]["margin"]
        print(f"  held-out margin: tuned {tm}, paper gains {bm}; wall {r['wall_s']:.1f} s")
        headline += [["convex: tuned held-out margin", tm, ""],
                     ["convex: paper-gains held-out margin", bm, ""],
                     [f"convex: {n}-trial tune wall time", r["wall_s"], "s"]]
        targets.append({"name": f"{n}-trial tune of paper-convex < {TARGET_WALL_S:g} s",
                        "value": r["wall_s"], "pass": r["wall_s"] < TARGET_WALL_S})
        targets.append({"name": "tuned held-out margin > paper gains'",
                        "value": (tm or 0) - (bm or 0), "pass": (tm or 0) > (bm or 0)})
    if "nonconvex-bound" in only:
        print(f"nonconvex-bound: {n} trials on 2 workers ...", flush=True)
        r = res["nonconvex_bound"] = nonconvex_bound(n, 2)
        tb, bb = r["tuned"]["held_out"]["ultimate_bound"], r["baseline"]["held_out"]["ultimate_bound"]
        print(f"  held-out ultimate bound at d = 0.02: tuned {tb}, paper gains {bb}; "
              f"wall {r['wall_s']:.1f} s")
        headline += [["nonconvex: tuned held-out bound", tb, ""],
                     ["nonconvex: paper-gains held-out bound", bb, ""]]
        targets.append({"name": "nonconvex tuned held-out bound < paper gains'",
                        "value": (bb or 0) - (tb or 0),
                        "pass": tb is not None and bb is not None and tb < bb})
    if "throughput" in only:
        m = 12 if args.quick else 40
        print(f"throughput: {m} trials on 1 and 2 workers (lag {LAG}) ...", flush=True)
        r = res["throughput"] = throughput(m)
        print(f"  1 worker {r['1_workers']['trials_per_s']:.3f} trials/s, 2 workers "
              f"{r['2_workers']['trials_per_s']:.3f} trials/s: ratio {r['ratio']:.2f} "
              f"(identical trials: {r['identical_trials']})")
        for w in (1, 2):
            v = r[f"{w}_workers"]
            print(f"  {w} worker(s): time inside the trials {v['trial_time_sum_s']:.1f} s, busy "
                  f"{100 * v['busy_fraction']:.0f} % of {w} x {v['wall_s']:.1f} s; load average "
                  f"after {v['load_average'][0]:.2f}")
        headline.append(["2 vs 1 worker trials/s", r["ratio"], "x"])
        targets.append({"name": f"2 workers >= {TARGET_RATIO}x the trials/s of 1",
                        "value": r["ratio"], "pass": r["ratio"] >= TARGET_RATIO})
        targets.append({"name": "1- and 2-worker studies identical",
                        "value": int(r["identical_trials"]), "pass": r["identical_trials"]})
    res["headline"], res["targets"] = headline, targets
    for t in targets:
        print(f"  [{'PASS' if t['pass'] else 'FAIL'}] {t['name']}: {t['value']:.4g}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"  wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""States in R^m on the fast kernel: an m = 2 expression model against the same model with
m = 1, per state component.

The m = 1 model (``f = a x^2``, ``phi = (x - c)^2``) runs on the fused scalar loop; its m = 2
copy (the same formulas in each component, ``phi = (x_0 - c)^2 + (x_1 + c)^2``) on the fast
kernel's vector loop (sidt.engine.fused.vector), and, for comparison, on the general
kernel.  A coupled m = 2 model (``f = (a x_0^2 - x_1, sin x_0 + a x_1^2)``, gain ``2 + cos
x_0``, a cost with ``sin^2(x_0 - x_1)``) shows what coupling costs.  Target: the m = 2 copy
at most 2x the m = 1 time per component (``t(m = 2) / 2 / t(m = 1)``).

Problems: the SIDT law (theta = 0.1, eps = 1, k0 = 1; sat sigma = 0.5, or sign), d = 0.01,
RK4 at dt = 1e-3 over t in [0, T]; graphs: a random geometric graph (mean degree ~22) and an
Erdos-Renyi graph (mean degree ~10 with a spanning cycle) of 10^4 nodes, and the paper's
5-node network (T = 10).  Each case alternates its runs in one process (best and median of
``--repeats``), ``parallel="members"`` (one thread per run) and ``"nodes"`` (the node loops
on both cores).  Kernels are compiled (or loaded) before the timed runs.

Run ``.venv/bin/python benchmarks/bench_vector.py [--quick] [--repeats 5] [--json PATH]``
(``--quick``: the random geometric graph and the paper network, sat, members, 3 repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_vector.json"
TARGET = 2.0
GAINS = dict(theta=0.1, eps=1.0, k0=1.0)


def _network(kind: str, n: int, seed: int):
    import sidt

    T = sidt.topologies
    if kind == "rgg":
        return T.random_geometric(n, radius=0.027 * (1e4 / n) ** 0.5, seed=seed)
    if kind == "er":
        return T.erdos_renyi(n, mean_degree=8.0, seed=seed, connect="ring")
    return sidt.scenarios.load("paper-convex").network


def _problems(kind: str, switch: str, seed: int = 5) -> dict:
    """The three problems of a case on graph ``kind``: m = 1, its m = 2 copy, a coupled m = 2."""
    import sidt
    from sidt.analysis.optimum import Optimum

    n = 5 if kind == "paper" else 10_000
    net = _network(kind, n, seed)
    t_end = 10.0 if kind == "paper" else 2.0
    c = np.random.default_rng(seed).uniform(1.0, 3.0, n)
    x0 = np.resize(np.array([-2.0, -1.0, 0.0, 1.0, 2.0]), n)
    law = (sidt.SIDT(switch="sat", sigma=0.5, **GAINS) if switch == "sat"
           else sidt.SIDT(switch="sign", **GAINS))

    def problem(plant, costs, hist, x_star):
        p = sidt.Problem(net, plant, costs, law, delay=0.01, history=hist, t_end=t_end,
                         final_window=1.0)
        xs = np.asarray(x_star, float)  # (closed form: sidt's search is O(n) Python)
        p.__dict__["optimum"] = Optimum(x_star=xs, phi_star=0.0, minima=[xs], stationary=[xs],
                                        method="closed form")
        return p

    E = sidt.plants.expression, sidt.costs.expression
    cm = c.mean()
    hist2 = np.stack([x0, -x0], 1)
    return {
        "m1": problem(E[0](n, f="a*x**2", params={"a": 0.1}),
                      E[1](n, phi="(x - c)**2", params={"c": c}), x0, [cm]),
        "m2": problem(E[0](n, f=["a*x[0]**2", "a*x[1]**2"], params={"a": 0.1}),
                      E[1](n, phi="(x[0] - c)**2 + (x[1] + c)**2", dim=2, params={"c": c}),
                      hist2, [cm, -cm]),
        "m2 coupled": problem(
            E[0](n, f=["a*x[0]**2 - x[1]", "sin(x[0]) + a*x[1]**2"], g="2 + cos(x[0])",
                 params={"a": 0.1}),
            E[1](n, phi="(x[0] - c)**2 + (x[1] + c)**2 + 0.5*sin(x[0] - x[1])**2", dim=2,
                 params={"c": c}),
            hist2, [cm, -cm]),
    }


def measure(kind: str, switch: str, parallel: str, repeats: int) -> dict:
    """One case's best and median seconds per run, and the per-component ratios."""
    import sidt

    probs = _problems(kind, switch)
    runs = [("m1", "fast"), ("m2", "fast"), ("m2", "general"), ("m2 coupled", "fast")]
    for name, kernel in runs:  # (compile or load first)
        sidt.simulate(probs[name], kernel=kernel, dt=1e-3, parallel=parallel)
    times: dict[str, list[float]] = {f"{name} {kernel}": [] for name, kernel in runs}
    status = {}
    for _ in range(repeats):
        for name, kernel in runs:
            r = sidt.simulate(probs[name], kernel=kernel, dt=1e-3, parallel=parallel)
            times[f"{name} {kernel}"].append(r.wall_time)
            status[f"{name} {kernel}"] = r.status.name
    p1 = probs["m1"]
    node_steps = p1.n * round(p1.t_end / 1e-3)
    best = {k: min(v) for k, v in times.items()}
    out = {"graph": kind, "switch": switch, "parallel": parallel, "n": p1.n,
           "mean_degree": p1.network.indices.size / p1.n, "status": status,
           "best_s": best, "median_s": {k: float(np.median(v)) for k, v in times.items()},
           "ns_per_node_step": {k: v / node_steps * 1e9 for k, v in best.items()},
           "load_avg_1min": os.getloadavg()[0]}
    t1 = best["m1 fast"]
    out["per_component"] = {"m2 fast": best["m2 fast"] / 2 / t1,
                            "m2 general": best["m2 general"] / 2 / t1,
                            "m2 coupled fast": best["m2 coupled fast"] / 2 / t1}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    args, _ = ap.parse_known_args()
    repeats = args.repeats or (3 if args.quick else 5)
    if args.quick:
        cases = [(k, "sat", "members") for k in ("rgg", "paper")]
    else:
        cases = [(k, s, p) for k in ("rgg", "er") for s in ("sat", "sign")
                 for p in ("members", "nodes")] + [("paper", s, "members") for s in ("sat", "sign")]
    rows = []
    t0 = time.perf_counter()
    print(f"{'graph':6} {'switch':5} {'parallel':8} {'m1 fast':>9} {'m2 fast':>9} "
          f"{'m2 gen':>9} {'coupled':>9}   per component: m2 fast / general / coupled "
          "(target <= 2x)")
    for kind, switch, parallel in cases:
        r = measure(kind, switch, parallel, repeats)
        rows.append(r)
        b, pc = r["best_s"], r["per_component"]
        print(f"{kind:6} {switch:5} {parallel:8} {b['m1 fast']:8.3f}s {b['m2 fast']:8.3f}s "
              f"{b['m2 general']:8.3f}s {b['m2 coupled fast']:8.3f}s   "
              f"{pc['m2 fast']:.2f}x / {pc['m2 general']:.2f}x / {pc['m2 coupled fast']:.2f}x"
              f"  {'PASS' if pc['m2 fast'] <= TARGET else 'FAIL'} (load {r['load_avg_1min']:.1f})",
              flush=True)
    worst = max(r["per_component"]["m2 fast"] for r in rows)
    res = {
        "cases": rows,
        "headline": [["worst m = 2 / m = 1 time per component (fast kernel)", worst, "x"]],
        "targets": [{"name": "m = 2 expression model <= 2x the m = 1 time per component",
                     "value": worst, "pass": worst <= TARGET}],
        "elapsed_s": time.perf_counter() - t0,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2))
    print(f"worst per-component ratio {worst:.2f}x (target <= {TARGET}x): "
          f"{'PASS' if worst <= TARGET else 'FAIL'}; wrote {args.json}")


if __name__ == "__main__":
    main()

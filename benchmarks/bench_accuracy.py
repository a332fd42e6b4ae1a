"""Which method for which accuracy: error against a fine reference vs runtime, per method
and kink mode, on the paper's convex example with the boundary-layer switch.

Workload (the one of ``bench_paper.py``): ``paper-convex``, d = 0.05, sat with sigma = 0.05,
t in [0, 60], constant history [-5, -2.5, 0, 2.5, 5]; error = max over t = 0, 0.1, ..., 60
and the nodes of |x - x_ref|.  Reference: RK4 with ``kinks="locate"`` at dt = 2e-5, checked
against the same at dt = 4e-5 on the general kernel (global splits: an independent
implementation of the same scheme).  Runtime: best of ``--repeats`` warm calls.  Each
(method, kink mode) runs on both kernels: ``fast`` (the fused kernel; with locate each
node splits its own step) and ``general`` (with locate the whole network's step is split).
The error-controlled pair ``bs23`` (general kernel; dt = 0.01, its output grid) runs at
rtol = atol = 1e-3 ... 1e-9 and reports its accepted steps and right-hand-side evaluations.

Run ``python benchmarks/bench_accuracy.py [--json PATH] [--quick]`` (``--quick``: t in
[0, 20] and fewer step sizes).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_accuracy.json"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true", help="t in [0, 20], fewer step sizes")
    ap.add_argument("--repeats", type=int, default=3, help="timed calls per case (best is kept)")
    args, _ = ap.parse_known_args(argv)

    import sidt

    t_end = 20.0 if args.quick else 60.0
    p = sidt.scenarios.load("paper-convex", delay=0.05, switch="sat", sigma=0.05, t_end=t_end,
                            final_window=1.0)
    ts = np.round(np.arange(0.0, t_end + 1e-9, 0.1), 6)

    def run(method: str, dt: float, kinks: str, kernel: str = "fast"):
        return sidt.simulate(p, method=method, dt=dt, save_times=ts, kinks=kinks, kernel=kernel)

    t0 = time.perf_counter()
    ref = run("rk4", 2e-5, "locate").states
    ref_check = float(np.abs(run("rk4", 4e-5, "locate", "general").states - ref).max())
    ref_s = time.perf_counter() - t0
    grids = {
        "euler": [1e-3, 5e-4, 2.5e-4, 1.25e-4] if not args.quick else [1e-3, 5e-4],
        "heun": [2e-3, 1e-3, 5e-4, 2.5e-4] if not args.quick else [2e-3, 1e-3],
        "rk4": [5e-3, 2.5e-3, 1e-3, 5e-4, 2.5e-4] if not args.quick else [2.5e-3, 1e-3, 5e-4],
    }
    rows = []
    for method, dts in grids.items():
        for kinks in ("step", "locate"):
            for kernel in ("fast", "general"):
                for dt in dts:
                    if 0.05 / dt < (2 if method == "rk4" else 1) - 1e-9:
                        continue
                    best = np.inf
                    r = None
                    for _ in range(args.repeats):
                        s0 = time.perf_counter()
                        r = run(method, dt, kinks, kernel)
                        best = min(best, time.perf_counter() - s0)
                    err = float(np.abs(r.states - ref).max())
                    rows.append({"method": method, "kinks": kinks, "kernel": kernel, "dt": dt,
                                 "error": err, "seconds": best})
    for tol in ([1e-3, 1e-5, 1e-7] if args.quick else [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9]):
        q = p.with_(method="bs23", rtol=tol, atol=tol)
        best = np.inf
        for _ in range(args.repeats):
            s0 = time.perf_counter()
            r = sidt.simulate(q, dt=0.01, save_times=ts)
            best = min(best, time.perf_counter() - s0)
        rows.append({"method": "bs23", "kinks": "step", "kernel": "general", "dt": 0.01,
                     "tol": tol, "error": float(np.abs(r.states - ref).max()), "seconds": best,
                     "steps": r.metrics["steps_accepted"],
                     "rejected": r.metrics["steps_rejected"],
                     "evaluations": r.metrics["rhs_evaluations"]})
    print(f"reference: rk4 locate dt 2e-5, fast kernel (self-check vs general kernel dt 4e-5: "
          f"{ref_check:.2g}; {ref_s:.1f} s)")
    print(f"{'method':6s} {'kinks':7s} {'kernel':8s} {'dt':>9s} {'error':>9s} {'order':>6s} "
          f"{'runtime':>9s}")
    prev = {}
    for row in rows:
        key = (row["method"], row["kinks"], row["kernel"])
        order = ""
        if "tol" in row:  # (bs23: its tolerance instead of dt, then its work)
            row["observed_order"] = None
            print(f"bs23   tol     general  {row['tol']:9.0e} {row['error']:9.2e} {'':>6s} "
                  f"{row['seconds'] * 1e3:7.1f} ms  ({row['steps']} steps, {row['rejected']} "
                  f"rejected, {row['evaluations']} evaluations)")
            continue
        if key in prev:
            e0, h0 = prev[key]
            order = f"{np.log(e0 / row['error']) / np.log(h0 / row['dt']):.2f}"
        prev[key] = (row["error"], row["dt"])
        row["observed_order"] = float(order) if order else None
        print(f"{row['method']:6s} {row['kinks']:7s} {row['kernel']:8s} {row['dt']:9.2e} {row['error']:9.2e} "
              f"{order:>6s} {row['seconds'] * 1e3:7.1f} ms")

    def cheapest(tol: float):
        ok = [r for r in rows if r["error"] <= tol]
        return min(ok, key=lambda r: r["seconds"]) if ok else None

    print("cheapest run reaching an error of:")
    picks = {}
    for tol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        c = cheapest(tol)
        picks[f"{tol:g}"] = c
        print(f"  {tol:7.0e}: " + ("none in the table" if c is None else
                                  f"{c['method']} {c['kinks']} ({c['kernel']}) "
                                  + (f"tol {c['tol']:g} " if "tol" in c else f"dt {c['dt']:g} ") +
                                  f"({c['error']:.2g}, {c['seconds'] * 1e3:.1f} ms)"))
    r4 = {(r["kinks"], r["dt"]): r for r in rows if r["method"] == "rk4" and r["kernel"] == "fast"}
    gain = (r4[("step", 1e-3)]["error"] / r4[("locate", 1e-3)]["error"]
            if ("step", 1e-3) in r4 and ("locate", 1e-3) in r4 else None)
    out = {
        "headline": [["rk4 dt 1e-3 error, step", r4.get(("step", 1e-3), {}).get("error"), ""],
                     ["rk4 dt 1e-3 error, locate", r4.get(("locate", 1e-3), {}).get("error"), ""],
                     ["error ratio step / locate at rk4 dt 1e-3", gain, "x"]],
        "targets": [{"name": "reference self-check below 1/4 of the smallest error",
                     "value": ref_check,
                     "pass": ref_check < 0.25 * min(r["error"] for r in rows)}],
        "reference_check": ref_check, "rows": rows, "cheapest": picks, "t_end": t_end,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()

"""Cold compile time of each compiled kernel loop, and the cached load, in fresh processes.

What a fresh install pays once per kernel loop (numba compiles on first use and caches on
disk).  Each case runs in its own interpreter with an empty numba cache directory
(``NUMBA_CACHE_DIR``) and times its first call, which is almost all compilation (the runs
are 10-100 steps); then a second interpreter with the cache that the first one wrote
times the same call again (the cache load).

Cases (the loop each compiles, see ``sidt.engine.members``):

* ``general``: the general kernel's member loop (``kernel="general"``, RK4, d = 0: the loop
  ``sidt reproduce`` uses for all of its runs), composed with the SIDT law and the paper's
  plant and Table I costs;
* ``general-node-delays``: its loop for per-node delays (and the predictor law);
* ``fused-rk4``: the fused kernel's RK4 loop (the default for built-in problems);
* ``fused-euler``, ``fused-heun``: its Euler and Heun loops;
* ``fused-rk4-locate``: its RK4 loop with located corners (``kinks="locate"``);
* ``lockstep``: the lock-step kernel (a batch of 64 members).

Run ``python benchmarks/bench_compile.py [--json PATH] [--quick] [--only CASE,...]``
(``--quick``: ``general`` and ``fused-rk4`` only) or ``python benchmarks/run.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from pathlib import Path

from _child import run_json_child  # (benchmarks/_child.py: scripts run from this folder)

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_compile.json"

_PRELUDE = """
import json, time
t0 = time.perf_counter()
import numpy as np
import sidt
t_import = time.perf_counter() - t0
p = sidt.scenarios.load("paper-convex", delay=%(delay)r, t_end=0.1, final_window=0.05)
batch = [p.with_(history=np.full(5, 0.1 * b)) for b in range(64)]
p.optimum  # (the problems' setup, shared by the batch, outside the timed call)
"""

CASES = {
    "general": ("sidt.simulate(p, kernel='general', method='rk4')", 0.0),
    "general-node-delays": ("sidt.simulate(p.with_(delay=0.0, actuator_delays=[0.05] * 5), "
                            "kernel='general', method='rk4')", 0.05),
    "fused-rk4": ("sidt.simulate(p, kernel='fast', method='rk4')", 0.05),
    "fused-euler": ("sidt.simulate(p, kernel='fast', method='euler')", 0.05),
    "fused-heun": ("sidt.simulate(p, kernel='fast', method='heun')", 0.05),
    "fused-rk4-locate": ("sidt.simulate(p, kernel='fast', method='rk4', kinks='locate')", 0.05),
    "lockstep": ("sidt.simulate_batch(batch, kernel='lockstep', method='rk4')", 0.05),
}
QUICK = ("general", "fused-rk4")

_CALL = """
t1 = time.perf_counter()
r = %(call)s
t_call = time.perf_counter() - t1
ok = all(x.success for x in r) if isinstance(r, list) else r.success
print(json.dumps({"import_s": t_import, "first_call_s": t_call, "success": ok}))
"""


def run_child(case: str, cache: str) -> dict:
    """One fresh interpreter running ``case`` with numba's cache in ``cache``."""
    call, delay = CASES[case]
    code = _PRELUDE % {"delay": delay} + _CALL % {"call": call}
    return run_json_child(code, {**os.environ, "NUMBA_CACHE_DIR": cache}, 1800)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--only", default="", help="comma-separated cases: " + ", ".join(CASES))
    # run.py passes its extra arguments to every benchmark: ignore the other benchmarks' ones
    args, _unknown = ap.parse_known_args(argv)
    cases = [c for c in args.only.split(",") if c] or (list(QUICK) if args.quick else list(CASES))
    bad = sorted(set(cases) - set(CASES))
    if bad:
        raise SystemExit(f"unknown case(s) {bad}; choose from {', '.join(CASES)}")
    rows = {}
    print(f"{'case':<18} {'cold first call':>16} {'cached first call':>18} {'import':>8}")
    for case in cases:
        with tempfile.TemporaryDirectory(prefix="sidt-bench-compile-") as cache:
            cold = run_child(case, cache)
            warm = run_child(case, cache) if "error" not in cold else {"error": "cold run failed"}
        rows[case] = {"cold": cold, "cached": warm}
        if "error" in cold or "error" in warm:
            print(f"{case:<18} error: {cold.get('error') or warm.get('error')}")
            continue
        print(f"{case:<18} {cold['first_call_s']:>14.1f} s {warm['first_call_s']:>16.3f} s "
              f"{cold['import_s']:>6.2f} s")
    res = {
        "benchmark": "compile",
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": os.cpu_count(), "python": platform.python_version()},
        "cases": rows,
        "headline": [(f"{c}: cold first call", r["cold"]["first_call_s"], "s")
                     for c, r in rows.items() if "first_call_s" in r["cold"]],
        "targets": [],
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    return res


if __name__ == "__main__":
    main()

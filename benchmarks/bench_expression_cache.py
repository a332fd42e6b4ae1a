"""A new expression model's first process and its second, whole-process wall times.

The first process meets a model nobody ran before (its expressions carry a fresh constant,
so its generated module and kernel copy are new); sidt's built-in kernels are already in
the cache, as after any earlier run.  It generates the module, compiles it and the kernel
loop composed with it (sidt.engine.compose; a run this small takes the general kernel's
copy, which compiles fastest, as long as the fused kernel's is not compiled:
sidt.engine.select.choose), and runs the paper's convex example with it.  The second process runs the same model: it imports the
generated module from sidt's cache and numba loads the composed loop from disk.  Each figure is printed with the load average, since
the machine may be shared.

Run ``python benchmarks/bench_expression_cache.py [--json PATH]`` (from the repository).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from _child import run_json_child  # (benchmarks/_child.py: scripts run from this folder)

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_expression_cache.json"

_CODE = """
import json, time
t0 = time.perf_counter()
import sidt
t_import = time.perf_counter() - t0
base = sidt.scenarios.load("paper-convex", delay=0.01)
plant = sidt.plants.expression(5, f="c*x**2 + %(tag)r*x", params={"c": 1.0})
costs = sidt.costs.expression(5, phi="a*x**2 + b*x + c", params={"a": 1.0, "b": [1, 2, 3, 4, 5],
                                                                 "c": [1, 2, 3, 4, 5]})
t_model = time.perf_counter() - t0 - t_import
r = sidt.simulate(base.with_(plant=plant, costs=costs))
print(json.dumps({"import_s": t_import, "model_s": t_model, "compile_s": r.compile_time,
                  "run_s": r.wall_time, "status": r.status.name,
                  "to_result_s": time.perf_counter() - t0}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    args = ap.parse_args()
    env = {**os.environ, "PYTHONPATH": str(HERE.parent / "src")}
    warm = run_json_child(_CODE % {"tag": 0.0}, env, 1200)   # the built-in kernels, cached
    tag = float(time.time() % 1e4) * 1e-12                     # a model nobody ran before
    rows = {}
    for name in ("first", "second"):
        load = os.getloadavg()[0]
        res = run_json_child(_CODE % {"tag": tag}, env, 1200)
        res["load_avg_1min_before"] = load
        res["load_avg_1min_after"] = os.getloadavg()[0]
        rows[name] = res
        print(f"{name:>6} process: {res.get('process_s', float('nan')):6.2f} s whole process "
              f"(import {res.get('import_s', 0):.2f} s, model {res.get('model_s', 0):.2f} s, "
              f"compile/load {res.get('compile_s', 0):.2f} s, run {res.get('run_s', 0):.3f} s); "
              f"load average {load:.2f}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"warm_up": warm, **rows}, indent=2))
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

"""What a command costs from the shell: whole-process wall time of the ``sidt`` console script.

Cases (each a fresh process, started the way a user starts it):

* ``help``: ``sidt --help`` (target <= 0.3 s);
* ``run-warm``: ``sidt run paper-convex --json`` with the kernel in numba's disk cache
  (target <= 1.0 s); one untimed run first fills the cache if it is empty;
* ``run-cold`` (with ``--cold``): the same command with an empty cache directory
  (``SIDT_CACHE_DIR`` pointed at a new temporary folder; target <= 10 s).

Each case is run ``--repeats`` times, alternating with the others, and reported as best and
median; the load average before and after is printed with them, since these are absolute
times on a shared machine.

Run ``python benchmarks/bench_startup.py [--repeats N] [--quick] [--cold] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_startup.json"
SIDT = Path(sys.executable).with_name("sidt")

CASES = {
    "help": (["--help"], 0.3),
    "run-warm": (["run", "paper-convex", "--json"], 1.0),
}
COLD = ("run-cold", ["run", "paper-convex", "--json"], 10.0)


def timed(args: list[str], env: dict | None = None) -> float:
    """Wall seconds of one ``sidt ARGS`` process (its output discarded)."""
    t0 = time.perf_counter()
    subprocess.run([str(SIDT), *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, env=env, cwd=tempfile.gettempdir())
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=10, help="runs of each case")
    ap.add_argument("--cold", action="store_true", help="also time an empty-cache run")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true", help="5 runs of each case")
    opts, _others = ap.parse_known_args()  # (benchmarks/run.py passes every option to all)
    if opts.quick:
        opts.repeats = min(opts.repeats, 5)
    if not SIDT.exists():
        raise SystemExit(f"no sidt console script next to {sys.executable}; pip install -e .")
    load0 = os.getloadavg()
    timed(CASES["run-warm"][0])  # (fills the cache if it is empty; not timed)
    times: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(opts.repeats):
        for name, (args, _target) in CASES.items():
            times[name].append(timed(args))
    targets = {name: target for name, (_args, target) in CASES.items()}
    if opts.cold:
        name, args, target = COLD
        with tempfile.TemporaryDirectory() as cache:
            env = {k: v for k, v in os.environ.items()
                   if k not in ("NUMBA_CACHE_DIR", "_SIDT_CACHE_SET")}
            times[name] = [timed(args, {**env, "SIDT_CACHE_DIR": cache})]
        targets[name] = target
    load1 = os.getloadavg()
    rows = {}
    print(f"load average {load0[0]:.2f} before, {load1[0]:.2f} after")
    print(f"{'case':<10} {'best':>8} {'median':>8} {'target':>8}  verdict (best)")
    for name, ts in times.items():
        best, med = min(ts), statistics.median(ts)
        verdict = "PASS" if best <= targets[name] else "FAIL"
        rows[name] = {"best_s": best, "median_s": med, "runs": ts, "target_s": targets[name],
                      "verdict": verdict}
        print(f"{name:<10} {best:>7.2f}s {med:>7.2f}s {targets[name]:>7.1f}s  {verdict}")
    opts.json.parent.mkdir(parents=True, exist_ok=True)
    summary = {
        "load_before": load0, "load_after": load1, "cases": rows,
        "headline": [(f"{name} best", row["best_s"], "s") for name, row in rows.items()],
        "targets": [{"name": f"{name} <= {row['target_s']:g} s", "value": row["best_s"],
                     "pass": row["verdict"] == "PASS"} for name, row in rows.items()],
    }
    opts.json.write_text(json.dumps(summary, indent=2))
    print(f"wrote {opts.json}")


if __name__ == "__main__":
    main()

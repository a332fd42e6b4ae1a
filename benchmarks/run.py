"""Run every ``benchmarks/bench_*.py``, print a summary table, write JSON to benchmarks/out/.

Each benchmark runs in its own fresh interpreter (so "first call" timings mean what they
say) with ``--json benchmarks/out/<name>.json``; its own report is shown as it runs.  The
summary (headline numbers and PASS/FAIL of each target) goes to stdout and to
``benchmarks/out/summary.json``.

Usage::

    .venv/bin/python benchmarks/run.py [--only NAME[,NAME]] [--quick] [--strict] [BENCHMARK ARGS...]

Benchmarks (``--only`` takes the name without ``bench_`` and ``.py``): ``core`` (kernel vs
numpy loop), ``paper`` (accuracy vs runtime against jitcdde / ddeint), ``scale`` (rings up
to 10^6 nodes: cost per node-step vs a bandwidth bound, peak RSS), ``ensemble``
(``simulate_batch`` vs sequential calls), ``compile`` (cold compile time of each kernel
loop, and its cached load).  ``--quick`` is passed to every benchmark: each
then does a shorter version of its run (fewer repeats, smaller budgets; each says what).
Other unrecognised arguments are passed to every benchmark too, and a benchmark ignores
those it does not know (e.g. ``--no-cold``, ``--numpy-steps 1000000``, ``--max-n 1e5``,
``--steps 100``).  ``--strict`` exits with status 1 when a target fails (by default the
run only reports).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"


def _fmt(value, unit: str) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if unit == "s":
        return f"{value:.3f} s" if value >= 0.1 else f"{value * 1e3:.2f} ms"
    if unit == "ns":
        return f"{value:,.0f} ns"
    if unit == "x":
        return f"{value:.1f}x"
    return f"{value:.3g}{(' ' + unit) if unit else ''}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Run the sidt benchmarks.")
    ap.add_argument("--only", action="append", default=[],
                    help="run only this benchmark (name without bench_ and .py); repeatable or "
                         "comma-separated")
    ap.add_argument("--quick", action="store_true", help="shorter runs (passed to every benchmark)")
    ap.add_argument("--strict", action="store_true", help="exit 1 if a target fails")
    args, passthrough = ap.parse_known_args(argv)
    if args.quick:
        passthrough = ["--quick", *passthrough]

    scripts = sorted(HERE.glob("bench_*.py"))
    only = {name.strip() for item in args.only for name in item.split(",") if name.strip()}
    if only:
        unknown = only - {s.stem.removeprefix("bench_") for s in scripts} - {s.stem for s in scripts}
        if unknown:
            print(f"unknown benchmark(s): {', '.join(sorted(unknown))}; have: "
                  + ", ".join(s.stem.removeprefix("bench_") for s in scripts), file=sys.stderr)
            return 2
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in only or s.stem in only]
    if not scripts:
        print("no benchmarks selected", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)

    results, failures = {}, []
    for script in scripts:
        name = script.stem.removeprefix("bench_")
        dest = OUT / f"{script.stem}.json"
        if dest.exists():
            dest.unlink()
        print(f"=== {script.name}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(script), "--json", str(dest), *passthrough],
                              cwd=HERE.parent)
        elapsed = time.perf_counter() - t0
        if proc.returncode != 0 or not dest.exists():
            failures.append(f"{name}: exited with status {proc.returncode}")
            results[name] = {"error": f"exit status {proc.returncode}", "elapsed_s": elapsed}
            continue
        res = json.loads(dest.read_text())
        res["elapsed_s"] = elapsed
        results[name] = res
        print(flush=True)

    # ---------------------------------------------------------------- summary table
    rows = []
    for name, res in results.items():
        if "error" in res:
            rows.append((name, "ERROR", res["error"]))
            continue
        for label, value, unit in res.get("headline", []):
            rows.append((name, label, _fmt(value, unit)))
        for t in res.get("targets", []):
            verdict = "PASS" if t["pass"] else "FAIL"
            rows.append((name, f"[{verdict}] {t['name']}", f"{t['value']:.4g}"))
            if not t["pass"]:
                failures.append(f"{name}: {t['name']} (measured {t['value']:.4g})")
        rows.append((name, "benchmark wall clock", _fmt(res["elapsed_s"], "s")))
    w0 = max(len("benchmark"), *(len(r[0]) for r in rows))
    w1 = max(len("metric"), *(len(r[1]) for r in rows))
    w2 = max(len("value"), *(len(r[2]) for r in rows))
    line = f"+-{'-' * w0}-+-{'-' * w1}-+-{'-' * w2}-+"
    print("summary")
    print(line)
    print(f"| {'benchmark':<{w0}} | {'metric':<{w1}} | {'value':>{w2}} |")
    print(line)
    for r in rows:
        print(f"| {r[0]:<{w0}} | {r[1]:<{w1}} | {r[2]:>{w2}} |")
    print(line)

    summary = {
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "args": passthrough,
        "failures": failures,
        "benchmarks": results,
    }
    (OUT / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {OUT / 'summary.json'}")
    if failures:
        print("not met / failed:\n  " + "\n  ".join(failures))
    return 1 if (args.strict and failures) else 0


if __name__ == "__main__":
    sys.exit(main())

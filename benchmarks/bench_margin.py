"""Margin-table benchmark: the empirical delay margins d_bar(r) of both paper examples.

Workload: ``sidt.analysis.delay_margin`` for the paper's convex and nonconvex examples at
r in {0.5, 1, 2, 5, 10}, 16 random histories per radius plus the 4 extreme patterns, the
default scan (25 intervals on [0, 0.5], 6 refinement steps), RK4, dt = 1e-3, t in [0, 60]
— exactly what ``sidt margin SCENARIO`` runs by default.  All histories of one delay are
one batched compiled call (members in parallel on the available cores).

Measured: total wall time (target from the issue: < 60 s on this 2-core machine), number
of simulations and simulated node-steps per second.  The margins themselves are printed
too (they are also in the docs).

Run ``python benchmarks/bench_margin.py [--json PATH] [--histories N]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_margin.json"
RADII = (0.5, 1.0, 2.0, 5.0, 10.0)
TARGET_SECONDS = 60.0


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--histories", type=int, default=16, help="random histories per radius")
    args, _ = ap.parse_known_args(argv)

    import sidt
    from sidt.analysis import delay_margin

    # warm-up: load (or compile) the kernel outside the timed region
    sidt.simulate_batch([sidt.scenarios.load("paper-convex", t_end=0.1, final_window=0.1)] * 2)
    rows = []
    t0 = time.perf_counter()
    sims = steps = 0
    for scen in ("paper-convex", "paper-nonconvex"):
        problem = sidt.scenarios.load(scen)
        for r in RADII:
            res = delay_margin(problem, r, n_random=args.histories)
            sims += res.n_simulations
            steps += res.node_steps
            rows.append({"scenario": scen, "radius": r, "margin": res.margin,
                         "bracket": list(res.bracket), "failing": res.failing_history,
                         "reason": res.failing_reason, "sims": res.n_simulations,
                         "seconds": res.wall_time})
    total = time.perf_counter() - t0
    print(f"{'scenario':16s} {'r':>5s} {'margin':>8s} {'bracket':>16s} {'sims':>5s} {'s':>6s}  failing")
    for row in rows:
        lo, hi = row["bracket"]
        print(f"{row['scenario']:16s} {row['radius']:5g} {str(row['margin']):>8s} "
              f"{f'[{lo}, {hi}]':>16s} {row['sims']:5d} {row['seconds']:6.2f}  "
              f"{row['failing']}: {row['reason']}")
    rate = steps / total
    print(f"total {total:.1f} s for {sims} simulations, {steps:.3g} node-steps "
          f"({rate:.3g} node-steps/s); target < {TARGET_SECONDS:g} s: "
          f"{'PASS' if total < TARGET_SECONDS else 'FAIL'}")
    out = {
        "headline": [["margin table wall time", total, "s"], ["simulations", sims, ""],
                     ["node-steps per second", rate, ""]],
        "targets": [{"name": f"margin table < {TARGET_SECONDS:g} s", "value": total,
                     "pass": total < TARGET_SECONDS}],
        "rows": rows,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()

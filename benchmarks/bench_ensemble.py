"""Ensembles: one ``simulate_batch`` call against sequential ``simulate`` calls.

Workload: the paper's 5-node convex example (``sidt.scenarios.load("paper-convex")``), sign
switch, d = 0.03, t in [0, 60], RK4 dt = 1e-3 (60 000 steps), 1000 members that differ only
in their initial history: constant histories drawn uniformly (seed 0) from the ball of
radius 5 around the consensus optimum, ``||x0 - x* 1||_2 <= 5`` in R^5 with x* = -1.5.
Every member saves every 100th step (t = 0, 0.1, ..., 60), in both modes.

Measured in the same process, after a warm-up of each compiled entry:

* ``batch``: one ``sidt.simulate_batch(problems)`` with sidt's defaults (``kernel="auto"``
  runs such a batch on the lock-step kernel, ``sidt.engine.lockstep``: members innermost,
  vectorised, chunks of 64 members on numba's threads);
* ``batch, serial``: the same on one thread (``parallel="serial"``, if available), over the
  first ``--serial-members`` members: the gain of batching without threads;
* ``sequential``: ``sidt.simulate(p)`` for each member in a Python loop, over the first
  ``--seq`` members (default all 1000); when fewer, the time is extrapolated linearly to
  1000 and the output says so.

All times are ``perf_counter`` around the calls (Python set-up and result construction
included).  ``agreement``: the saved trajectories and final states of a few members
(first, second, middle and last of the sequential subset) must be bitwise equal between
the batch and the sequential runs.

Target (from the issue): the batch is >= 5x faster than the sequential calls.

Run ``python benchmarks/bench_ensemble.py [--json PATH] [--quick]`` or ``python benchmarks/run.py``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_ensemble.json"

SCENARIO = "paper-convex"
DELAY = 0.03
T_END = 60.0
FINAL_WINDOW = 10.0
METHOD = "rk4"
DT = 1e-3
SAVE_EVERY = 100
MEMBERS = 1000
RADIUS = 5.0
X_STAR = -1.5
SEED = 0
TARGET_RATIO = 5.0


def ball_histories(count: int, n: int, centre: float, radius: float, seed: int) -> np.ndarray:
    """``count`` points uniform in the n-ball of ``radius`` around ``centre * 1``."""
    rng = np.random.default_rng(seed)
    g = rng.standard_normal((count, n))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    r = radius * rng.random(count) ** (1.0 / n)
    return centre + g * r[:, None]


def fmt_s(v: float) -> str:
    return f"{v:.3f} s" if v >= 0.1 else f"{v * 1e3:.2f} ms"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--members", type=int, default=None, help="ensemble size (default 1000)")
    ap.add_argument("--seq", type=int, default=None,
                    help="sequential simulate calls actually timed (default: all members; "
                         "fewer are extrapolated)")
    ap.add_argument("--serial-members", type=int, default=None,
                    help="members of the one-thread batch (default 200)")
    ap.add_argument("--seq-general", type=int, default=None,
                    help="sequential calls on the general kernel (kernel='general'), timed and "
                         "extrapolated (default 100; 20 with --quick)")
    ap.add_argument("--quick", action="store_true",
                    help="100 sequential calls (extrapolated), 100-member serial batch")
    args, _unknown = ap.parse_known_args(argv)
    B = args.members or MEMBERS
    n_seq = min(B, args.seq or (100 if args.quick else B))
    n_ser = min(B, args.serial_members or (100 if args.quick else 200))

    t_start = time.perf_counter()
    import numba
    import sidt

    base = sidt.scenarios.load(SCENARIO, delay=DELAY, switch="sign", t_end=T_END,
                               final_window=FINAL_WINDOW)
    opt = base.optimum
    if abs(float(opt.x_star[0]) - X_STAR) > 1e-9:
        raise SystemExit(f"scenario {SCENARIO!r} no longer has x* = {X_STAR}: {opt.x_star}")
    hists = ball_histories(B, base.n, X_STAR, RADIUS, SEED)
    problems = [base.with_(history=h) for h in hists]     # the optimum is carried over
    kw = dict(method=METHOD, dt=DT, save_every=SAVE_EVERY)
    has_parallel = "parallel" in inspect.signature(sidt.simulate_batch).parameters

    # warm-up: every compiled entry used below
    t0 = time.perf_counter()
    # (16 members: a batch of 8 or more runs on the lock-step kernel, sidt.engine.lockstep)
    sidt.simulate_batch([p.with_(t_end=0.1, final_window=0.1) for p in problems[:16]], **kw)
    sidt.simulate(problems[0].with_(t_end=0.1, final_window=0.1), **kw)
    if has_parallel:
        sidt.simulate_batch([p.with_(t_end=0.1, final_window=0.1) for p in problems[:16]],
                            parallel="serial", **kw)
    warm_s = time.perf_counter() - t0

    # batch, default mode
    t0 = time.perf_counter()
    res_b = sidt.simulate_batch(problems, **kw)
    batch_s = time.perf_counter() - t0
    batch_kernel_s = res_b[0].wall_time * B

    # batch on one thread, subset
    serial = None
    if has_parallel:
        t0 = time.perf_counter()
        sidt.simulate_batch(problems[:n_ser], parallel="serial", **kw)
        ser_s = time.perf_counter() - t0
        serial = {"members": n_ser, "seconds": ser_s, "per_member_s": ser_s / n_ser,
                  "extrapolated_to_all_s": ser_s / n_ser * B}

    # sequential, subset
    res_s = []
    t0 = time.perf_counter()
    for p in problems[:n_seq]:
        res_s.append(sidt.simulate(p, **kw))
    seq_s = time.perf_counter() - t0
    seq_kernel_s = sum(r.wall_time for r in res_s)
    seq_all = seq_s / n_seq * B
    extrapolated = n_seq < B

    # sequential calls on the general kernel (subset, extrapolated): what a call cost before
    # the fused kernel, for comparison (the target is judged on the default kernel above)
    seq_gen = None
    if "kernel" in inspect.signature(sidt.simulate).parameters:
        n_gen = min(B, args.seq_general or (20 if args.quick else 100))
        sidt.simulate(problems[0].with_(t_end=0.1, final_window=0.1), kernel="general", **kw)
        t0 = time.perf_counter()
        res_g = [sidt.simulate(p, kernel="general", **kw) for p in problems[:n_gen]]
        g_s = time.perf_counter() - t0
        seq_gen = {"timed_calls": n_gen, "seconds_timed": g_s, "per_call_s": g_s / n_gen,
                   "seconds_for_all": g_s / n_gen * B,
                   "equal_to_batch": bool(all(np.array_equal(a.states, b.states)
                                              for a, b in zip(res_g, res_b)))}

    # agreement
    check = sorted({0, min(1, n_seq - 1), n_seq // 2, n_seq - 1})
    agree = []
    for i in check:
        a, b = res_b[i], res_s[i]
        agree.append({"member": i,
                      "states_equal": bool(np.array_equal(a.states, b.states)),
                      "times_equal": bool(np.array_equal(a.times, b.times)),
                      "last_state_equal": bool(np.array_equal(a.last_state, b.last_state)),
                      "max_abs_diff": float(np.max(np.abs(a.states - b.states)))})
    bitwise = all(x["states_equal"] and x["times_equal"] and x["last_state_equal"] for x in agree)
    statuses = {}
    for r in res_b:
        statuses[str(r.status)] = statuses.get(str(r.status), 0) + 1
    ratio = seq_all / batch_s

    threads = numba.get_num_threads()
    res = {
        "benchmark": "ensemble",
        "workload": {"scenario": SCENARIO, "switch": "sign", "delay": DELAY, "t_end": T_END,
                     "method": METHOD, "dt": DT, "steps": int(round(T_END / DT)),
                     "save_every": SAVE_EVERY, "members": B, "radius": RADIUS, "x_star": X_STAR,
                     "seed": SEED},
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "numba": numba.__version__, "platform": platform.platform(),
                    "cpus": os.cpu_count(), "numba_threads": threads,
                    "threading_layer": _threading_layer(numba)},
        "warmup_s": warm_s,
        "batch": {"seconds": batch_s, "kernel_seconds": batch_kernel_s, "per_member_s": batch_s / B,
                  "mode": "default" + ("" if has_parallel else " (no parallel option)")},
        "batch_serial": serial,
        "sequential": {"timed_calls": n_seq, "seconds_timed": seq_s, "kernel_seconds_timed": seq_kernel_s,
                       "per_call_s": seq_s / n_seq, "seconds_for_all": seq_all,
                       "extrapolated": extrapolated},
        "ratio_sequential_over_batch": ratio,
        "sequential_general_kernel": seq_gen,
        "ratio_sequential_general_over_batch": seq_gen["seconds_for_all"] / batch_s if seq_gen else None,
        "ratio_sequential_over_serial_batch": (seq_s / n_seq) / serial["per_member_s"] if serial else None,
        "agreement": {"members": agree, "bitwise": bitwise},
        "statuses": statuses,
        "headline": [
            [f"batch of {B} (one simulate_batch)", batch_s, "s"],
            [f"{B} sequential simulate" + (f" (extrapolated from {n_seq})" if extrapolated else ""),
             seq_all, "s"],
            ["ratio sequential / batch", ratio, "x"],
            *([["ratio sequential (general kernel) / batch", seq_gen["seconds_for_all"] / batch_s, "x"]]
              if seq_gen else []),
            *([[f"ratio sequential / one-thread batch ({n_ser} members)",
                (seq_s / n_seq) / serial["per_member_s"], "x"]] if serial else []),
        ],
        "targets": [
            {"name": f"batch >= {TARGET_RATIO:g}x faster than sequential simulate calls",
             "value": ratio, "threshold": TARGET_RATIO, "pass": bool(ratio >= TARGET_RATIO)},
            {"name": f"batch and sequential results bitwise equal ({len(agree)} members)",
             "value": float(max(x["max_abs_diff"] for x in agree)), "threshold": 0.0, "pass": bitwise},
        ],
        "elapsed_s": 0.0,
    }
    res["elapsed_s"] = time.perf_counter() - t_start

    print(f"bench_ensemble: {B} histories of {SCENARIO} (sign), d = {DELAY}, {METHOD} dt = {DT:g}, "
          f"t in [0, {T_END:g}] ({res['workload']['steps']:,} steps each); numba threads: {threads}")
    print(f"  warm-up (cache load/compile of the entries): {fmt_s(warm_s)}")
    print(f"  batch, one simulate_batch call     : {fmt_s(batch_s)}  ({batch_s / B * 1e3:.2f} ms/member; "
          f"kernel {fmt_s(batch_kernel_s)})")
    if serial:
        print(f"  batch on one thread ({n_ser} members) : {fmt_s(serial['seconds'])}  "
              f"({serial['per_member_s'] * 1e3:.2f} ms/member)")
    print(f"  sequential simulate, {n_seq} calls    : {fmt_s(seq_s)}  ({seq_s / n_seq * 1e3:.2f} ms/call; "
          f"kernel {seq_kernel_s / n_seq * 1e3:.2f} ms/call)")
    if extrapolated:
        print(f"  sequential, {B} calls (extrapolated linearly from {n_seq}): {fmt_s(seq_all)}")
    print(f"  ratio sequential / batch: {ratio:.2f}x"
          + (f";  sequential / one-thread batch: {res['ratio_sequential_over_serial_batch']:.2f}x"
             if serial else ""))
    if seq_gen:
        print(f"  sequential simulate, general kernel, {seq_gen['timed_calls']} calls: "
              f"{fmt_s(seq_gen['seconds_timed'])} ({seq_gen['per_call_s'] * 1e3:.2f} ms/call; all {B} "
              f"extrapolated {fmt_s(seq_gen['seconds_for_all'])}); ratio to the batch "
              f"{seq_gen['seconds_for_all'] / batch_s:.2f}x; results equal: {seq_gen['equal_to_batch']}")
    print(f"  statuses: {statuses}")
    for x in agree:
        print(f"  member {x['member']:>4}: states {'==' if x['states_equal'] else '!='}, last state "
              f"{'==' if x['last_state_equal'] else '!='} (max |diff| {x['max_abs_diff']:.1e})")
    for t in res["targets"]:
        print(f"  {'PASS' if t['pass'] else 'FAIL'}  {t['name']}  (measured {t['value']:.4g})")
    print(f"  total {res['elapsed_s']:.1f} s")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"  wrote {args.json}")
    return res


def _threading_layer(numba) -> str | None:
    try:
        return numba.threading_layer()
    except Exception:  # noqa: BLE001 - no parallel region run yet
        return None


if __name__ == "__main__":
    main(sys.argv[1:])

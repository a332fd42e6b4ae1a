"""Core benchmark: the compiled sidt kernel against a plain numpy-per-step loop.

Workload: the paper's 5-node convex example (``sidt.scenarios.load("paper-convex")``),
input delay d = 0.03, explicit Euler, dt = 1e-4, t_end = 100, i.e. 10^6 steps (each step
one evaluation of the SIDT law on the delayed state and one Euler update of 5 nodes).
Saving is made negligible (every 10^4-th step) and the final-window metrics cover only the
last 1.0 time units.

Measured:

* ``first call``: the first ``sidt.simulate`` in this process (numba loads the kernel from
  its on-disk cache, or compiles it when the cache is missing or stale);
* ``cache load``: the first (10-step) call in a fresh subprocess using sidt's on-disk numba
  cache; ``cold compile`` (unless ``--no-cold``): the same with an empty numba cache
  directory, i.e. a true compilation;
* ``sidt``: best of ``--repeats`` timed calls after the warm-up, with ``time.perf_counter``
  around ``simulate`` and the kernel-only ``Result.wall_time``;
* ``sidt call overhead``: a 10-step call (everything in ``simulate`` outside the stepping);
* ``numpy``: the same algorithm written as a numpy-per-step loop (vectorised over nodes,
  ring buffer of past states, edge-list form), timed over ``--numpy-steps`` steps and
  extrapolated linearly to the sidt step count; a dense-matrix variant (Laplacian product,
  n x n sign matrix) is timed over a fifth of those steps for reference;
* ``agreement``: both implementations run ``--check-steps`` steps from the same history and
  the final states are compared (must agree to 1e-9, so the comparison is of the same
  algorithm).

Targets (from the issue): after compilation sidt runs the 10^6 steps in < 0.5 s, and is
>= 50x faster than the numpy loop.

Run ``python benchmarks/bench_core.py [--json PATH]`` or ``python benchmarks/run.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _child import run_json_child  # (benchmarks/_child.py: scripts run from this folder)

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_core.json"

# workload
SCENARIO = "paper-convex"
DELAY = 0.03
DT = 1e-4
T_END = 100.0            # -> 10^6 Euler steps
FINAL_WINDOW = 1.0
SAVE_EVERY = 10_000

# targets from the issue
TARGET_SPEEDUP = 50.0    # numpy time / sidt time
TARGET_SECONDS = 0.5     # sidt, 10^6 steps, after compilation
AGREE_TOL = 1e-9

# ------------------------------------------------------------------ paper example, by hand
# Written out independently of sidt (the scenario file is only checked against it).
PAPER_L = np.array([
    [3, -1, -1, -1, 0],
    [-1, 2, -1, 0, 0],
    [-1, -1, 2, 0, 0],
    [-1, 0, 0, 2, -1],
    [0, 0, 0, -1, 1],
], dtype=float)
PAPER_B = np.arange(1.0, 6.0)          # phi_i = x^2 + i x + i, grad = 2 x + i
PAPER_X0 = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
THETA, EPS, K0 = 0.1, 11.0, 0.1


def _setup(dt: float, delay: float):
    K = int(round(delay / dt))
    assert K >= 1 and abs(K * dt - delay) < 1e-12, "delay must be a nonzero multiple of dt"
    A = -PAPER_L.copy()
    np.fill_diagonal(A, 0.0)               # weights a_ij (off-diagonal of -L)
    R = K + 1
    ring = np.empty((R, PAPER_X0.size))
    ring[:] = PAPER_X0                     # x(t) = x0 for -d <= t <= 0
    return K, R, A, ring, PAPER_X0.copy()


def numpy_loop(nsteps: int, dt: float = DT, delay: float = DELAY) -> np.ndarray:
    """Euler for x' = x^2 + u(t - d), u = SIDT(x(t - d)); numpy vectorised over nodes.

    Edge-list form (the faster of the two numpy variants here; it is the baseline).
    ``x`` is a length-5 vector (the example is scalar, m = 1, so ``||.||`` is ``abs``).
    The past lives in a ring buffer of K + 1 states (K = d / dt); before t = 0 the state is
    the constant initial history.  Returns the state after ``nsteps`` steps.
    """
    K, R, A, ring, x = _setup(dt, delay)
    n = x.size
    rows, cols = np.nonzero(A)             # directed edges i -> j, j in N_i
    tw = THETA * A[rows, cols]
    for s in range(nsteps):
        y = ring[(s - K) % R]              # delayed state x(t_s - d)
        ueta = -K0 * (2.0 * y + PAPER_B)   # -k0 grad phi_i(y_i)
        w = np.abs(ueta)
        dy = y[cols] - y[rows]
        c = tw * dy + EPS * (w[rows] + w[cols]) * np.sign(dy)
        u = ueta + np.bincount(rows, c, minlength=n) - y * y    # g = 1, f(y) = y^2
        x = x + dt * (x * x + u)
        ring[(s + 1) % R] = x              # slot of x_{s+1-R}, already read
    return x


def numpy_loop_dense(nsteps: int, dt: float = DT, delay: float = DELAY) -> np.ndarray:
    """The same loop with the Laplacian product and a dense n x n sign matrix."""
    K, R, A, ring, x = _setup(dt, delay)
    adj = A != 0.0                         # neighbour sets N_i
    L = PAPER_L
    for s in range(nsteps):
        y = ring[(s - K) % R]
        ueta = -K0 * (2.0 * y + PAPER_B)
        w = np.abs(ueta)
        S = np.sign(y[None, :] - y[:, None])          # S[i, j] = sign(y_j - y_i)
        ubar = (-THETA * (L @ y)
                + EPS * np.sum(np.where(adj, (w[:, None] + w[None, :]) * S, 0.0), axis=1)
                + ueta)
        x = x + dt * (x * x + ubar - y * y)
        ring[(s + 1) % R] = x
    return x


# ------------------------------------------------------------------ sidt side
def load_problem(sidt):
    p = sidt.scenarios.load(SCENARIO, delay=DELAY, t_end=T_END, final_window=FINAL_WINDOW)
    Ld = p.network.laplacian().toarray()
    if not np.array_equal(Ld, PAPER_L):
        raise SystemExit(f"scenario {SCENARIO!r} no longer has the paper's Laplacian:\n{Ld}")
    return p


def run_sidt(sidt, p):
    t0 = time.perf_counter()
    r = sidt.simulate(p, method="euler", dt=DT, save_every=SAVE_EVERY)
    total = time.perf_counter() - t0
    if not r.success:
        raise SystemExit(f"sidt run failed: {r.message}")
    return total, r


def kernel_cache_present() -> bool | None:
    """Whether numba index files for sidt's kernel exist next to the sources (checked
    without importing sidt)."""
    import importlib.util

    spec = importlib.util.find_spec("sidt")
    if spec is None or not spec.submodule_search_locations:
        return None
    pyc = Path(list(spec.submodule_search_locations)[0]) / "__pycache__"
    return any(pyc.glob("kernel*member*.nbi"))  # (the member loops, sidt.engine.members)


_COLD_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import sidt
t1 = time.perf_counter()
p = sidt.scenarios.load("paper-convex", delay=%(delay)r, t_end=%(dt)r * 10, final_window=%(dt)r * 10)
t2 = time.perf_counter()
r = sidt.simulate(p, method="euler", dt=%(dt)r, save_every=10)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_call_s": t3 - t2, "wall_time_s": r.wall_time}))
"""


def first_call_subprocess(fresh_cache: bool) -> dict:
    """First (10-step) call in a fresh interpreter: with an empty numba cache directory (a
    real compilation) or with sidt's own on-disk cache (a cache load)."""
    with tempfile.TemporaryDirectory(prefix="sidt-bench-numba-") as cache:
        env = dict(os.environ)
        if fresh_cache:
            env["NUMBA_CACHE_DIR"] = cache
        return run_json_child(_COLD_CHILD % {"delay": DELAY, "dt": DT}, env, 600)


# ------------------------------------------------------------------ main
def fmt_s(v: float) -> str:
    return f"{v:.3f} s" if v >= 0.1 else f"{v * 1e3:.1f} ms"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--repeats", type=int, default=3, help="timed sidt calls after warm-up (best kept)")
    ap.add_argument("--numpy-steps", type=int, default=100_000,
                    help="steps of the numpy loop actually timed (extrapolated to the sidt count); "
                         "1000000 runs it in full")
    ap.add_argument("--check-steps", type=int, default=2000, help="steps of the agreement run")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-compile subprocess")
    ap.add_argument("--quick", action="store_true",
                    help="--no-cold, --repeats 1, --numpy-steps 20000 (unless given)")
    # run.py passes its extra arguments to every benchmark: ignore the other benchmarks' ones
    args, _unknown = ap.parse_known_args(argv)
    if args.quick:
        args.no_cold = True
        if "--repeats" not in (argv or sys.argv[1:]):
            args.repeats = 1
        if "--numpy-steps" not in (argv or sys.argv[1:]):
            args.numpy_steps = 20_000

    cache_before = kernel_cache_present()
    t0 = time.perf_counter()
    import sidt
    import_s = time.perf_counter() - t0

    p = load_problem(sidt)
    nsteps = int(round(T_END / DT))
    n = p.n

    # (a) first call: cache load or compilation, plus the 10^6 steps
    first_total, r_first = run_sidt(sidt, p)

    # (b) best of `repeats` warm calls
    totals, walls = [], []
    for _ in range(args.repeats):
        tot, r = run_sidt(sidt, p)
        totals.append(tot)
        walls.append(r.wall_time)
    best_total = min(totals)
    best_wall = min(walls)
    warm_wall_median = float(np.median(walls))
    # first call minus a warm run of the same work = cache load / compile cost
    first_overhead = first_total - best_total

    # fixed per-call overhead: the same call for 10 steps, best of 5
    p_short = p.with_(t_end=10 * DT, final_window=10 * DT)
    short = []
    for _ in range(5):
        t_s, r_s = run_sidt(sidt, p_short)
        short.append((t_s, r_s.wall_time))
    short_total = min(s[0] for s in short)
    short_wall = min(s[1] for s in short)

    # agreement on a short common run
    cs = args.check_steps
    p_check = p.with_(t_end=cs * DT, final_window=cs * DT)
    r_check = sidt.simulate(p_check, method="euler", dt=DT, save_every=cs)
    x_np = numpy_loop(cs)
    x_dense = numpy_loop_dense(cs)
    x_sidt = r_check.last_state[:, 0]
    max_abs_diff = float(np.max(np.abs(x_np - x_sidt)))
    max_abs_diff_dense = float(np.max(np.abs(x_dense - x_sidt)))
    agree = bool(max(max_abs_diff, max_abs_diff_dense) <= AGREE_TOL)

    # numpy timing (best of 1: it is long; the first 10 steps are not special in numpy)
    nn = args.numpy_steps
    t0 = time.perf_counter()
    numpy_loop(nn)
    numpy_measured = time.perf_counter() - t0
    numpy_per_step = numpy_measured / nn
    numpy_extrap = numpy_per_step * nsteps
    extrapolated = nn != nsteps
    nd = max(1, nn // 5)
    t0 = time.perf_counter()
    numpy_loop_dense(nd)
    dense_per_step = (time.perf_counter() - t0) / nd

    cached = first_call_subprocess(fresh_cache=False)
    cold = None if args.no_cold else first_call_subprocess(fresh_cache=True)

    ns_step = best_total / nsteps * 1e9
    ns_step_kernel = best_wall / nsteps * 1e9
    speedup = numpy_extrap / best_total
    res = {
        "benchmark": "core",
        "workload": {
            "scenario": SCENARIO, "n_nodes": n, "n_edges_directed": int(p.network.indices.size),
            "method": "euler", "dt": DT, "t_end": T_END, "delay": DELAY,
            "delay_steps": int(round(DELAY / DT)), "final_window": FINAL_WINDOW,
            "save_every": SAVE_EVERY, "steps": nsteps,
        },
        "machine": {
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": __import__("numba").__version__, "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
        },
        "sidt": {
            "import_s": import_s,
            "kernel_cache_present_before": cache_before,
            "first_call_s": first_total,
            "first_call_wall_time_s": r_first.wall_time,
            "first_call_overhead_s": first_overhead,
            "warm_calls_s": totals,
            "warm_wall_times_s": walls,
            "best_s": best_total,
            "best_wall_time_s": best_wall,
            "median_wall_time_s": warm_wall_median,
            "python_overhead_s": best_total - best_wall,
            "ns_per_step": ns_step,
            "ns_per_node_step": ns_step / n,
            "kernel_ns_per_step": ns_step_kernel,
            "short_call_10_steps_s": short_total,
            "short_call_10_steps_wall_time_s": short_wall,
            "final_state": r.last_state[:, 0].tolist(),
        },
        "cache_load_subprocess": cached,
        "cold_compile": cold,
        "numpy": {
            "steps_timed": nn,
            "measured_s": numpy_measured,
            "ns_per_step": numpy_per_step * 1e9,
            "ns_per_node_step": numpy_per_step * 1e9 / n,
            "time_for_steps_s": numpy_extrap,
            "extrapolated": extrapolated,
            "variant": "edge-list (bincount)",
            "dense_variant_steps_timed": nd,
            "dense_variant_ns_per_step": dense_per_step * 1e9,
        },
        "agreement": {
            "steps": cs, "max_abs_diff": max_abs_diff,
            "max_abs_diff_dense_variant": max_abs_diff_dense, "tol": AGREE_TOL, "ok": agree,
            "sidt": x_sidt.tolist(), "numpy": x_np.tolist(), "numpy_dense": x_dense.tolist(),
        },
        "speedup_numpy_over_sidt": speedup,
        # what benchmarks/run.py puts in its summary table: [label, value, unit]
        "headline": [
            ["sidt, 10^6 steps (best warm)", best_total, "s"],
            ["sidt kernel wall_time (best)", best_wall, "s"],
            ["sidt first call (10^6 steps)", first_total, "s"],
            *([["first call, new process, cached kernel", cached["first_call_s"], "s"]]
              if "error" not in cached else []),
            *([["first call, new process, cold compile", cold["first_call_s"], "s"]]
              if cold and "error" not in cold else []),
            ["sidt per step", ns_step, "ns"],
            ["sidt per node-step", ns_step / n, "ns"],
            ["numpy, 10^6 steps" + (" (extrapolated)" if extrapolated else ""), numpy_extrap, "s"],
            ["numpy per step", numpy_per_step * 1e9, "ns"],
            ["speedup numpy / sidt", speedup, "x"],
            ["agreement max |diff|", max(max_abs_diff, max_abs_diff_dense), ""],
        ],
        "targets": [
            {"name": f"sidt 10^6 steps after compilation < {TARGET_SECONDS} s",
             "value": best_total, "threshold": TARGET_SECONDS, "pass": bool(best_total < TARGET_SECONDS)},
            {"name": f"speedup numpy/sidt >= {TARGET_SPEEDUP:g}x",
             "value": speedup, "threshold": TARGET_SPEEDUP, "pass": bool(speedup >= TARGET_SPEEDUP)},
            {"name": f"numpy and sidt agree to {AGREE_TOL:g} ({cs} steps)",
             "value": max(max_abs_diff, max_abs_diff_dense), "threshold": AGREE_TOL, "pass": agree},
        ],
    }

    # ---------------------------------------------------------------- report
    ext = f"extrapolated from {nn:,} steps" if extrapolated else "measured in full"
    rows = [
        ("workload", f"{SCENARIO}, n = {n}, Euler dt = {DT:g}, delay = {DELAY} "
                     f"({res['workload']['delay_steps']} steps), {nsteps:,} steps"),
        ("import sidt", fmt_s(import_s)),
        ("sidt first call (10^6 steps)", f"{fmt_s(first_total)}  (kernel cache "
                                        f"{'present' if cache_before else 'absent'} before; "
                                        f"load/compile cost ~ {fmt_s(max(first_overhead, 0.0))})"),
    ]
    if "error" in cached:
        rows.append(("cache load (new process)", f"failed: {cached['error']}"))
    else:
        rows.append(("cache load (new process)", f"{fmt_s(cached['first_call_s'])} first 10-step call "
                                                 f"with the on-disk cache (+ {fmt_s(cached['import_s'])} import)"))
    if cold is not None:
        if "error" in cold:
            rows.append(("cold compile (fresh cache)", f"failed: {cold['error']}"))
        else:
            rows.append(("cold compile (fresh cache)",
                         f"{fmt_s(cold['first_call_s'])} first call in a new process "
                         f"(+ {fmt_s(cold['import_s'])} import)"))
    rows += [
        (f"sidt 10^6 steps, best of {args.repeats}", f"{fmt_s(best_total)}  (kernel wall_time "
                                                     f"{fmt_s(best_wall)}; all: "
                                                     + ", ".join(f"{t:.3f}" for t in totals) + " s)"),
        ("sidt per step / node-step", f"{ns_step:.0f} ns / {ns_step / n:.0f} ns"),
        ("sidt call overhead (10 steps)", f"{fmt_s(short_total)} (kernel {fmt_s(short_wall)})"),
        ("numpy loop measured", f"{fmt_s(numpy_measured)} for {nn:,} steps (edge-list variant)"),
        ("numpy loop, 10^6 steps", f"{fmt_s(numpy_extrap)}  ({ext})"),
        ("numpy per step / node-step", f"{numpy_per_step * 1e9:.0f} ns / {numpy_per_step * 1e9 / n:.0f} ns"
                                       f"  (edge-list; dense variant {dense_per_step * 1e9:.0f} ns/step)"),
        ("speedup numpy / sidt", f"{speedup:.1f}x"),
        (f"agreement after {cs} steps", f"max |x_numpy - x_sidt| = {max_abs_diff:.2e} "
                                        f"(dense variant {max_abs_diff_dense:.2e})"),
    ]
    w = max(len(k) for k, _ in rows)
    print("bench_core: sidt compiled kernel vs numpy-per-step loop")
    for k, v in rows:
        print(f"  {k:<{w}}  {v}")
    for t in res["targets"]:
        print(f"  {'PASS' if t['pass'] else 'FAIL'}  {t['name']}  (measured {t['value']:.4g})")
    if extrapolated:
        print(f"  note: the numpy time for {nsteps:,} steps is extrapolated linearly from {nn:,} "
              f"timed steps (use --numpy-steps {nsteps} to run it in full)")

    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"  wrote {args.json}")
    return res


if __name__ == "__main__":
    main()

"""Scaling to large rings: cost per node-step against a bandwidth/flop lower bound, and
peak memory against the delay-buffer size.

Workload: ring networks (``sidt.topologies.ring(n)``, each node linked to i +- 1, unit
weights) with n = 10^3, 10^4, 10^5, 10^6 (``--max-n``); plant f = x^2, g = 1
(``sidt.plants.paper``); costs phi_i = x^2 + c_i x with c_i ~ U[1, 5] (seed 0); initial
history constant, the pattern [-5, -2.5, 0, 2.5, 5] repeated around the ring; SIDT gains of
the paper (theta 0.1, eps 11, k0 0.1), sign switch; d = 0.05; dt = 1e-3; t in [0, 20]
(20 000 steps) unless that exceeds ``--budget`` node-steps (default 3e9: n = 10^3 ... 10^5
run all 20 000 steps, 10^6 3000), in which case fewer steps are run (at least 100;
``--steps`` forces a count for every n); the general kernel's comparison cases at the
largest n take at most 5e8 (``GENERAL_BUDGET``: 500 steps at 10^6, 17-113 ns per
node-step); Euler and RK4.  ``--full-run`` adds the issue's
whole workload at n = 10^6 (20 000 steps, each method, default mode, one call).  Best of ``--repeats`` simulate
calls per case (2): the shared machine's noise is large (the same case has measured 24 and
256 ns per node-step in two runs a minute apart).  Only the first
and last states are saved and the final window is 10 steps, so saving and metrics cost
nothing measurable.  Cost per node-step = kernel ``Result.wall_time / (n * steps)``.

The kernel call has a fixed cost besides its steps: at n = 10^6 (fused kernel) about
0.2-0.3 s for Euler and 0.35-0.55 s for RK4 (2 threads / 1 thread), mostly the first touch
of the ring buffer's pages (53 slots x 8 MB, twice that for RK4's derivatives; ~1.7 us per
4 KiB page fault on this VM).  Each case measures it with a one-step call of the same problem (``setup_s``,
best of 2) and also prints the marginal cost ``(wall - setup) / (n (steps - 1))``.  The
targets are judged on the whole call, so its length must represent the issue's workload
(20 000 steps, where the fixed cost is ~1 %): with 100 steps at 10^6 the fixed cost was
~25-30 % of the call; with 500 steps it was ~5 % while the step cost 5-12 ns, and ~20 %
once the stencil copies and their effort lanes brought Euler to ~1.7 ns on two threads,
hence 3000 steps (~5 % again).

Each (n, method) case runs in its own subprocess, so its peak RSS is its own: the child
records ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` and ``VmHWM`` of /proc/self/status
and uses the smaller (on Linux ru_maxrss can carry the parent's peak across fork + exec;
VmHWM is the peak of the process image itself).  The machine figures run in a subprocess
too, so this parent stays small.  The child first imports sidt and runs a 5-node warm-up
(kernel cache load) and records that peak as its baseline, then builds the problem and
simulates.  For n > 1e4 (and for RK4) the optimum x* = -sum c / (2 n) is supplied in
closed form: sidt's ``find_optimum`` runs one scipy BFGS per node and a 20001-point scan
(O(n) Python-level work, about 5 s at n = 1e4 and 40 s at 1e5 here; its time at n <= 1e4
is reported as ``optimum_s``); the optimum only feeds the final-window metrics.

Machine figures, measured in the same run (single thread, arrays of ``--stream-mb`` MB,
far larger than the 32 MB L3; best of 5):

* ``numpy copy`` (``np.copyto``), ``numba copy`` and ``numba triad`` (a = b + s c): bytes
  counted STREAM-style (copy 16 B/element, triad 24 B/element; stores count 8 B, no
  write-allocate).  The bound uses the best of the three.
* ``numba FMA``: a vectorisable loop doing 16 dependent FMAs per element on an L1-resident
  array; FMA = 2 flops.
* the same triad and FMA loops with ``prange`` on all numba threads.

Threads: each case runs ``sidt.simulate`` with the benchmark's default ``parallel`` mode
(or ``--parallel``): ``"nodes"`` (node blocks on all numba threads, opt-in in sidt) for
n >= 20 000, ``"members"`` (one thread for a single problem; sidt's ``auto``) below.  Where
node loops run on several threads the bound uses the all-thread bandwidth and flop rate,
otherwise the single-thread ones.  At the largest n such
cases are run a second time with ``parallel="serial"`` for comparison.  The targets are
judged on the default mode.

Kernels: every case runs ``sidt.simulate(kernel=...)`` with ``--kernel`` (default ``auto``:
the fused kernel of ``sidt.engine.fused`` for this workload); at the largest n the default
case is repeated with ``kernel="general"`` (default mode and serial), so both kernels are
measured in the same run.  A target checks that the default multi-thread run at n = 10^6
is >= 1.6x faster than the same kernel on one thread.

Lower bound per node-step (``bytes / bandwidth`` vs ``flops / flop rate``, the larger of
the two; a roofline).  It is for sidt's algorithm and data layout, assuming one fused pass
over the nodes per step in which every array element the step needs is moved once between
DRAM and the core (n = 10^6: every array is 8 MB or more, and the ring buffer 400+ MB, so
nothing is reused from cache between steps).  Counting, for m = 1, degree deg = 2:

* network (CSR, int64 indptr/indices, float64 weights): 8 + deg * 16 = 40 B;
* per-node parameters as sidt stores them: cost row (code, a, c, b) 32 B, plant row
  (code, coefficient) 16 B;
* Euler: delayed state x(t - d) from the ring 8 B, current state read 8 B, new state
  written to the ring 8 B: total 112 B;
* RK4 (delay on the grid; stages at c = 0, 1/2, 1, so the feedback is needed at t - d,
  t - d + h/2, t - d + h, the middle one by cubic Hermite from the stored x and x' at the
  two ends): ring x and x' at both ends 32 B, current state 8 B, new state 8 B, x' of the
  step (kept for later interpolation) 8 B: total 144 B (the feedback at t - d can be
  recomputed from data the pass already reads, so no carried array is counted);
* the same steps in sidt's *stencil copies* (``layout = "stencil"``: nodes whose CSR row
  is i + offsets, here every node but the two where the ring wraps, with the paper's plant
  and quadratic costs of uniform coefficient and quadratic weight): no indptr or indices
  and no parameter rows are read, only the edge weights 16 B and one linear cost term 8 B
  per node: Euler 48 B, RK4 80 B.  Each case records the layout it ran
  (``data_layout``), and its bound is that layout's; a bound for the CSR layout would be
  no bound for these runs (they are faster than it);
* flops (+ - * / each 1; abs, sign, compares 0): one feedback evaluation 21 (gradient 3,
  per edge 7, subtract f(y) and divide by g 4); Euler 27 (feedback, drift 4, update 2);
  RK4 79 (2 feedback evaluations, the third reused from the previous step, Hermite 7,
  stages 22, combination 8).

This streaming bound (the issue's: every byte of a step moved once) assumes nothing stays in
cache between steps.  At 10^6 nodes that is not quite so: a step's stencil data is 48 MB
(Euler) and the machine's L3 32 MB, so part of the current state, the weights and the
linear terms can be reused, and a run can come out *below* the bound (Euler did in
session 9: 0.84x).  The *strict* bound is also printed: only the bytes no cache can keep
(``dram_min_bytes``: the delayed state read and the new state written, 16 B for Euler;
x and x' each read and written once, 32 B for RK4) against the same bandwidth, or the
flops.  The target is judged on the streaming bound, as the issue states it; the strict
ratio says how far the run is from what the hardware could allow.

Memory estimate: the delay buffer sidt allocates, (d/dt + 3) n m 8 bytes of states (sidt's
ring has d/dt + 3 slots; the fused kernel's RK4 ring d/dt + 2 + min(TILE_STEPS, d/dt - 1)
for its step tiles, ``sidt.engine.fused.ring_slots``: 60 at d/dt = 50), times 2 for RK4,
which also stores derivatives.  The peak above the baseline is also divided by the issue's
own formula, (d/dt + 1) n m 8 bytes (times 2 for RK4), and printed with the targets
(``vs_issue_formula``).
Two ratios are printed: the raw process peak / estimate (interpreter, numpy, scipy, numba
and the loaded kernels included), and the peak above the child's baseline (its resident
memory after ``import sidt`` and the 5-node warm-up, not the warm-up's peak, so transient
warm-up memory is not subtracted) / estimate: the memory of building the problem
(network, parameters, history) and running it.  The memory target is judged on the second:
the baseline (~210 MiB here) does not grow with n, and at the issue's d/dt = 50 it is half
the buffer, so no Python + numba process could meet 1.5x counting it (peak <= 1.5 x 404 MiB
= 606 MiB leaves 202 MiB next to the buffer for everything else).  Memory rows: at the
largest n each method runs once more with a longer delay (``--memory-delays``, default
0.2: 203 slots; not with ``--quick``), where the buffer outweighs the baseline and the raw
ratio shows it.

Targets (from the issue): at n = 10^6, cost per node-step within 1.5x of the bound, and peak
RSS above the baseline within 1.5x of the delay-buffer estimate (each method).

Run ``python benchmarks/bench_scale.py [--json PATH] [--max-n N] [--steps S] [--quick]``
or ``python benchmarks/run.py``.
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

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_scale.json"

NS = (10**3, 10**4, 10**5, 10**6)
METHODS = ("euler", "rk4")
DELAY = 0.05
DT = 1e-3
T_END = 20.0
WINDOW_STEPS = 10
PATTERN = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
THETA, EPS, K0 = 0.1, 11.0, 0.1
SEED = 0
TARGET_BOUND = 1.5
TARGET_RSS = 1.5
TARGET_PAR = 1.6   # the 2-core run at n = 1e6 against the 1-core run
NODES_MIN = 20_000  # from this n on the default cases run parallel="nodes"
BUDGET = 3e9          # node-steps per case (the largest n: 3000 steps)
GENERAL_BUDGET = 5e8  # ... for the general kernel's comparison cases (17-113 ns per node-step)

# ---------------------------------------------------------------- cost model (see docstring)
DEG = 2


def model(method: str, deg: int = DEG, layout: str = "csr") -> dict:
    """Bytes and flops per node-step of an ideal fused step (m = 1; see the docstring) for
    the data the run reads: ``"csr"`` (CSR rows, the per-node parameter rows) or
    ``"stencil"`` (sidt's stencil copies: neighbours by offset, the edge weights, one
    linear cost term per node, the uniform quadratic weight and plant coefficient as
    scalars)."""
    fb = 3 + 7 * deg + 4                   # one feedback evaluation
    if method == "euler":
        state = {"delayed x (ring)": 8, "x read": 8, "x_new write (ring)": 8}
        flops, evals = fb + 4 + 2, 1
    else:
        state = {"ring x at ka, ka+1": 16, "ring x' at ka, ka+1": 16, "x read": 8,
                 "x_new write (ring)": 8, "x' write (ring)": 8}
        flops, evals = 2 * fb + 7 + 22 + 8, 2
    if layout == "stencil":
        items = {"edge weights": 8 * deg, "linear cost term": 8, **state}
    else:
        items = {"CSR indptr + indices + weights": 8 + 16 * deg, "cost row + plant row": 32 + 16,
                 **state}
    # the bytes no cache can keep between steps: a value is read d / dt steps after it was
    # written, and the ring ((d/dt + 3) n 8 B, 400+ MB at 10^6) fits in no cache; the rest
    # (current state, weights, linear terms: 32 B, 32 MB at 10^6) may partly stay in L3
    dram_min = 16 if method == "euler" else 32
    return {"bytes": sum(items.values()), "bytes_items": items, "flops": flops,
            "feedback_evaluations": evals, "layout": layout, "dram_min_bytes": dram_min}


def data_layout(sidt, p, kernel: str) -> str:
    """``"stencil"`` when the fused kernel runs (nearly) every node of ``p`` in its stencil
    copies (``sidt.engine.fused.stencil_runs``; the paper's plant and quadratic costs with
    uniform coefficient and quadratic weight), else ``"csr"``."""
    try:
        from sidt.engine import fused as KF
        runs = KF.stencil_runs
    except (ImportError, AttributeError):
        return "csr"
    if kernel == "general" or p.plant.params[0, 0] != 0 or p.costs.params[0, 0] != 0:
        return "csr"
    pp, cp = p.plant.params, p.costs.params
    if np.any(pp[:, 1] != pp[0, 1]) or np.any(cp[:, 1] != cp[0, 1]):
        return "csr"
    net = p.network
    _, _, lo, hi = runs(net.indptr, net.indices, net.weights, int(KF.block_size(net.n)))
    return "stencil" if int((hi - lo).sum()) >= 0.99 * net.n else "csr"


def buffer_estimate(n: int, method: str, m: int = 1, delay: float = DELAY,
                    slots: int | None = None) -> float:
    """The delay buffer sidt allocates: ``slots`` (the child's ``ring_slots``; else
    d/dt + 3) x n x m x 8 B, twice for RK4 (derivatives)."""
    slots = round(delay / DT) + 3 if slots is None else slots
    return slots * n * m * 8 * (2 if method == "rk4" else 1)


def issue_buffer_estimate(n: int, method: str, m: int = 1, delay: float = DELAY) -> float:
    """The issue's formula, (d/dt + 1) x n x m floats, twice for RK4 (derivatives)."""
    return (round(delay / DT) + 1) * n * m * 8 * (2 if method == "rk4" else 1)


def add_memory_ratios(case: dict, n: int, method: str, delay: float) -> None:
    """The buffer estimate and both memory ratios of a finished case, in place: the raw
    process peak over the estimate, and the peak above the child's resident memory after
    the warm-up (not the warm-up's peak: transient warm-up memory is not subtracted)."""
    est = buffer_estimate(n, method, delay=delay, slots=case.get("ring_slots"))
    case["buffer_estimate_bytes"] = est
    case["rss_above_baseline_vs_issue_formula"] = (
        (case["rss_peak_bytes"] - case["rss_baseline_bytes"])
        / issue_buffer_estimate(n, method, delay=delay))
    case["rss_ratio"] = case["rss_peak_bytes"] / est
    case["rss_above_baseline_ratio"] = (case["rss_peak_bytes"] - case["rss_baseline_bytes"]) / est


# ---------------------------------------------------------------- machine figures
def machine_figures(mb: int, repeats: int = 5) -> dict:
    import numba as nb

    @nb.njit(cache=False)
    def nb_copy(a, b):
        for i in range(a.size):
            a[i] = b[i]

    @nb.njit(cache=False)
    def nb_triad(a, b, c, s):
        for i in range(a.size):
            a[i] = b[i] + s * c[i]

    @nb.njit(cache=False, fastmath=True)
    def nb_fma(x, reps, p, q):
        for _ in range(reps):
            for i in range(x.size):
                v = x[i]
                for _k in range(16):
                    v = v * p + q
                x[i] = v

    @nb.njit(cache=False, parallel=True)
    def nb_triad_par(a, b, c, s):
        for i in nb.prange(a.size):
            a[i] = b[i] + s * c[i]

    @nb.njit(cache=False, parallel=True, fastmath=True)
    def nb_fma_par(x, reps, p, q):  # x: (threads, len), one row per thread
        for t in nb.prange(x.shape[0]):
            for _ in range(reps):
                for i in range(x.shape[1]):
                    v = x[t, i]
                    for _k in range(16):
                        v = v * p + q
                    x[t, i] = v

    n = mb * 2**20 // 8
    a = np.zeros(n)
    b = np.ones(n)
    c = np.full(n, 2.0)
    nb_copy(a[:8], b[:8])
    nb_triad(a[:8], b[:8], c[:8], 3.0)
    small = np.ones(2048)
    nb_fma(small, 1, 0.999999, 1e-6)
    threads = nb.get_num_threads()
    smallp = np.ones((threads, 2048))
    nb_triad_par(a[:8], b[:8], c[:8], 3.0)
    nb_fma_par(smallp, 1, 0.999999, 1e-6)

    def best(fn):
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return min(ts)

    t_np = best(lambda: np.copyto(a, b))
    t_nbc = best(lambda: nb_copy(a, b))
    t_tri = best(lambda: nb_triad(a, b, c, 3.0))
    reps = 20000
    t_fma = best(lambda: nb_fma(small, reps, 0.999999, 1e-6))
    t_tri_p = best(lambda: nb_triad_par(a, b, c, 3.0))
    t_fma_p = best(lambda: nb_fma_par(smallp, reps, 0.999999, 1e-6))
    res = {
        "array_mb": mb,
        "threads": threads,
        "parallel_triad_GBps": 24 * n / t_tri_p / 1e9,
        "parallel_fma_GFlops": 2 * 16 * smallp.size * reps / t_fma_p / 1e9,
        "numpy_copy_GBps": 16 * n / t_np / 1e9,
        "numba_copy_GBps": 16 * n / t_nbc / 1e9,
        "numba_triad_GBps": 24 * n / t_tri / 1e9,
        "numba_fma_GFlops": 2 * 16 * small.size * reps / t_fma / 1e9,
    }
    res["bandwidth_GBps"] = max(res["numpy_copy_GBps"], res["numba_copy_GBps"], res["numba_triad_GBps"])
    return res


# ---------------------------------------------------------------- one case (child process)
def _rss_now() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _rss_peak() -> int:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux


def _vm_hwm() -> int | None:
    """Peak RSS of this process image (/proc/self/status VmHWM): unlike ru_maxrss it does
    not include the parent's peak inherited through fork + exec."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def closed_form_optimum(sidt, costs, c):
    """x* of sum_i (x^2 + c_i x): -sum c / (2 n).  sidt's own ``find_optimum`` runs one
    scipy BFGS per node plus a 20001-point scan of Phi (about 5 s at n = 1e4 and 40 s at
    1e5 here), so for n > 1e4 the benchmark supplies the optimum (it only feeds the
    final-window metrics, not the dynamics)."""
    from sidt.analysis.optimum import Optimum

    n = c.size
    z = -np.sum(c) / (2.0 * n)
    return Optimum(x_star=np.array([z]), phi_star=float(n * z * z + np.sum(c) * z),
                   minima=[np.array([z])], method="closed form (benchmark)")


def build_problem(sidt, n: int, method: str, steps: int, delay: float = DELAY):
    try:
        from sidt.topologies import ring
    except ImportError:
        ring = None
    if ring is not None:
        net = ring(n)
    else:  # fallback while sidt.topologies is not there
        import scipy.sparse as sp

        i = np.arange(n)
        rows = np.concatenate([i, i])
        cols = np.concatenate([(i + 1) % n, (i - 1) % n])
        net = sidt.Network.from_adjacency(sp.csr_matrix((np.ones(2 * n), (rows, cols)), shape=(n, n)))
    rng = np.random.default_rng(SEED)
    c = rng.uniform(1.0, 5.0, n)
    costs = sidt.costs.quadratic_scalar(n, 1.0, c, 0.0)
    hist = np.resize(PATTERN, n)
    t_end = steps * DT
    p = sidt.Problem(net, sidt.plants.paper(n), costs,
                     controller=sidt.SIDT(THETA, EPS, K0, "sign", 0.05), delay=delay,
                     history=hist, t_end=t_end, final_window=min(WINDOW_STEPS, steps) * DT,
                     solver=sidt.SolverOptions(method, DT, t_end))
    return p, c


def parallel_mode(sidt, n: int, requested: str | None) -> tuple[dict, str, int]:
    """(extra simulate kwargs, effective mode, threads used) for a single problem of n nodes."""
    import inspect

    import numba

    if "parallel" not in inspect.signature(sidt.simulate).parameters:
        return {}, "serial (no parallel option)", 1
    mode = requested or "auto"
    if mode == "auto":
        # the benchmark's choice: sidt's own auto keeps one problem on one thread
        mode = "nodes" if n >= NODES_MIN else "members"
    threads = numba.get_num_threads() if mode == "nodes" else 1   # members: B = 1, one thread
    return {"parallel": mode}, mode, threads


def _ring_slots(kernel: str, K: int, rk4: bool, layout: str) -> int:
    """Slots of the ring the run allocates: the fused kernel's on the stencil layout (its
    RK4 step tiles keep more, ``sidt.engine.fused.ring_slots``), else K + 3."""
    import importlib

    try:
        slots = importlib.import_module("sidt.engine.fused").ring_slots
    except (ImportError, AttributeError):
        return K + 3
    return int(slots(K, rk4)) if kernel in ("auto", "fast") and layout == "stencil" else K + 3


def run_case(n: int, method: str, steps: int, repeats: int = 1, parallel: str | None = None,
             kernel: str = "auto", delay: float = DELAY) -> dict:
    t0 = time.perf_counter()
    import inspect

    import sidt

    kw, mode, threads = parallel_mode(sidt, n, parallel)
    if "kernel" in inspect.signature(sidt.simulate).parameters:
        kw["kernel"] = kernel   # "auto": the fused kernel where it applies (this workload)
    else:
        kernel = "general (no kernel option)"
    warm, _ = build_problem(sidt, 5, method, 100)
    sidt.simulate(warm, save_every=100, **kw)   # same compiled entry as the measured call
    warm_s = time.perf_counter() - t0
    rss_base_peak, rss_base_now, hwm_base = _rss_peak(), _rss_now(), _vm_hwm()
    t0 = time.perf_counter()
    p, c = build_problem(sidt, n, method, steps, delay)
    build_s = time.perf_counter() - t0
    layout = data_layout(sidt, p, kernel)
    t0 = time.perf_counter()
    if n <= 10**4 and method == "euler":
        _ = p.optimum
        optimum_how = "sidt find_optimum"
    else:
        p.__dict__["optimum"] = closed_form_optimum(sidt, p.costs, c)
        optimum_how = "closed form"
    optimum_s = time.perf_counter() - t0
    rss_built = _rss_now()
    walls, totals = [], []
    for _ in range(repeats):
        r = None  # the peak is one run's: the previous repeat's result is not kept alive
        t0 = time.perf_counter()
        r = sidt.simulate(p, method=method, dt=DT, save_every=steps, **kw)
        totals.append(time.perf_counter() - t0)
        walls.append(r.wall_time)
    peak = _rss_peak()
    hwm = _vm_hwm()
    x = r.last_state
    success, status = bool(r.success), str(r.status)
    del r
    # the call's fixed cost: a one-step run of the same problem (after the peak is taken)
    one = p.with_(t_end=DT, final_window=DT)
    setup = min(sidt.simulate(one, method=method, dt=DT, save_every=1, **kw).wall_time
                for _ in range(2))
    del one
    wall = min(walls)
    marginal = (wall - setup) / (n * (steps - 1)) * 1e9 if steps > 1 else float("nan")
    try:  # sidt's own estimate of what the run allocates, where this sidt has one
        est = sys.modules[sidt.simulate.__module__].memory_estimate(
            1, n, 1, int(round(delay / DT)), method == "rk4", 1, 2)
        sidt_est = int(est["total"])
    except Exception:  # noqa: BLE001 - absent or another signature
        sidt_est = None
    return {
        "n": n, "method": method, "steps": steps, "delay": delay, "success": success,
        "kernel": kernel, "layout": layout,
        "parallel_mode": mode, "threads": threads,
        "status": status, "wall_time_s": wall, "simulate_s": min(totals),
        "setup_s": setup, "marginal_ns_per_node_step": marginal,
        "wall_times_s": walls,
        "build_s": build_s, "import_warmup_s": warm_s, "optimum_s": optimum_s,
        "optimum_how": optimum_how,
        "ns_per_node_step": wall / (n * steps) * 1e9,
        "rss_baseline_peak_bytes": rss_base_peak, "rss_baseline_bytes": rss_base_now,
        "rss_after_build_bytes": rss_built, "ru_maxrss_bytes": peak,
        "vm_hwm_baseline_bytes": hwm_base, "vm_hwm_bytes": hwm,
        # the peak of this process image; ru_maxrss may include the parent's inherited peak
        "rss_peak_bytes": min(peak, hwm) if hwm else peak,
        "final_mean": float(np.mean(x)), "final_spread": float(np.ptp(x)),
        "sidt_memory_estimate_bytes": sidt_est,
        "ring_slots": _ring_slots(kernel, round(delay / DT), method == "rk4", layout),
    }


def spawn_case(n: int, method: str, steps: int, repeats: int, parallel: str | None,
               timeout: float, kernel: str = "auto", delay: float = DELAY) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--case", str(n), method, str(steps),
           "--repeats", str(repeats), "--kernel", kernel, "--delay", repr(delay)] + (
               ["--parallel", parallel] if parallel else [])
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"n": n, "method": method, "steps": steps, "error": f"timed out after {timeout:g} s"}
    if out.returncode != 0:
        tail = (out.stderr.strip().splitlines() or ["failed"])[-1]
        return {"n": n, "method": method, "steps": steps, "error": tail}
    return json.loads(out.stdout.strip().splitlines()[-1])


def spawn_machine(mb: int) -> dict:
    """Machine figures in a child, so this process stays small (a child's ru_maxrss starts
    from its parent's peak)."""
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--machine",
                          "--stream-mb", str(mb)], capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        raise SystemExit(f"machine figures failed: {out.stderr.strip()[-500:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--max-n", type=float, default=None, help="largest n (default 1e6)")
    ap.add_argument("--steps", type=int, default=None, help="steps for every case (default: "
                    "20000, or budget / n if smaller)")
    ap.add_argument("--budget", type=float, default=None, help="node-steps per case (default 3e9; "
                    "at least 100 steps are run)")
    ap.add_argument("--full-run", action="store_true", help="also run n = 1e6 for all 20000 steps "
                    "(each method, default mode, one call; ~25 + 65 s here)")
    ap.add_argument("--stream-mb", type=int, default=256, help="array size of the bandwidth test")
    ap.add_argument("--repeats", type=int, default=None, help="timed simulate calls per case, best "
                    "kept (default 2; 1 with --quick)")
    ap.add_argument("--quick", action="store_true", help="budget 2e7 node-steps per case, 1 repeat, "
                    "no serial comparison")
    ap.add_argument("--parallel", default=None, help="sidt.simulate(parallel=...) for every case "
                    "(default: nodes for n >= 20000, else sidt's auto)")
    ap.add_argument("--kernel", default="auto", help="sidt.simulate(kernel=...) for every case "
                    "(default auto: the fused kernel; at the largest n the general kernel is run "
                    "too, for comparison)")
    ap.add_argument("--memory-delays", default="0.2", help="comma-separated longer delays run at "
                    "the largest n for the memory rows (default 0.2; '' for none; none with --quick)")
    ap.add_argument("--delay", type=float, default=DELAY, help=argparse.SUPPRESS)
    ap.add_argument("--case", nargs=3, metavar=("N", "METHOD", "STEPS"), help=argparse.SUPPRESS)
    ap.add_argument("--machine", action="store_true", help=argparse.SUPPRESS)
    args, _unknown = ap.parse_known_args(argv)
    if args.machine:
        res = machine_figures(args.stream_mb)
        print(json.dumps(res))
        return res
    if args.case:
        res = run_case(int(args.case[0]), args.case[1], int(args.case[2]), args.repeats or 1,
                       args.parallel, args.kernel, args.delay)
        print(json.dumps(res))
        return res

    t_start = time.perf_counter()
    max_n = int(args.max_n) if args.max_n else NS[-1]
    budget = args.budget or (2e7 if args.quick else BUDGET)
    full = int(round(T_END / DT))
    ns = [n for n in NS if n <= max_n]

    mach_before = spawn_machine(args.stream_mb)
    cases = []
    for n in ns:
        steps = args.steps or max(100, min(full, int(budget // n)))
        for method in METHODS:
            reps = args.repeats or (1 if args.quick else 2)
            todo = [(args.parallel, args.kernel)]
            while todo:
                par, kern = todo.pop(0)
                st = steps
                if kern == "general" and kern != args.kernel and not args.steps:
                    st = max(100, min(steps, int(GENERAL_BUDGET // n)))
                c = spawn_case(n, method, st, reps, par, timeout=900, kernel=kern)
                c["default_mode"] = par is None and kern == args.kernel
                if "error" not in c:
                    add_memory_ratios(c, n, method, DELAY)
                    if c["default_mode"] and n == ns[-1] and not args.quick:
                        if c.get("threads", 1) > 1:
                            todo.append(("serial", kern))  # the same case on one thread
                        if kern != "general":
                            todo.append((None, "general"))  # the general kernel, same mode
                            if c.get("threads", 1) > 1:
                                todo.append(("serial", "general"))
                cases.append(c)
                print(f"  ran n={n:<8} {method:<5} steps={st:<6} {kern:<7} "
                      + (f"{c.get('parallel_mode')}, {c['ns_per_node_step']:.1f} ns/node-step"
                         if "error" not in c else c["error"]), flush=True)
    # memory rows: the largest n with a longer delay, so the buffer outweighs the process's
    # fixed baseline (interpreter, libraries, compiled kernels)
    mem_delays = [] if args.quick else [float(v) for v in args.memory_delays.split(",") if v.strip()]
    for delay in mem_delays:
        steps = args.steps or 100
        for method in METHODS:
            c = spawn_case(ns[-1], method, steps, 1, args.parallel, timeout=900,
                           kernel=args.kernel, delay=delay)
            c["default_mode"] = False
            c["memory_row"] = True
            if "error" not in c:
                add_memory_ratios(c, ns[-1], method, delay)
            cases.append(c)
            print(f"  ran n={ns[-1]:<8} {method:<5} steps={steps:<6} d = {delay:g} (memory row)",
                  flush=True)
    # the issue's whole workload at the largest n: 20 000 steps must finish on this machine
    full_cases = []
    if args.full_run:
        for method in METHODS:
            c = spawn_case(ns[-1], method, full, 1, args.parallel, timeout=3600, kernel=args.kernel)
            c["default_mode"] = False
            c["full_run"] = True
            if "error" not in c:
                add_memory_ratios(c, ns[-1], method, DELAY)
            full_cases.append(c)
            print(f"  ran n={ns[-1]:<8} {method:<5} steps={full:<6} (full run) "
                  + (f"{c['wall_time_s']:.1f} s, {c['ns_per_node_step']:.1f} ns/node-step, "
                     f"{c['status']}" if "error" not in c else c["error"]), flush=True)
    cases += full_cases
    mach_after = spawn_machine(args.stream_mb)
    bw = max(mach_before["bandwidth_GBps"], mach_after["bandwidth_GBps"])
    fr = max(mach_before["numba_fma_GFlops"], mach_after["numba_fma_GFlops"])
    bw_p = max(bw, mach_before["parallel_triad_GBps"], mach_after["parallel_triad_GBps"])
    fr_p = max(fr, mach_before["parallel_fma_GFlops"], mach_after["parallel_fma_GFlops"])
    models = {f"{m}/{lay}": model(m, layout=lay) for m in METHODS for lay in ("csr", "stencil")}
    for m, mod in models.items():
        mod["bytes_bound_ns"] = mod["bytes"] / bw
        mod["flops_bound_ns"] = mod["flops"] / fr
        mod["bound_ns"] = max(mod["bytes_bound_ns"], mod["flops_bound_ns"])
        mod["bound_ns_all_threads"] = max(mod["bytes"] / bw_p, mod["flops"] / fr_p)
        mod["strict_bound_ns"] = max(mod["dram_min_bytes"] / bw, mod["flops"] / fr)
        mod["strict_bound_ns_all_threads"] = max(mod["dram_min_bytes"] / bw_p, mod["flops"] / fr_p)
    for c in cases:
        if "error" not in c:
            key = "bound_ns" if c.get("threads", 1) == 1 else "bound_ns_all_threads"
            mod = models[f"{c['method']}/{c.get('layout', 'csr')}"]
            c["bound_ns"] = mod[key]
            c["bound_ratio"] = c["ns_per_node_step"] / c["bound_ns"]
            c["strict_bound_ns"] = mod["strict_" + key]
            c["strict_bound_ratio"] = c["ns_per_node_step"] / c["strict_bound_ns"]

    targets, headline = [], []
    big = max(ns)
    for c in cases:
        if "error" in c or c.get("memory_row") or c.get("full_run"):
            continue
        tag = (f"n={c['n']:g} {c['method']} {c.get('kernel', '')} {c.get('parallel_mode', '')} "
               f"({c.get('threads', 1)} thr)")
        headline.append([f"{tag} per node-step", c["ns_per_node_step"], "ns"])
        if c["n"] == big:
            headline.append([f"{tag} measured/bound", c["bound_ratio"], "x"])
            if c.get("default_mode", True):
                headline.append([f"{tag} peak RSS", c["rss_peak_bytes"] / 2**20, "MiB"])
    for c in cases:
        if c["n"] != 10**6 or "error" in c or not c.get("default_mode", True):
            continue
        targets.append({"name": f"n=1e6 {c['method']}: per node-step within {TARGET_BOUND:g}x of the bound",
                        "value": c["bound_ratio"], "threshold": TARGET_BOUND,
                        "pass": bool(c["bound_ratio"] <= TARGET_BOUND),
                        "strict_bound_ratio": c["strict_bound_ratio"]})
        # judged on the run's own memory: the peak above the child's baseline (import sidt
        # and a 5-node warm-up: ~210 MiB here, the same for every n).  The raw process
        # peak is printed next to it; at d/dt = 50 the baseline alone is half the buffer.
        targets.append({"name": f"n=1e6 {c['method']}: peak RSS above the import/warm-up baseline "
                        f"within {TARGET_RSS:g}x of the delay-buffer estimate",
                        "value": c["rss_above_baseline_ratio"], "threshold": TARGET_RSS,
                        "pass": bool(c["rss_above_baseline_ratio"] <= TARGET_RSS),
                        "raw_process_peak_ratio": c["rss_ratio"],
                        "vs_issue_formula": c["rss_above_baseline_vs_issue_formula"]})
    for c in full_cases:
        targets.append({"name": f"n={ns[-1]:g} {c['method']}: {full} steps finish",
                        "value": c.get("wall_time_s", float("nan")), "threshold": None,
                        "pass": bool("error" not in c and c["success"])})
    # parallel: the default (node-parallel) run against the same kernel on one thread
    for c in cases:
        if c["n"] != 10**6 or "error" in c or not c.get("default_mode", True) or c.get("threads", 1) < 2:
            continue
        one = [d for d in cases if "error" not in d and d["n"] == c["n"] and d["method"] == c["method"]
               and d.get("kernel") == c.get("kernel") and d.get("threads", 1) == 1
               and not d.get("memory_row") and not d.get("full_run")]
        if one:
            sp = one[0]["ns_per_node_step"] / c["ns_per_node_step"]
            c["speedup_vs_1_thread"] = sp
            targets.append({"name": f"n=1e6 {c['method']}: {c['threads']}-thread run >= {TARGET_PAR:g}x "
                            "faster than 1 thread", "value": sp, "threshold": TARGET_PAR,
                            "pass": bool(sp >= TARGET_PAR)})
    res = {
        "benchmark": "scale",
        "workload": {"topology": "ring k=1", "ns": ns, "delay": DELAY, "dt": DT, "t_end_full": T_END,
                     "budget_node_steps": budget, "switch": "sign", "seed": SEED,
                     "delay_steps": int(round(DELAY / DT))},
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "numba": __import__("numba").__version__, "platform": platform.platform(),
                    "cpus": os.cpu_count(), "before": mach_before, "after": mach_after,
                    "bandwidth_used_GBps": bw, "flop_rate_used_GFlops": fr,
                    "bandwidth_all_threads_GBps": bw_p, "flop_rate_all_threads_GFlops": fr_p},
        "model": models, "cases": cases, "headline": headline, "targets": targets,
        "elapsed_s": time.perf_counter() - t_start,
    }

    # ---------------------------------------------------------------- report
    print("bench_scale: ring networks, sign switch, d = 0.05, dt = 1e-3 (kernel wall_time per node-step; "
          "rows marked d = ... are the memory rows)")
    for tag, mf in (("before", mach_before), ("after", mach_after)):
        print(f"  machine ({tag}): numpy copy {mf['numpy_copy_GBps']:.1f} GB/s, numba copy "
              f"{mf['numba_copy_GBps']:.1f} GB/s, numba triad {mf['numba_triad_GBps']:.1f} GB/s, "
              f"numba FMA {mf['numba_fma_GFlops']:.1f} GFlop/s (1 thread); {mf['threads']} threads: "
              f"triad {mf['parallel_triad_GBps']:.1f} GB/s, FMA {mf['parallel_fma_GFlops']:.1f} GFlop/s")
    for m, mod in models.items():
        print(f"  bound {m:<13}: {mod['bytes']} B / {bw:.1f} GB/s = {mod['bytes_bound_ns']:.1f} ns, "
              f"{mod['flops']} flop / {fr:.1f} GFlop/s = {mod['flops_bound_ns']:.2f} ns "
              f"-> {mod['bound_ns']:.1f} ns per node-step (1 thread); all threads "
              f"{mod['bound_ns_all_threads']:.1f} ns; strict ({mod['dram_min_bytes']} B from DRAM) "
              f"{mod['strict_bound_ns']:.2f} / {mod['strict_bound_ns_all_threads']:.2f} ns")
    hdr = (f"  {'n':>8} {'method':<6} {'steps':>6} {'kernel':<7} {'mode':<8} {'thr':>3} {'ns/node-step':>12} {'x bound':>8} {'kernel':>9} "
           f"{'1 step':>7} {'marginal':>8} {'build':>7} {'peak RSS':>9} {'estimate':>9} {'ratio':>6} {'>base':>6} {'sidt est':>9}")
    print(hdr)
    for c in cases:
        if "error" in c:
            print(f"  {c['n']:>8} {c['method']:<6} {c['steps']:>6} error: {c['error']}")
            continue
        if c.get("memory_row"):
            print(f"  {c['n']:>8} {c['method']:<6} {c['steps']:>6} d = {c['delay']:<10g} "
                  f"{c.get('threads', 1):>3} {c['ns_per_node_step']:>12.1f} {'':>8} "
                  f"{c['wall_time_s']:>8.2f}s {c['build_s']:>6.2f}s "
                  f"{c['rss_peak_bytes'] / 2**20:>7.0f}Mi {c['buffer_estimate_bytes'] / 2**20:>7.0f}Mi "
                  f"{c['rss_ratio']:>6.2f} {c['rss_above_baseline_ratio']:>6.3f} "
                  + (f"{c['sidt_memory_estimate_bytes'] / 2**20:>7.0f}Mi"
                     if c.get("sidt_memory_estimate_bytes") else f"{'-':>9}"))
            continue
        print(f"  {c['n']:>8} {c['method']:<6} {c['steps']:>6} {(str(c.get('kernel', ''))[:4] + ('/st' if c.get('layout') == 'stencil' else ''))[:7]:<7} "
              f"{c.get('parallel_mode', '')[:8]:<8} "
              f"{c.get('threads', 1):>3} {c['ns_per_node_step']:>12.1f} "
              f"{c['bound_ratio']:>8.1f} {c['wall_time_s']:>8.2f}s {c.get('setup_s', float('nan')):>6.3f}s "
              f"{c.get('marginal_ns_per_node_step', float('nan')):>8.1f} {c['build_s']:>6.2f}s "
              f"{c['rss_peak_bytes'] / 2**20:>7.0f}Mi {c['buffer_estimate_bytes'] / 2**20:>7.0f}Mi "
              f"{c['rss_ratio']:>6.2f} {c['rss_above_baseline_ratio']:>6.3f} "
              + (f"{c['sidt_memory_estimate_bytes'] / 2**20:>7.0f}Mi" if c.get("sidt_memory_estimate_bytes")
                 else f"{'-':>9}")
              + ("" if c["success"] else f"  status {c['status']}")
              + ("  (full run)" if c.get("full_run") else ""))
    print("  (1 step = the same call for one step: the fixed cost; marginal = (kernel - 1 step) / "
          "(n (steps - 1)) in ns)")
    print("  (ratio = peak RSS / estimate; >base = (peak RSS - RSS after import and warm-up) / estimate; "
          "sidt est = sidt.simulate.memory_estimate total)")
    for t in targets:
        raw = (f"; raw process peak / estimate {t['raw_process_peak_ratio']:.3g}"
               if "raw_process_peak_ratio" in t else "")
        if "vs_issue_formula" in t:
            issue = t["vs_issue_formula"]
            raw += f"; {issue:.3g}x the issue's (d/dt + 1) formula"
        if "strict_bound_ratio" in t:
            raw += f"; {t['strict_bound_ratio']:.3g}x the strict bound"
            if t["value"] < 1.0:
                raw += " (below the bound: part of a step's data came from cache)"
        unit = " s" if t["threshold"] is None else ""
        print(f"  {'PASS' if t['pass'] else 'FAIL'}  {t['name']}  (measured {t['value']:.4g}{unit}{raw})")
    if big < 10**6:
        print("  (targets are at n = 1e6; not run with this --max-n)")
    print(f"  total {res['elapsed_s']:.1f} s")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"  wrote {args.json}")
    return res


if __name__ == "__main__":
    main(sys.argv[1:])

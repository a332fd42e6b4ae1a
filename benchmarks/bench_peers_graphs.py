"""Irregular graphs against solve-dde and jitcdde at matched accuracy, and the cost per edge
slot against a bandwidth/flop bound measured in the same run.

Workload: four seeded graph families at ``--n`` nodes (default 10^4), seeds other than the
tests' (they use 0-11): random geometric in the unit square (mean degree ~23, radius from
the mean degree with the boundary correction, seed 101), Barabasi-Albert (m = 5, mean
degree ~10, hubs of hundreds of edges, seed 102), Erdos-Renyi (mean degree 8 plus a
spanning cycle, ``connect="ring"``: ~10, seed 103) and a 2-D grid (rows x cols, rows =
isqrt(n), 4-neighbour, not periodic) with random symmetric edge weights U[0.5, 1.5] (seed
104).  The paper's plant x' = x^2 + u(t - d), costs x^2 + c_i x with c_i ~ U[1, 5] (seed
0), the SIDT law with theta = 0.1, k0 = 0.1 and eps = 1 (the paper's eps = 11, tuned on 5
nodes, makes the degree-10 ... 23 graphs diverge: a probe at n = 1000 blew up on the
random geometric, Barabasi-Albert and Erdos-Renyi graphs at d = 0.05), and on the
Barabasi-Albert graph theta = eps = 0.05 (its hubs, ~390 edges at 10^4 nodes, sum hundreds
of delayed terms: with theta = 0.1 and eps = 1 both switches blew up there), d = 0.05,
constant history repeating [-5, -2.5, 0, 2.5, 5], t in [0, ``--t-end``] (default 10).  Two
switches: ``sat`` with the smooth boundary layer sigma = 0.5 and the ``sign`` law.  Edge
weights a_ij enter the consensus term only; the switching term is unweighted (as in
``sidt.controllers.sidt``).  A problem whose reference diverges is reported as such, and
neither matched nor run by the peers.

* **Error**: max over t = 0, 0.5, ..., t_end and the nodes of |x - x_ref|.
* **Reference**: sidt RK4 with ``kinks="locate"`` at dt = ``--ref-dt`` (default 1e-4),
  checked against the same at twice the step; that difference must be below 1/4 of every
  error that decides a match (a target per problem).
* **sidt**: plain RK4 at dt = 2.5e-2, 1.25e-2, 1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2.5e-4 and
  RK4 + locate at dt = 1e-2, 6.25e-3, 5e-3, 2.5e-3, 2e-3, 1.25e-3, 1e-3, 5e-4 (the coarse
  rows because solve-dde's errors here are 1e-5 ... 1 at every tolerance), and the
  error-controlled pair ``bs23`` at rtol = atol = 1e-3, 3e-4, 1e-4, ..., 1e-7 (general
  kernel, dt = 1e-2 its output grid), after warm-up
  (``perf_counter`` around ``simulate``), with ``parallel=--parallel`` (default ``auto``:
  ``nodes``, numba's threads over the node blocks, when the network has more than one
  block (n > 4096), else ``serial``: a one-block network gains nothing from the threads,
  and on this shared machine the per-step thread hand-off of ``nodes`` made a 1000-node
  run 20x slower).
* **solve-dde** 1.0.1: RK23 (cubic Hermite past) at rtol = atol = ``--tols`` (default
  1e-3 ... 1e-6), the right-hand side vectorised with numpy over the CSR edge list (both
  directions of each edge, ``np.bincount`` per row), each run spawned in its own process
  with its address space capped (``--peer-mem-gb``, default 80 % of the available memory;
  a run that needs more is reported as not finished), given ``--peer-timeout`` seconds
  (default 1800; a run past it is reported as not finished, and the tighter tolerances
  are then not run).
* **jitcdde** (optional; skipped with the reason when it does not import): each family at
  ``--jit-n`` nodes (default 100; same seeds and mean degrees, capped at n / 3), each
  switch (``sat`` as ``s / Max(sigma, Abs(s))``, ``sign`` as ``sign(s)``), the C backend
  compiled once per problem (compile time reported), adaptive Bogacki-Shampine at atol =
  rtol = ``--jit-tols`` (default 1e-3 ... 1e-6), as ``bench_paper`` runs it, in a spawned
  process given ``--jit-timeout`` seconds (default 900) for its compile and all its runs;
  a problem whose compile or runs do not finish in that time is reported as such.  The
  sidt rows and the reference are re-run at jit-n for its matches.
* **Repeats**, the same rule for every solver: a run is timed ``--repeats`` times (default
  3) and the best taken when its first call took less than ``REPEAT_BELOW_S`` = 20 s, else
  once.
* **Matching** (``bench_peers_ring``'s rule): each finished peer run is matched with the
  fastest sidt run whose error is equal or smaller; ratio = peer seconds / sidt seconds;
  target >= 10x at every matched tolerance, on every graph family and switch.
* **Plateau** (reported, never matched): plain RK4 at dt = d / K, K = 20, 24, 30, 36, 42,
  48, one call each.  If their errors fall slower than first order in dt (the slope of a
  least-squares line through log error against log dt is below 1), the problem has a
  chattering plateau (the error is the chattering's phase at the sampled times, not a
  truncation error) whose floor is their smallest error.  (A rise alone is no plateau:
  the sat corners make a converging RK4's error wobble with the step too, e.g. 2.2e-4,
  1.0e-4, 1.7e-4, ..., 2.8e-5 on the random geometric graph with sat, slope ~2.4; the
  sign law's sample was flat, 0.27-0.31, at n = 1000.)  A peer run with an error at or
  above half that floor is on the plateau and is not matched (a match there would pair
  runs that do not resolve the chattering); nor is a peer run whose error is below 4x the
  reference check (the reference cannot tell it from a more accurate run: with the sign
  law the located reference moves by 0.02-0.09 between dt and 2 dt at n = 1000).  When
  the reference check itself is at or above half the floor (the sign law: no solver
  converges pointwise), every error is on the plateau: the problem is reported, nothing
  is matched, and the peers are not run.
* **Cost per node-step and per edge slot** of every sidt row: seconds / (n steps) and
  seconds / (nnz steps), nnz = 2 |E| the CSR edge slots (a node-step costs mean-degree
  edge slots plus the node's own work).
* **Bound per edge slot** of one RK4 step (the CSR loop ``_block_hg`` of
  ``sidt.engine.fused.csr``, the delay on the grid): two evaluations of the law per step,
  over every edge slot; a slot reads the neighbour index (int64, 8 B) and the weight
  (8 B) in each, the neighbour's delayed state (c = 1/2: cubic Hermite from x and x' at two
  ring slots, 32 B; c = 1: one ring value, 8 B) and its cost row (a, b of the gradient,
  16 B) in each: **104 B**; flops (+ - * / 1 each, abs and compares 0): gradient 3,
  -k0 * 1, theta a_ij 1, eps (|u_i| + |u_j|) 2, the difference 1, the switch and the
  accumulation 5 (sat: a division, two products, two sums; sign: a product, four sums)
  per evaluation, and the Hermite interpolation 7 once: **33**.  Bound = max(104 B /
  bandwidth, 33 flop / flop rate), the machine figures measured in this run (below), with
  all threads where the run used them.  Every byte is counted at DRAM bandwidth as if no
  neighbour value came from cache, so at 10^4 nodes (every array in L2/L3) a run can beat
  it; the *strict* bound counts only the 16 B of index and weight (once per step) and is
  printed too.  The target is judged on the first.
* **Machine figures** (before the first and after the last timed run, the better kept):
  ``numpy copy`` and a numba triad (STREAM counting, no write-allocate) on
  ``--stream-mb`` MB arrays (default 256), and a flop rate from a numba loop of 16 FMAs
  per element over independent elements of an L1-resident array (FMA = 2 flops); one
  thread, and all numba threads (``prange``).
* **10^6 nodes** (``--big-n``): Erdos-Renyi (seed 105) and random geometric (seed 106),
  mean degree ~10 (random geometric: the smallest radius from that mean degree up, in 5 %
  steps, that gives a connected graph; a random geometric graph of mean degree 10 at 10^6
  nodes has ~45 isolated nodes, so its mean degree comes out larger: printed), each switch,
  plain RK4 at dt = 1e-3, ``parallel="nodes"``.  The marginal cost of the steps past t = d
  is (wall(t_end = d + ``--big-t``) - wall(t_end = d)) / (nnz steps), best of
  ``--repeats`` (at most 2) per call, so that neither the call's fixed cost (first touch of
  the ring's pages, the CSR scan) nor the first d / dt steps (delayed times in the
  history) weigh in; the whole-call cost is printed too.  Target: within 2x of the bound
  (with all threads).  The same marginal cost on one thread (one call each) is printed with
  the two-thread scaling: far below 2, another process held a core during the run.

``--quick``: n = 1000, big-n = 10^5, t_end = 1, ref-dt 2e-4, tolerances 1e-3 and 1e-4,
repeats 1, jitcdde at jit-n = 30 on the Erdos-Renyi graph with sat at tol 1e-4 only, 64 MB
machine arrays.  Every option still applies on top (e.g. ``--quick --families rgg``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_peers_graphs.json"
D = 0.05
#: the law's gains; FAMILY_GAINS override them per graph family and ``--gains`` for all
GAINS = {"theta": 0.1, "eps": 1.0, "k0": 0.1, "sigma": 0.5}
#: Barabasi-Albert hubs (degree ~390 at 10^4 nodes) sum hundreds of consensus and switching
#: terms: with theta = 0.1, eps = 1 the delayed loop diverges there (a probe at n = 10^4:
#: sat and sign both blew up), with theta = eps = 0.05 it stays bounded
FAMILY_GAINS = {"ba": {"theta": 0.05, "eps": 0.05}}
FAMILIES = ("rgg", "ba", "er", "grid")
FAMILY_NAMES = {"rgg": "random geometric", "ba": "Barabasi-Albert", "er": "Erdos-Renyi",
                "grid": "weighted 2-D grid"}
SEEDS = {"rgg": 101, "ba": 102, "er": 103, "grid": 104}
BIG_SEEDS = {"er": 105, "rgg": 106}
MEAN_DEGREE = {"rgg": 23.0, "ba": 10.0, "er": 10.0, "grid": 4.0}
# the sidt rows: (kinks, dt); every dt divides d = 0.05 and 0.5
STEP_DTS = (2.5e-2, 1.25e-2, 1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
LOCATE_DTS = (1e-2, 6.25e-3, 5e-3, 2.5e-3, 2e-3, 1.25e-3, 1e-3, 5e-4)
#: rtol = atol of the sidt rows with the error-controlled pair (method bs23): half decades,
#: as the fixed-step rows' eight step sizes
BS23_TOLS = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7)
PLATEAU_K = (20, 24, 30, 36, 42, 48)
REPEAT_BELOW_S = 20.0
CHILD_STACK_BYTES = 1 << 30
TARGET_RATIO = 10.0
BIG_TARGET = 2.0
# the per-edge-slot model of one RK4 step of the CSR loop (see the docstring)
SLOT_BYTES = {"index, weight (2 evaluations)": 2 * 16, "neighbour ring x, x' at 2 slots (c = 1/2)": 32,
              "neighbour ring x (c = 1)": 8, "neighbour cost row a, b (2 evaluations)": 2 * 16}
SLOT_FLOPS = 2 * (3 + 1 + 1 + 2 + 1 + 5) + 7
STRICT_SLOT_BYTES = 16


# ---------------------------------------------------------------- graphs and problems
def _rgg_radius(n: int, mean_degree: float) -> float:
    """Radius whose expected mean degree in the unit square is ``mean_degree``: n pi r^2
    (1 - 8 r / (3 pi) + r^2 / (2 pi)) (the boundary loses the rest), solved by iteration."""
    r = math.sqrt(mean_degree / (math.pi * n))
    for _ in range(50):
        r = math.sqrt(mean_degree / (math.pi * n * (1 - 8 * r / (3 * math.pi) + r * r / (2 * math.pi))))
    return r


def make_network(family: str, n: int, seed: int, mean_degree: float):
    """The seeded graph of ``family`` with about ``n`` nodes (the grid: rows x cols =
    isqrt(n) x n // isqrt(n)); returns ``(network, description)``."""
    import scipy.sparse as sp

    import sidt
    from sidt.errors import ConfigError

    T = sidt.topologies
    if family == "rgg":
        r = _rgg_radius(n, mean_degree)
        for _ in range(40):
            try:
                return T.random_geometric(n, radius=r, seed=seed), f"radius {r:.4g}"
            except ConfigError:  # disconnected: the next radius up
                r *= 1.05
        raise RuntimeError(f"random geometric n = {n}: no connected sample up to radius {r:g}")
    if family == "ba":
        m = max(1, round(mean_degree / 2))
        return T.barabasi_albert(n, m, seed=seed), f"m {m}"
    if family == "er":
        md = max(1.0, mean_degree - 2.0)
        return (T.erdos_renyi(n, mean_degree=md, seed=seed, connect="ring"),
                f"mean degree {md:g} + spanning cycle")
    if family == "grid":
        rows = math.isqrt(n)
        cols = n // rows
        g = T.grid2d(rows, cols)
        upper = sp.triu(g.adjacency(), k=1).tocsr()
        upper.data = np.random.default_rng(seed).uniform(0.5, 1.5, upper.nnz)
        w = (upper + upper.T).tocsr()
        w.sort_indices()
        return (sidt.Network.from_csr(w.indptr, w.indices, w.data),
                f"{rows} x {cols}, weights U[0.5, 1.5]")
    raise ValueError(f"unknown family {family!r}; have {', '.join(FAMILIES)}")


def _closed_form_optimum(c: np.ndarray):
    """x* = -sum c / (2 n) for phi_i = x^2 + c_i x (sidt's scipy search is O(n) Python)."""
    from sidt.analysis.optimum import Optimum

    xs = -c.sum() / (2 * c.size)
    return Optimum(x_star=np.array([xs]), phi_star=float(np.sum(xs * xs + c * xs)),
                   minima=[np.array([xs])], stationary=[np.array([xs])], method="closed form")


def gains_for(family: str, override: dict | None = None) -> dict[str, float]:
    """The law's gains on ``family``'s graphs: :data:`GAINS`, then :data:`FAMILY_GAINS`,
    then ``override`` (``--gains``)."""
    return {**GAINS, **FAMILY_GAINS.get(family, {}), **(override or {})}


def parse_gains(text: str) -> dict[str, float]:
    """``"theta=0.2,sigma=0.2"`` -> ``{"theta": 0.2, "sigma": 0.2}``."""
    out = {}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        if key.strip() not in GAINS:
            raise SystemExit(f"--gains: unknown gain {key.strip()!r} ({', '.join(GAINS)})")
        out[key.strip()] = float(value)
    return out


def make_problem(net, switch: str, t_end: float, gains: dict, cost_seed: int = 0):
    """The benchmark's problem on ``net``; returns ``(problem, c, x0)``."""
    import sidt

    n = net.n
    c = np.random.default_rng(cost_seed).uniform(1.0, 5.0, n)
    x0 = np.resize(np.array([-5.0, -2.5, 0.0, 2.5, 5.0]), n)
    g = gains
    law = (sidt.SIDT(theta=g["theta"], eps=g["eps"], k0=g["k0"], switch="sat", sigma=g["sigma"])
           if switch == "sat" else
           sidt.SIDT(theta=g["theta"], eps=g["eps"], k0=g["k0"], switch="sign"))
    p = sidt.Problem(net, sidt.plants.paper(n), sidt.costs.quadratic_scalar(n, 1.0, c), law,
                     delay=D, history=x0, t_end=t_end, final_window=min(1.0, t_end / 2))
    p.__dict__["optimum"] = _closed_form_optimum(c)
    return p, c, x0


# ---------------------------------------------------------------- peers (child processes)
def solve_dde_run(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, c: np.ndarray,
                  x0: np.ndarray, switch: str, gains: dict, t_end: float, ts: np.ndarray,
                  tol: float):
    """solve-dde RK23 on the CSR graph: ``(states (S, n), seconds, steps)``."""
    from solve_dde import solve_dde

    n = c.size
    rows = np.repeat(np.arange(n), np.diff(indptr))
    cols = np.asarray(indices)
    tw = gains["theta"] * np.asarray(weights)
    k0, eps, sigma = gains["k0"], gains["eps"], gains["sigma"]
    sat = switch == "sat"

    def law(y):
        ue = -k0 * (2.0 * y + c)
        nu = np.abs(ue)
        s = y[cols] - y[rows]
        sw = s / np.maximum(sigma, np.abs(s)) if sat else np.sign(s)
        return np.bincount(rows, tw * s + eps * (nu[rows] + nu[cols]) * sw, n) + ue

    def rhs(t, y, Z):
        yd = Z[:, 0]
        return y * y + law(yd) - yd * yd  # f(x) + g u(t - d), u = (ubar - f(y_d)) / g, g = 1

    t0 = time.perf_counter()
    # its rejected trial steps overflow on some graphs (x' = x^2); the accepted solution is
    # judged by its error like any other
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            sol = solve_dde(rhs, (0.0, t_end), [D], x0, x0, method="RK23", rtol=tol, atol=tol,
                        dense_output=True)
    wall = time.perf_counter() - t0
    return np.array([sol.sol(t) for t in ts]), wall, int(sol.t.size)


def jitcdde_runs(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, c: np.ndarray,
                 x0: np.ndarray, switch: str, gains: dict, ts: np.ndarray, tols: list[float],
                 repeats: int) -> dict:
    """Compile the symbolic DDE once, then integrate at each tolerance (best of ``repeats``
    below REPEAT_BELOW_S): ``{"compile_s", "runs": [(tol, states, seconds)]}``."""
    import contextlib
    import tempfile

    import symengine as se
    from jitcdde import jitcdde, t, y

    n = c.size
    yd = [y(i, t - D) for i in range(n)]
    ue = [-gains["k0"] * (2 * yd[i] + float(c[i])) for i in range(n)]
    nu = [se.Abs(u) for u in ue]
    f = []
    for i in range(n):
        ubar = ue[i]
        for e in range(indptr[i], indptr[i + 1]):
            j = int(indices[e])
            s = yd[j] - yd[i]
            sw = s / se.Max(gains["sigma"], se.Abs(s)) if switch == "sat" else se.sign(s)
            ubar += gains["theta"] * float(weights[e]) * s + gains["eps"] * (nu[i] + nu[j]) * sw
        f.append(y(i) ** 2 + ubar - yd[i] ** 2)
    t0 = time.perf_counter()
    dde = jitcdde(f, delays=[D], max_delay=D, verbose=False)
    # from an empty directory: jitcdde builds with setuptools, which reads a pyproject.toml
    # in the working directory (bench_paper.py)
    with tempfile.TemporaryDirectory() as empty, contextlib.chdir(empty):
        dde.compile_C(simplify=False, verbose=False)
    compile_s = time.perf_counter() - t0
    runs = []
    for tol in tols:
        best, states = math.inf, None
        for k in range(repeats):
            dde.purge_past()
            dde.constant_past(x0, time=0.0)
            dde.set_integration_parameters(atol=tol, rtol=tol, min_step=1e-14, first_step=1e-4)
            out = np.empty((ts.size, n))
            t1 = time.perf_counter()
            dde.step_on_discontinuities()
            out[0] = x0
            for q in range(1, ts.size):
                out[q] = dde.integrate(ts[q])
            el = time.perf_counter() - t1
            if el < best:
                best, states = el, out
            if el >= REPEAT_BELOW_S:
                break
        runs.append((tol, states, best))
    return {"compile_s": compile_s, "runs": runs}


def _child(conn, limit_bytes: int | None, fn: Callable, args: tuple) -> None:
    """Run ``fn(*args)`` in this spawned process (address space capped at ``limit_bytes``)
    and send ``("ok", result)`` or ``("error", message)`` back."""
    import resource
    import threading

    if limit_bytes:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    def work() -> None:
        try:
            conn.send(("ok", fn(*args)))
        except MemoryError:
            conn.send(("error", f"out of memory (address space capped at "
                                f"{limit_bytes / 2**30:.1f} GiB)"))
        except Exception as exc:  # reported, not raised: one peer failing ends no benchmark
            conn.send(("error", f"{type(exc).__name__}: {str(exc).strip()[:300]}"))
        finally:
            conn.close()

    # on a thread with a large stack: jitcdde's symbolic pass (symengine, recursive)
    # overflowed the main thread's 8 MiB on the 100-node graphs of mean degree 10 ... 23
    # (a segmentation fault, exit code -11), and compiled with an unlimited stack
    threading.stack_size(CHILD_STACK_BYTES)
    worker = threading.Thread(target=work)
    worker.start()
    worker.join()


def spawned(fn: Callable, args: tuple, limit_bytes: int | None = None,
            timeout: float | None = None) -> tuple[str, Any]:
    """``fn(*args)`` in a fresh spawned process: ``("ok", result)``, or ``("error",
    why)`` (memory, exception, or past ``timeout`` seconds: then the process is ended)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, limit_bytes, fn, args))
    proc.start()
    send.close()
    try:
        if not recv.poll(timeout):
            proc.terminate()
            proc.join(10)
            return "error", f"did not finish in {timeout:g} s"
        got = recv.recv()
    except EOFError:
        got = ("error", f"the process died (exit code {proc.exitcode}: killed for memory, or a crash)")
    proc.join()
    return got


# ---------------------------------------------------------------- machine figures
def machine_figures(mb: int, repeats: int = 5) -> dict:
    """Bandwidth (numpy copy, numba triad; GB/s) and FMA rate (GFlop/s), one thread and all
    numba threads (bench_scale's loops)."""
    import numba as nb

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
    def nb_fma_par(x, reps, p, q):
        for t in nb.prange(x.shape[0]):
            for _ in range(reps):
                for i in range(x.shape[1]):
                    v = x[t, i]
                    for _k in range(16):
                        v = v * p + q
                    x[t, i] = v

    n = mb * 2**20 // 8
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    threads = nb.get_num_threads()
    small, smallp = np.ones(2048), np.ones((threads, 2048))
    nb_triad(a[:8], b[:8], c[:8], 3.0)
    nb_fma(small, 1, 0.999999, 1e-6)
    nb_triad_par(a[:8], b[:8], c[:8], 3.0)
    nb_fma_par(smallp, 1, 0.999999, 1e-6)

    def best(fn: Callable[[], Any]) -> float:
        out = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            out = min(out, time.perf_counter() - t0)
        return out

    reps = 20000
    res = {
        "array_mb": mb, "threads": threads,
        "numpy_copy_GBps": 16 * n / best(lambda: np.copyto(a, b)) / 1e9,
        "numba_triad_GBps": 24 * n / best(lambda: nb_triad(a, b, c, 3.0)) / 1e9,
        "numba_fma_GFlops": 32 * small.size * reps / best(lambda: nb_fma(small, reps, 0.999999, 1e-6)) / 1e9,
        "parallel_triad_GBps": 24 * n / best(lambda: nb_triad_par(a, b, c, 3.0)) / 1e9,
        "parallel_fma_GFlops": 32 * smallp.size * reps
        / best(lambda: nb_fma_par(smallp, reps, 0.999999, 1e-6)) / 1e9,
    }
    res["bandwidth_GBps"] = max(res["numpy_copy_GBps"], res["numba_triad_GBps"])
    return res


def slot_bounds(mach: list[dict]) -> dict:
    """The per-edge-slot bounds (ns per slot per RK4 step), one thread and all threads, from
    the best of the machine figures."""
    bw1 = max(m["bandwidth_GBps"] for m in mach)
    fr1 = max(m["numba_fma_GFlops"] for m in mach)
    bwp = max(bw1, max(m["parallel_triad_GBps"] for m in mach))
    frp = max(fr1, max(m["parallel_fma_GFlops"] for m in mach))
    nbytes = sum(SLOT_BYTES.values())
    out = {"bytes_per_slot": nbytes, "bytes_items": SLOT_BYTES, "flops_per_slot": SLOT_FLOPS,
           "strict_bytes_per_slot": STRICT_SLOT_BYTES}
    for tag, bw, fr in (("one_thread", bw1, fr1), ("all_threads", bwp, frp)):
        out[tag] = {"bandwidth_GBps": bw, "flop_rate_GFlops": fr,
                    "bytes_ns": nbytes / bw, "flops_ns": SLOT_FLOPS / fr,
                    "bound_ns": max(nbytes / bw, SLOT_FLOPS / fr),
                    "strict_bound_ns": max(STRICT_SLOT_BYTES / bw, SLOT_FLOPS / fr)}
    return out


# ---------------------------------------------------------------- one problem
def _parallel_for(n: int, parallel: str) -> tuple[str, int]:
    """The ``parallel`` mode of the sidt rows on an n-node network and its thread count."""
    import numba

    from sidt.engine import fused as KF

    nblk = -(-n // int(KF.block_size(n)))
    mode = parallel if parallel != "auto" else ("nodes" if nblk > 1 else "serial")
    return mode, (min(numba.get_num_threads(), nblk) if mode == "nodes" else 1)


def plateau_order(plateau: list[dict]) -> float | None:
    """Slope of the least-squares line through (log dt, log error) of the plateau rows."""
    pts = [(math.log(q["dt"]), math.log(q["error"])) for q in plateau if q["error"] > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def plateau_floor(plateau: list[dict]) -> float | None:
    """The smallest error of the plateau rows when they fall slower than first order in dt
    (a chattering plateau), else None."""
    order = plateau_order(plateau)
    return min(q["error"] for q in plateau) if order is not None and order < 1.0 else None


def sidt_side(p, ts: np.ndarray, args, mode: str, label: str) -> dict:
    """Reference, its check, the sidt rows and the plateau rows of problem ``p``."""
    import sidt

    n = p.network.n
    nnz = p.network.indices.size
    t_end = p.t_end

    def run(dt: float, kinks: str = "step"):
        t0 = time.perf_counter()
        r = sidt.simulate(p, method="rk4", dt=dt, save_times=ts, kinks=kinks, parallel=mode)
        return r, time.perf_counter() - t0

    run(5e-2 if t_end > 0.2 else 1e-2, "step")  # warm-up (cache load or compile)
    run(5e-2 if t_end > 0.2 else 1e-2, "locate")
    t0 = time.perf_counter()
    ref, _ = run(args.ref_dt, "locate")
    ref2, _ = run(2 * args.ref_dt, "locate")
    ref_states = ref.states[:, :, 0]
    ref_check = float(np.abs(ref2.states[:, :, 0] - ref_states).max())
    print(f"  {label}: reference rk4+locate dt {args.ref_dt:g} (vs dt {2 * args.ref_dt:g}: "
          f"{ref_check:.2g}, status {ref.status.name}); {time.perf_counter() - t0:.1f} s", flush=True)
    rows = []
    for kinks, dts in (("step", STEP_DTS), ("locate", LOCATE_DTS)):
        for dt in dts:
            r, best = run(dt, kinks)
            for _ in range(args.repeats - 1 if best < REPEAT_BELOW_S else 0):
                best = min(best, run(dt, kinks)[1])
            steps = round(t_end / dt)
            rows.append({"solver": "sidt", "setting": f"rk4{'+locate' if kinks == 'locate' else ''} dt {dt:g}",
                         "kinks": kinks, "dt": dt, "status": r.status.name,
                         "error": float(np.abs(r.states[:, :, 0] - ref_states).max()),
                         "seconds": best, "ns_per_node_step": best / (n * steps) * 1e9,
                         "ns_per_edge_slot": best / (nnz * steps) * 1e9})
    # the error-controlled pair (general kernel, the same parallel mode; dt: its output
    # grid): ns per node-step and edge slot per accepted step
    sidt.simulate(p.with_(method="bs23", rtol=1e-2, atol=1e-2), dt=1e-2, save_times=ts,
                  parallel=mode)  # warm-up
    for tol in BS23_TOLS:
        q = p.with_(method="bs23", rtol=tol, atol=tol)
        t0 = time.perf_counter()
        r = sidt.simulate(q, dt=1e-2, save_times=ts, parallel=mode)
        best = time.perf_counter() - t0
        for _ in range(args.repeats - 1 if best < REPEAT_BELOW_S else 0):
            t0 = time.perf_counter()
            sidt.simulate(q, dt=1e-2, save_times=ts, parallel=mode)
            best = min(best, time.perf_counter() - t0)
        steps = max(1, r.metrics["steps_accepted"] or 0)
        rows.append({"solver": "sidt", "setting": f"bs23 tol {tol:g}", "kinks": "adaptive",
                     "dt": None, "status": r.status.name,
                     "error": float(np.abs(r.states[:, :, 0] - ref_states).max()),
                     "seconds": best, "steps": steps, "evaluations": r.metrics["rhs_evaluations"],
                     "ns_per_node_step": best / (n * steps) * 1e9,
                     "ns_per_edge_slot": best / (nnz * steps) * 1e9})
    plateau = []
    for k in PLATEAU_K:
        dt = D / k
        r, w = run(dt, "step")
        plateau.append({"setting": f"rk4 dt d/{k} = {dt:.4g}", "dt": dt, "seconds": w,
                        "error": float(np.abs(r.states[:, :, 0] - ref_states).max())})
    return {"ref_states": ref_states, "reference_check": ref_check, "reference_status": ref.status.name,
            "rows": rows, "plateau": plateau}


def match(rows: list[dict], peers: list[dict], floor: float | None, ref_check: float) -> list[dict]:
    """Each finished peer run against the fastest sidt row of equal or smaller error, unless
    it is on the plateau (see the docstring)."""
    found = []
    all_plateau = floor is not None and ref_check >= 0.5 * floor
    for pr in peers:
        m = {"peer": pr["setting"], "peer_error": pr.get("error"), "peer_seconds": pr.get("seconds"),
             "sidt": None, "ratio": None, "pass": None}
        if not pr.get("finished"):
            m["note"] = f"not finished: {pr.get('reason')}"
        elif all_plateau:
            m["note"] = (f"not matched: the reference check ({ref_check:.2g}) is itself on the "
                         f"plateau (floor {floor:.2g}): every error is the chattering's phase")
        elif pr["error"] < 4.0 * ref_check:
            m["note"] = (f"not matched: error {pr['error']:.2g} below 4x the reference check "
                         f"({ref_check:.2g}): the reference cannot judge it")
        elif floor is not None and pr["error"] >= 0.5 * floor:
            m["note"] = f"not matched: on the plateau (error {pr['error']:.2g} >= floor {floor:.2g} / 2)"
        else:
            ok = [r for r in rows if r["error"] <= pr["error"]]
            if not ok:
                m["note"] = f"no sidt row is as accurate ({pr['error']:.2g})"
            else:
                best = min(ok, key=lambda r: r["seconds"])
                m.update(sidt=best["setting"], sidt_error=best["error"], sidt_seconds=best["seconds"],
                         ratio=pr["seconds"] / best["seconds"])
                m["pass"] = bool(m["ratio"] >= TARGET_RATIO)
        found.append(m)
    return found


def compare(family: str, switch: str, net, desc: str, t_end: float, ts: np.ndarray, args,
            peer: str, tols: list[float], limit: int, bounds: dict | None) -> dict:
    """One (graph, switch) problem against one peer: the sidt side, the peer's runs, the
    matches and the verdicts."""
    gains = gains_for(family, args.gains)
    p, c, x0 = make_problem(net, switch, t_end, gains, args.cost_seed)
    n, nnz = net.n, net.indices.size
    mode, threads = _parallel_for(n, args.parallel)
    label = f"{FAMILY_NAMES[family]} ({desc}), n {n}, mean degree {nnz / n:.1f}, max degree " \
            f"{int(np.diff(net.indptr).max())}, {switch}"
    side = sidt_side(p, ts, args, mode, label)
    ref_states = side.pop("ref_states")
    if bounds is not None:
        bnd = bounds["all_threads" if threads > 1 else "one_thread"]
        for r in side["rows"]:
            if r["kinks"] == "step":
                r["ratio_to_bound"] = r["ns_per_edge_slot"] / bnd["bound_ns"]
                r["ratio_to_strict_bound"] = r["ns_per_edge_slot"] / bnd["strict_bound_ns"]
    peers: list[dict] = []
    extra: dict[str, Any] = {}
    arrays = (net.indptr, net.indices, net.weights, c, x0, switch, gains)
    floor = plateau_floor(side["plateau"])
    if side["reference_status"] != "SUCCESS":
        why = (f"not run: the reference {side['reference_status'].lower()} (these gains do "
               "not keep this graph bounded)")
        peers = [{"solver": peer, "setting": f"tol {tol:g}", "finished": False, "reason": why}
                 for tol in tols]
        tols = []
    elif floor is not None and side["reference_check"] >= 0.5 * floor:
        # nothing can be matched (match(): every error is the chattering's phase), so the
        # peers, whose tight tolerances take longest on a chattering problem, are not run
        why = (f"not run: the reference check ({side['reference_check']:.2g}) is itself on "
               f"the plateau (floor {floor:.2g}), so no run can be matched")
        peers = [{"solver": peer, "setting": f"tol {tol:g}", "finished": False, "reason": why}
                 for tol in tols]
        tols = []
    if peer == "solve-dde":
        late = None
        for tol in tols:
            if late is not None:  # a tighter tolerance takes longer still
                peers.append({"solver": "solve-dde", "setting": f"RK23 tol {tol:g}",
                              "finished": False, "reason": f"not run: tol {late:g} did not "
                              f"finish in {args.peer_timeout:g} s"})
                continue
            got = spawned(solve_dde_run, arrays + (t_end, ts, tol), limit, args.peer_timeout)
            if got[0] != "ok" and "did not finish" in str(got[1]):
                late = tol
            if got[0] == "ok" and got[1][1] < REPEAT_BELOW_S:
                for _ in range(args.repeats - 1):
                    again = spawned(solve_dde_run, arrays + (t_end, ts, tol), limit,
                                    args.peer_timeout)
                    if again[0] == "ok" and again[1][1] < got[1][1]:
                        got = again
            if got[0] != "ok":
                peers.append({"solver": "solve-dde", "setting": f"RK23 tol {tol:g}", "finished": False,
                              "reason": got[1]})
                continue
            states, wall, steps = got[1]
            peers.append({"solver": "solve-dde", "setting": f"RK23 tol {tol:g}", "tol": tol,
                          "finished": True, "error": float(np.abs(states - ref_states).max()),
                          "seconds": wall, "steps": steps})
    elif tols:
        got = spawned(jitcdde_runs, arrays + (ts, tols, args.repeats), limit, args.jit_timeout)
        if got[0] != "ok":
            extra["jitcdde"] = {"finished": False, "reason": got[1]}
            peers = [{"solver": "jitcdde", "setting": f"BS tol {tol:g}", "finished": False,
                      "reason": got[1]} for tol in tols]
        else:
            extra["jitcdde"] = {"finished": True, "compile_s": got[1]["compile_s"]}
            for tol, states, wall in got[1]["runs"]:
                peers.append({"solver": "jitcdde", "setting": f"BS tol {tol:g}", "tol": tol,
                              "finished": True, "error": float(np.abs(states - ref_states).max()),
                              "seconds": wall})
    matches = match(side["rows"], peers, floor, side["reference_check"])
    judged = [m["peer_error"] for m in matches if m["ratio"] is not None] + \
             [m["sidt_error"] for m in matches if m["ratio"] is not None]
    ratios = [m["ratio"] for m in matches if m["ratio"] is not None]
    res = {"family": family, "switch": switch, "graph": desc, "n": n, "edge_slots": nnz,
           "mean_degree": nnz / n, "max_degree": int(np.diff(net.indptr).max()), "gains": gains,
           "parallel": mode, "threads": threads, "peer": peer, **extra, **side, "peers": peers,
           "plateau_order": plateau_order(side["plateau"]), "plateau_floor": floor, "matches": matches,
           "min_ratio": min(ratios) if ratios else None,
           "pass": (all(r >= TARGET_RATIO for r in ratios) if ratios else None),
           "reference_check_pass": (side["reference_check"] < 0.25 * min(judged)) if judged else None}
    print_problem(res)
    return res


def print_problem(res: dict) -> None:
    """The rows, plateau, peers and matches of one problem."""
    print(f"    {'solver':9s} {'setting':22s} {'error':>9s} {'seconds':>9s} {'ns/node-step':>12s} "
          f"{'ns/slot':>8s} {'x bound':>7s}")
    for r in res["rows"]:
        xb = f"{r['ratio_to_bound']:7.2f}" if "ratio_to_bound" in r else f"{'':7s}"
        print(f"    {'sidt':9s} {r['setting']:22s} {r['error']:9.2e} {r['seconds']:9.3f} "
              f"{r['ns_per_node_step']:12.1f} {r['ns_per_edge_slot']:8.2f} {xb}")
    for pr in res["peers"]:
        if pr["finished"]:
            print(f"    {pr['solver']:9s} {pr['setting']:22s} {pr['error']:9.2e} {pr['seconds']:9.3f}")
        else:
            print(f"    {pr['solver']:9s} {pr['setting']:22s} not finished: {pr['reason']}")
    if "jitcdde" in res and res["jitcdde"].get("finished"):
        print(f"    jitcdde compile {res['jitcdde']['compile_s']:.1f} s")
    pe = [q["error"] for q in res["plateau"]]
    print(f"    plateau rows (never matched), rk4 dt d/K, K = {', '.join(map(str, PLATEAU_K))}: "
          + " ".join(f"{e:.3g}" for e in pe)
          + f"; order {res['plateau_order']:.2f}"
          + (f" < 1: a plateau, floor {res['plateau_floor']:.3g}" if res["plateau_floor"] is not None
             else " >= 1: no plateau"))
    for m in res["matches"]:
        if m["ratio"] is None:
            print(f"    {m['peer']}: {m['note']}")
        else:
            print(f"    {m['peer']} ({m['peer_error']:.2g}, {m['peer_seconds']:.2f} s) vs sidt {m['sidt']} "
                  f"({m['sidt_error']:.2g}, {m['sidt_seconds']:.3f} s): {m['ratio']:.1f}x "
                  f"{'>= 10x' if m['pass'] else '< 10x'}")
    print(flush=True)


# ---------------------------------------------------------------- 10^6 nodes
def big_case(family: str, switch: str, n: int, seed: int, args, bounds: dict) -> dict:
    """Marginal ns per edge slot of plain RK4 steps past t = d on a large graph."""
    import sidt

    t0 = time.perf_counter()
    net, desc = make_network(family, n, seed, 10.0)
    build_s = time.perf_counter() - t0
    nnz = net.indices.size
    mode, threads = _parallel_for(n, "nodes")
    dt = 1e-3
    steps = round(args.big_t / dt)

    def timed(par: str, repeats: int) -> dict[float, float]:
        walls = {}
        for t_end in (D, D + args.big_t):
            p, _, _ = make_problem(net, switch, t_end, gains_for(family, args.gains),
                                   args.cost_seed)
            best = math.inf
            for _ in range(repeats):
                # (the kernel's own time: a first call's compile, or its cache load, is not
                # part of it)
                r = sidt.simulate(p, method="rk4", dt=dt, save_times=[0.0, t_end], parallel=par)
                best = min(best, r.wall_time)
            walls[t_end] = best
        return walls

    walls = timed(mode, min(2, args.repeats))
    # the same on one thread (one call each): the two-thread scaling says whether the
    # second core was free (far below 2: another process held it during the run)
    serial = timed("serial", 1) if threads > 1 else walls
    serial_marginal = (serial[D + args.big_t] - serial[D]) / (nnz * steps) * 1e9
    whole_steps = round((D + args.big_t) / dt)
    marginal = (walls[D + args.big_t] - walls[D]) / (nnz * steps) * 1e9
    whole = walls[D + args.big_t] / (nnz * whole_steps) * 1e9
    bnd = bounds["all_threads" if threads > 1 else "one_thread"]
    res = {"family": family, "switch": switch, "graph": desc, "n": n, "edge_slots": nnz,
           "mean_degree": nnz / n, "max_degree": int(np.diff(net.indptr).max()), "build_s": build_s,
           "threads": threads, "dt": dt, "seconds_t_end_d": walls[D],
           "seconds_t_end_d_plus": walls[D + args.big_t], "marginal_steps": steps,
           "marginal_ns_per_edge_slot": marginal, "whole_call_ns_per_edge_slot": whole,
           "marginal_ns_per_node_step": marginal * nnz / n,
           "serial_marginal_ns_per_edge_slot": serial_marginal,
           "two_thread_scaling": serial_marginal / marginal,
           "bound_ns": bnd["bound_ns"], "strict_bound_ns": bnd["strict_bound_ns"],
           "ratio_to_bound": marginal / bnd["bound_ns"],
           "ratio_to_strict_bound": marginal / bnd["strict_bound_ns"]}
    res["pass"] = bool(res["ratio_to_bound"] <= BIG_TARGET)
    print(f"  {FAMILY_NAMES[family]} n {n} ({desc}; mean degree {nnz / n:.1f}, built in {build_s:.1f} s), "
          f"{switch}: {walls[D]:.2f} s to t = d, {walls[D + args.big_t]:.2f} s to t = d + {args.big_t:g}; "
          f"marginal {marginal:.2f} ns/slot ({res['marginal_ns_per_node_step']:.1f} ns/node-step), whole call "
          f"{whole:.2f}; bound {bnd['bound_ns']:.2f} (strict {bnd['strict_bound_ns']:.2f}): "
          f"{res['ratio_to_bound']:.2f}x the bound ({res['ratio_to_strict_bound']:.2f}x strict) "
          f"{'PASS' if res['pass'] else 'FAIL'}; one thread {serial_marginal:.2f} ns/slot "
          f"({res['two_thread_scaling']:.2f}x)", flush=True)
    return res


# ---------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true",
                    help="n 1000, big-n 1e5, t_end 1, two tolerances, jitcdde small (see the docstring)")
    ap.add_argument("--n", type=float, default=None, help="nodes of each graph (default 1e4)")
    ap.add_argument("--big-n", type=float, default=None, help="nodes of the large graphs (default 1e6; 0 skips)")
    ap.add_argument("--big-t", type=float, default=0.1,
                    help="time past t = d of the large-graph calls (default 0.1: 100 steps)")
    ap.add_argument("--t-end", type=float, default=None, help="horizon (default 10)")
    ap.add_argument("--families", default=",".join(FAMILIES), help="graph families (rgg,ba,er,grid)")
    ap.add_argument("--switches", default="sat,sign", help="switches (sat,sign)")
    ap.add_argument("--tols", default=None, help="solve-dde rtol = atol values (default 1e-3,1e-4,1e-5,1e-6)")
    ap.add_argument("--ref-dt", type=float, default=None, help="reference step (default 1e-4; --quick 2e-4)")
    ap.add_argument("--parallel", default="auto",
                    help="sidt.simulate(parallel=...) of the sidt rows (default auto: see the docstring)")
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed calls of each run shorter than REPEAT_BELOW_S, best taken (default 3)")
    ap.add_argument("--peer-mem-gb", type=float, default=None,
                    help="address-space cap of each peer run (default 80%% of the available memory)")
    ap.add_argument("--jit-n", type=int, default=None, help="nodes of the jitcdde problems (default 100; 0 skips)")
    ap.add_argument("--jit-families", default=None, help="families for jitcdde (default all)")
    ap.add_argument("--jit-switches", default=None, help="switches for jitcdde (default sat,sign)")
    ap.add_argument("--jit-tols", default=None, help="jitcdde atol = rtol values (default 1e-3,1e-4,1e-5,1e-6)")
    ap.add_argument("--peer-timeout", type=float, default=1800.0,
                    help="seconds a solve-dde run may take (tighter tolerances are then not run)")
    ap.add_argument("--jit-timeout", type=float, default=900.0,
                    help="seconds for one jitcdde problem: compile and every run (default 900)")
    ap.add_argument("--gains", default="",
                    help="gains of the law for every family, e.g. theta=0.2,eps=0.5,k0=0.2,sigma=0.2")
    ap.add_argument("--seed-offset", type=int, default=0,
                    help="added to every graph seed and to the costs' seed (other instances)")
    ap.add_argument("--stream-mb", type=int, default=None, help="machine-figure arrays, MB (default 256)")
    args, _ = ap.parse_known_args(argv)
    args.gains = parse_gains(args.gains)
    args.cost_seed = args.seed_offset
    seeds = {k: v + args.seed_offset for k, v in SEEDS.items()}
    big_seeds = {k: v + args.seed_offset for k, v in BIG_SEEDS.items()}
    q = args.quick
    n = int(args.n) if args.n is not None else (1000 if q else 10_000)
    big_n = int(args.big_n) if args.big_n is not None else (100_000 if q else 1_000_000)
    t_end = args.t_end if args.t_end is not None else (1.0 if q else 10.0)
    args.ref_dt = args.ref_dt if args.ref_dt is not None else (2e-4 if q else 1e-4)
    tols = ([float(v) for v in args.tols.split(",")] if args.tols
            else ([1e-3, 1e-4] if q else [1e-3, 1e-4, 1e-5, 1e-6]))
    args.repeats = args.repeats if args.repeats is not None else (1 if q else 3)
    jit_n = args.jit_n if args.jit_n is not None else (30 if q else 100)
    jit_families = (args.jit_families or ("er" if q else ",".join(FAMILIES))).split(",")
    jit_switches = (args.jit_switches or ("sat" if q else "sat,sign")).split(",")
    jit_tols = ([float(v) for v in args.jit_tols.split(",")] if args.jit_tols
                else ([1e-4] if q else [1e-3, 1e-4, 1e-5, 1e-6]))
    stream_mb = args.stream_mb or (64 if q else 256)
    families = [f for f in args.families.split(",") if f]
    switches = [s for s in args.switches.split(",") if s]
    started = time.perf_counter()

    import sidt
    import sidt.engine.select

    have = {}
    for mod, hint in (("solve_dde", "pip install solve-dde --no-deps"), ("jitcdde", "pip install jitcdde")):
        try:
            __import__(mod)
            have[mod] = None
        except ImportError as exc:
            have[mod] = f"not installed ({hint}): {exc}"
            print(f"{mod} skipped: {have[mod]}")
    avail = sidt.engine.select.available_memory() or 8 << 30
    limit = int(args.peer_mem_gb * 2**30) if args.peer_mem_gb else int(0.8 * avail)
    ts = np.round(np.arange(0.0, t_end + 1e-9, 0.5), 6)

    mach = [machine_figures(stream_mb)]
    bounds = slot_bounds(mach)
    b1, bp = bounds["one_thread"], bounds["all_threads"]
    print(f"machine (before): bandwidth {mach[0]['bandwidth_GBps']:.1f} GB/s (1 thread), triad "
          f"{mach[0]['parallel_triad_GBps']:.1f} GB/s ({mach[0]['threads']} threads); FMA "
          f"{mach[0]['numba_fma_GFlops']:.1f} / {mach[0]['parallel_fma_GFlops']:.1f} GFlop/s")
    print(f"bound per edge slot per RK4 step: {bounds['bytes_per_slot']} B, {SLOT_FLOPS} flop: "
          f"{b1['bound_ns']:.2f} ns (1 thread), {bp['bound_ns']:.2f} ns (all threads); strict "
          f"({STRICT_SLOT_BYTES} B) {b1['strict_bound_ns']:.2f} / {bp['strict_bound_ns']:.2f} ns", flush=True)

    # the sidt side runs without solve-dde too (then nothing is matched)
    problems = []
    print(f"\n== n = {n}, t in [0, {t_end:g}], solve-dde at tol {', '.join(f'{v:g}' for v in tols)}")
    for fam in families:
        net, desc = make_network(fam, n, seeds[fam], MEAN_DEGREE[fam])
        for sw in switches:
            problems.append(compare(fam, sw, net, desc, t_end, ts, args, "solve-dde",
                                    tols if have["solve_dde"] is None else [], limit, bounds))
    jit_problems = []
    if jit_n and have["jitcdde"] is None:
        print(f"\n== jitcdde at n = {jit_n}, tol {', '.join(f'{v:g}' for v in jit_tols)}")
        for fam in jit_families:
            net, desc = make_network(fam, jit_n, seeds[fam], min(MEAN_DEGREE[fam], jit_n / 3))
            for sw in jit_switches:
                jit_problems.append(compare(fam, sw, net, desc, t_end, ts, args, "jitcdde", jit_tols,
                                            limit, None))
    big = []
    if big_n:
        print(f"\n== n = {big_n}, mean degree ~10, plain RK4 dt 1e-3")
        for fam in ("er", "rgg"):
            for sw in switches:
                big.append(big_case(fam, sw, big_n, big_seeds[fam], args, bounds))
    # the bounds from the better of the machine figures before and after; the ratios again
    mach.append(machine_figures(stream_mb))
    bounds = slot_bounds(mach)
    print(f"machine (after): bandwidth {mach[1]['bandwidth_GBps']:.1f} GB/s (1 thread), triad "
          f"{mach[1]['parallel_triad_GBps']:.1f} GB/s ({mach[1]['threads']} threads); FMA "
          f"{mach[1]['numba_fma_GFlops']:.1f} / {mach[1]['parallel_fma_GFlops']:.1f} GFlop/s; bound "
          f"{bounds['one_thread']['bound_ns']:.2f} / {bounds['all_threads']['bound_ns']:.2f} ns per slot")
    for res in problems:
        bnd = bounds["all_threads" if res["threads"] > 1 else "one_thread"]
        for r in res["rows"]:
            if r["kinks"] == "step":
                r["ratio_to_bound"] = r["ns_per_edge_slot"] / bnd["bound_ns"]
                r["ratio_to_strict_bound"] = r["ns_per_edge_slot"] / bnd["strict_bound_ns"]
    for b in big:
        bnd = bounds["all_threads" if b["threads"] > 1 else "one_thread"]
        b.update(bound_ns=bnd["bound_ns"], strict_bound_ns=bnd["strict_bound_ns"],
                 ratio_to_bound=b["marginal_ns_per_edge_slot"] / bnd["bound_ns"],
                 ratio_to_strict_bound=b["marginal_ns_per_edge_slot"] / bnd["strict_bound_ns"])
        b["pass"] = bool(b["ratio_to_bound"] <= BIG_TARGET)

    # summary
    print("\n== summary: matched ratio (peer s / sidt s) per problem and tolerance")
    target_rows = []
    for res in problems + jit_problems:
        cells = []
        for m in res["matches"]:
            cells.append(f"{m['peer'].split(' tol ')[-1]}: "
                         + (f"{m['ratio']:.1f}x" if m["ratio"] is not None else "-"))
        print(f"  {res['peer']:9s} {res['family']:4s} {res['switch']:4s} n {res['n']:6d}: " + "; ".join(cells)
              + (f"  -> min {res['min_ratio']:.1f}x {'PASS' if res['pass'] else 'FAIL'}"
                 if res["min_ratio"] is not None else "  -> nothing matched"))
        target_rows.append({"name": f"{res['peer']} {FAMILY_NAMES[res['family']]} {res['switch']} n = {res['n']}: "
                                    f">= {TARGET_RATIO:g}x at every matched tolerance",
                            "value": res["min_ratio"], "pass": res["pass"]})
        target_rows.append({"name": f"{res['peer']} {res['family']} {res['switch']} n = {res['n']}: reference "
                                    "check below 1/4 of every deciding error",
                            "value": res["reference_check"], "pass": res["reference_check_pass"]})
    for b in big:
        print(f"  big n {b['n']} {b['family']:4s} {b['switch']:4s}: marginal {b['marginal_ns_per_edge_slot']:.2f} "
              f"ns/slot, {b['ratio_to_bound']:.2f}x the bound {b['bound_ns']:.2f} ns "
              f"({b['ratio_to_strict_bound']:.2f}x strict): {'PASS' if b['pass'] else 'FAIL'}")
        target_rows.append({"name": f"n = {b['n']} {FAMILY_NAMES[b['family']]} {b['switch']}: RK4 within "
                                    f"{BIG_TARGET:g}x of the per-edge-slot bound",
                            "value": b["ratio_to_bound"], "pass": b["pass"]})
    # run.py prints every target's value: a problem with nothing matched has none (its
    # matches say why, in the table above and in "problems")
    target_rows = [t for t in target_rows if t["value"] is not None and t["pass"] is not None]
    solve_ratios = [r["min_ratio"] for r in problems if r["min_ratio"] is not None]
    jit_ratios = [r["min_ratio"] for r in jit_problems if r["min_ratio"] is not None]
    elapsed = time.perf_counter() - started
    print(f"total {elapsed:.0f} s")
    out = {
        "headline": [["n", n, ""],
                     ["smallest matched ratio vs solve-dde", min(solve_ratios) if solve_ratios else None, "x"],
                     ["smallest matched ratio vs jitcdde", min(jit_ratios) if jit_ratios else None, "x"],
                     ["largest big-n ratio to the slot bound",
                      max((b["ratio_to_bound"] for b in big), default=None), "x"]],
        "targets": target_rows,
        "config": {"n": n, "big_n": big_n, "t_end": t_end, "tols": tols, "jit_n": jit_n,
                   "jit_tols": jit_tols, "ref_dt": args.ref_dt, "repeats": args.repeats,
                   "quick": q, "gains": GAINS, "family_gains": FAMILY_GAINS,
                   "gains_override": args.gains, "d": D, "seeds": seeds, "big_seeds": big_seeds,
                   "cost_seed": args.cost_seed, "peer_mem_limit_bytes": limit},
        "skipped": {k: v for k, v in have.items() if v},
        "machine": mach, "bounds": bounds,
        "problems": problems, "jitcdde_problems": jit_problems, "big": big, "seconds": elapsed,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2, default=float))
    return out


if __name__ == "__main__":
    main()

"""Large ring against a general-purpose Python DDE solver (solve-dde), at matched accuracy.

Workload (the scale case, sat variant so that solutions converge pointwise): a ring of
``--n`` nodes (default 10^4; i linked to i +- 1), plant x' = x^2 + u(t - d), costs
x^2 + c_i x with c_i ~ U[1, 5] (seed 0), the SIDT law with the paper's gains and the
boundary layer sigma = 0.05, d = 0.05, constant history repeating [-5, -2.5, 0, 2.5, 5],
t in [0, ``--t-end``] (default 20).

* **Error**: max over t = 0, 0.5, ..., t_end and the nodes of |x - x_ref|.
* **Reference**: sidt RK4 with ``kinks="locate"`` at dt = ``--ref-dt`` (default 1e-4),
  checked against the same at twice the step (that difference bounds the reference error
  and must be below 1/4 of every error it judges).
* **sidt**: RK4 at dt = 2e-3 ... 2.5e-4 with the default ``kinks="step"`` and with
  ``kinks="locate"`` (each node's step split at the corners of its own input, found in the
  stored past: the fused kernel's per-node splits; also at dt = 2.5e-3, 1.5625e-3 and
  1.25e-3), and Heun + locate at dt = 2.5e-3 (the cheapest run below the loosest peer's
  error), after warm-up (``perf_counter`` around ``simulate``; the repeats: below), with
  ``parallel=--parallel`` (default ``nodes``: the node blocks on numba's threads, all the
  cores; ``serial`` for one core).  The locate rows at dt >= 1e-3 are also run serial, so
  the table shows what the second core buys.
* **solve-dde** 1.0.1 (``pip install solve-dde --no-deps``; it needs numpy, scipy,
  matplotlib): its RK23 method (cubic Hermite for the past) at rtol = atol = ``--tols``, the
  right-hand side vectorised with numpy over the edge list.
* **Repeats**, the same rule for both solvers: a run is timed ``--repeats`` times (default
  3) and the best taken when its first call took less than ``REPEAT_BELOW_S`` = 20 s,
  else once (solve-dde at tol 1e-5 and 1e-6, ~40 and ~100 s, and the slowest located sidt
  row): both solvers get the same rule on this shared, noisy machine.
* **Memory**: each solve-dde run is spawned in its own process with its address space
  capped (``--peer-mem-gb``, default 80% of the available memory); a run that needs more
  is reported as not finished (it keeps every step's dense output: at n = 10^4 and
  tol 1e-7 it was OOM-killed at 23 GB on this 24 GB machine).
* **Matching**: each solve-dde run is matched with the fastest sidt run whose error is equal
  or smaller; the target is >= 10x at every matched tolerance.
* **Plateau** (reported, never matched): plain Heun and RK4 at dt = d / K for K near 20,
  and plain RK4 at K = 30, 36, 42, 48 (one call each).  Their errors (0.58-0.77 near
  K = 20 at n = 10^4; 0.27-0.71 for RK4 at K = 25 ... 50) are the chattering's phase, not
  a truncation error: they jump up and down with the step, as do the peer's at tol 1e-3
  and 1e-4 (0.66, 0.59).  The fixed rows at dt 2e-3 and 1e-3 (K = 25, 50) lie on it too,
  so the matches at those two tolerances pair runs that do not resolve the chattering.
  Matching against a dense sample of such a plateau would pick a lucky step, so the
  matched rows are the fixed set above.
* **Reference check**: the reference's own error (against twice its step) must be below 1/4
  of every error that decides a match (the peers' and their matched sidt runs'); sidt rows
  more accurate than 4x the check are flagged as at the reference's resolution.
* **Second core**: the located rows run on both threads and on one; their time ratio is
  printed (and written as ``located_two_thread_scaling``).  Far below 2 it means another
  process held a core during the run, so the two-thread rows (and the matches they decide)
  were slowed (one run of the same code scaled 1.02-1.97x and matched 8.3x at tol 1e-3,
  two others 1.87-2.17x (11.1x) and 1.70-1.89x (9.0x)).  The verdict is kept as measured.

``--quick``: n = 1000 and two tolerances.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_peers_ring.json"
D, SIGMA, THETA, EPS, K0 = 0.05, 0.05, 0.1, 11.0, 0.1
# the plain-step plateau rows: dt = D / K (t = 0.5 k on every grid)
PLATEAU_K_HEUN = (18, 19, 20, 21, 22, 24, 26)
PLATEAU_K_RK4 = (18, 19, 20, 21, 22, 24, 30, 36, 42, 48)
# runs whose first call is shorter than this are repeated (--repeats), the best taken
REPEAT_BELOW_S = 20.0


def make_problem(n: int, t_end: float):
    import sidt

    rng = np.random.default_rng(0)
    c = rng.uniform(1.0, 5.0, n)
    x0 = np.resize(np.array([-5.0, -2.5, 0.0, 2.5, 5.0]), n)
    p = sidt.Problem(sidt.topologies.ring(n), sidt.plants.paper(n), sidt.costs.quadratic_scalar(n, 1.0, c),
                     sidt.SIDT(theta=THETA, eps=EPS, k0=K0, switch="sat", sigma=SIGMA), delay=D,
                     history=x0, t_end=t_end, final_window=min(1.0, t_end))
    p.__dict__["optimum"] = _closed_form_optimum(p, c)
    return p, c, x0


def _closed_form_optimum(p, c):
    """x* = -sum c / (2 n) for phi_i = x^2 + c_i x (sidt's scipy search is O(n) Python)."""
    from sidt.analysis.optimum import Optimum

    xs = -c.sum() / (2 * c.size)
    return Optimum(x_star=np.array([xs]), phi_star=float(np.sum(xs * xs + c * xs)),
                   minima=[np.array([xs])], stationary=[np.array([xs])], method="closed form")


def solve_dde_run(n, c, x0, t_end, ts, tol):
    from solve_dde import solve_dde

    rows = np.concatenate([np.arange(n), np.arange(n)])
    cols = np.concatenate([(np.arange(n) + 1) % n, (np.arange(n) - 1) % n])

    def law(y):
        ue = -K0 * (2.0 * y + c)
        nu = np.abs(ue)
        s = y[cols] - y[rows]
        term = THETA * s + EPS * (nu[rows] + nu[cols]) * s / np.maximum(SIGMA, np.abs(s))
        return np.bincount(rows, term, n) + ue

    def rhs(t, y, Z):
        yd = Z[:, 0]
        return y * y + law(yd) - yd * yd  # f(x) + g u(t - d), u = (ubar - f(y_d)) / g, g = 1

    t0 = time.perf_counter()
    sol = solve_dde(rhs, (0.0, t_end), [D], x0, x0, method="RK23", rtol=tol, atol=tol,
                    dense_output=True)
    wall = time.perf_counter() - t0
    states = np.array([sol.sol(t) for t in ts])
    return states, wall, int(sol.t.size)


def _limited_run(limit_bytes, *args):
    """:func:`solve_dde_run` in this (child) process with its address space capped, so that
    a peer run that needs more memory than the machine has fails with MemoryError instead
    of being killed by the OOM killer together with the benchmark."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
    try:
        return solve_dde_run(*args)
    except MemoryError:
        return None


def peer_run(limit_bytes, *args):
    """solve-dde in a fresh process (spawned) under ``limit_bytes`` of address space:
    ``(states, seconds, steps)``, or ``None`` when it ran out of memory."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
        return ex.submit(_limited_run, limit_bytes, *args).result()


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true", help="n = 1000, two tolerances")
    ap.add_argument("--n", type=float, default=1e4, help="ring size (default 1e4)")
    ap.add_argument("--t-end", type=float, default=20.0, help="horizon (default 20)")
    ap.add_argument("--tols", default="1e-3,1e-4,1e-5,1e-6", help="solve-dde rtol = atol values")
    ap.add_argument("--ref-dt", type=float, default=1e-4, help="reference step (default 1e-4)")
    ap.add_argument("--parallel", default="nodes",
                    help="sidt.simulate(parallel=...) of the sidt rows (default nodes: all cores)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="timed calls of each run shorter than REPEAT_BELOW_S, best taken "
                         "(default 3; both solvers)")
    ap.add_argument("--peer-mem-gb", type=float, default=None,
                    help="address-space cap of each solve-dde run (default 80%% of the memory "
                         "available at the start)")
    args, _ = ap.parse_known_args(argv)
    n = 1000 if args.quick else int(args.n)
    tols = [1e-3, 1e-4] if args.quick else [float(v) for v in args.tols.split(",")]
    t_end = args.t_end

    import sidt

    try:
        import solve_dde  # noqa: F401
        have_peer = True
    except ImportError:
        have_peer = False
        print("solve-dde is not installed (pip install solve-dde --no-deps): sidt side only")

    p, c, x0 = make_problem(n, t_end)
    ts = np.round(np.arange(0.0, t_end + 1e-9, 0.5), 6)

    def run(dt, kinks="step", method="rk4", parallel=args.parallel):
        t0 = time.perf_counter()
        r = sidt.simulate(p, method=method, dt=dt, save_times=ts, kinks=kinks, parallel=parallel)
        return r, time.perf_counter() - t0

    import numba

    from sidt.engine import fused as kernel_fast

    # one problem: only parallel="nodes" uses the threads, one node block each at most
    nblk = -(-n // kernel_fast.block_size(n))
    threads = min(numba.get_num_threads(), nblk) if args.parallel == "nodes" else 1
    for method, kinks, par in [("rk4", "step", args.parallel), ("rk4", "locate", args.parallel),
                               ("heun", "locate", args.parallel), ("rk4", "locate", "serial")]:
        run(1e-2, kinks, method, par)  # warm-up (numba cache load / compile)
    t0 = time.perf_counter()
    ref, _ = run(args.ref_dt, "locate")
    ref2, _ = run(2 * args.ref_dt, "locate")
    ref_check = float(np.abs(ref2.states - ref.states).max())
    print(f"n = {n}, t in [0, {t_end:g}]; reference rk4+locate dt {args.ref_dt:g} "
          f"(vs dt {2 * args.ref_dt:g}: {ref_check:.2g}); {time.perf_counter() - t0:.1f} s")
    rows = []
    # (method, kinks, dt, parallel); t = 0.5 k lies on every grid
    cases = [("heun", "locate", 2.5e-3, args.parallel)]
    cases += [("rk4", "step", dt, args.parallel) for dt in (2e-3, 1e-3, 5e-4, 2.5e-4)]
    cases += [("rk4", "locate", dt, args.parallel)
              for dt in (2.5e-3, 2e-3, 1.5625e-3, 1.25e-3, 1e-3, 5e-4, 2.5e-4)]
    if threads > 1:
        cases += [("rk4", "locate", dt, "serial") for dt in (2.5e-3, 2e-3, 1.5625e-3, 1e-3)]
    for method, kinks, dt, par in cases:
        r, best = run(dt, kinks, method, par)
        for _ in range(args.repeats - 1 if best < REPEAT_BELOW_S else 0):
            best = min(best, run(dt, kinks, method, par)[1])
        err = float(np.abs(r.states - ref.states).max())
        name = f"{method}{'+locate' if kinks == 'locate' else ''} dt {dt:g}"
        nthr = threads if par == args.parallel else 1
        rows.append({"solver": "sidt", "setting": name + (f" ({nthr} thr)" if threads > 1 else ""),
                     "parallel": par, "threads": nthr, "error": err, "seconds": best,
                     "ns_per_node_step": best / (n * round(t_end / dt)) * 1e9})
    # the error plateau of the plain steps: dt = d / K near the loose tolerances' matches,
    # reported and never matched (a match picked from a dense sample of a plateau whose
    # errors jump with the step would be chance, not accuracy)
    plateau = []
    for method, ks in (("heun", PLATEAU_K_HEUN), ("rk4", PLATEAU_K_RK4)):
        for k in ks:
            dt = D / k
            r, w = run(dt, "step", method, args.parallel)
            plateau.append({"solver": "sidt", "setting": f"{method} dt d/{k} = {dt:.4g}",
                            "method": method, "dt": dt,
                            "error": float(np.abs(r.states - ref.states).max()), "seconds": w})
    peers = []
    if have_peer:
        import sidt.engine.select

        # sidt's own reading of the available memory
        avail = sidt.engine.select.available_memory() or 8 << 30
        limit = int(args.peer_mem_gb * 2 ** 30) if args.peer_mem_gb else int(0.8 * avail)
        for tol in tols:
            got = peer_run(limit, n, c, x0, t_end, ts, tol)
            for _ in range(args.repeats - 1 if got is not None and got[1] < REPEAT_BELOW_S
                           else 0):
                again = peer_run(limit, n, c, x0, t_end, ts, tol)
                if again is not None and again[1] < got[1]:
                    got = again
            if got is None:
                print(f"solve-dde tol {tol:g}: out of memory (address space capped at "
                      f"{limit / 2 ** 30:.1f} GiB): it keeps every step's dense output")
                peers.append({"solver": "solve-dde", "setting": f"RK23 tol {tol:g}", "error": None,
                              "seconds": None, "finished": False,
                              "reason": f"out of memory at {limit / 2 ** 30:.1f} GiB"})
                continue
            states, wall, nt = got
            err = float(np.abs(states[:, :, None] - ref.states).max())
            peers.append({"solver": "solve-dde", "setting": f"RK23 tol {tol:g}", "error": err,
                          "seconds": wall, "steps": nt, "finished": True})
    # errors below 4x the reference check are at the reference's resolution: reported, and
    # left out of the check (they judge no match unless a peer is as accurate)
    resolution = 4.0 * ref_check
    for row in rows:
        row["below_reference_resolution"] = bool(row["error"] < resolution)
    print(f"{'solver':10s} {'setting':30s} {'error':>9s} {'runtime':>9s}")
    for row in rows + [pr for pr in peers if pr.get("finished", True)]:
        flag = " (< reference resolution)" if row.get("below_reference_resolution") else ""
        print(f"{row['solver']:10s} {row['setting']:30s} {row['error']:9.2e} "
              f"{row['seconds']:8.2f}s{flag}")
    for method in ("heun", "rk4"):
        errs = [q["error"] for q in plateau if q["method"] == method]
        if errs:
            dts = [q["dt"] for q in plateau if q["method"] == method]
            mono = all(a >= b for a, b in zip(errs, errs[1:]))
            print(f"plateau, plain {method} at dt {min(dts):.3g} ... {max(dts):.3g} (never "
                  f"matched): errors {min(errs):.3f} ... {max(errs):.3f}, "
                  f"{'monotone' if mono else 'not monotone'} in dt: "
                  + " ".join(f"{e:.3f}" for e in errs))
    def match(pool, label):
        """Each finished peer run against the fastest run of ``pool`` at equal or smaller
        error."""
        found = []
        print(f"matched ({label}):")
        for pr in [pr for pr in peers if pr.get("finished", True)]:
            ok = [r for r in pool if r["error"] <= pr["error"]]
            if not ok:
                found.append({"peer": pr["setting"], "sidt": None, "ratio": None})
                print(f"  {pr['setting']}: no sidt run in the table is as accurate "
                      f"({pr['error']:.2g})")
                continue
            best = min(ok, key=lambda r: r["seconds"])
            ratio = pr["seconds"] / best["seconds"]
            found.append({"peer": pr["setting"], "sidt": best["setting"], "ratio": ratio})
            print(f"  {pr['setting']} ({pr['error']:.2g}, {pr['seconds']:.1f} s) vs sidt "
                  f"{best['setting']} ({best['error']:.2g}, {best['seconds']:.3f} s): {ratio:.1f}x")
        return found

    # how much of the second core the sidt rows got: the located rows run on both threads
    # and on one (a scaling far below 2 means another process held a core, and the matched
    # ratios of the two-thread rows understate sidt; the verdict is kept as measured)
    scaling = [one["seconds"] / two["seconds"]
               for one in rows if one["threads"] == 1 and one["setting"].startswith("rk4+locate")
               for two in rows if two["threads"] > 1
               and two["setting"].split(" (")[0] == one["setting"].split(" (")[0]]
    if scaling:
        print(f"two-thread scaling of the located rows: {min(scaling):.2f} ... "
              f"{max(scaling):.2f}x (one thread / {threads} threads"
              + ("; below 1.6: a core was busy, the two-thread rows are slow" if
                 min(scaling) < 1.6 else "") + ")")
    matches = match(rows, "any sidt run")
    serial_rows = [r for r in rows if r["threads"] == 1]
    matches_serial = match(serial_rows, "sidt on one thread") if len(serial_rows) < len(rows) \
        else matches
    ratios = [m["ratio"] for m in matches if m["ratio"] is not None]
    by_setting = {r["setting"]: r for r in rows}
    judged = ([pr["error"] for pr in peers if pr.get("finished", True)]
              + [by_setting[m["sidt"]]["error"] for m in matches + matches_serial if m["sidt"]])
    worst = min(ratios) if ratios else None
    out = {
        "headline": [["n", n, ""], ["smallest matched ratio vs solve-dde", worst, "x"]],
        "targets": ([{"name": f"n = {n} ring: >= 10x faster than solve-dde at matched accuracy",
                      "value": worst, "pass": worst >= 10.0}] if worst is not None else [])
        + [{"name": "reference check below 1/4 of every error that decides a match "
                    "(the peers' and their matched sidt runs')", "value": ref_check,
            "pass": ref_check < 0.25 * min(judged) if judged else None}],
        "n": n, "t_end": t_end, "reference_check": ref_check, "sidt": rows, "peers": peers,
        "plateau": plateau,
        "matches": matches, "matches_one_thread": matches_serial, "threads": threads,
        "located_two_thread_scaling": scaling,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()

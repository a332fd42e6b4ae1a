"""Accuracy vs runtime on the paper example: sidt's fixed-step kernel against DDE peers.

Workload: the paper's 5-node convex example (``sidt.scenarios.load("paper-convex")``) with
the boundary-layer switch ``sat_sigma`` (sigma = 0.05), input delay d = 0.05, constant
history [-5, -2.5, 0, 2.5, 5], t in [0, 60].  The sat variant is used because its
right-hand side is Lipschitz (the sign variant chatters, so no solver converges pointwise).

* ``reference``: sidt RK4 with ``kinks="locate"`` at dt = ``--ref-dt`` (2e-5), saved at
  t = 0, 0.1, ..., 60 (``save_times``).  Its convergence is checked against the general kernel (global splits) at 2 x ref-dt: the max abs
  difference over the saved times is (for a method of order >= 1) an upper estimate of the
  reference's own error; a target checks it is < 1/4 of the smallest error in the table, so
  every error below is measured to better than ~25%.
* ``error``: max over the saved times and nodes of ``|x - x_ref|``.
* ``sidt``: RK4 at dt = 5e-3 ... 5e-5 and Heun at 2e-3 ... 1e-4 (default
  kink mode), and RK4 with ``kinks="locate"`` at 2e-3 ... 2.5e-4 (each node's step split
  at the corners of its input, docs/accuracy.md), all on the fused kernel (all
  multiples dividing d, 0.1 and 60); runtime is the best of
  ``--repeats`` warm calls of ``sidt.simulate`` (``perf_counter`` around the call; the
  kernel-only ``Result.wall_time`` is reported too).  The first call (numba cache load or
  compile) is reported separately.
* ``jitcdde`` (optional peer): the same DDE written symbolically (symengine; ``sat`` exactly
  as ``s / Max(sigma, Abs(s))``, m = 1 so ``||s|| = |s|``), C backend compiled by gcc
  (compile time reported separately), adaptive Bogacki-Shampine with Hermite past; the
  initial derivative jump at t = 0 is handled with ``step_on_discontinuities``.  Tolerances
  atol = rtol = ``--jit-tols``.  Runtime = ``step_on_discontinuities`` + one ``integrate``
  per saved time, best of ``--repeats``.  The state at t = 0 is the given past (jitcdde has
  already stepped beyond 0 when asked), so it is taken as x0.  ``sympy`` is not needed:
  the delays are passed explicitly and ``compile_C(simplify=False)``.
* ``ddeint`` (optional peer): scipy ``ode``-based, pure-Python right-hand side (numpy over
  the edge list, like ``bench_core``'s numpy loop), integrated over a grid of spacing
  ``--ddeint-h`` (its past is a linear interpolant of the grid values, and it evaluates the
  *current* state from the last grid point, so it is first order in that spacing).  One run
  (it is slow).

Matching: for each peer run, the sidt configuration (method, dt) with error <= the peer's
error that is fastest is its match; ratio = peer runtime / sidt runtime.  This favours the
peer (sidt is charged for a run at least as accurate as the peer's, on a dt grid with steps
of 2-2.5x).  For information, the ratio at exactly the peer's error is also printed,
interpolating sidt's runtime log-log along its error/runtime Pareto front.

Target (from the issue): sidt is at least 10x faster than jitcdde (after compile) at equal
or better accuracy; judged on the smallest ratio over the matched jitcdde tolerances.

Run ``python benchmarks/bench_paper.py [--json PATH] [--quick]`` or ``python benchmarks/run.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / "out" / "bench_paper.json"

SCENARIO = "paper-convex"
DELAY = 0.05
SIGMA = 0.05
T_END = 60.0
FINAL_WINDOW = 10.0
SAVE_DT = 0.1
SIDT_DTS = {"rk4": (5e-3, 2.5e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5),
            "heun": (2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4),
            # RK4 with the law's corners located and the steps split there (kinks="locate",
            # per node in the fused kernel; see docs/accuracy.md)
            "rk4+locate": (2e-3, 1e-3, 5e-4, 2.5e-4)}
JIT_TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
TARGET_RATIO = 10.0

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


def save_times() -> np.ndarray:
    k = int(round(T_END / SAVE_DT))
    return np.round(np.arange(k + 1) * SAVE_DT, 12)


def load_problem(sidt):
    p = sidt.scenarios.load(SCENARIO, delay=DELAY, switch="sat", sigma=SIGMA, t_end=T_END,
                            final_window=FINAL_WINDOW)
    Ld = p.network.laplacian().toarray()
    if not np.array_equal(Ld, PAPER_L):
        raise SystemExit(f"scenario {SCENARIO!r} no longer has the paper's Laplacian:\n{Ld}")
    c = p.controller
    if (c.theta, c.eps, c.k0, c.switch, c.sigma) != (THETA, EPS, K0, "sat", SIGMA):
        raise SystemExit(f"scenario {SCENARIO!r} has other gains: {c}")
    x0 = np.asarray(p.history.initial_state(p.n, p.dim))[:, 0]
    if not np.array_equal(x0, PAPER_X0):
        raise SystemExit(f"scenario {SCENARIO!r} has another initial history: {x0}")
    return p


def sidt_run(sidt, p, method, dt, ts, repeats):
    best, best_wall, r = np.inf, np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        base, _, mode = method.partition("+")
        r = sidt.simulate(p, method=base, dt=dt, save_times=ts, kinks=mode or "step")
        el = time.perf_counter() - t0
        if not r.success:
            raise SystemExit(f"sidt {method} dt={dt:g} failed: {r.message}")
        best, best_wall = min(best, el), min(best_wall, r.wall_time)
    return best, best_wall, r.states[:, :, 0]


# ------------------------------------------------------------------ jitcdde
def jitcdde_build():
    """Symbolic right-hand side and compilation; returns (integrator, compile seconds)."""
    import symengine as se
    from jitcdde import jitcdde, t, y

    n = PAPER_X0.size
    yd = [y(i, t - DELAY) for i in range(n)]
    ueta = [-K0 * (2 * yd[i] + PAPER_B[i]) for i in range(n)]
    w = [se.Abs(u) for u in ueta]
    f = []
    for i in range(n):
        ubar = ueta[i]
        for j in range(n):
            if j != i and PAPER_L[i, j] != 0:
                s = yd[j] - yd[i]
                ubar += THETA * (-PAPER_L[i, j]) * s + EPS * (w[i] + w[j]) * s / se.Max(SIGMA, se.Abs(s))
        f.append(y(i) ** 2 + ubar - yd[i] ** 2)      # f(x) + g (ubar - f(y)) / g, g = 1
    t0 = time.perf_counter()
    dde = jitcdde(f, delays=[DELAY], max_delay=DELAY, verbose=False)
    # compiled from an empty working directory: jitcdde builds its C module with setuptools,
    # which reads a pyproject.toml in the working directory, and the virtual environment's
    # setuptools (65) rejects sidt's (an SPDX license string needs setuptools >= 77, which
    # only sidt's own build asks for): from the repository root the compile failed
    with tempfile.TemporaryDirectory() as empty, contextlib.chdir(empty):
        dde.compile_C(simplify=False, verbose=False)
    return dde, time.perf_counter() - t0


def jitcdde_run(dde, tol, ts):
    dde.purge_past()
    dde.constant_past(PAPER_X0, time=0.0)
    dde.set_integration_parameters(atol=tol, rtol=tol, min_step=1e-14, first_step=1e-4)
    out = np.empty((ts.size, PAPER_X0.size))
    t0 = time.perf_counter()
    dde.step_on_discontinuities()
    out[0] = PAPER_X0
    for k in range(1, ts.size):
        out[k] = dde.integrate(ts[k])
    return time.perf_counter() - t0, out


# ------------------------------------------------------------------ ddeint
def ddeint_run(h):
    from ddeint import ddeint

    A = -PAPER_L.copy()
    np.fill_diagonal(A, 0.0)
    rows, cols = np.nonzero(A)
    tw = THETA * A[rows, cols]
    n = PAPER_X0.size

    def rhs(Y, t):
        x = Y(t)
        yv = Y(t - DELAY)
        ueta = -K0 * (2.0 * yv + PAPER_B)
        w = np.abs(ueta)
        dy = yv[cols] - yv[rows]
        c = tw * dy + EPS * (w[rows] + w[cols]) * dy / np.maximum(SIGMA, np.abs(dy))
        return x * x + ueta + np.bincount(rows, c, minlength=n) - yv * yv

    k = int(round(T_END / h))
    tt = np.arange(k + 1) * h
    every = int(round(SAVE_DT / h))
    assert abs(every * h - SAVE_DT) < 1e-12, "--ddeint-h must divide 0.1"
    t0 = time.perf_counter()
    out = ddeint(rhs, lambda t: PAPER_X0.copy(), tt)
    return time.perf_counter() - t0, np.asarray(out)[::every]


def unavailable(exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()
    return f"unavailable: {type(exc).__name__}: {msg[0] if msg else ''}"[:300]


def _front(sidt_rows):
    """sidt's Pareto front: runs sorted by runtime whose error beats every faster run."""
    front, best = [], np.inf
    for r in sorted(sidt_rows, key=lambda r: r["runtime_s"]):
        if r["error"] < best:
            front.append(r)
            best = r["error"]
    return front


def _interp_ratio(sidt_rows, err, peer_runtime):
    """peer runtime / sidt runtime at exactly the peer's error, interpolating sidt's front
    log-linearly (None outside the front's error range)."""
    front = _front(sidt_rows)
    for a, b in zip(front, front[1:]):
        if a["error"] >= err >= b["error"]:
            w = (np.log(err) - np.log(a["error"])) / (np.log(b["error"]) - np.log(a["error"]))
            rt = np.exp(np.log(a["runtime_s"]) + w * (np.log(b["runtime_s"]) - np.log(a["runtime_s"])))
            return float(peer_runtime / rt)
    return None


def match(sidt_rows, err):
    ok = [r for r in sidt_rows if r["error"] <= err]
    return min(ok, key=lambda r: r["runtime_s"]) if ok else None


def fmt_s(v: float) -> str:
    return f"{v:.3f} s" if v >= 0.1 else f"{v * 1e3:.2f} ms"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    ap.add_argument("--quick", action="store_true",
                    help="repeats 1, jitcdde tolerances 1e-5, 1e-7, 1e-8 only, ddeint grid 0.01")
    ap.add_argument("--repeats", type=int, default=None, help="timed calls per configuration (best kept; default 3)")
    ap.add_argument("--ref-dt", type=float, default=None, help="reference RK4 step (default 2e-5)")
    ap.add_argument("--jit-tols", type=float, nargs="*", default=None, help="jitcdde atol = rtol values")
    ap.add_argument("--ddeint-h", type=float, default=None, help="ddeint grid spacing (default 0.005)")
    ap.add_argument("--no-peers", action="store_true", help="skip jitcdde and ddeint")
    args, _unknown = ap.parse_known_args(argv)
    quick = args.quick
    repeats = args.repeats or (1 if quick else 3)
    ref_dt = args.ref_dt or 2e-5
    jit_tols = tuple(args.jit_tols) if args.jit_tols is not None else (
        (1e-5, 1e-7, 1e-8) if quick else JIT_TOLS)
    ddeint_h = args.ddeint_h or (0.01 if quick else 0.005)

    t_start = time.perf_counter()
    import sidt

    p = load_problem(sidt)
    ts = save_times()

    # first call: numba cache load (or compile) + a short run
    t0 = time.perf_counter()
    sidt.simulate(p.with_(t_end=0.1, final_window=0.1), method="rk4", dt=1e-3)
    first_call = time.perf_counter() - t0

    # reference and its convergence check
    t0 = time.perf_counter()
    ref = sidt.simulate(p, method="rk4", dt=ref_dt, save_times=ts, kinks="locate").states[:, :, 0]
    ref2 = sidt.simulate(p, method="rk4", dt=2 * ref_dt, save_times=ts, kinks="locate",
                         kernel="general").states[:, :, 0]  # (global splits: independent)
    ref_s = time.perf_counter() - t0
    ref_conv = float(np.max(np.abs(ref - ref2)))

    def err(x):
        return float(np.max(np.abs(np.asarray(x) - ref)))

    sidt_rows = []
    for method, dts in SIDT_DTS.items():
        for dt in dts:
            tot, wall, x = sidt_run(sidt, p, method, dt, ts, repeats)
            sidt_rows.append({"method": method, "dt": dt, "steps": int(round(T_END / dt)),
                              "error": err(x), "runtime_s": tot, "wall_time_s": wall})

    # ---------------------------------------------------------------- peers
    peers: dict = {}
    if args.no_peers:
        peers["jitcdde"] = peers["ddeint"] = "skipped (--no-peers)"
    else:
        try:
            import jitcdde  # noqa: F401
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                dde, compile_s = jitcdde_build()
                rows = []
                for tol in jit_tols:
                    try:
                        best, x = np.inf, None
                        for _ in range(repeats):
                            el, x = jitcdde_run(dde, tol, ts)
                            best = min(best, el)
                        rows.append({"tol": tol, "error": err(x), "runtime_s": best})
                    except Exception as exc:  # noqa: BLE001 - a tolerance the peer cannot do
                        rows.append({"tol": tol, "error": None, "runtime_s": None,
                                     "failed": unavailable(exc).removeprefix("unavailable: ")})
            peers["jitcdde"] = {"version": _dist_version("jitcdde"), "compile_s": compile_s,
                                "runs": rows}
        except Exception as exc:  # noqa: BLE001
            peers["jitcdde"] = unavailable(exc)
        try:
            import ddeint  # noqa: F401
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                el, x = ddeint_run(ddeint_h)
            peers["ddeint"] = {"version": _dist_version("ddeint"),
                               "runs": [{"h": ddeint_h, "error": err(x), "runtime_s": el}]}
        except Exception as exc:  # noqa: BLE001
            peers["ddeint"] = unavailable(exc)

    matches = []
    for name, info in peers.items():
        if not isinstance(info, dict):
            continue
        for run in info["runs"]:
            if run.get("error") is None:
                continue
            m = match(sidt_rows, run["error"])
            knob = f"tol {run['tol']:g}" if "tol" in run else f"h {run['h']:g}"
            matches.append({
                "peer": name, "peer_setting": knob, "peer_error": run["error"],
                "peer_runtime_s": run["runtime_s"],
                "sidt_method": m and m["method"], "sidt_dt": m and m["dt"],
                "sidt_error": m and m["error"], "sidt_runtime_s": m and m["runtime_s"],
                "ratio": (run["runtime_s"] / m["runtime_s"]) if m else None,
                "ratio_interpolated": _interp_ratio(sidt_rows, run["error"], run["runtime_s"]),
            })

    jit_matched = [m for m in matches if m["peer"] == "jitcdde" and m["ratio"] is not None]
    targets = []
    if jit_matched:
        worst = min(jit_matched, key=lambda m: m["ratio"])
        targets.append({
            "name": f"sidt >= {TARGET_RATIO:g}x faster than jitcdde (after compile) at equal or better "
                    f"accuracy (min over {len(jit_matched)} matched tolerances)",
            "value": worst["ratio"], "threshold": TARGET_RATIO, "pass": bool(worst["ratio"] >= TARGET_RATIO)})
    smallest = min(r["error"] for r in sidt_rows)
    targets.append({"name": "reference converged: |ref(dt) - ref(2 dt)| < smallest sidt error / 4",
                    "value": ref_conv, "threshold": smallest / 4, "pass": bool(ref_conv < smallest / 4)})

    headline = [["sidt first call (cache load/compile)", first_call, "s"]]
    for r in sidt_rows:
        if r["method"] == "rk4":
            headline.append([f"sidt rk4 dt={r['dt']:g} runtime (error {r['error']:.1e})", r["runtime_s"], "s"])
    if isinstance(peers.get("jitcdde"), dict):
        headline.append(["jitcdde compile", peers["jitcdde"]["compile_s"], "s"])
    for m in matches:
        if m["ratio"] is not None:
            headline.append([f"{m['peer']} {m['peer_setting']} / sidt {m['sidt_method']} dt={m['sidt_dt']:g}",
                             m["ratio"], "x"])
    res = {
        "benchmark": "paper",
        "workload": {"scenario": SCENARIO, "switch": "sat", "sigma": SIGMA, "delay": DELAY,
                     "t_end": T_END, "save_dt": SAVE_DT, "n_saved": int(ts.size),
                     "error_metric": "max abs error over saved times and nodes"},
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "numba": __import__("numba").__version__, "platform": platform.platform(),
                    "cpus": os.cpu_count()},
        "quick": quick, "repeats": repeats,
        "sidt_first_call_s": first_call,
        "reference": {"method": "rk4+locate", "dt": ref_dt, "check_dt": 2 * ref_dt,
                      "max_abs_diff": ref_conv, "seconds_both": ref_s},
        "sidt": sidt_rows, "peers": peers, "matches": matches,
        "headline": headline, "targets": targets,
        "elapsed_s": time.perf_counter() - t_start,
    }

    # ---------------------------------------------------------------- report
    print(f"bench_paper: paper example (sat, sigma={SIGMA}), d={DELAY}, t in [0, {T_END:g}], "
          f"error = max |x - x_ref| over {ts.size} saved times")
    print(f"  reference: sidt rk4+locate dt={ref_dt:g}; |ref - rk4(dt={2 * ref_dt:g})| = {ref_conv:.2e} "
          f"({fmt_s(ref_s)} for both)")
    print(f"  sidt first call (numba cache load or compile): {fmt_s(first_call)}")
    print(f"  {'solver':<10} {'setting':<14} {'error':>9} {'runtime':>10} {'kernel':>10}")
    for r in sidt_rows:
        print(f"  {'sidt ' + r['method']:<10} {'dt ' + format(r['dt'], 'g'):<14} {r['error']:>9.2e} "
              f"{fmt_s(r['runtime_s']):>10} {fmt_s(r['wall_time_s']):>10}")
    for name, info in peers.items():
        if not isinstance(info, dict):
            print(f"  {name:<10} {info}")
            continue
        if "compile_s" in info:
            print(f"  {name:<10} {'compile':<14} {'':>9} {fmt_s(info['compile_s']):>10}")
        for run in info["runs"]:
            knob = f"tol {run['tol']:g}" if "tol" in run else f"h {run['h']:g}"
            if run.get("error") is None:
                print(f"  {name:<10} {knob:<14} failed: {run.get('failed')}")
            else:
                print(f"  {name:<10} {knob:<14} {run['error']:>9.2e} {fmt_s(run['runtime_s']):>10}")
    if matches:
        print("  matched accuracy (fastest sidt run with error <= the peer's):")
        for m in matches:
            if m["ratio"] is None:
                print(f"    {m['peer']} {m['peer_setting']} (error {m['peer_error']:.2e}): no sidt run "
                      "that accurate")
            else:
                print(f"    {m['peer']} {m['peer_setting']} (error {m['peer_error']:.2e}, "
                      f"{fmt_s(m['peer_runtime_s'])}) vs sidt {m['sidt_method']} dt={m['sidt_dt']:g} "
                      f"(error {m['sidt_error']:.2e}, {fmt_s(m['sidt_runtime_s'])}): "
                      f"ratio {m['ratio']:.1f}x"
                      + (f" (interpolated on sidt's error/runtime front: {m['ratio_interpolated']:.1f}x)"
                         if m["ratio_interpolated"] is not None else ""))
    for t in targets:
        print(f"  {'PASS' if t['pass'] else 'FAIL'}  {t['name']}  (measured {t['value']:.4g})")
    print(f"  total {res['elapsed_s']:.1f} s")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"  wrote {args.json}")
    return res


def _dist_version(name: str) -> str | None:
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001
        return None


if __name__ == "__main__":
    main(sys.argv[1:])

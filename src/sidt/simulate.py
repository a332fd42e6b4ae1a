"""``simulate(problem) -> Result``: the one entry point to the compiled kernel."""

from __future__ import annotations

import contextlib
import dataclasses
import time
from typing import Any, Sequence

import numpy as np

from .engine import abi, general as K, select
from .engine.compose import composed_models, kernel_rows
from .engine.select import memory_estimate
from .errors import ConfigError, SimulationError
from .integrators import get_method
from .problem import Problem, SolverOptions
from .results import Result, Status
from .batch_setup import (_batch_options, _choose_kernel, _delays, _mode, _steps,  # noqa: F401
                          batch_kernel, delay_steps)

__all__ = ["simulate", "simulate_batch", "batch_kernel", "delay_steps", "control_input",
           "memory_estimate"]


def _save_steps(nsteps: int, dt: float, save_every: int | None, save_times: Sequence[float] | None,
                save_dt: float) -> np.ndarray:
    if save_every is not None and save_times is not None:
        raise ConfigError("give save_every or save_times, not both")
    if save_times is not None:
        from .checks import real_array

        ts = real_array(save_times, "save_times", finite=True)
        if ts.ndim != 1:
            raise ConfigError("save_times must be 1-dimensional")
        idx = np.rint(ts / dt)
        off = np.abs(idx * dt - ts) > 1e-9 * np.maximum(1.0, np.abs(ts))
        if np.any(off):
            raise ConfigError(
                f"save_times[{int(np.flatnonzero(off)[0])}] = {ts[off][0]:g} is not on the step "
                f"grid (multiples of dt = {dt:g})"
            )
        if np.any(idx < 0) or np.any(idx > nsteps):
            raise ConfigError("save_times must lie in [0, t_end]")
        return np.unique(idx.astype(np.int64))
    every = save_every if save_every is not None else max(1, round(save_dt / dt))
    if isinstance(every, bool) or not isinstance(every, (int, float, np.integer)) \
            or int(every) != every or every < 1:
        raise ConfigError(f"save_every must be a positive integer, got {save_every!r}")
    count = nsteps // int(every) + 2
    avail = select.available_memory()
    if avail is not None and 8 * count > 0.5 * avail:   # checked before allocating
        raise ConfigError(
            f"saving every {int(every)} of {nsteps:.3g} steps keeps {count:.3g} samples, whose "
            f"time index alone needs about {select.fmt_bytes(8 * count)} of the {select.fmt_bytes(avail)} "
            "available; shorten t_end or save less often (save_dt, save_every)")
    steps = np.arange(0, nsteps + 1, int(every), dtype=np.int64)
    if steps[-1] != nsteps:
        steps = np.append(steps, nsteps)
    return steps


def simulate(
    problem: Problem,
    *,
    method: str | None = None,
    dt: float | None = None,
    save_every: int | None = None,
    save_times: Sequence[float] | None = None,
    blowup: float | None = None,
    throw: bool = True,
    parallel: str = "auto",
    kernel: str = "auto",
    kinks: str | None = None,
) -> Result:
    """Integrate ``problem`` with a fixed-step explicit method and the delay ring buffer.

    Parameters
    ----------
    problem : Problem
        What to simulate.
    method : {"euler", "heun", "rk4"}, optional
        Default ``problem.solver.method`` (``rk4`` unless the scenario says otherwise).
    dt : float, optional
        Step size; default ``problem.solver.dt`` (1e-3).  ``t_end`` and ``final_window``
        must be multiples of it, and a nonzero delay at least ``dt``.
    save_every : int, optional
        Save every k-th step (default: every ``problem.solver.save_dt`` = 0.01 time units).
        The final step is always saved.
    save_times : sequence of float, optional
        Save exactly at these times (multiples of ``dt``) instead.
    blowup : float, optional
        Divergence threshold on ``max |x_ik|`` (default 1e6).
    throw : bool
        If True (default), a singular input gain raises :class:`sidt.SimulationError`; if
        False it is returned as status ``singular_gain``.  Divergence never raises: it is a
        result (status ``diverged``, the trajectory kept up to the last finite state).
    parallel : {"auto", "nodes", "members", "serial"}
        Use of the cores (see :func:`simulate_batch`); results do not depend on it.
    kernel : {"auto", "fast", "lockstep", "general"}
        Which compiled kernel runs (see :func:`simulate_batch`); results do not depend on it
        (bitwise), except on networks of more than ``sidt.engine.fused.ONE_BLOCK_MAX`` nodes
        (the fast kernel's control effort, and RK4 on rings, whose fast copy uses fused
        multiply-adds and adds each node's edge terms in another order: equal to
        rounding) and with ``kinks="locate"``: the fast kernel
        splits each node's step at that node's corners, the general kernel splits the whole
        network's step at every corner (the same located points, both to the method's
        order; they differ by truncation error).
    kinks : {"step", "locate"}, optional
        Default ``problem.solver.kinks`` (``step``).  ``locate`` splits steps at the points
        where the SIDT law is not smooth (found in the stored past), which restores the
        method's order through the sat boundary layer; see ``docs/accuracy.md``.  It applies
        to the SIDT law (and gradient-consensus, which has no corner) with a constant delay
        ``d >= dt``; for ``d = 0`` and the smooth baseline laws steps are not split.  Delay
        models and per-node / per-edge delays raise :class:`ConfigError`.

    Returns
    -------
    Result
    """
    if not isinstance(problem, Problem):
        raise ConfigError(f"simulate expects a sidt.Problem, got {type(problem).__name__}")
    return simulate_batch([problem], method=method, dt=dt, save_every=save_every,
                          save_times=save_times, blowup=blowup, throw=throw, parallel=parallel,
                          kernel=kernel, kinks=kinks)[0]


def simulate_batch(
    problems: Sequence[Problem],
    *,
    method: str | None = None,
    dt: float | None = None,
    save_every: int | None = None,
    save_times: Sequence[float] | None = None,
    blowup: float | None = None,
    throw: bool = True,
    parallel: str = "auto",
    kernel: str = "auto",
    kinks: str | None = None,
) -> list[Result]:
    """Simulate B problems in one call (members in parallel); returns one Result per problem.

    The problems must share the network, the plant, the cost family (parameters may differ),
    the controller law (gains and switch may differ), ``t_end``, ``final_window`` and
    ``history_input``; they may differ in delay, initial history, gains, sigma and cost
    parameters.  Solver options come from ``problems[0].solver`` unless given here.  Each
    member has its own status: one diverging member does not stop the others.  Results are
    identical to calling :func:`simulate` on each problem.

    ``parallel`` picks how the cores are used: ``members`` (batch members in parallel; the
    default ``auto``), ``nodes`` (one member at a time, node loops in parallel: opt-in for
    one large network on otherwise idle cores — about 2x on 2 idle cores at n = 10^6, much
    slower when the cores are shared), or ``serial`` (one thread).  Members run on as many
    threads as numba's thread count (``NUMBA_NUM_THREADS``, ``numba.set_num_threads``;
    :mod:`sidt.engine.members`), node loops on numba's own threads.  All modes give identical
    results.

    ``kernel`` picks the compiled loop (``docs/kernels.md``): ``fast``, the fused
    one-pass-per-step kernel of :mod:`sidt.engine.fused` (the SIDT law or
    gradient-consensus, a constant delay ``d >= dt`` (``>= 2 dt`` for rk4), state dimension
    1, or 2 to 4 on its vector loop, :mod:`sidt.engine.fused.vector`, which gives the
    general kernel's bits); ``lockstep`` (:mod:`sidt.engine.lockstep`), the members of such a batch together,
    the member axis innermost, for at least ``sidt.engine.lockstep.MIN_BATCH`` members of
    at most ``sidt.engine.fused.ONE_BLOCK_MAX`` nodes with ``kinks="step"``; ``general``,
    the kernel for everything; ``auto`` (default) the first of these that applies.  A
    named kernel that cannot run the batch raises :class:`sidt.ConfigError` saying why.
    With ``kinks="step"`` all give the same bits, except on networks larger than
    ``ONE_BLOCK_MAX`` nodes: the fused kernel sums the control effort block by block, and
    its RK4 ring copy uses fused multiply-adds (``sidt.engine.fused``, "Fused
    multiply-adds"), rounding differences that the sign switch can grow to the
    chattering's size.  With ``kinks="locate"`` the fused kernel splits each node's step
    at its own corners and the general kernel the whole network's step (equal to
    truncation error; ``docs/accuracy.md``).
    """
    problems, opts = _batch_options(problems, method, dt, blowup, kinks)
    first = problems[0]
    rk = get_method(opts.method)
    h = float(opts.dt)
    nsteps = _steps(first.t_end, h, "t_end")
    nwin = _steps(first.final_window, h, "final_window")
    n, m = first.n, first.dim
    B = len(problems)
    splits, node_d, edge_d, hetero, use_tab, s_tab = _delays(problems, opts, rk, h, nsteps)
    nz = _controller_states(first)
    if rk.adaptive:
        from .engine.adaptive import reason

        why = reason(problems, opts, use_tab, hetero, nz)
        if why is not None:
            raise ConfigError(f"method 'bs23': {why}")
    kmax = max(k for k, _ in splits)
    # constant histories need one sample each (the kernel broadcasts it over the past)
    H = 1 if all(p.history.kind == "constant" for p in problems) else kmax + 2
    save = _save_steps(nsteps, h, save_every, save_times, opts.save_dt)
    ctrl_p = np.ascontiguousarray(np.stack([p.controller.params() for p in problems]))
    mode = _mode(parallel)
    chosen = _choose_kernel(problems, opts, rk, splits, use_tab, hetero, ctrl_p, kernel, mode,
                            float(B) * n * nsteps)
    import numba

    use_lock, use_fast = chosen == "lockstep", chosen in ("fast", "lockstep")
    select.check_memory(B, n, m, kmax, rk.hermite(), H, save.size, chosen,
                        1 if mode == "serial" else numba.get_num_threads(),
                        "nodes" if mode == "nodes" and not use_lock else "members")
    hist_x = np.empty((B, H, n, m))
    hist_dx = np.empty((B, H, n, m))
    dx_end = np.empty((B, n, m))
    for b, p in enumerate(problems):
        hist_x[b], hist_dx[b], dx_end[b] = p.history.on_grid(n, m, h, H)
    optima = [p.optimum for p in problems]

    # (save, member, node, dim) with each member's block contiguous: the general and fused
    # kernels take one member at a time (one compiled signature for every B); the lock-step
    # kernel writes the whole array, in its own layout
    outs = _outputs(B, save.size, n, m, use_lock)
    out_x, last_x, win_min, win_max, win_mean, stats = outs
    # (the rows the kernels read: kernel_rows adds the code column that the composed loops
    # of an expression model read)
    composed = composed_models(first.plant, first.costs)
    cost_p = (np.ascontiguousarray(kernel_rows(first.costs, composed))[None] if B == 1 else
              np.ascontiguousarray(np.stack([kernel_rows(p.costs, composed) for p in problems])))
    xstar = np.ascontiguousarray(np.stack([o.x_star for o in optima]).astype(float))
    plant_p = np.ascontiguousarray(kernel_rows(first.plant, composed), dtype=float)

    def general_args() -> tuple:
        # (built only for the general kernel: x0 is a copy of the last history sample;
        # controller states start at 0)
        x0 = np.ascontiguousarray(hist_x[:, -1])
        z0 = np.zeros((B, n, nz))
        return (
            x0, z0, hist_x, hist_dx, dx_end,
            first.network.indptr, first.network.indices, first.network.weights,
            plant_p, cost_p, ctrl_p,
            float(first.plant.g_min), np.ascontiguousarray(rk.A, float), np.asarray(rk.b, float),
            np.asarray(rk.c, float), rk.hermite(), h, nsteps,
            np.array([k for k, _ in splits], np.int64), np.array([f for _, f in splits]),
            s_tab, use_tab, node_d, edge_d, hetero, first.history_input == "zero", opts.kinks == "locate",
            save, nsteps - nwin, float(opts.blowup), xstar,
            out_x, last_x, win_min, win_max, win_mean, stats,
        )

    counts = None
    loop = None if use_fast else _general_loop(problems, opts, rk, mode)
    # the kernels compile (or load from numba's cache) their loop before the members run and
    # return the seconds that took: wall_time is the run alone, compile_time that
    t0 = time.perf_counter()
    if use_lock:
        from .engine import lockstep as KL

        with _threads(1 if mode == "serial" else None):
            compile_s = KL.run(hist_x, hist_dx, dx_end, first.network, plant_p, cost_p,
                               ctrl_p, rk, h, nsteps, splits[0][0], splits[0][1],
                               first.history_input == "zero", save, nsteps - nwin, opts.blowup,
                               xstar, out_x, last_x, win_min, win_max, win_mean, stats,
                               models=(first.plant, first.costs, first.controller.law))
    elif use_fast:
        from .engine import fused as KF

        with _threads(1 if mode == "serial" else None):
            compile_s = KF.run("nodes" if mode == "nodes" else "members", hist_x, hist_dx,
                               dx_end, first.network, plant_p, cost_p, ctrl_p,
                               first.plant.g_min, rk, h, nsteps,
                               np.array([k for k, _ in splits], np.int64),
                               np.array([f for _, f in splits]), first.history_input == "zero",
                               save, nsteps - nwin, opts.blowup, xstar, out_x, last_x, win_min,
                               win_max, win_mean, stats, locate=opts.kinks == "locate",
                               models=(first.plant, first.costs, first.controller.law))
    elif rk.adaptive:
        compile_s, counts = _run_adaptive(loop, mode, problems, opts, h, nsteps, hist_x,
                                          hist_dx, dx_end, plant_p, cost_p, ctrl_p, save,
                                          nsteps - nwin, xstar, outs)
    else:
        with _threads(1 if mode == "serial" else None):
            # a node-parallel loop takes the members one at a time; user callables have
            # only the members loops, which then run the members on threads
            threads = 1 if loop.targetoptions.get("parallel") else numba.get_num_threads()
            compile_s = K.run_batch(loop, threads, *general_args())
    wall = time.perf_counter() - t0 - compile_s
    results = []
    for b, problem in enumerate(problems):
        # (B > 1: each result owns a copy of its trajectory, not a view of the whole batch's)
        states = out_x[:, b] if B == 1 else out_x[:int(stats[b, abi.S_SAVED]), b].copy()
        results.append(_finish(problem, opts, optima[b], stats[b], save, states, last_x[b],
                               win_min[b], win_max[b], win_mean[b], nwin, h, wall / B,
                               compile_s / B, throw, None if counts is None else counts[b]))
    return results


def _general_loop(problems: list[Problem], opts: SolverOptions, rk: Any, mode: str) -> Any:
    """The general kernel's compiled loop for the batch: the error-controlled one for an
    adaptive method (node-parallel in ``nodes`` mode), else the member loop of the mode,
    the kink mode and the delays (:func:`sidt.engine.general_loops.kernel_for`)."""
    first = problems[0]
    if rk.adaptive:
        entry = K.ADAPTIVE_NODES_LOOP if mode == "nodes" else K.ADAPTIVE_LOOP
    else:
        entry = K.member_loop_name("nodes" if mode == "nodes" else "members",
                                   opts.kinks == "locate", K.needs_full_loop(problems))
    return K.kernel_for(first.plant, first.costs, entry, law=first.controller.law)


def _run_adaptive(loop: Any, mode: str, problems: list[Problem], opts: SolverOptions, h: float,
                  nsteps: int, hist_x: np.ndarray, hist_dx: np.ndarray, dx_end: np.ndarray,
                  plant_p: np.ndarray, cost_p: np.ndarray, ctrl_p: np.ndarray,
                  save: np.ndarray, win_start: int, xstar: np.ndarray,
                  outs: tuple) -> tuple[float, np.ndarray]:
    """Run the batch on the error-controlled ``loop`` (:mod:`sidt.engine.adaptive`): the
    members on threads, or (a node-parallel loop) one at a time.  Returns the compile
    seconds and the members' step counts (:data:`sidt.engine.adaptive.COUNTS`)."""
    import numba

    from .engine import adaptive as KA

    first = problems[0]
    counts = np.zeros((len(problems), len(KA.COUNTS)))
    threads = (1 if mode == "serial" or loop.targetoptions.get("parallel")
               else numba.get_num_threads())
    net = first.network
    compile_s = KA.run_batch(
        loop, threads, np.ascontiguousarray(hist_x[:, -1]), hist_x, hist_dx, dx_end,
        net.indptr, net.indices, net.weights, plant_p, cost_p, ctrl_p,
        float(first.plant.g_min), h, np.array([p.delay for p in problems], float), nsteps,
        float(opts.rtol), float(opts.atol), first.history_input == "zero", save, win_start,
        float(opts.blowup), xstar, *outs, counts)
    return compile_s, counts


def _outputs(B: int, S: int, n: int, m: int, lockstep: bool) -> tuple:
    """What the kernels write: the saved states (NaN until written), the last state, the
    final window's per-node min / max and mean sums, and each member's status row."""
    out_x = (np.full((S, B, n, m), np.nan) if lockstep
             else np.full((B, S, n, m), np.nan).transpose(1, 0, 2, 3))
    return (out_x, np.empty((B, n, m)), np.full((B, n, m), np.inf), np.full((B, n, m), -np.inf),
            np.zeros((B, m)), np.zeros((B, abi.N_STATS)))


def _controller_states(problem: Problem) -> int:
    """Controller states per node of ``problem``'s law; rejects laws the costs cannot serve."""
    ctrl = problem.controller
    fam = problem.costs.family
    if "hess" in ctrl.declaration.needs and not (
            problem.costs.builtin or problem.costs.expression is not None
            or (fam is not None and "hess" in fam.formulas)):
        raise ConfigError(f"controller {ctrl.name!r} needs the Hessians of the costs: use a "
                          "built-in cost family (sidt.costs), sidt.costs.expression (its "
                          "Hessian is derived), a cost family with a 'hess' formula, or "
                          "another controller for user-callable costs")
    return int(ctrl.state_dim(problem.dim))


@contextlib.contextmanager
def _threads(count: int | None):
    """Run with ``count`` numba threads (None: leave the setting alone)."""
    import numba

    if count is None:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(count)
    try:
        yield
    finally:
        numba.set_num_threads(old)


def _finish(problem: Problem, opts: SolverOptions, opt: Any, st: np.ndarray, save: np.ndarray,
            out_x: np.ndarray, last_x: np.ndarray, wmin: np.ndarray, wmax: np.ndarray,
            wmean: np.ndarray, nwin: int, h: float, wall: float, compile_s: float,
            throw: bool, counts: np.ndarray | None = None) -> Result:
    code = int(st[abi.S_STATUS])
    saved = int(st[abi.S_SAVED])
    times = save[:saved] * h
    states = np.ascontiguousarray(out_x[:saved])
    config = problem.to_dict()
    config["simulation"].update(dataclasses.asdict(opts))  # the options this run used
    t_fail = None
    if code == abi.STATUS_OK:
        status, message = Status.SUCCESS, f"reached t_end = {problem.t_end:g}"
        last_time = problem.t_end
    elif code == abi.STATUS_DIVERGED:
        t_fail = float(st[abi.S_FAIL_STEP] * h)
        last_time = float(st[abi.S_LAST_STEP] * h)
        status = Status.DIVERGED
        message = (f"diverged at t = {t_fail:.6g}: a state left |x| <= {opts.blowup:g} (or became "
                   f"non-finite); trajectory kept up to t = {last_time:.6g}")
        if counts is not None:  # (bs23: its step size can fall below its floor)
            from .engine.adaptive import FAIL_STEP_SIZE, STEP_FLOOR

            if st[abi.S_FAIL_NODE] == FAIL_STEP_SIZE:
                message = (f"diverged at t = {t_fail:.6g}: the step size fell below "
                           f"{STEP_FLOOR:g} x max(1, t_end) without meeting rtol = "
                           f"{opts.rtol:g}, atol = {opts.atol:g} (the solution is not smooth "
                           f"enough there, or blows up); trajectory kept up to t = "
                           f"{last_time:.6g}")
    else:
        t_fail = float(st[abi.S_FAIL_STEP] * h)
        node = int(st[abi.S_FAIL_NODE])
        y = last_x[node]
        gval = problem.plant.gain(last_x)[node]
        message = (f"input gain g_{node}(x) = {gval:.3g} at node {node}, x = {np.array2string(y, precision=4)}, "
                   f"t = {t_fail:.6g} (controller evaluated at the delayed time): |g| <= g_min = "
                   f"{problem.plant.g_min:g} violates Assumption 1 (g bounded away from zero)")
        if throw:
            raise SimulationError(message)
        status = Status.SINGULAR_GAIN
        last_time = t_fail
    if status is Status.DIVERGED and (times.size == 0 or last_time > times[-1] + 0.5 * h):
        # keep the last finite state in the trajectory too
        times = np.append(times, last_time)
        states = np.concatenate([states, last_x[None]], axis=0)
    metrics = _metrics(problem, opt, status, st, wmin, wmax, wmean, nwin, h)
    if counts is not None:  # (the error-controlled method's steps and evaluations)
        from .engine.adaptive import COUNTS

        metrics.update({key: int(v) for key, v in zip(COUNTS, counts)})
    return Result(times=times, states=states, status=status, message=message, t_fail=t_fail,
                  last_state=last_x.copy(), last_time=last_time, config=config, metrics=metrics,
                  problem=problem, wall_time=wall, compile_time=compile_s)


def _metrics(problem: Problem, opt: Any, status: Status, st: np.ndarray, wmin: np.ndarray,
             wmax: np.ndarray, wmean: np.ndarray, nwin: int, h: float) -> dict[str, Any]:
    base: dict[str, Any] = {
        "x_star": opt.x_star,
        "phi_star": opt.phi_star,
        "final_window": problem.final_window,
        "window_start": problem.t_end - problem.final_window,
    }
    count = st[abi.S_WIN_COUNT]
    base["control_effort"] = float(st[abi.S_EFFORT])
    keys = ("final_mean", "consensus_error", "final_spread", "optimality_gap", "ultimate_bound", "cost_gap")
    if status is not Status.SUCCESS or count == 0:
        return {**base, **{k: None for k in keys}}
    final_mean = wmean / count
    return {
        **base,
        "final_mean": final_mean,
        "consensus_error": float(st[abi.S_MAX_CONS]),
        "final_spread": float(np.max(wmax - wmin)),
        "optimality_gap": float(np.linalg.norm(final_mean - opt.x_star)),
        "ultimate_bound": float(st[abi.S_MAX_UB]),
        "cost_gap": float(st[abi.S_SUM_COST] / count - opt.phi_star),
    }


def control_input(problem: Problem, y: np.ndarray) -> np.ndarray:
    """The controller output ``u = xi(y)`` for states ``y`` (shape (n, m)), computed by the
    same compiled law the simulator applies (``y`` plays the delayed state ``x(t - d)``;
    a controller with internal states, such as pi-consensus, is evaluated at ``z = 0``).

    Raises SimulationError if ``|g_i(y_i)| <= g_min`` for some node.
    """
    y = np.ascontiguousarray(y, dtype=float)
    if y.shape != (problem.n, problem.dim):
        raise ConfigError(f"y must have shape ({problem.n}, {problem.dim}), got {y.shape}")
    out = np.empty_like(y)
    z = np.zeros((problem.n, _controller_states(problem)))
    fn = K.kernel_for(problem.plant, problem.costs, "eval_feedback", law=problem.controller.law)
    composed = composed_models(problem.plant, problem.costs)
    bad = fn(y, z, problem.network.indptr, problem.network.indices, problem.network.weights,
             np.ascontiguousarray(kernel_rows(problem.plant, composed), dtype=float),
             np.ascontiguousarray(kernel_rows(problem.costs, composed), dtype=float),
             problem.controller.params(),
             float(problem.plant.g_min), out)
    if bad >= 0:
        raise SimulationError(f"input gain g_{bad}(y) is zero at node {bad} (Assumption 1)")
    return out

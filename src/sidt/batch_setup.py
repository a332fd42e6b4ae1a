"""How a batch will run, before anything is allocated: the batch checked (one network, plant,
cost family and law), the solver options it uses, each member's delay on the step grid
checked against its controller, and the kernel that runs it (:func:`batch_kernel`).
:func:`sidt.simulate.simulate_batch` is the front end that calls these."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from .delays import delay_table
from .engine import select
from .errors import ConfigError
from .integrators import get_method
from .problem import Problem, SolverOptions

__all__ = ["batch_kernel", "delay_steps"]

_TOL = 1e-9

#: most steps a run may take (the kernels count steps in int64; 10^15 RK4 steps of even one
#: node would take years)
_MAX_STEPS = 10 ** 15


def delay_steps(delay: float, dt: float) -> tuple[int, float]:
    """Split ``delay = (K + frac) dt`` with integer ``K >= 1`` (or ``(0, 0.0)`` for d = 0).

    Raises ConfigError when ``0 < delay < dt`` (the past would be needed inside the step).
    """
    if delay == 0:
        return 0, 0.0
    r = delay / dt
    if r < 1 - _TOL:
        raise ConfigError(
            f"dt = {dt:g} is larger than the delay {delay:g}; choose dt <= delay "
            f"(e.g. dt = {delay / 10:g}) or delay = 0"
        )
    if not math.isfinite(r) or r > _MAX_STEPS:
        raise ConfigError(f"the delay {delay:g} is {r:.2g} steps of dt = {dt:g}, more than the "
                          f"{_MAX_STEPS:.0e} a run can take; choose a smaller delay")
    k = int(math.floor(r + _TOL))
    frac = r - k
    if frac < _TOL:
        frac = 0.0
    return k, frac


def _steps(span: float, dt: float, field: str) -> int:
    r = span / dt
    if not math.isfinite(r) or r > _MAX_STEPS:
        raise ConfigError(f"{field} = {span:g} is {r:.2g} steps of dt = {dt:g}, more than the "
                          f"{_MAX_STEPS:.0e} a run can take; shorten {field} or enlarge dt")
    k = round(r)
    if abs(r - k) > 1e-6 * max(1.0, r):
        raise ConfigError(f"{field} = {span:g} is not a multiple of dt = {dt:g}; adjust one of them")
    return int(k)


def _check_batch(problems: Sequence[Problem]) -> None:
    first = problems[0]
    for b, p in enumerate(problems[1:], start=1):
        if not isinstance(p, Problem):
            raise ConfigError(f"problems[{b}] is a {type(p).__name__}, not a sidt.Problem")
        net_same = p.network is first.network or (
            np.array_equal(p.network.indptr, first.network.indptr)
            and np.array_equal(p.network.indices, first.network.indices)
            and np.array_equal(p.network.weights, first.network.weights))
        if not net_same:
            raise ConfigError(f"problems[{b}] has another network; a batch shares one network")
        same_hooks = (p.plant.builtin and first.plant.builtin) or (
            p.plant.f is first.plant.f and p.plant.g is first.plant.g
            and p.plant.g_min == first.plant.g_min)
        if p.plant is not first.plant and not (
                same_hooks and np.array_equal(p.plant.params, first.plant.params)):
            raise ConfigError(f"problems[{b}] has another plant; a batch shares one plant")
        # (the built-in families share one hook, so the family is told by name: quadratic
        # with m = 1 has the rows' shape of quadratic-scalar)
        if (p.costs.value is not first.costs.value or p.costs.params.shape != first.costs.params.shape
                or p.costs.builtin != first.costs.builtin or p.costs.name != first.costs.name):
            raise ConfigError(f"problems[{b}] has costs of another family or shape; a batch may "
                              "differ in cost parameters only")
        for key in ("t_end", "final_window", "history_input"):
            if getattr(p, key) != getattr(first, key):
                raise ConfigError(f"problems[{b}].{key} = {getattr(p, key)!r} differs from "
                                  f"problems[0].{key} = {getattr(first, key)!r}; a batch shares it")
        if p.controller.law is not first.controller.law:
            raise ConfigError(f"problems[{b}] uses another controller ({p.controller.name}, not "
                              f"{first.controller.name}); a batch shares the law")


def batch_kernel(problems: Sequence[Problem], *, method: str | None = None,
                 dt: float | None = None, parallel: str = "auto", kernel: str = "auto",
                 kinks: str | None = None) -> str:
    """The kernel :func:`simulate_batch` would run ``problems`` on with these options:
    ``"general"``, ``"fast"`` or ``"lockstep"`` (nothing is simulated or compiled).

    A short warm-up run that should compile what the full runs will use passes this as
    its ``kernel``: ``kernel="auto"`` takes the run's length into account for models of
    your own (:func:`sidt.engine.select.choose`).
    """
    problems, opts = _batch_options(problems, method, dt, None, kinks)
    rk = get_method(opts.method)
    h = float(opts.dt)
    nsteps = _steps(problems[0].t_end, h, "t_end")
    splits, _, _, hetero, use_tab, _ = _delays(problems, opts, rk, h, nsteps)
    ctrl_p = np.ascontiguousarray(np.stack([p.controller.params() for p in problems]))
    return _choose_kernel(problems, opts, rk, splits, use_tab, hetero, ctrl_p, kernel,
                          _mode(parallel), float(len(problems)) * problems[0].n * nsteps)


def _batch_options(problems: Sequence[Problem], method: str | None, dt: float | None,
                   blowup: float | None, kinks: str | None) -> tuple[list[Problem], Any]:
    """The batch as a checked list, and the solver options its run uses."""
    problems = list(problems)
    if not problems:
        raise ConfigError("simulate_batch needs at least one problem")
    if not isinstance(problems[0], Problem):
        raise ConfigError(f"problems[0] is a {type(problems[0]).__name__}, not a sidt.Problem")
    _check_batch(problems)
    opts = dataclasses.replace(
        problems[0].solver,
        **{k: v for k, v in {"method": method, "dt": dt, "blowup": blowup, "kinks": kinks}.items()
           if v is not None},
    )
    return problems, opts


def _mode(parallel: str) -> str:
    """The parallel mode ``parallel`` names (``auto``: ``members``)."""
    if parallel not in ("auto", "members", "nodes", "serial"):
        raise ConfigError(f"parallel must be auto, members, nodes or serial; got {parallel!r}")
    # node-parallel loops pay a thread hand-off per loop (~10 per step); measured on this
    # 2-core machine they are ~2x faster only when the cores are otherwise idle and up to
    # 10x slower when another process competes, so they are opt-in ("nodes")
    return "members" if parallel == "auto" else parallel


def _choose_kernel(problems: list[Problem], opts: SolverOptions, rk: Any, splits: list,
                   use_tab: np.ndarray, hetero: np.ndarray, ctrl_p: np.ndarray, kernel: str,
                   mode: str, work: float) -> str:
    """The kernel that runs the batch (:func:`sidt.engine.select.choose`), told whether the
    fused or lock-step loop it would run is compiled already."""
    first = problems[0]
    entry = "nodes" if mode == "nodes" else "members"
    models = (first.plant, first.costs, first.controller.law)

    def ready(which: str) -> bool:
        from .engine import fused as KF, lockstep as KL
        from .engine.compose import is_compiled

        loop = (KL.chunk_loop(models) if which == "lockstep" else
                KF.member_loop(entry, opts.kinks == "locate", rk, models))
        return is_compiled(loop)

    return select.choose(problems, rk, splits, use_tab, hetero, ctrl_p, kernel,
                         opts.kinks == "locate", work=work, ready=ready)


def _delays(problems: list[Problem], opts: SolverOptions, rk: Any, h: float,
            nsteps: int) -> tuple:
    """Each member's delay on the grid of step ``h``, checked against its controller.

    Returns
    -------
    tuple
        ``splits`` (per member ``(K, frac)``, ``d = (K + frac) h``; for per-node / per-edge
        delays and delay models ``K`` covers the largest lag), ``node_d``, ``edge_d`` (per-node
        and per-edge delays in steps: one column when no member has them), ``hetero`` (per
        member: such delays are used), ``use_tab`` (per member: a delay model's table of
        delayed times is used) and ``s_tab`` (those tables, per member, step and stage).
    """
    first = problems[0]
    n = first.n
    B = len(problems)
    splits: list = []
    tables: list = []
    nnz = first.network.indices.size
    # per-node / per-edge delays in steps (one column when no member has them: the kernels
    # read them only for such members; at n = 10^6 the full arrays are 24 MB)
    any_hetero = any(p.hetero for p in problems)
    node_d = np.zeros((B, n if any_hetero else 1))
    edge_d = np.zeros((B, nnz if any_hetero else 1))
    hetero = np.zeros(B, dtype=np.bool_)
    for b, p in enumerate(problems):
        if p.hetero:
            if not p.controller.declaration.per_node_delays:
                raise ConfigError(f"controller {p.controller.name!r} does not support per-node / "
                                  "per-edge delays (use one input delay, delay = d)")
            nd, ed = p.actuator_delays / h, p.edge_delays / h
            nd = np.where(np.abs(nd - np.rint(nd)) < 1e-9, np.rint(nd), nd)
            ed = np.where(np.abs(ed - np.rint(ed)) < 1e-9, np.rint(ed), ed)
            rows = np.repeat(np.arange(n), np.diff(first.network.indptr))
            lags = np.concatenate([nd, nd[rows] + ed])
            pos = lags[lags > 0]
            if pos.size and pos.min() < 1 - _TOL:
                raise ConfigError(f"a per-node / per-edge delay of {pos.min() * h:g} is below dt = {h:g}; "
                                  "use dt <= the smallest nonzero delay")
            hetero[b] = pos.size > 0
            node_d[b], edge_d[b] = nd, ed
            splits.append((int(np.ceil(lags.max() - _TOL)) if pos.size else 0, 0.0))
            tables.append(None)
        elif p.delay_model is None:
            splits.append(delay_steps(p.delay, h))
            tables.append(None)
        else:
            tab = delay_table(p.delay_model, nsteps, h, np.asarray(rk.c, float))
            lag = np.arange(nsteps)[:, None] - tab
            splits.append((max(1, int(np.ceil(lag.max() - 1e-9))), 0.0))
            tables.append(tab)
    for b, p in enumerate(problems):
        decl = p.controller.declaration
        if tables[b] is not None and not decl.delay_models:
            raise ConfigError(f"controller {decl.name!r} needs a constant delay; got a delay model "
                              "(time-varying or sampled): use delay = d or another controller")
        if decl.delay_on_grid and splits[b][1] != 0.0:
            raise ConfigError(f"controller {decl.name!r} needs a delay that is a multiple of dt; "
                              f"got d = {p.delay:g} with dt = {h:g}: pick dt = d / k (integer k) "
                              "or another controller")
    use_tab = np.array([t is not None for t in tables])
    if opts.kinks == "locate" and (use_tab.any() or hetero.any()):
        raise ConfigError("kinks = 'locate' finds the corners of the law on one constant delay's "
                          "stored interval; it is not implemented for delay models or per-node / "
                          "per-edge delays: use kinks = 'step'")
    if use_tab.any():
        s_tab = np.zeros((B, nsteps, rk.c.size))
        for b, t in enumerate(tables):
            if t is not None:
                s_tab[b] = t
    else:
        s_tab = np.zeros((B, 1, 1))
    return splits, node_d, edge_d, hetero, use_tab, s_tab

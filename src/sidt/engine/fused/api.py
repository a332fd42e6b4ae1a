"""The fused kernel from Python: its scope (:func:`supports`), ring size, the step's points
and :func:`run`."""

from __future__ import annotations

from typing import Any, Sequence
import numba as nb
import numpy as np

from ...controllers.sidt import SIDT_LAW
from ...families.scalar import USER_CODE
from ..abi import N_STATS
from ..compose import composed_models, for_models, kernel_rows, scalar_models_reason
from .common import FAST_METHODS, TILE_STEPS, _COST_CODES, _PLANT_CODES, block_size
from .driver import MEMBER_LOOPS, run_batch_fast
from .stencil_runs import stencil_runs

# ------------------------------------------------------------- Python side


def ring_slots(K: int, hermite: bool, tile: int | None = None) -> int:
    """Slots of the fused kernel's ring for a delay of ``K`` steps: K + 3, and for RK4
    (``hermite``) the ``min(tile, K - 1) - 1`` more that its step tiles may need ("Step
    tiles"; ``tile`` defaults to :data:`TILE_STEPS`).  For RK4 an upper bound, which
    :func:`sidt.engine.select.memory_estimate` uses: the ring has these slots where the RK4
    stencil copy may run in tiles (stencil runs, the paper's plant with quadratic costs of
    uniform coefficients, the classic tableau, the delay on the grid, no located kinks),
    else K + 3."""
    tile = TILE_STEPS if tile is None else tile
    return K + 2 + (max(1, min(tile, K - 1)) if hermite else 1)

def supports(problems: Sequence[Any], method: Any, splits: Sequence[tuple[int, float]],
             use_tab: np.ndarray, hetero: np.ndarray, ctrl_p: np.ndarray,
             locate: bool = False) -> str | None:
    """Why the fused kernel cannot run this batch, or None when it can.

    Parameters
    ----------
    problems : sequence of Problem
        The batch (sharing network, plant and cost family).
    method : type
        The Runge-Kutta class (:mod:`sidt.integrators`).
    splits : sequence of (int, float)
        ``(K, frac)`` per member, ``d = (K + frac) dt``.
    use_tab, hetero : numpy.ndarray of bool
        Per member: a delay model's table is used; per-node / per-edge delays are used.
    ctrl_p : numpy.ndarray, shape (B, C)
        Controller parameter vectors (``ctrl_p[:, 0]`` is the controller code).
    locate : bool
        ``kinks="locate"`` (the vector loop for m > 1, :mod:`sidt.engine.fused.vector`,
        does not locate them).

    Returns
    -------
    str or None
    """
    first = problems[0]
    if first.dim != 1:
        from .vector import supports as vector_supports

        return vector_supports(problems, method, splits, use_tab, hetero, locate)
    why = scalar_models_reason(first.plant, first.costs)
    if why is not None:
        return why
    if method.name not in FAST_METHODS:
        return f"method {method.name!r} is not one of {', '.join(FAST_METHODS)}"
    composed = composed_models(first.plant, first.costs)
    rows = kernel_rows(first.plant, composed)
    pcode = float(rows[0, 0])
    codes = (USER_CODE,) if composed and first.plant.family is not None else _PLANT_CODES
    if pcode not in codes or np.any(rows[:, 0] != pcode):
        return f"plant family code {pcode:g} is not implemented by the fused step"
    codes = (USER_CODE,) if composed and first.costs.family is not None else _COST_CODES
    for p in problems:
        cc = kernel_rows(p.costs, composed)[:, 0]
        if float(cc[0]) not in codes or np.any(cc != cc[0]):
            return f"cost family code {float(cc[0]):g} is not implemented by the fused step"
    return law_and_delay_reason(problems, method, splits, use_tab, hetero, "the fused step")


def law_and_delay_reason(problems: Sequence[Any], method: Any, splits: Sequence[tuple[int, float]],
                         use_tab: np.ndarray, hetero: np.ndarray, what: str) -> str | None:
    """The checks the fused step and the vector loop (``what``, for the message) share: the
    SIDT law, a constant delay of at least one step (two for the Hermite reads of RK4), no
    delay model, no per-node / per-edge delays.  None when they pass."""
    for p in problems:
        if p.controller.law.root is not SIDT_LAW:
            return (f"the controller {p.controller.name!r} does not run the SIDT law ({what} "
                    "implements sidt and gradient-consensus)")
    if np.any(use_tab):
        return "a delay model (time-varying delay) is used"
    if np.any(hetero):
        return "per-node / per-edge delays are used"
    kmin = 2 if method.hermite() else 1
    for k, _ in splits:
        if k < kmin:
            return (f"the delay is {k} step(s) of dt; {what} needs d >= {kmin} dt"
                    + (" for rk4" if kmin == 2 else " (d = 0 runs on the general kernel)"))
    return None


def method_points(method: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The distinct delayed times of a step (``c`` values, first stage of each), the point
    of each stage, and the stage whose feedback is carried to the next step (-1: none)."""
    cs = np.asarray(method.c, float)
    pts: list[float] = []
    first: list[int] = []
    stage_pt = np.empty(cs.size, np.int64)
    for j, c in enumerate(cs):
        if c not in pts:
            pts.append(float(c))
            first.append(j)
        stage_pt[j] = pts.index(c)
    carry = -1
    for j, c in enumerate(cs):
        if c == 1.0:
            carry = j
    return np.array(pts), np.array(first, np.int64), stage_pt, carry


def member_loop(entry: str, locate: bool, method: Any, models: tuple) -> Any:
    """The member loop :func:`run` calls (``entry``, ``locate`` and ``models`` as there),
    composed, not compiled yet (for m > 1 the vector loop's,
    :func:`sidt.engine.fused.vector.member_loop`)."""
    if models[1] is not None and models[1].dim > 1:
        from .vector import member_loop as vector_loop

        return vector_loop(entry, models)
    return for_models(MEMBER_LOOPS["nodes" if entry == "nodes" else "members", bool(locate),
                                   method.name], *models)


def run(entry: str, hist_x: np.ndarray, hist_dx: np.ndarray, dx_end: np.ndarray, network: Any,
        plant_p: np.ndarray, cost_p: np.ndarray, ctrl_p: np.ndarray, g_min: float, method: Any,
        h: float, nsteps: int, K: np.ndarray, frac: np.ndarray, zero_hist: bool,
        save_steps: np.ndarray, win_start: int, blowup: float, xstar: np.ndarray,
        out_x: np.ndarray, last_x: np.ndarray, win_min: np.ndarray, win_max: np.ndarray,
        win_mean_sum: np.ndarray, stats: np.ndarray, locate: bool = False,
        models: tuple = (None, None, None)) -> float:
    """Run the fused kernel on arrays shaped as :func:`sidt.simulate.simulate_batch` builds
    them for the general kernel (``m > 1``: the vector loop, :mod:`sidt.engine.fused.vector`);
    outputs are written in place.  Returns the
    seconds spent compiling (or loading) the member loop before the run.

    ``entry`` is ``"members"`` (members in parallel) or ``"nodes"`` (node blocks in parallel).
    ``locate``: split each node's step at the corners of its input (``kinks="locate"``).
    ``models``: the batch's plant, costs and law (the loop is composed with their formulas
    where they are families of your own or a law variant,
    :func:`sidt.engine.compose.for_models`).
    """
    if hist_x.shape[-1] > 1:  # states in R^m: the vector loop (sidt.engine.fused.vector)
        from . import vector

        return vector.run(entry, hist_x, hist_dx, dx_end, network, plant_p, cost_p, ctrl_p,
                          g_min, method, h, nsteps, K, frac, zero_hist, save_steps, win_start,
                          blowup, xstar, out_x, last_x, win_min, win_max, win_mean_sum, stats,
                          models)
    pt_c, pt_first, stage_pt, carry_stage = method_points(method)
    pdet = -1
    if locate:
        # the corners are detected at the end of the delayed interval (c = 1): a method
        # without a stage there (Euler) gets that point, as a pseudo-stage ns whose value is
        # carried to the next step's c = 0 (the same delayed time): still one evaluation
        # of the law per step
        if 1.0 not in pt_c:
            ns = len(stage_pt)
            pt_c = np.append(pt_c, 1.0)
            pt_first = np.append(pt_first, ns)
            stage_pt = np.append(stage_pt, len(pt_c) - 1)
            carry_stage = ns
        pdet = int(np.flatnonzero(pt_c == 1.0)[0])
    if len(pt_c) > 3 or np.asarray(method.c).size > 4:
        raise ValueError("the fused step has at most 4 stages and 3 distinct delayed times")
    loop = member_loop(entry, locate, method, models)
    # members on threads, or one member at a time with its node blocks on numba's threads
    threads, nthr = (1, nb.get_num_threads()) if entry == "nodes" else (nb.get_num_threads(), 1)
    st_off, st_ptr, st_lo, st_hi = stencil_runs(network.indptr, network.indices,
                                                network.weights,
                                                int(block_size.py_func(network.n)))
    return run_batch_fast(loop, threads, nthr, TILE_STEPS, hist_x[..., 0], hist_dx[..., 0],
                          dx_end[..., 0], network.indptr, network.indices, network.weights,
                          st_off, st_ptr, st_lo, st_hi, plant_p, cost_p, ctrl_p, float(g_min),
                          np.ascontiguousarray(method.A, float), np.asarray(method.b, float),
                          np.asarray(method.c, float), pt_c, pt_first, stage_pt,
                          int(carry_stage), bool(method.hermite()), float(h), int(nsteps),
                          np.asarray(K, np.int64), np.asarray(frac, float), bool(zero_hist),
                          pdet, save_steps, int(win_start), float(blowup), xstar,
                          out_x[..., 0], last_x[..., 0], win_min, win_max, win_mean_sum,
                          stats)


assert N_STATS == 10  # the stats layout this module writes (sidt.engine.general)

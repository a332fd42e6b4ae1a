"""The fast kernel's loop for states in R^m, m = 2 .. :data:`MAX_DIM`: the SIDT law in one
pass over the edges per delayed time, with each node's sums in registers.

The scalar blocks of :mod:`sidt.engine.fused` hold one state component per node.  For m > 1
the law couples a node's components (``||ueta_i||``, the sat switch's ``||y_j - y_i||``) and
the plant may too (``f = [x[1], -sin(x[0])]``), so this loop keeps the general kernel's
schedule (:func:`sidt.engine.general._run_member`: the stages, the shared and carried
feedback, the zero history input, the breaking points of the Hermite reads) and its
operations, and runs the law differently:

* **Each node's inputs to its neighbours once per delayed time.**  The delayed state, the
  gradient term and its norm are computed for all nodes first (the model's array hooks,
  :mod:`sidt._model_hooks`, or an expression model's generated ones) into rows
  ``(y_0 .. y_{m-1}, ||ueta||)``; an edge slot reads its neighbour's row, one cache line.
  The general kernel reads the neighbour's state from the ring and its norm from a second
  array per slot.
* **The sums in registers.**  The variant for dimension ``_M`` (a build-time constant,
  :data:`VECTOR_LOOPS`) keeps node i's state and its m sums in scalars, where the general
  loop adds each edge slot's share into ``out[i, k]`` in memory.
* **The node loops on numba's threads** in the ``nodes`` variant (one member at a time).

The operations and their order are the general kernel's, so states, saves, status, failure
times, the control effort and the final-window metrics are bitwise the general kernel's
(tests/unit/test_kernel_vector.py), for any network size and thread count: the effort is
summed in node order.

Scope (:func:`supports`): the SIDT law (sidt, gradient-consensus), a constant delay ``d >=
dt`` (``>= 2 dt`` for the Hermite reads of RK4), no delay model, no per-node / per-edge
delays, ``kinks="step"``, any explicit Runge-Kutta method, the built-in families and
expression models (:func:`sidt.plants.expression`, :func:`sidt.costs.expression`), whose
input gain may depend on the state (checked against ``g_min`` at every delayed time, as
in the general kernel).
"""

from __future__ import annotations

from typing import Any, Sequence

import numba as nb
import numpy as np

from ... import _model_hooks as hooks
from ..._model_hooks import cost_grad, plant_f, plant_g
from ...controllers.sidt import law_input, sat_scale, switch_share
from ..abi import (STATUS_DIVERGED, STATUS_SINGULAR, S_EFFORT, S_FAIL_NODE,
                   S_FAIL_STEP, S_LAST_STEP, S_SAVED, S_STATUS)
from ..general import _accumulate, _g_sign_change, _interp, _start_outputs
from ..members import compiled_variant, run_members
from ..ring import _slot
from .common import _GRID, _ZERO, point_kind

__all__ = ["MAX_DIM", "VECTOR_LOOPS", "supports", "member_loop", "run"]

#: the largest state dimension the loop takes (its variants keep m sums in scalars)
MAX_DIM = 4

# Build-time constant of the law's variants (VECTOR_LOOPS: each member loop calls the one
# of its dimension): the state dimension.
_M = 2


@nb.njit(cache=True, error_model="numpy", inline="always")
def _rows(y, cp, pp, k0, vg, fd, gd, vr, g_min, gsign):  # pragma: no cover - compiled
    """The law's node terms at the delayed states ``y`` (n, m): the gradient terms into
    ``vg``, the rows ``(y_0 .. y_{m-1}, ||ueta||)`` into ``vr``, ``f(y)`` into ``fd`` and
    ``g(y)`` into ``gd``.  Returns the first node whose ``|g|`` is at most ``g_min`` or whose
    gain changed sign since the previous evaluation (the general kernel's two checks, in
    its order), else -1."""
    n, m = y.shape
    cost_grad(y, cp, vg)
    plant_f(y, pp, fd)
    plant_g(y, pp, gd)
    for i in range(n):
        if not (abs(gd[i]) > g_min):
            return i
    bad = _g_sign_change(gd, gsign)
    if bad >= 0:
        return bad
    for i in nb.prange(n):
        s = 0.0
        for k in range(m):
            v = -k0 * vg[i, k]
            vg[i, k] = v
            s += v * v
            vr[i, k] = y[i, k]
        vr[i, m] = np.sqrt(s)
    return -1


@nb.njit(cache=True, error_model="numpy", inline="always")
def _law(vr, vg, fd, gd, indptr, indices, weights, theta, eps, sigma, use_sat,
         out, jo):  # pragma: no cover - compiled
    """The SIDT input of every node from the rows of :func:`_rows` into ``out`` (n, m):
    :func:`sidt.controllers.sidt.sidt_feedback`'s operations in its order, node i's state
    and sums in scalars (dimension ``_M``)."""
    n = out.shape[1]
    for ii in nb.prange(n):
        i = nb.uint64(ii)
        y0 = vr[i, 0]
        y1 = vr[i, 1]
        y2 = vr[i, 2] if _M > 2 else 0.0
        y3 = vr[i, 3] if _M > 3 else 0.0
        ni = vr[i, _M]
        a0 = vg[i, 0]
        a1 = vg[i, 1]
        a2 = vg[i, 2] if _M > 2 else 0.0
        a3 = vg[i, 3] if _M > 3 else 0.0
        for e in range(indptr[ii], indptr[ii + 1]):
            j = nb.uint64(indices[e])
            ta = theta * weights[e]
            wp = eps * (ni + vr[j, _M])
            d0 = vr[j, 0] - y0
            d1 = vr[j, 1] - y1
            d2 = vr[j, 2] - y2 if _M > 2 else 0.0
            d3 = vr[j, 3] - y3 if _M > 3 else 0.0
            c = 0.0
            if use_sat:
                nrm = 0.0
                nrm += d0 * d0
                nrm += d1 * d1
                if _M > 2:
                    nrm += d2 * d2
                if _M > 3:
                    nrm += d3 * d3
                c = sat_scale(wp, np.sqrt(nrm), sigma)
            a0 += switch_share(d0, ta, wp, c, use_sat)
            a1 += switch_share(d1, ta, wp, c, use_sat)
            if _M > 2:
                a2 += switch_share(d2, ta, wp, c, use_sat)
            if _M > 3:
                a3 += switch_share(d3, ta, wp, c, use_sat)
        gi = gd[i]
        out[jo, i, 0] = law_input(a0, fd[i, 0], gi)
        out[jo, i, 1] = law_input(a1, fd[i, 1], gi)
        if _M > 2:
            out[jo, i, 2] = law_input(a2, fd[i, 2], gi)
        if _M > 3:
            out[jo, i, 3] = law_input(a3, fd[i, 3], gi)


@nb.njit(cache=True, error_model="numpy")
def _member_vec(hist_x, hist_dx, dx_hist_end, indptr, indices, weights, pp, cp, ctrl, g_min, A,
                bw, cs, hermite, h, nsteps, K, frac, zero_hist, save_steps, win_start, blowup,
                xstar, out_x, last_x, win_min, win_max, win_mean_sum,
                stats):  # pragma: no cover - compiled
    """One member, arrays as the general kernel's member loop takes them (``hist_x,
    hist_dx`` (H, n, m), ``dx_hist_end`` (n, m), ``out_x`` (S, n, m), ...), ``m == _M``."""
    n = dx_hist_end.shape[0]
    m = _M  # (the variant's dimension, a constant: the component loops unroll)
    ns = cs.shape[0]
    theta = ctrl[1]
    eps = ctrl[2]
    k0 = ctrl[3]
    sigma = ctrl[4]
    use_sat = ctrl[5] > 0.5
    R = K + 3
    H = hist_x.shape[0]
    ring_x = np.empty((R, n, m))
    ring_dx = np.empty((R if hermite else 1, n, m))
    for idx in range(-(K + 1), 1):
        s = _slot(idx, R)
        hi = H - 1 + idx if H > 1 else 0  # H == 1: a constant history, one sample
        for i in nb.prange(n):
            for k in range(m):
                ring_x[s, i, k] = hist_x[hi, i, k]
                if hermite:
                    ring_dx[s, i, k] = hist_dx[hi, i, k]
    x = ring_x[_slot(0, R)]
    ks = np.empty((ns, n, m))
    xis = np.zeros((ns + 1, n, m))  # index ns: carry from the previous step's c == 1 stage
    src = np.empty(ns, dtype=np.int64)
    ys = np.empty((n, m))
    yd = np.empty((n, m))
    vg = np.empty((n, m))
    fd = np.empty((n, m))
    gd = np.empty(n)
    gs = np.empty(n)
    fs = np.empty((n, m))
    vr = np.empty((n, m + 1))
    cost_buf = np.empty(n)
    mean_buf = np.empty(m)
    # zero history input with d on the grid: x' jumps at t = d (u switches on); the left
    # derivative there, f(x(d)), for the Hermite reads (as in the general kernel)
    kspec = K if (zero_hist and frac == 0.0) else -(K + 5)
    dx_spec = np.zeros((n, m))
    gsign = np.zeros(n)
    have_carry = False
    carry_invalid = False
    carry_stage = -1
    for j in range(ns):
        if cs[j] == 1.0:
            carry_stage = j

    nsave = save_steps.shape[0]
    ptr = _start_outputs(x, save_steps, out_x, win_start, cp, xstar, win_min, win_max,
                         win_mean_sum, stats, mean_buf, cost_buf)

    for step in range(nsteps):
        x = ring_x[_slot(step, R)]
        s1 = _slot(step + 1, R)
        for j in range(ns):
            if j == 0:
                ysj = x
            else:
                for i in nb.prange(n):
                    for k in range(m):
                        acc = x[i, k]
                        for l in range(j):
                            a = A[j, l]
                            if a != 0.0:
                                acc += h * a * ks[l, i, k]
                        ys[i, k] = acc
                ysj = ys
            # the feedback of this stage's delayed time: shared with an earlier stage,
            # carried from the previous step, zero (the zero history input), or the law
            src[j] = j
            if cs[j] == 0.0 and have_carry:
                src[j] = ns
            else:
                for l in range(j):
                    if cs[l] == cs[j]:
                        src[j] = src[l]
                        break
            if src[j] == j:
                kd, ka, tau, left = point_kind(cs[j], step, K, frac, False, zero_hist, hermite,
                                               kspec)
                if kd == _ZERO:
                    if left and j == carry_stage:
                        carry_invalid = True
                    for i in range(n):
                        for k in range(m):
                            xis[j, i, k] = 0.0
                else:
                    if kd == _GRID:  # on the grid: read the ring slot in place
                        ydj = ring_x[_slot(ka, R)]
                    else:
                        _interp(ring_x, ring_dx, R, ka, tau, hermite, dx_hist_end, kspec,
                                dx_spec, h, yd)
                        ydj = yd
                    bad = _rows(ydj, cp, pp, k0, vg, fd, gd, vr, g_min, gsign)
                    if bad >= 0:
                        stats[S_STATUS] = STATUS_SINGULAR
                        stats[S_FAIL_STEP] = ka + tau
                        stats[S_FAIL_NODE] = bad
                        for i in range(n):
                            for k in range(m):
                                last_x[i, k] = ydj[i, k]
                        stats[S_SAVED] = ptr
                        return
                    _law(vr, vg, fd, gd, indptr, indices, weights, theta, eps, sigma, use_sat,
                         xis, j)
            sj = src[j]
            # control effort: the integral of sum_i ||u_i||^2 with the method's weights
            eff = 0.0
            for i in range(n):
                for k in range(m):
                    eff += xis[sj, i, k] * xis[sj, i, k]
            stats[S_EFFORT] += h * bw[j] * eff
            # stage derivative f + g u (indexed in place: array views of ks and xis per
            # stage cost reference counting, a fixed cost per step that small networks see)
            plant_f(ysj, pp, fs)
            plant_g(ysj, pp, gs)
            for i in nb.prange(n):
                gi = gs[i]
                for k in range(m):
                    ks[j, i, k] = fs[i, k] + gi * xis[sj, i, k]
            if j == 0 and hermite:
                s0 = _slot(step, R)
                for i in nb.prange(n):
                    for k in range(m):
                        ring_dx[s0, i, k] = ks[0, i, k]
        # combine into the ring slot of step + 1 (it held x(t - d - 2h), no longer read)
        xnew = ring_x[s1]
        nbad = 0
        for i in nb.prange(n):
            for k in range(m):
                acc = x[i, k]
                for j in range(ns):
                    acc += h * bw[j] * ks[j, i, k]
                xnew[i, k] = acc
                if not (abs(acc) <= blowup):
                    nbad += 1
        if nbad > 0:
            stats[S_STATUS] = STATUS_DIVERGED
            stats[S_FAIL_STEP] = step + 1
            for i in range(n):
                for k in range(m):
                    last_x[i, k] = x[i, k]
            stats[S_LAST_STEP] = step
            stats[S_SAVED] = ptr
            return
        if carry_stage >= 0:
            c_src = src[carry_stage]
            if c_src != ns:
                for i in nb.prange(n):
                    for k in range(m):
                        xis[ns, i, k] = xis[c_src, i, k]
            have_carry = not carry_invalid
            carry_invalid = False
        x = ring_x[s1]
        if step + 1 == kspec and hermite:
            plant_f(x, pp, dx_spec)
        if ptr < nsave and save_steps[ptr] == step + 1:
            for i in nb.prange(n):
                for k in range(m):
                    out_x[ptr, i, k] = x[i, k]
            ptr += 1
        if step + 1 >= win_start:
            _accumulate(x, cp, xstar, win_min, win_max, win_mean_sum, stats, mean_buf, cost_buf)
    for i in range(n):
        for k in range(m):
            last_x[i, k] = x[i, k]
    stats[S_LAST_STEP] = nsteps
    stats[S_SAVED] = ptr


def _vector_loop(mode: str, dim: int) -> Any:
    # (the law's variant for the dimension: a callee reads the constant from its own globals)
    law = compiled_variant(_law, f"_law_m{dim}", _M=dim)
    return compiled_variant(_member_vec, f"_member_vec_{mode}_m{dim}", parallel=mode == "nodes",
                            _law=law, _M=dim)


#: (mode, m) -> the member loop for states in R^m (compiled on first use)
VECTOR_LOOPS = {(mode, dim): _vector_loop(mode, dim) for mode in ("members", "nodes")
                for dim in range(2, MAX_DIM + 1)}


# ------------------------------------------------------------- Python side


def _model_hooks(model: Any) -> dict | None:
    """The array hooks that replace :mod:`sidt._model_hooks`' for ``model`` in the loop: an
    expression model's generated ones; ``{}`` for a built-in family; None for Python
    callables (not taken here)."""
    if model.builtin:
        return {}
    info = getattr(model, "expression", None)
    if info is None:
        return None
    mod = info.module
    if hasattr(mod, "plant_f"):
        return {hooks.plant_f: mod.plant_f, hooks.plant_g: mod.plant_g}
    return {hooks.cost_values: mod.cost_values, hooks.cost_grad: mod.cost_grad}


def supports(problems: Sequence[Any], method: Any, splits: Sequence[tuple[int, float]],
             use_tab: np.ndarray, hetero: np.ndarray, locate: bool = False) -> str | None:
    """Why the vector loop cannot run this batch (m > 1), or None when it can (arguments as
    :func:`sidt.engine.fused.supports`)."""
    from ..compose import composed_models
    from .api import law_and_delay_reason

    first = problems[0]
    if first.dim > MAX_DIM:
        return f"the state dimension is m = {first.dim} (the fast kernel takes m <= {MAX_DIM})"
    for what, model in (("plant", first.plant), ("costs", first.costs)):
        if _model_hooks(model) is None and not composed_models(first.plant, first.costs):
            return (f"the {what} are Python callables (the fast kernel takes built-in "
                    "families and expression models for m > 1)")
    for p in problems:
        if p.controller.law.base is not None:
            return (f"the controller {p.controller.name!r} runs a variant of the SIDT law (the "
                    "vector loop implements sidt and gradient-consensus)")
    if locate:
        return "kinks = 'locate' with m > 1 runs on the general kernel"
    return law_and_delay_reason(problems, method, splits, use_tab, hetero, "the fast kernel")


def member_loop(entry: str, models: tuple) -> Any:
    """The member loop :func:`run` calls (``entry`` as there) for ``models`` = (plant, costs,
    law), composed with their hooks (:mod:`sidt.engine.compose`; a built-in family's copy of
    the hooks that runs it alone, an expression model's generated hooks), not compiled
    yet."""
    from ..._model_hooks import for_families
    from ..compose import compose, composed_models, for_models

    plant, costs = models[0], models[1]
    loop = VECTOR_LOOPS["nodes" if entry == "nodes" else "members", costs.dim]
    names = (plant.name if plant.builtin else None, costs.name if costs.builtin else None)
    leaves = dict(for_families(*names))
    tags = ["v", *(name.replace("-", "_") for name in names if name is not None)]
    if composed_models(plant, costs):  # (families of scalar formulas, applied componentwise)
        return for_models(loop, plant, costs, None, leaves=leaves, hooks_tag="_".join(tags))
    for model in (plant, costs):
        if not model.builtin:
            leaves.update(_model_hooks(model))
            tags.append("x" + model.expression.source_hash)
    return compose(loop, leaves, "_".join(tags))


def run(entry: str, hist_x: np.ndarray, hist_dx: np.ndarray, dx_end: np.ndarray, network: Any,
        plant_p: np.ndarray, cost_p: np.ndarray, ctrl_p: np.ndarray, g_min: float, method: Any,
        h: float, nsteps: int, K: np.ndarray, frac: np.ndarray, zero_hist: bool,
        save_steps: np.ndarray, win_start: int, blowup: float, xstar: np.ndarray,
        out_x: np.ndarray, last_x: np.ndarray, win_min: np.ndarray, win_max: np.ndarray,
        win_mean_sum: np.ndarray, stats: np.ndarray, models: tuple) -> float:
    """Run the vector loop on arrays shaped as :func:`sidt.simulate.simulate_batch` builds
    them for the general kernel; outputs are written in place.  ``entry``: ``"members"``
    (members on threads) or ``"nodes"`` (one member at a time, its node loops on numba's
    threads).  Returns the seconds spent compiling (or loading) the loop."""
    loop = member_loop(entry, models)
    threads = 1 if entry == "nodes" else nb.get_num_threads()
    A = np.ascontiguousarray(method.A, float)
    bw = np.asarray(method.b, float)
    cs = np.asarray(method.c, float)
    hermite = bool(method.hermite())
    indptr, indices, weights = network.indptr, network.indices, network.weights

    def member(b: int) -> tuple:
        return (hist_x[b], hist_dx[b], dx_end[b], indptr, indices, weights, plant_p, cost_p[b],
                ctrl_p[b], float(g_min), A, bw, cs, hermite, float(h), int(nsteps), int(K[b]),
                float(frac[b]), bool(zero_hist), save_steps, int(win_start), float(blowup),
                xstar[b], out_x[:, b], last_x[b], win_min[b], win_max[b], win_mean_sum[b],
                stats[b])

    return run_members(loop, member, hist_x.shape[0], threads)

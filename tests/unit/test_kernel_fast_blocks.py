"""The dispatch-free located block against the general one, called directly.

``sidt.engine.fused._block_locate_hg`` is ``_block_locate`` for RK4's usual step (points
carried / Hermite / grid) written out without the per-point dispatch.  Located runs are not
the general kernel's (per-node against global splits), so the fused-vs-general equality
tests cannot see a slip in it; here both blocks run on the same ring-buffer contents, kink
codes and carry, and every output (states, derivatives, carry, kink codes, effort sums)
must be bitwise equal; for the paper's plant with quadratic costs so must the located
block's copy compiled with the family codes as constants (``fam = (0,)``), the one the
member loop runs there.  The contents are random near a consensus value, so that some nodes
split their step at located corners and the others take the plain step.  A second test
goes through the member loop: on a run without corners the located step must give the
plain step's bits (a 1e-15 perturbation of the located block fails it).
"""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.engine import fused as KF
from sidt.engine.ring import hermite_weights
from sidt.integrators import get_method

from .test_kernel_fast import assert_close

N, K, STEP, H = 60, 4, 9, 0.01


def _case(seed: int, sat: bool, costs_family: str, linear_plant: bool):
    rng = np.random.default_rng(seed)
    net = sidt.topologies.ring(N, k=2 if seed % 2 else 1)
    plant = (sidt.plants.linear(N, rng.uniform(-0.5, 0.5, N), rng.uniform(0.5, 2.0, N))
             if linear_plant else sidt.plants.paper(N))
    if costs_family == "quadratic":
        costs = sidt.costs.quadratic_scalar(N, 1.0, rng.uniform(1.0, 5.0, N))
    else:
        costs = sidt.costs.table2(N, 2.0, rng.uniform(-2.0, 2.0, N))
    R = K + 3
    ring_x = -1.5 + rng.uniform(-0.15, 0.15, (R, N))
    ring_dx = rng.uniform(-3.0, 3.0, (R, N))
    method = get_method("rk4")()
    pt_c, _first, stage_pt, carry_stage = KF.method_points(method)
    assert list(pt_c) == [0.0, 0.5, 1.0] and stage_pt[carry_stage] == 2
    sv0 = float(STEP - K)  # the delayed interval [sv0, sv0 + 1] (d on the grid)
    sa, sb, sc = (int(sv0) % R, (int(sv0) + 1) % R, (int(sv0) + 2) % R)
    w = hermite_weights(0.5, H)
    theta, eps, k0, sigma = 0.1, 11.0, 0.1, 0.05
    ecode = np.zeros(net.indices.size, np.int8)
    ocode = np.zeros(N, np.int8)
    dx_end = np.zeros(N)
    dx_spec = np.zeros(1)
    kspec = -(K + 5)
    pp = np.ascontiguousarray(plant.params)
    cp = np.ascontiguousarray(costs.params)
    KF._init_codes(sv0, ring_x, ring_dx, R, True, dx_end, kspec, dx_spec, H, net.indptr,
                   net.indices, cp, cp[0, 0], sigma, sat, ecode, ocode)
    common = dict(ring_x=ring_x, ring_dx=ring_dx, carry=rng.uniform(-1.0, 1.0, N),
                  ecode=ecode, ocode=ocode)
    law = (net.indptr, net.indices, net.weights, pp, pp[0, 0], cp, cp[0, 0], theta, eps, k0,
           sigma, sat)
    rk = (np.ascontiguousarray(method.A, float), np.asarray(method.b, float),
          np.asarray(method.c, float))
    return common, law, rk, stage_pt, (sa, sb, sc, w, sv0, R, kspec, dx_spec, dx_end)


def _run_blocks(common, law, rk, stage_pt, where):
    sa, sb, sc, w, sv0, R, kspec, dx_spec, dx_end = where
    A, bw, cs = rk
    s0, s1 = STEP % R, (STEP + 1) % R
    bsz = N // 3  # three blocks, each with its own scratch row, as on threads
    outs = []
    # "hg": the located block's general copy; "hg00": its copy with the family codes as
    # constants, which the member loop runs for the paper's plant with quadratic costs
    variants = ["general", "hg"] + (["hg00"] if law[4] == 0.0 and law[6] == 0.0 else [])
    for variant in variants:
        arr = {k: v.copy() for k, v in common.items()}
        scratch = np.zeros((3, KF.SCRATCH))
        rets = []
        for blk in range(3):
            if variant == "general":
                pkind = np.array([KF._CARRY, KF._HRING, KF._GRID], np.int64)
                psa = np.array([0, sa, sb], np.int64)
                psb = np.array([0, sb, sc], np.int64)
                ptau = np.array([0.0, 0.5, 0.0])
                pw = np.zeros((3, 4))
                pw[1] = w
                # (scalars in tuples: the fused kernel's "Calls of at most 30 arguments")
                ret = KF._block_locate((blk, bsz, N, s0, s1), arr["ring_x"], arr["ring_dx"],
                                       arr["carry"], dx_spec.copy(), dx_end, (True, 3, 2, 4, 2, 1),
                                       pkind, psa, psb, ptau, pw, stage_pt, A, bw, (H, 1e6, False),
                                       *law[:7], tuple(law[7:]), (sv0, R, kspec), cs, arr["ecode"],
                                       arr["ocode"], scratch)
            else:
                # (its scalars in tuples: the fused kernel's "Calls of at most 30 arguments")
                ret = KF._block_locate_hg((blk, bsz, N, s0, s1), arr["ring_x"], arr["ring_dx"],
                                          arr["carry"], dx_spec.copy(), dx_end, sa, sb,
                                          (w[0], w[1], w[2], w[3]), sb, stage_pt, 4, A, bw,
                                          (H, 1e6, False), *law[:7], tuple(law[7:]),
                                          (sv0, R, kspec), cs, arr["ecode"], arr["ocode"],
                                          scratch, (0,) if variant == "hg00" else ())
            rets.append(ret)
        outs.append((rets, arr))
    return outs


@pytest.mark.parametrize("seed, sat, costs_family, linear_plant", [
    (0, True, "quadratic", False), (1, False, "quadratic", True),
    (2, True, "table2", True), (3, False, "table2", False)])
def test_dispatch_free_located_block_equals_the_general_block(seed, sat, costs_family,
                                                              linear_plant):
    common, law, rk, stage_pt, where = _case(seed, sat, costs_family, linear_plant)
    outs = _run_blocks(common, law, rk, stage_pt, where)
    assert len(outs) == (3 if seed == 0 else 2)  # seed 0: paper plant, quadratic costs
    (ret_g, arr_g) = outs[0]
    for ret_h, arr_h in outs[1:]:
        assert ret_g == ret_h  # per block: effort sums (plain, by stage; split nodes), blow-ups
        for key in arr_g:
            np.testing.assert_array_equal(arr_g[key], arr_h[key], err_msg=key)
    # both paths ran: nodes of every block split at located corners (their effort is the
    # fifth return), and other nodes took the plain step (the first three; with the sign
    # switch every node of a block may split)
    assert all(r[4] > 0.0 for r in ret_g) and sum(r[0] for r in ret_g) > 0.0
    s1 = (STEP + 1) % where[5]
    assert not np.array_equal(arr_g["ring_x"][s1], common["ring_x"][s1])


def test_located_rk4_without_corners_equals_the_plain_step_bitwise():
    """End to end through the member loop: with every pair inside a wide boundary layer
    and every gradient of one sign, no kink function changes sign, so ``kinks="locate"``
    (which runs ``_block_locate_hg`` for RK4 with the delay on the grid) must give the
    plain step's bits (``_block_hg``; its stencil copy, whose effort terms are summed in
    another order).  A slip in the dispatch or in the slots, weights
    or carry passed to the located block shows here.  On a 2k-ring (k = 2), bit for bit;
    on a plain ring of several blocks, whose plain RK4 steps take the contracted stencil
    copy (``kernel_fast``, "Fused multiply-adds"), to rounding."""
    n = KF.ONE_BLOCK_MAX + KF.BLOCK + 37  # several blocks
    rng = np.random.default_rng(7)
    c = rng.uniform(1.0, 5.0, n)
    hist = rng.uniform(3.0, 4.0, n)
    for net, parallel in [(sidt.topologies.ring(n, k=2), "serial"),
                          (sidt.topologies.ring(n, k=2), "nodes"),
                          (sidt.topologies.ring(n), "nodes")]:
        p = sidt.Problem(net, sidt.plants.paper(n), sidt.costs.quadratic_scalar(n, 1.0, c),
                         sidt.SIDT(eps=4.0, switch="sat", sigma=100.0), delay=0.01,
                         history=hist, t_end=0.2, final_window=0.05)
        step = sidt.simulate(p, method="rk4", dt=1e-3, kernel="fast", kinks="step",
                             parallel=parallel, save_every=10)
        loc = sidt.simulate(p, method="rk4", dt=1e-3, kernel="fast", kinks="locate",
                            parallel=parallel, save_every=10)
        assert step.success and loc.success
        assert np.all(loc.states > 0.0)  # the gradients 2 x + c_i keep their sign
        if net.indptr[1] == 2:  # the plain ring: the contracted copy, to rounding
            assert_close(step, loc, rtol=1e-12)
            continue
        np.testing.assert_array_equal(step.states, loc.states)
        # the effort's sum order differs (the plain step's stencil runs add their terms
        # in lanes on networks of several blocks; the located block node by node)
        ms, ml = dict(step.metrics), dict(loc.metrics)
        assert ms.pop("control_effort") == pytest.approx(ml.pop("control_effort"), rel=1e-12)
        assert ms == ml

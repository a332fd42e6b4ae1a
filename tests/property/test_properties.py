"""Hypothesis properties of the SIDT law on random connected graphs (single integrator).

For a symmetric graph the Laplacian terms and the (antisymmetric, equally weighted) switch
terms cancel in the sum over nodes, so sum_i u_i = -k0 sum_i grad phi_i(y_i).
"""

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import sidt

SETTINGS = settings(max_examples=50, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def connected_graphs(draw, max_n=8):
    """(n, edges with weights): random spanning tree plus extra random edges."""
    n = draw(st.integers(2, max_n))
    edges = {}
    for v in range(1, n):
        u = draw(st.integers(0, v - 1))
        edges[(u, v)] = draw(st.floats(0.01, 10.0, **finite))
    extra = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=2 * n))
    for i, j in extra:
        if i != j:
            edges[(min(i, j), max(i, j))] = draw(st.floats(0.01, 10.0, **finite))
    return n, [(i, j, w) for (i, j), w in edges.items()]


@st.composite
def setups(draw):
    n, edges = draw(connected_graphs())
    m = draw(st.sampled_from([1, 2]))
    a = np.array(draw(st.lists(st.floats(0.1, 5.0, **finite), min_size=n, max_size=n)))
    b = np.array(draw(st.lists(st.floats(-5, 5, **finite), min_size=n * m, max_size=n * m))).reshape(n, m)
    switch = draw(st.sampled_from(["sign", "sat"]))
    ctrl = sidt.SIDT(theta=draw(st.floats(0.01, 5.0, **finite)), eps=draw(st.floats(0.0, 20.0, **finite)),
                     k0=draw(st.floats(0.01, 2.0, **finite)), switch=switch,
                     sigma=draw(st.floats(0.01, 2.0, **finite)))
    y = np.array(draw(st.lists(st.floats(-10, 10, **finite), min_size=n * m, max_size=n * m))).reshape(n, m)
    net = sidt.Network.from_edges(n, edges)
    problem = sidt.Problem(net, sidt.plants.single_integrator(n),
                           sidt.costs.quadratic_scalar(n, a=a, b=b, dim=m), controller=ctrl,
                           history=y, t_end=1e-3, final_window=1e-3)
    return problem, a, b, y


def own_grads(a, b, y):
    return 2.0 * a[:, None] * y + b


def scale_of(problem, a, b, y):
    """Magnitude of the largest term entering the sums (for a rounding tolerance)."""
    c = problem.controller
    g = np.abs(c.k0 * own_grads(a, b, y))
    w = problem.network.weights.max()
    deg = problem.network.degrees().max()
    return 1.0 + deg * (c.theta * w * 2 * np.abs(y).max() + 2 * c.eps * np.linalg.norm(g, axis=1).max()) + g.max()


@SETTINGS
@given(setups())
def test_sum_of_inputs_is_minus_k0_total_gradient(setup):
    problem, a, b, y = setup
    u = sidt.control_input(problem, y)
    want = -problem.controller.k0 * own_grads(a, b, y).sum(axis=0)
    tol = 1e-12 * problem.n * scale_of(problem, a, b, y)
    np.testing.assert_allclose(u.sum(axis=0), want, rtol=0, atol=tol)


@SETTINGS
@given(setups(), st.lists(st.floats(-10, 10, **finite), min_size=2, max_size=2))
def test_at_consensus_input_is_local_gradient_step(setup, z):
    problem, a, b, _ = setup
    n, m = problem.n, problem.dim
    y = np.broadcast_to(np.array(z[:m]), (n, m)).copy()
    u = sidt.control_input(problem, y)
    k0 = problem.controller.k0
    grads = own_grads(a, b, y)
    # consensus and switch terms vanish exactly (all differences are 0, sign(0) = 0)
    np.testing.assert_allclose(u, -k0 * grads, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(u.mean(axis=0), -(k0 / n) * grads.sum(axis=0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(grads.sum(axis=0), problem.costs.total_gradient(y[0]), rtol=1e-12, atol=1e-12)


@SETTINGS
@given(setups(), st.sampled_from([1e-3, 1e-2]))
def test_one_euler_step_moves_mean_by_gradient(setup, dt):
    problem, a, b, x0 = setup
    problem = problem.with_(t_end=dt, final_window=dt, dt=dt, method="euler")
    res = sidt.simulate(problem, save_every=1)
    assert res.status is sidt.Status.SUCCESS
    assert res.times.tolist() == [0.0, dt]
    np.testing.assert_array_equal(res.states[0], x0)
    k0, n = problem.controller.k0, problem.n
    want = -dt * (k0 / n) * own_grads(a, b, x0).sum(axis=0)
    got = res.states[1].mean(axis=0) - res.states[0].mean(axis=0)
    tol = 1e-12 * dt * scale_of(problem, a, b, x0) + 1e-13 * (1 + np.abs(x0).max())
    np.testing.assert_allclose(got, want, rtol=0, atol=tol)


@SETTINGS
@given(st.floats(-1e150, 1e150, **finite), st.floats(1e-6, 10.0, **finite))
def test_the_scalar_pair_norm_is_the_absolute_value_bit_for_bit(s, sigma):
    """The m = 1 sat term takes ||s|| = |s| (controllers.sidt.edge_term and the fused
    kernels); the general m uses sqrt(sum s_k^2).  In binary64 with round-to-nearest
    sqrt(fl(s^2)) == |s| whenever s^2 neither overflows nor underflows to a subnormal, and
    below that both norms are under sigma, so the sat term is the same bits either way."""
    from sidt.controllers.sidt import edge_term

    ta, wp = 0.7, 3.0
    ya = np.zeros((1, 1))
    yb = np.array([[s]])
    out = np.zeros((1, 1))
    edge_term(out, 0, ya, 0, yb, 0, ta, wp, sigma, True)
    nrm = float(np.sqrt(np.float64(s) * np.float64(s)))  # the m > 1 formula
    expect = 0.0 + (ta * s + (wp / (sigma if nrm < sigma else nrm)) * s)
    assert out[0, 0] == expect


@st.composite
def window_states(draw):
    """(x, cost params, code, xstar): states over many magnitudes, tiny ones included
    (below 1.5e-154 their squares are subnormal or zero), and now and then NaN (which the
    kernel's blow-up check stops before the window pass; the statistics must still agree),
    for the fused kernel's window pass."""
    n = draw(st.integers(1, 40))
    mags = st.one_of(st.floats(-1e3, 1e3, **finite), st.floats(-1e-150, 1e-150, **finite),
                     st.floats(-1e-300, 1e-300, **finite))
    if draw(st.integers(0, 9)) == 0:
        mags = st.one_of(mags, st.just(np.nan))
    x = np.array(draw(st.lists(mags, min_size=n, max_size=n)))
    code = draw(st.sampled_from([0.0, 1.0, 2.0]))
    cp = np.array(draw(st.lists(st.floats(-5, 5, **finite), min_size=4 * n, max_size=4 * n)))
    cp = cp.reshape(n, 4)
    cp[:, 0] = code
    xstar = np.array([draw(st.one_of(st.floats(-10, 10, **finite), st.just(0.0)))])
    return x, cp, code, xstar


@SETTINGS
@given(window_states(), st.integers(0, 2))
@example((np.array([np.nan, np.nan]), np.zeros((2, 4)), 0.0, np.array([0.5])), 1)  # no number
def test_fused_window_pass_equals_general_accumulate(case, calls):
    """sidt.engine.fused's final-window pass (one pass over the nodes, the sums in node
    order, the largest distances taken at the smallest and largest state) gives the general
    kernel's ``_accumulate`` statistics bit for bit, from running values."""
    from sidt.engine import abi, general as KG
    from sidt.engine import fused as KF

    x, cp, code, xstar = case
    n = x.size
    stats0 = np.zeros(abi.N_STATS)
    stats0[abi.S_MAX_CONS] = 1e-3 * calls  # running maxima from earlier window steps
    stats0[abi.S_MAX_UB] = 2e-3 * calls
    stats0[abi.S_SUM_COST] = 0.25 * calls
    ref = dict(stats=stats0, wmin=np.full((n, 1), 0.5 * calls - 0.5),
               wmax=np.full((n, 1), 0.5 - 0.5 * calls), mean=np.full(1, 0.1 * calls))
    got = {k: v.copy() for k, v in ref.items()}
    KG._accumulate(x.reshape(n, 1), cp, xstar, ref["wmin"], ref["wmax"], ref["mean"],
                   ref["stats"], np.empty(1), np.empty(n))
    KF._window_pass(x, cp, code, xstar, got["wmin"], got["wmax"], got["mean"], got["stats"])
    for key in ref:  # bit for bit (assert_array_equal would take -0.0 for 0.0)
        np.testing.assert_array_equal(got[key].view(np.int64), ref[key].view(np.int64),
                                      err_msg=key)


@SETTINGS
@given(st.lists(st.floats(-50, 50, **finite) | st.sampled_from([0.0, -0.0, 1.5]), min_size=5,
                max_size=5),
       st.floats(0.0, 10.0, **finite), st.floats(0.0, 20.0, **finite),
       st.floats(1e-6, 10.0, **finite), st.sampled_from([True, False]))
@example([1.5, 1.5, 0.0, 0.0, -0.0], 1.0, 4.0, 0.3, True)
@example([0.0, -0.0, 2.0, -2.0, 0.25], 1.0, 4.0, 0.3, False)
def test_an_edge_term_and_its_mirror_are_the_law_at_both_ends(vals, ta, eps, sigma, use_sat):
    """The consensus terms are antisymmetric to the last bit: the term of the edge's lower
    end (``edge_share``) added to that end's sum, and its mirror (``_mirror_term``) added
    to the other end's, equal the law's per-slot update there (the SIDT law's operations,
    written out below in Python floats), as the ring's RK4 stencil copy uses them; only a
    zero's sign may differ, where the sum itself is zero.  ``law_edge``, which every other
    loop calls, is that update to the last bit, a zero's sign included."""
    from sidt.controllers.sidt import edge_share, law_edge
    from sidt.engine import fused as KF

    def slot(out, ni, yi, yj, vj):  # the edge-slot update, written out
        wp = eps * (ni + abs(vj))
        dk = yj - yi
        if use_sat:
            nrm = abs(dk)
            c = wp / (sigma if nrm < sigma else nrm)
            return out + (ta * dk + c * dk)
        t = ta * dk
        return out + (t + wp) if dk > 0.0 else (out + (t - wp) if dk < 0.0 else out)

    yi, yj, vi, vj, out = vals
    ni, nj = abs(vi), abs(vj)
    g = edge_share(ni, yi, yj, vj, ta, eps, sigma, use_sat)
    lower = slot(out, ni, yi, yj, vj)
    got = law_edge(out, ni, yi, yj, vj, ta, eps, sigma, use_sat)
    assert np.float64(got).view(np.int64) == np.float64(lower).view(np.int64)
    assert out + g == lower  # (equal floats have equal bits, but for a zero's sign)
    upper = slot(out, nj, yj, yi, vi)
    mirrored = out + KF._mirror_term(g, use_sat)
    assert mirrored == upper

"""The error-controlled method (``method="bs23"``) against independent references.

* d = 0: scipy's DOP853 at 1e-12 on the delay-free paper-convex problem (sat), with our
  own numpy right-hand side, and scipy's own RK23 (the same pair) at the same tolerances.
* d > 0: the exact solution of x' = -a x(t - tau) by the method of steps (two identical
  nodes, see ``test_method_of_steps.py``), with the feedback history input and with the
  zero one (whose input switches on at t = tau: a breaking point the steps must land on).

Every problem here runs the paper's plant (with c = 0 where a single integrator is meant:
f = 0, g = 1) and scalar quadratic costs, so the suite compiles one copy of the loop.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sidt
from tests.helpers import PAPER_B, PAPER_LAPLACIAN, PAPER_X0, adjacency_from_laplacian, ubar
from tests.reference.test_method_of_steps import A_COEF, K0, X0, exact

GAINS = dict(theta=0.1, eps=11.0, k0=0.1, switch="sat", sigma=0.05)
T_END = 5.0


def paper_d0(tol: float):
    return sidt.scenarios.load("paper-convex", switch="sat", sigma=0.05, t_end=T_END,
                               final_window=1.0, dt=1e-2, method="bs23", rtol=tol, atol=tol)


def rhs_d0(t, x):
    y = x.reshape(-1, 1)
    return ubar(adjacency_from_laplacian(PAPER_LAPLACIAN), y, 2.0 * y + PAPER_B[:, None],
                **GAINS).ravel()


@pytest.fixture(scope="module")
def dop853():
    times = np.round(np.arange(0.0, T_END + 1e-9, 0.01), 10)
    ref = solve_ivp(rhs_d0, (0.0, T_END), PAPER_X0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=times)
    assert ref.success
    return ref


@pytest.mark.parametrize("tol", [1e-4, 1e-6, 1e-8])
def test_d0_matches_dop853_and_scipys_own_pair(dop853, tol):
    res = sidt.simulate(paper_d0(tol))
    assert res.status is sidt.Status.SUCCESS
    np.testing.assert_allclose(res.times, dop853.t, atol=1e-12)
    err = np.max(np.abs(res.states[:, :, 0] - dop853.y.T))
    rk23 = solve_ivp(rhs_d0, (0.0, T_END), PAPER_X0, method="RK23", rtol=tol, atol=tol,
                     t_eval=dop853.t)
    err23 = np.max(np.abs(rk23.y - dop853.y))
    # the same pair, the same error norm and step rule: errors and work of one size
    # (the first steps differ: scipy picks its own, sidt tries dt)
    assert err < 5.0 * err23 + 1e-12, (err, err23)
    assert err < 200.0 * tol
    assert res.metrics["rhs_evaluations"] < 2.0 * rk23.nfev, (res.metrics, rk23.nfev)
    assert res.metrics["steps_accepted"] > 0


def test_tighter_tolerances_take_more_steps_and_fewer_than_a_fixed_step():
    loose, tight = (sidt.simulate(paper_d0(tol)) for tol in (1e-4, 1e-8))
    assert loose.metrics["steps_accepted"] < tight.metrics["steps_accepted"]
    # a fixed-step RK4 run of the same accuracy (error < 1e-6 here) takes 10^5 steps
    assert tight.metrics["steps_accepted"] < 1e4
    # the final-window metrics are sampled on the dt grid, as the fixed-step methods' are
    fine = sidt.simulate(paper_d0(1e-8), dt=5e-5)
    ref = sidt.simulate(paper_d0(1e-8), method="rk4", dt=5e-5)
    for key in ("consensus_error", "ultimate_bound", "optimality_gap", "cost_gap"):
        assert fine.metrics[key] == pytest.approx(ref.metrics[key], rel=1e-6, abs=1e-10)
    for r in (tight, fine):
        assert r.metrics["control_effort"] == pytest.approx(ref.metrics["control_effort"],
                                                            rel=1e-6)


def scalar_dde(tau: float, t_end: float, tol: float, dt: float, history_input="feedback"):
    net = sidt.Network.from_edges(2, [(0, 1)])
    return sidt.Problem(
        net, sidt.plants.paper(2, coefficient=0.0), sidt.costs.quadratic_scalar(2, a=1.0, b=0.0),
        controller=sidt.SIDT(k0=K0, switch="sat", sigma=0.05), delay=tau, history=[X0, X0],
        history_input=history_input, t_end=t_end, final_window=t_end,
        solver=sidt.SolverOptions(method="bs23", dt=dt, rtol=tol, atol=tol))


def dde_error(tau, tol, dt=0.25, history_input="feedback"):
    res = sidt.simulate(scalar_dde(tau, 6.0, tol, dt, history_input), save_every=1)
    assert res.status is sidt.Status.SUCCESS
    assert np.array_equal(res.states[:, 0], res.states[:, 1])
    t = res.times
    if history_input == "zero":  # x = x0 until tau, then the DDE shifted by tau
        ref = np.where(t <= tau, X0, exact(np.maximum(t - tau, 0.0), A_COEF, tau, X0))
    else:
        ref = exact(t, A_COEF, tau, X0)
    return np.max(np.abs(res.states[:, 0, 0] - ref)), res


@pytest.mark.parametrize("tau, history_input", [(1.0, "feedback"), (0.7, "feedback"),
                                                (1.0, "zero"), (0.35, "zero")])
def test_error_follows_the_tolerance_on_the_exact_dde(tau, history_input):
    errs = [dde_error(tau, tol, history_input=history_input)[0] for tol in (1e-4, 1e-6, 1e-8)]
    assert errs[2] < 1e-6, errs
    assert errs[0] > 10.0 * errs[1] > 100.0 * errs[2], errs


def test_a_sloped_history_and_its_jump_in_slope_at_zero():
    # x' = -a x(t - tau) with the history x(s) = 1 + s / 2 on [-tau, 0]: x' jumps at t = 0
    # (1/2 before, -a (1 - tau / 2) after).  Exact by the method of steps on [0, 2 tau].
    tau, a = 1.0, A_COEF
    hist = sidt.History.from_function(lambda s: [1.0 + s / 2, 1.0 + s / 2],
                                      derivative=lambda s: [0.5, 0.5])
    p = scalar_dde(tau, 2.0, 1e-9, 0.05).with_(history=hist)
    res = sidt.simulate(p, save_every=1)
    t = res.times

    def first(u):
        return 1.0 - a * ((1.0 - tau / 2) * u + u * u / 4)

    v = np.maximum(t - tau, 0.0)
    ref = np.where(t <= tau, first(t),
                   first(tau) - a * (v - a * ((1.0 - tau / 2) * v * v / 2 + v ** 3 / 12)))
    assert np.max(np.abs(res.states[:, 0, 0] - ref)) < 1e-7


def test_breaking_points_are_landed_on():
    # the zero history input switches on at t = tau (off the dt grid here): the steps land
    # there, so the error follows a tight tolerance through it
    err, _ = dde_error(0.35, 1e-9, dt=0.1, history_input="zero")
    assert err < 1e-7


def test_batch_members_equal_single_runs_and_threads_change_nothing():
    problems = [scalar_dde(tau, 3.0, tol, 0.05) for tau, tol in ((1.0, 1e-6), (0.5, 1e-6))]
    problems.append(problems[0].with_(k0=1.1))
    batch = sidt.simulate_batch(problems, method="bs23")
    serial = sidt.simulate_batch(problems, method="bs23", parallel="serial")
    for p, rb, rs in zip(problems, batch, serial):
        single = sidt.simulate(p)
        for r in (rb, rs):
            assert np.array_equal(r.states, single.states)
            assert r.metrics == single.metrics


def test_divergence_is_a_result_with_its_time():
    # x' = x^2 with no input before t = d (the zero history input): x(0) = 20 blows up at
    # t = 1 / 20, before the law acts
    net = sidt.Network.from_edges(2, [(0, 1)])
    p = sidt.Problem(net, sidt.plants.paper(2), sidt.costs.quadratic_scalar(2, a=1.0, b=0.0),
                     controller=sidt.SIDT(k0=0.1, switch="sat", sigma=0.05), delay=0.1,
                     history=[20.0, 20.0], history_input="zero", t_end=1.0, final_window=0.5,
                     solver=sidt.SolverOptions(method="bs23", dt=1e-3, rtol=1e-6, atol=1e-6))
    res = sidt.simulate(p)
    assert res.status is sidt.Status.DIVERGED
    assert 0.049 < res.t_fail <= 0.05
    assert np.all(np.isfinite(res.states))
    assert "diverged at t" in res.message and "a state left" in res.message
    # with no blow-up threshold in reach the steps shrink towards the singularity until
    # they fall below their floor: that stops the run too, with its own reason
    res = sidt.simulate(p, blowup=1e300)
    assert res.status is sidt.Status.DIVERGED
    assert 0.049 < res.t_fail < 0.051 and np.all(np.isfinite(res.states))
    assert "the step size fell below" in res.message


@pytest.mark.parametrize("change, words", [
    (dict(kinks="locate"), "kinks = 'locate'"),
    (dict(delay=0.0, actuator_delays=[0.01, 0.02]), "per-node"),
    (dict(controller=sidt.controllers.PIConsensus()), "controller states"),
    (dict(controller=sidt.controllers.SIDTPredictor()), "predictor"),
])
def test_what_it_does_not_run_is_refused_by_name(change, words):
    p = scalar_dde(0.05, 1.0, 1e-6, 0.01)
    if "kinks" in change:
        p = p.with_(**change)
    else:
        import dataclasses

        p = dataclasses.replace(p, **change)
    with pytest.raises(sidt.ConfigError, match=words):
        sidt.simulate(p)


def test_user_callables_run_through_the_same_loop():
    # the paper's plant and convex costs as Python callables (tests/user_model.py): the
    # loop's copy bound to them gives the built-ins' numbers, the final-window cost included
    from tests.user_model import paper_costs, paper_plant

    p = sidt.scenarios.load("paper-convex", switch="sat", delay=0.03, t_end=3.0,
                            final_window=1.0, method="bs23", dt=0.01, rtol=1e-6, atol=1e-6)
    user = p.with_(plant=paper_plant(), costs=paper_costs())
    a = sidt.simulate(user)
    b = sidt.simulate(p)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)
    # (node-parallel: user callables have the members loop only, which then runs)
    assert np.array_equal(sidt.simulate(user, parallel="nodes").states, a.states)
    for key in ("cost_gap", "ultimate_bound", "control_effort", "steps_accepted"):
        assert a.metrics[key] == pytest.approx(b.metrics[key], rel=1e-9, abs=1e-12)


def test_the_fast_kernel_refuses_it():
    with pytest.raises(sidt.ConfigError, match="bs23"):
        sidt.simulate(scalar_dde(0.05, 1.0, 1e-6, 0.01), kernel="fast")


def test_tolerances_round_trip_through_the_scenario():
    p = scalar_dde(0.5, 2.0, 1e-7, 0.05).with_(atol=1e-9)
    from sidt.config import problem_from_dict

    q = problem_from_dict(p.to_dict())
    assert (q.solver.method, q.solver.rtol, q.solver.atol) == ("bs23", 1e-7, 1e-9)
    a, b = sidt.simulate(p), sidt.simulate(q)
    assert np.array_equal(a.states, b.states)
    with pytest.raises(sidt.ConfigError, match="solver.rtol"):
        sidt.SolverOptions(method="bs23", rtol=-1.0)


def test_the_command_line_runs_it_with_its_tolerances(capsys):
    import json

    from sidt.cli import METHOD_NAMES, main

    assert METHOD_NAMES == tuple(sidt.METHODS)
    rc = main(["run", "paper-convex", "--delay", "0.03", "--t-end", "5", "--final-window", "1",
               "--switch", "sat", "--method", "bs23", "--dt", "0.01", "--rtol", "1e-6",
               "--atol", "1e-8", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "bs23" and out["status"] == "success"
    assert out["steps_accepted"] > 0 and out["rhs_evaluations"] >= 3 * out["steps_accepted"]
    problem = sidt.scenarios.load("paper-convex", delay=0.03, t_end=5.0, final_window=1.0,
                                  switch="sat", method="bs23", dt=0.01, rtol=1e-6, atol=1e-8)
    assert out["steps_accepted"] == sidt.simulate(problem).metrics["steps_accepted"]


def test_the_node_parallel_loop_gives_the_members_loops_bits_on_any_thread_count():
    import numba

    # 2500 nodes: three blocks of the error norm's and the effort's sums
    n = 2500
    net = sidt.Network.from_edges(n, [(i, (i + 1) % n) for i in range(n)])
    rng = np.random.default_rng(7)
    p = sidt.Problem(
        net, sidt.plants.paper(n, coefficient=0.0),
        sidt.costs.quadratic_scalar(n, a=1.0, b=rng.normal(size=n)),
        controller=sidt.SIDT(**GAINS), delay=0.2, history=rng.normal(size=n), t_end=2.0,
        final_window=0.5, solver=sidt.SolverOptions(method="bs23", dt=0.05, rtol=1e-6,
                                                    atol=1e-6))
    ref = sidt.simulate(p, parallel="members")
    assert ref.metrics["steps_rejected"] > 0
    before = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            r = sidt.simulate(p, parallel="nodes")
            assert np.array_equal(r.states, ref.states)
            assert r.metrics == ref.metrics
    finally:
        numba.set_num_threads(before)

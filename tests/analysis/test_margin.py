"""Empirical delay margins, verdicts and ensembles."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.analysis import (LabelledHistory, Tolerances, ball_histories, delay_margin, verdict)


def scalar_dde(a: float = 1.0, t_end: float = 400.0) -> sidt.Problem:
    """x' = -a x(t - tau) as two identical nodes (consensus and sign terms vanish):
    single integrator, phi = x^2 (grad 2x), k0 = a / 2."""
    net = sidt.Network.from_edges(2, [(0, 1)])
    return sidt.Problem(net, sidt.plants.single_integrator(2), sidt.costs.quadratic_scalar(2, 1.0, 0.0),
                        sidt.SIDT(k0=a / 2), history=[1.0, 1.0], t_end=t_end, final_window=50.0,
                        solver=sidt.SolverOptions(dt=0.01, method="rk4"))


def test_margin_of_the_scalar_dde_is_pi_over_2a():
    """x' = -a x(t - tau) is asymptotically stable exactly for a tau < pi/2.  With a 400 s
    horizon and an ultimate-bound tolerance of 0.2 (from x0 = 1) the search must bracket
    pi/2 within 0.05: slow decay just below pi/2 (or slow growth just above) is what limits
    the resolution at a finite horizon."""
    for a in (1.0, 2.0):
        res = delay_margin(scalar_dde(a), 1.0,
                           histories=[LabelledHistory("x0 = 1", sidt.History.constant([1.0, 1.0]))],
                           d_max=3.0 / a, n_grid=30, refine=8, tol=Tolerances(ultimate=0.2))
        exact = np.pi / (2 * a)
        lo, hi = res.bracket
        assert abs(res.margin - exact) < 0.05, (a, res.bracket)
        assert hi is not None and hi - lo <= 0.02
        assert res.failing_reason and "ultimate bound" in res.failing_reason


@pytest.fixture(scope="module")
def paper_margins():
    problem = sidt.scenarios.load("paper-convex")
    kw = dict(n_random=2, seed=1, d_max=0.2, n_grid=10, refine=3)
    return problem, {r: delay_margin(problem, r, **kw) for r in (0.5, 10.0)}


def test_semiglobal_tradeoff_small_radius_tolerates_more_delay(paper_margins):
    _, m = paper_margins
    assert m[0.5].margin is not None and m[10.0].margin is not None
    assert m[0.5].margin > m[10.0].margin
    for res in m.values():
        assert res.n_simulations == res.n_histories * len(res.scanned)
        assert res.bracket[1] is not None  # something failed inside [0, d_max]


def test_runs_below_the_margin_converge_and_the_failing_run_fails(paper_margins):
    """Re-simulate independently (unbatched ``simulate``) every history at each scanned
    delay up to the margin, and the failing history at the upper bracket end."""
    problem, m = paper_margins
    tol = Tolerances()
    for r, res in m.items():
        hist = {h.label: h.history for h in ball_histories(problem.optimum.x_star, problem.n, r,
                                                            n_random=2, seed=1)}
        passed = [row["delay"] for row in res.scanned if row["passed"]]
        assert max(passed) == pytest.approx(res.margin)
        for d in passed[::2] + [res.margin]:
            for label, h in hist.items():
                v = verdict(sidt.simulate(problem.with_(delay=d, history=h), throw=False), tol)
                assert v.converged, (r, d, label, v.reason)
        bad = sidt.simulate(problem.with_(delay=res.bracket[1], history=hist[res.failing_history]),
                            throw=False)
        assert not verdict(bad, tol).converged


def test_margin_fails_at_zero_delay_is_reported_as_none():
    problem = sidt.scenarios.load("paper-convex", t_end=2.0, final_window=1.0)
    res = delay_margin(problem, 5.0, n_random=0, d_max=0.1, n_grid=2)
    # after 2 s the states have not reached consensus: every delay fails, d = 0 included
    assert res.margin is None and res.bracket == (None, 0.0)
    assert res.n_simulations == res.n_histories


def test_ball_histories_stay_in_the_ball():
    xs = np.array([1.0, -2.0])
    hs = ball_histories(xs, 6, 0.7, n_random=20, seed=3)
    assert [h.label for h in hs[:4]] == ["all +r", "all -r", "alternating", "spread -r..r"]
    assert len(hs) == 24
    for h in hs:
        vals, _, _ = h.history.on_grid(6, 2, 0.01, 50)  # s in [-0.49, 0]
        assert np.max(np.linalg.norm(vals - xs, axis=2)) <= 0.7 + 1e-12
    # extremes touch the sphere
    v0 = hs[0].history.initial_state(6, 2)
    assert np.allclose(np.linalg.norm(v0 - xs, axis=1), 0.7)
    # seeded
    again = ball_histories(xs, 6, 0.7, n_random=20, seed=3)
    assert np.array_equal(again[7].history.initial_state(6, 2), hs[7].history.initial_state(6, 2))
    other = ball_histories(xs, 6, 0.7, n_random=20, seed=4)
    assert not np.array_equal(other[7].history.initial_state(6, 2), hs[7].history.initial_state(6, 2))


def test_verdict_reasons():
    problem = sidt.scenarios.load("paper-convex", t_end=20.0, final_window=5.0)
    ok = sidt.simulate(problem.with_(delay=0.01))
    v = verdict(ok)
    assert v.converged and v.reason == "converged practically"
    v = verdict(ok, Tolerances(consensus=1e-3))
    assert not v.converged and "consensus error" in v.reason
    bad = sidt.simulate(problem.with_(delay=0.6))
    v = verdict(bad)
    assert not v.converged and v.status == "diverged" and v.t_fail > 0
    with pytest.raises(sidt.ConfigError, match="tolerance consensus must be > 0"):
        Tolerances(consensus=0)

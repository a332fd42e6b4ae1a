"""The worker's task in-process (no Dask): a run's row does not depend on its chunk, equals
sidt.simulate one by one, and diverging runs are rows."""

from __future__ import annotations

import tomllib

import numpy as np

import sidt
from sidt.sweep import parse_sweep
from sidt.sweep.tasks import build_problem, run_chunk

from .conftest import SWEEP

DETERMINISTIC = ("status", "message", "converged", "verdict", "history_label", "seed", "metrics")


def _rows(plan, runs):
    out = run_chunk(plan.spec(), [(r.idx, r.key, r.params) for r in runs])
    return {row["key"]: row for row in out["rows"]}


def test_chunk_composition_does_not_change_a_run(plan):
    runs = plan.runs[::7]                  # mixed delays (0.6 diverges), radii, histories, gains
    assert any(r.axes["history"] == 7 for r in runs)     # a time-varying history among them
    whole = _rows(plan, runs)
    rev = _rows(plan, runs[::-1])
    single = {}
    for r in runs[:6]:
        single.update(_rows(plan, [r]))
    for key, row in whole.items():
        for k in DETERMINISTIC:
            assert rev[key][k] == row[k], k
            if key in single:
                assert single[key][k] == row[k], k


def test_rows_equal_sidt_simulate_one_by_one(plan):
    runs = plan.runs[::11] + [plan.runs[15]]             # 15: the time-varying history
    rows = _rows(plan, runs)
    statuses = set()
    for r in runs:
        p, label, seed = build_problem(plan.spec(), r.params)
        s = sidt.simulate(p, throw=False).summary()
        row = rows[r.key]
        statuses.add(row["status"])
        assert row["status"] == s["status"]
        m = row["metrics"]
        for k in ("consensus_error", "final_spread", "optimality_gap", "ultimate_bound",
                  "cost_gap", "t_fail", "phi_star"):
            assert m[k] == s[k], (k, r.idx)
        assert m["final_mean"] == (s["final_mean"][0] if s["final_mean"] else None)
        # every summary metric is carried (parameters are stored as their own columns)
        assert set(m) >= set(s) - {"scenario", "status", "message", "t_end", "delay", "dt",
                                   "method", "switch", "sigma", "history_input", "final_window",
                                   "wall_time", "delay_model"}
        # the problem is the one the parameters describe
        assert p.delay == r.params["delay"] and p.controller.k0 == r.params["k0"]
        h = sidt.analysis.ball_histories(p.optimum.x_star, p.n, r.params["history"]["radius"],
                                         n_random=4, seed=3)[r.params["history"]["index"]]
        assert label == h.label
        x0 = p.history.initial_state(p.n, 1)
        assert np.array_equal(x0, h.history.initial_state(p.n, 1))
    assert statuses == {"success", "diverged"}


def test_diverging_run_is_a_row():
    text = SWEEP.replace("[0.0, 0.01, 0.03, 0.1, 0.6]", "[0.6]").replace("count = 8", "count = 1")
    p = parse_sweep(tomllib.loads(text))
    rows = _rows(p, p.runs)
    assert [row["status"] for row in rows.values()] == ["diverged"] * 4
    for row in rows.values():
        assert row["metrics"]["t_fail"] > 0 and row["metrics"]["ultimate_bound"] is None
        assert row["converged"] == 0
        assert row["verdict"].startswith("diverged")


def test_trajectories_are_decimated_and_exact():
    text = SWEEP.replace('seed = 3\n', 'seed = 3\ntrajectory_every = 0.25\n', 1)
    p = parse_sweep(tomllib.loads(text))
    runs = [p.runs[0], p.runs[-1]]
    out = run_chunk(p.spec(), [(r.idx, r.key, r.params) for r in runs])
    for r, row in zip(runs, out["rows"]):
        times_b, states_b, shape = row["trajectory"]
        times = np.frombuffer(times_b, "<f8")
        states = np.frombuffer(states_b, "<f8").reshape(shape)
        prob, _, _ = build_problem(p.spec(), r.params)
        ref = sidt.simulate(prob, save_every=500, throw=False)     # 0.25 / dt
        assert np.array_equal(times, ref.times) and np.array_equal(states, ref.states)
    assert np.allclose(np.frombuffer(out["rows"][0]["trajectory"][0], "<f8"),
                       np.arange(0, 2.01, 0.25))


def test_store_writes_rows_and_trajectories_atomically(tmp_path):
    from sidt.sweep import iter_trajectories, read_runs
    from sidt.sweep.store import Store

    text = SWEEP.replace('seed = 3\n', 'seed = 3\ntrajectory_every = 0.5\n', 1)
    p = parse_sweep(tomllib.loads(text))
    runs = p.runs[:3]
    out = run_chunk(p.spec(), [(r.idx, r.key, r.params) for r in runs])
    store = Store(tmp_path / "s.sqlite")
    store.lock()
    store.open()
    store.initialize(p)
    assert store.initialized() and store.meta()["n_runs"] == len(p.runs)
    n, secs = store.write_task("t0", out, {r.key: r.params for r in runs},
                               {r.key: r.axes for r in runs}, p.scenario_name, p.sidt_version)
    assert n == 3 and secs > 0
    # the same task reported again stores nothing twice
    assert store.write_task("t1", out, {r.key: r.params for r in runs},
                            {r.key: r.axes for r in runs}, p.scenario_name, p.sidt_version)[0] == 0
    store.close()
    df = read_runs(tmp_path / "s.sqlite")
    assert list(df["idx"]) == [0, 1, 2] and list(df["history"]) == [0, 0, 1]
    assert "control_effort" in df.columns or "ultimate_bound" in df.columns
    traj = {k: (t, x) for k, t, x in iter_trajectories(tmp_path / "s.sqlite")}
    assert set(traj) == {r.key for r in runs}
    t, x = traj[runs[0].key]
    assert np.allclose(t, np.arange(0, 2.01, 0.5)) and x.shape == (5, 5, 1)
    # a second writer on the same store is refused while the first holds the lock
    a = Store(tmp_path / "s.sqlite")
    a.lock()
    b = Store(tmp_path / "s.sqlite")
    try:
        import pytest

        with pytest.raises(sidt.ConfigError, match="in use by another running sweep"):
            b.lock()
    finally:
        a.close()

"""Running sweeps on Dask: 1 vs 2 workers vs one by one, worker death, divergence, store
identity and resume, the CLI around it."""

from __future__ import annotations

import os
import shutil
import signal
import sqlite3
import tomllib

import pandas as pd
import pytest

import sidt
from sidt import ConfigError
from sidt.sweep import parse_sweep, read_runs, run_sweep
from sidt.sweep.cli import main
from sidt.sweep.tasks import build_problem

from .conftest import N_RUNS, SWEEP, quiet, table


@pytest.fixture(scope="module")
def cluster2():
    """A LocalCluster with two single-thread worker processes (reached by address)."""
    import logging

    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.CRITICAL)
    yield cluster
    cluster.close()


def test_one_worker_two_workers_and_one_by_one_agree(plan, ref_store, tmp_path, cluster2):
    two = tmp_path / "two.sqlite"
    stats = run_sweep(plan, two, scheduler=cluster2.scheduler_address, chunk_size=5,
                      progress=False, echo=quiet)
    assert stats.threads == 2 and stats.n_completed == N_RUNS and stats.n_tasks == 32
    a, b = table(ref_store), table(two)
    assert len(a) == N_RUNS and a["key"].is_unique
    pd.testing.assert_frame_equal(a, b)
    # both ran on their cluster: 1 worker for the reference, 2 here
    con = sqlite3.connect(two)
    assert len({w for (w,) in con.execute("SELECT DISTINCT worker FROM runs")}) == 2
    con.close()
    # ... and equal to sidt.simulate run by run, bit for bit
    spec = plan.spec()
    by_key = a.set_index("key")
    for r in plan.runs:
        p, _, _ = build_problem(spec, r.params)
        s = sidt.simulate(p, throw=False).summary()
        row = by_key.loc[r.key]
        assert row["status"] == s["status"]
        for k in ("consensus_error", "final_spread", "optimality_gap", "ultimate_bound",
                  "cost_gap", "t_fail"):
            v = row[k]
            assert (s[k] is None and pd.isna(v)) or v == s[k], (k, r.idx, v, s[k])


def test_a_worker_killed_mid_task_loses_and_duplicates_nothing(plan, ref_store, tmp_path, cluster2):
    killed: dict = {}

    def kill_a_busy_worker(info, client):
        if killed:
            return
        for addr, keys in client.processing().items():
            if keys:
                pid = client.run(os.getpid, workers=[addr])[addr]
                os.kill(pid, signal.SIGKILL)
                killed.update(addr=addr, pid=pid, keys=list(keys))
                return

    path = tmp_path / "killed-worker.sqlite"
    stats = run_sweep(plan, path, scheduler=cluster2.scheduler_address, chunk_size=4,
                      progress=False, echo=quiet, on_task_done=kill_a_busy_worker)
    assert killed, "no worker was busy when a task completed"
    assert stats.n_completed == N_RUNS and not stats.failed
    pd.testing.assert_frame_equal(table(ref_store), table(path))
    con = sqlite3.connect(path)
    rows = dict(con.execute("SELECT task, pid FROM tasks").fetchall())
    assert sum(n for (n,) in con.execute("SELECT n_runs FROM tasks")) == N_RUNS
    con.close()
    # the tasks that were on the killed worker were recomputed by another process
    for k in killed["keys"]:
        assert k in rows and rows[k] != killed["pid"]


def test_diverging_runs_are_rows(ref_store):
    df = read_runs(ref_store)
    assert len(df) == N_RUNS                       # the sweep completed around them
    div = df[df["status"] == "diverged"]
    assert (div["delay"] == 0.6).sum() >= 30 and set(div["delay"]) <= {0.1, 0.6}
    assert ((div["t_fail"] > 0) & (div["t_fail"] < 2.0)).all()
    assert div["ultimate_bound"].isna().all() and div["consensus_error"].isna().all()
    assert (div["converged"] == 0).all() and div["verdict"].str.startswith("diverged").all()
    assert set(df[df["delay"] <= 0.03]["status"]) == {"success"}


def test_store_identity_resume_and_cli(plan, ref_store, sweep_file, tmp_path, capsys):
    store = tmp_path / "copy.sqlite"
    shutil.copy(ref_store, store)
    with pytest.raises(ConfigError, match=r"already holds this sweep \(complete: nothing left to "
                                          r"do\); pass --resume"):
        run_sweep(plan, store, workers=1, progress=False, echo=quiet)
    stats = run_sweep(plan, store, workers=1, resume=True, progress=False, echo=quiet)
    assert stats.nothing_to_do and stats.n_pending == 0
    other = parse_sweep(tomllib.loads(SWEEP.replace("count = 8", "count = 5")))
    with pytest.raises(ConfigError, match="holds another sweep"):
        run_sweep(other, store, workers=1, resume=True, progress=False, echo=quiet)
    # the CLI: one line on stderr, exit 2; --resume on a finished sweep does nothing
    assert main(["sweep", str(sweep_file), "--store", str(store)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume" in err[0] and err[0].startswith("sidt: error:")
    assert main(["sweep", str(sweep_file), "--store", str(store), "--resume"]) == 0
    out = capsys.readouterr().out
    assert "160 runs" in out.splitlines()[0] and "nothing to do" in out
    pd.testing.assert_frame_equal(table(ref_store), table(store))


def test_dry_run_prints_the_count_and_plan_only(sweep_file, tmp_path, capsys):
    store = tmp_path / "never.sqlite"
    assert main(["sweep", str(sweep_file), "--store", str(store), "--dry-run", "--workers", "2",
                 "--chunk-size", "10"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == ("sweep 'test-sweep': 160 runs (5 delay x 2 radius x 8 history "
                                   "x 2 (k0 = eps, zipped))")
    assert "delay       5  [0, 0.01, 0.03, 0.1, 0.6] (list)" in out
    assert "ball_histories indices 0..7 (n_random = 4, seed = 3)" in out
    assert "tasks: 16 of <= 10 runs" in out and "dry run: nothing simulated" in out
    assert not store.exists()


def test_cli_validation_error_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SWEEP.replace("[[zip]]\nk0 = [0.1, 0.2]", "[[zip]]\nk0 = [0.1, 0.2, 0.3]"))
    assert main(["sweep", str(bad), "--store", str(tmp_path / "s.sqlite")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["sidt: error: [[zip]] #1: zipped axes need equal lengths, got k0: 3, eps: 2"]
    assert not (tmp_path / "s.sqlite").exists()
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(bad), "--chunk-size", "0"])
    assert exc.value.code == 2
    assert "expected an integer >= 1" in capsys.readouterr().err


def test_a_local_sweep_leaves_this_process_environment_alone(plan, tmp_path):
    """The Dask nanny writes the workers' NUMBA_NUM_THREADS=1 into the parent too; numba
    then refuses to compile anything new in this process.  The runner restores it."""
    import os

    before = {k: os.environ.get(k) for k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")}
    run_sweep(plan, tmp_path / "env.sqlite", workers=1, progress=False, echo=lambda *a, **k: None)
    assert {k: os.environ.get(k) for k in before} == before
    # and compiling a new function afterwards still works
    import numba

    @numba.njit
    def twice(x):
        return 2 * x

    assert twice(2) == 4

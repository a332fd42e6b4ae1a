"""A sweep killed with SIGKILL (the whole process group: client, scheduler and workers) at
random points, then resumed, ends with exactly the table of an uninterrupted run."""

from __future__ import annotations

import os
import random
import signal
import sqlite3
import subprocess
import sys
import time

import pandas as pd
import psutil

from .conftest import N_RUNS, table


def _count(store) -> int:
    if not store.exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT count(*) FROM runs").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:          # not created yet / schema not committed yet
        return 0


def _group_alive(pgid: int) -> list[int]:
    alive = []
    for p in psutil.process_iter(["pid", "status"]):
        try:
            if os.getpgid(p.pid) == pgid and p.info["status"] != psutil.STATUS_ZOMBIE:
                alive.append(p.pid)
        except (ProcessLookupError, psutil.Error):
            pass
    return alive


def _check_store(store) -> int:
    """Integrity after a kill: the file is sound, every stored task is complete."""
    if not store.exists():
        return 0
    con = sqlite3.connect(store)
    try:
        names = {n for (n,) in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "runs" not in names:
            return 0
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        rows = con.execute("SELECT count(*) FROM runs").fetchone()[0]
        assert con.execute("SELECT count(DISTINCT key) FROM runs").fetchone()[0] == rows
        in_tasks = con.execute("SELECT coalesce(sum(n_runs), 0) FROM tasks").fetchone()[0]
        assert in_tasks == rows, "a task's rows were stored partially"
        by_task = con.execute("SELECT count(*) FROM runs r LEFT JOIN tasks t ON r.task = t.task "
                              "WHERE t.task IS NULL").fetchone()[0]
        assert by_task == 0
        assert con.execute("SELECT count(*) FROM runs WHERE status IS NULL OR summary IS NULL "
                           "OR key NOT IN (SELECT key FROM plan)").fetchone()[0] == 0
        return rows
    finally:
        con.close()


def test_sigkill_at_random_points_and_resume(sweep_file, ref_store, tmp_path):
    seed = int(os.environ.get("SIDT_KILL_SEED", random.randrange(2**31)))
    rng = random.Random(seed)
    store = tmp_path / "killed.sqlite"
    base = [sys.executable, "-m", "sidt.sweep.cli", "sweep", str(sweep_file), "--store",
            str(store), "--workers", "1", "--no-progress"]
    # kill 1 at a random time during start-up (before or while the store is created, and at
    # the latest once the first runs are stored: a warm sweep finishes in a few seconds),
    # kills 2 and 3 once a random number of runs is stored; each restart uses another chunk size
    triggers = [("time", rng.uniform(0.3, 4.0)),
                ("rows", rng.randint(1, N_RUNS // 3)),
                ("rows", rng.randint(N_RUNS // 3 + 1, 5 * N_RUNS // 6))]
    chunk_sizes = [2, 3, 4, 5]
    log = []
    for i, (kind, value) in enumerate(triggers):
        args = base + ["--chunk-size", str(chunk_sizes[i])] + (["--resume"] if i else [])
        with open(tmp_path / f"out{i}.txt", "w") as out:
            proc = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT,
                                    start_new_session=True)
        t0 = time.monotonic()
        while proc.poll() is None and time.monotonic() - t0 < 120:
            if kind == "time" and (time.monotonic() - t0 >= value or _count(store) > 0):
                break
            if kind == "rows" and _count(store) >= max(value, log[-1][2] + 1 if log else 1):
                break
            time.sleep(0.01)
        finished = proc.poll() is not None
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:      # the sweep ended, and its whole group with it
            pass
        proc.wait()
        t1 = time.monotonic()
        while _group_alive(proc.pid) and time.monotonic() - t1 < 20:
            time.sleep(0.05)
        assert not _group_alive(proc.pid), f"processes of the killed sweep survive (seed {seed})"
        rows = _check_store(store)
        log.append((kind, value, rows, finished))
        print(f"kill {i}: {kind} {value} -> {rows} rows after {t1 - t0:.1f} s", flush=True)
    mid = [entry for entry in log if 0 < entry[2] < N_RUNS and not entry[3]]
    assert len(mid) >= 2, f"kills did not land mid-sweep: {log} (seed {seed})"

    t0 = time.monotonic()
    done = subprocess.run(base + ["--chunk-size", "6", "--resume"], capture_output=True,
                          text=True, timeout=300)
    print(f"final run {time.monotonic() - t0:.1f} s", flush=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"resuming: {log[-1][2]} runs already stored, {N_RUNS - log[-1][2]} to run" in done.stdout
    again = subprocess.run(base + ["--resume"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "nothing to do" in again.stdout
    assert _check_store(store) == N_RUNS
    pd.testing.assert_frame_equal(table(ref_store), table(store), obj=f"store (seed {seed}, {log})")

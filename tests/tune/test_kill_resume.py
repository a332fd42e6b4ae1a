"""``sidt tune`` killed with SIGKILL at 3 random moments and resumed: every finished trial
is kept once and the study ends as an uninterrupted one with the same seed does."""

from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path


TRIALS = 20
ARGS = ["tune", "paper-convex", "--objective", "ultimate-bound", "--radius", "1",
        "--delay", "0.01", "--trials", str(TRIALS), "--workers", "0", "--seed", "5",
        "--histories", "0", "--held-out", "16", "--t-end", "6", "--final-window", "2",
        "--tol-consensus", "5", "--tol-optimality", "0.5", "--tol-ultimate", "10",
        "--no-progress", "--json"]


def _cmd(store: Path) -> list[str]:
    return [sys.executable, "-m", "sidt.cli", *ARGS, "--store", str(store), "--resume"]


def _env() -> dict[str, str]:
    src = str(Path(__file__).resolve().parents[2] / "src")
    return {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _n_finished(store: Path) -> int:
    if not store.exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=1)
        try:
            return con.execute("SELECT count(*) FROM trials WHERE state IN "
                               "('COMPLETE', 'PRUNED')").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0


def _trials(store: Path) -> list[tuple]:
    """(slot, params, state, value) of every finished trial, in storage order."""
    con = sqlite3.connect(store)
    try:
        rows = con.execute(
            "SELECT t.trial_id, t.state FROM trials t WHERE t.state IN ('COMPLETE', 'PRUNED') "
            "ORDER BY t.trial_id").fetchall()
        out = []
        for tid, state in rows:
            slot = json.loads(con.execute(
                "SELECT value_json FROM trial_user_attributes WHERE trial_id = ? AND key = 'slot'",
                (tid,)).fetchone()[0])
            params = tuple(sorted(con.execute(
                "SELECT param_name, param_value FROM trial_params WHERE trial_id = ?",
                (tid,)).fetchall()))
            val = con.execute("SELECT value FROM trial_values WHERE trial_id = ?",
                              (tid,)).fetchone()
            out.append((slot, params, state, None if val is None else val[0]))
        return out
    finally:
        con.close()


def test_sigkill_three_times_then_resume_keeps_every_trial_once(tmp_path):
    rng = random.Random(20261221)
    store = tmp_path / "killed.sqlite"
    targets = sorted(rng.sample(range(2, TRIALS - 3), 3))   # finished trials at each kill
    kills = []
    for target in targets:
        proc = subprocess.Popen(_cmd(store), env=_env(), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while _n_finished(store) < target and proc.poll() is None \
                and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(rng.uniform(0.0, 0.05))     # a random moment inside the next trial
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        kills.append(_n_finished(store))
    assert kills == sorted(kills) and kills[-1] < TRIALS
    done = subprocess.run(_cmd(store), env=_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    resumed = json.loads(done.stdout)

    ref_store = tmp_path / "straight.sqlite"
    ref = subprocess.run(_cmd(ref_store), env=_env(), capture_output=True, text=True,
                         timeout=300)
    assert ref.returncode == 0, ref.stderr
    straight = json.loads(ref.stdout)

    killed_trials = _trials(store)
    slots = [t[0] for t in killed_trials]
    assert sorted(slots) == list(range(TRIALS))            # every slot once, none lost
    assert sorted(killed_trials) == sorted(_trials(ref_store))   # the same trials
    assert resumed["best"]["values"] == straight["best"]["values"]
    assert resumed["best"]["gains"] == straight["best"]["gains"]
    assert resumed["session"]["n_complete"] + resumed["session"]["n_pruned"] \
        == TRIALS - kills[-1]

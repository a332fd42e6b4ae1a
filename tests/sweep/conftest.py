"""Shared fixtures of the sweep tests: a small, fast sweep (t_end = 2) and its reference
store computed once by an uninterrupted single-worker run."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pandas as pd
import pytest

# 5 delays x 2 radii x 8 ball histories (4 extremes, 3 random constant, 1 random time-varying)
# x 2 zipped gain pairs = 160 runs; delay 0.6 diverges
SWEEP = """
[sweep]
name = "test-sweep"
scenario = "paper-convex"
seed = 3

[base]
t_end = 2.0
final_window = 1.0
dt = 0.0005

[axes]
delay = [0.0, 0.01, 0.03, 0.1, 0.6]
radius = [0.5, 2.0]
history = {count = 8, seed = 3}

[[zip]]
k0 = [0.1, 0.2]
eps = [11.0, 12.0]
"""
N_RUNS = 160

# columns that describe execution, not the run (excluded when comparing stores)
VOLATILE = ("wall_time", "task", "worker", "completed_at")


def quiet(_msg: str) -> None:
    pass


def table(path: str | Path) -> pd.DataFrame:
    """Deterministic content of a store's runs table, sorted by key."""
    con = sqlite3.connect(str(path))
    try:
        df = pd.read_sql_query("SELECT * FROM runs", con)
    finally:
        con.close()
    df = df.drop(columns=list(VOLATILE))
    df["summary"] = [json.dumps({k: v for k, v in json.loads(s).items() if k != "wall_time"},
                                sort_keys=True) for s in df["summary"]]
    return df.sort_values("key").reset_index(drop=True)


@pytest.fixture(scope="session")
def sweep_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("sweep") / "test-sweep.toml"
    p.write_text(SWEEP)
    return p


@pytest.fixture(scope="session")
def plan(sweep_file):
    from sidt.sweep import load_sweep

    return load_sweep(sweep_file)


@pytest.fixture(scope="session")
def ref_store(plan, tmp_path_factory) -> Path:
    """The sweep run uninterrupted on a local cluster with one worker."""
    from sidt.sweep import run_sweep

    path = tmp_path_factory.mktemp("ref") / "ref.sqlite"
    stats = run_sweep(plan, path, workers=1, chunk_size=7, progress=False, echo=quiet)
    assert stats.n_completed == N_RUNS and not stats.failed
    return path

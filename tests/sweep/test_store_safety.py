"""The store's safety (issue 27): the lock follows the file, not the path; errors leave no
lock file and no half-made store; a foreign SQLite file is refused unmodified."""

from __future__ import annotations

import os
import sqlite3

import pytest

from sidt.cli import main
from sidt.errors import ConfigError
from sidt.sweep import load_sweep
from sidt.sweep.store import Store

SWEEP = """
[sweep]
scenario = "paper-convex"
[base]
t_end = 0.02
final_window = 0.01
[axes]
delay = [{}]
"""


def _plan(tmp_path, delays="0.0, 0.002", name="a"):
    f = tmp_path / f"{name}.toml"
    f.write_text(SWEEP.format(delays))
    return f, load_sweep(f)


def _new_store(path, plan) -> Store:
    store = Store(path)
    store.lock()
    store.open()
    store.initialize(plan)
    return store


@pytest.mark.parametrize("alias", ["symlink", "hardlink"])
def test_an_alias_of_a_locked_store_is_refused(tmp_path, alias):
    _, plan = _plan(tmp_path)
    first = _new_store(tmp_path / "s.sqlite", plan)
    other = tmp_path / "alias.sqlite"
    (os.symlink if alias == "symlink" else os.link)(tmp_path / "s.sqlite", other)
    try:
        with pytest.raises(ConfigError, match="in use by another running sweep"):
            Store(other).lock()
    finally:
        first.close()
    second = Store(other)      # released: the alias may write now
    second.lock()
    second.close()


def test_errors_leave_no_lock_file_and_no_new_store(tmp_path, capsys):
    f, plan = _plan(tmp_path)
    _new_store(tmp_path / "s.sqlite", plan).close()
    g, _ = _plan(tmp_path, "0.0, 0.004", name="b")
    before = sorted(p.name for p in tmp_path.iterdir())
    digest = (tmp_path / "s.sqlite").read_bytes()
    assert main(["sweep", str(g), "--store", str(tmp_path / "s.sqlite")]) == 2
    err = capsys.readouterr().err
    assert "holds another sweep" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert not any(p.name.endswith(".lock") for p in tmp_path.iterdir())
    assert (tmp_path / "s.sqlite").read_bytes() == digest


def test_a_store_created_by_a_failed_start_is_removed(tmp_path, monkeypatch):
    from sidt.sweep import runner

    _, plan = _plan(tmp_path)

    def no_cluster(*_args, **_kw):
        raise ConfigError("cannot reach the Dask scheduler (test)")

    monkeypatch.setattr(runner, "_start_client", no_cluster)
    with pytest.raises(ConfigError, match="cannot reach"):
        runner.run_sweep(plan, tmp_path / "new.sqlite", progress=False, echo=lambda _s: None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.toml"]


def test_a_foreign_sqlite_file_is_refused_unmodified(tmp_path):
    _, plan = _plan(tmp_path)
    path = tmp_path / "mine.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE notes (t TEXT)")
    con.commit()
    con.close()
    data, mtime = path.read_bytes(), path.stat().st_mtime_ns
    with pytest.raises(ConfigError, match="not a sidt sweep store"):
        Store(path).lock()
    assert path.read_bytes() == data and path.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.toml", "mine.sqlite"]


def _truncate(path):
    with open(path, "r+b") as fh:
        fh.truncate(path.stat().st_size // 2)


def _sql(statement):
    def damage(path):
        con = sqlite3.connect(path)
        con.execute(statement)
        con.commit()
        con.close()
    return damage


@pytest.mark.parametrize("damage", [_truncate,
                                    _sql("UPDATE meta SET value = '{bad' WHERE name = 'axes'"),
                                    _sql("DROP TABLE runs")], ids=["truncated", "meta", "no-runs"])
@pytest.mark.parametrize("command", ["sweep-report", "sweep"])
def test_a_damaged_store_is_one_line(tmp_path, capsys, damage, command):
    f, plan = _plan(tmp_path)
    store = _new_store(tmp_path / "s.sqlite", plan)
    store.con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    store.close()
    damage(tmp_path / "s.sqlite")
    data = (tmp_path / "s.sqlite").read_bytes()
    argv = (["sweep-report", str(tmp_path / "s.sqlite"), "--out", str(tmp_path / "rep")]
            if command == "sweep-report" else
            ["sweep", str(f), "--store", str(tmp_path / "s.sqlite"), "--resume", "--workers", "1"])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sidt: error:") and "Traceback" not in err[0]
    assert (tmp_path / "s.sqlite").read_bytes() == data
    assert not (tmp_path / "rep").exists()

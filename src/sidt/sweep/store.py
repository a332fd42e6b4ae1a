"""The sweep store: one SQLite file (WAL mode), one row per completed run.

Tables
------
``meta(name, value)``
    ``format``, ``sweep_id``, ``name``, ``scenario``, ``sidt_version``, ``n_runs``,
    ``axes`` (JSON list of swept axis names), ``sweep_file`` (its text), ``created_at``...
``plan(idx, key, axes, params)``
    Every planned run (written once, when the store is created): its position, key, swept
    values and resolved parameters (JSON).
``runs``
    One row per *completed* run: key, idx, every resolved parameter as a column, the
    history's radius/index/label and seed, status, message, every summary metric, the
    practical-convergence verdict (default :class:`sidt.analysis.Tolerances`), wall time,
    the task and worker that computed it, the full summary (JSON).
``trajectories(key, times, states, shape)``
    Optional decimated trajectories (little-endian float64 BLOBs, ``states`` of shape
    ``(S, n, m)``), written in the same transaction as the run's row.
``tasks`` and ``sessions``
    Execution log (timings per task, one row per ``sidt sweep`` invocation).

Durability: ``journal_mode = WAL`` and ``synchronous = FULL``; the client process is the
only writer and commits once per completed task (rows + task log in one transaction), so a
run is durable the moment it is reported done, and a process killed at any point leaves
either the whole task or nothing.  Readers (``sweep-report``, pandas, DuckDB) can read
while a sweep runs.
"""

from __future__ import annotations

import json
import os
import re
import sqlite3
import time
from pathlib import Path
from typing import Any, Iterable

from ..errors import ConfigError

__all__ = ["Store", "PARAM_COLUMNS", "METRIC_COLUMNS", "FORMAT", "read_runs", "read_meta",
           "check_store_path"]

FORMAT = "sidt-sweep-store/1"

PARAM_COLUMNS = {
    "delay": "REAL", "t_end": "REAL", "final_window": "REAL", "history_input": "TEXT",
    "theta": "REAL", "eps": "REAL", "k0": "REAL", "switch": "TEXT", "sigma": "REAL",
    "gamma": "REAL",
    "method": "TEXT", "dt": "REAL", "save_dt": "REAL", "blowup": "REAL",
    "radius": "REAL", "history": "INTEGER", "history_kind": "TEXT", "history_label": "TEXT",
    "seed": "INTEGER",
}
METRIC_COLUMNS = {
    "status": "TEXT", "message": "TEXT", "converged": "INTEGER", "verdict": "TEXT",
    "x_star": "", "phi_star": "REAL", "final_mean": "", "consensus_error": "REAL",
    "final_spread": "REAL", "optimality_gap": "REAL", "ultimate_bound": "REAL",
    "cost_gap": "REAL", "window_start": "REAL", "t_fail": "REAL",
}
EXTRA_COLUMNS = {
    "wall_time": "REAL", "task": "TEXT", "worker": "TEXT", "completed_at": "REAL",
    "sidt_version": "TEXT", "scenario": "TEXT", "params": "TEXT", "summary": "TEXT",
}

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS plan (idx INTEGER PRIMARY KEY, key TEXT NOT NULL UNIQUE,
                                 axes TEXT NOT NULL, params TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
  key TEXT PRIMARY KEY, idx INTEGER NOT NULL UNIQUE,
  {", ".join(f'"{c}" {t}'.strip() for c, t in {**PARAM_COLUMNS, **METRIC_COLUMNS, **EXTRA_COLUMNS}.items())}
);
CREATE TABLE IF NOT EXISTS trajectories (key TEXT PRIMARY KEY REFERENCES runs(key),
                                         times BLOB, states BLOB, shape TEXT);
CREATE TABLE IF NOT EXISTS tasks (task TEXT PRIMARY KEY, session INTEGER, n_runs INTEGER,
                                  compute_s REAL, store_s REAL, worker TEXT, pid INTEGER,
                                  finished_at REAL);
CREATE TABLE IF NOT EXISTS sessions (id INTEGER PRIMARY KEY, started_at REAL, finished_at REAL,
                                     scheduler TEXT, workers INTEGER, chunk_size INTEGER,
                                     resume INTEGER, pending INTEGER, completed INTEGER,
                                     failed INTEGER, wall_s REAL);
"""

_ROW_COLUMNS = ["key", "idx", *PARAM_COLUMNS, *METRIC_COLUMNS, *EXTRA_COLUMNS]
_NAME = re.compile(r"^[a-z_][a-z0-9_]*$")


def _insert_sql(columns: list[str]) -> str:
    return (f"INSERT INTO runs ({', '.join(chr(34) + c + chr(34) for c in columns)}) "
            f"VALUES ({', '.join('?' * len(columns))})")


def _connect(path: Path, *, readonly: bool = False) -> sqlite3.Connection:
    if readonly:
        try:
            con = sqlite3.connect(f"{Path(path).resolve().as_uri()}?mode=ro", uri=True, timeout=30)
            con.execute("SELECT count(*) FROM sqlite_master").fetchone()
        except sqlite3.OperationalError:   # e.g. WAL files cannot be created read-only
            con = sqlite3.connect(path, timeout=30)
    else:
        con = sqlite3.connect(path, timeout=30, isolation_level=None)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")
    con.execute("PRAGMA busy_timeout=30000")
    return con


def _is_store(con: sqlite3.Connection) -> bool:
    row = con.execute("SELECT name FROM sqlite_master WHERE type='table' AND name='meta'").fetchone()
    if row is None:
        return False
    return con.execute("SELECT value FROM meta WHERE name='format'").fetchone() is not None


def _check_path(p: Path) -> None:
    if p.is_dir():
        raise ConfigError(f"store {str(p)!r} is a directory; give the SQLite file")
    if not p.is_file():
        raise ConfigError(f"store {str(p)!r} does not exist (create it with 'sidt sweep FILE "
                          f"--store {p}')")


def read_meta(path: str | Path) -> dict[str, Any]:
    """The store's ``meta`` table as a dict (JSON values decoded); a ConfigError for a path
    that is missing, a directory, not SQLite, corrupt or not a sidt store."""
    p = Path(path)
    _check_path(p)
    try:
        con = _connect(p, readonly=True)
    except sqlite3.DatabaseError as exc:
        raise ConfigError(f"{p} is not a readable SQLite store ({exc})") from None
    try:
        if not _is_store(con):
            raise ConfigError(f"{p} is not a sidt sweep store (no meta table)")
        return {k: json.loads(v) for k, v in con.execute("SELECT name, value FROM meta")}
    except (sqlite3.DatabaseError, ValueError) as exc:
        raise ConfigError(f"{p} is not a readable SQLite store ({exc})") from None
    finally:
        con.close()


def check_store_path(path: str | Path) -> None:
    """Check, before anything is computed or written, that ``path`` can be a store: its
    folder exists, it is not a directory, and an existing file is an SQLite database that is
    empty or a sidt store (anything else is refused unmodified)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"--store {str(path)!r} is a directory; give a file path")
    if not path.parent.is_dir():
        raise ConfigError(f"--store {str(path)!r}: the folder {str(path.parent)!r} does not "
                          "exist; create it first")
    _refuse_foreign(path)


def _refuse_foreign(path: Path) -> None:
    """Refuse, without writing to it, an existing file that is not SQLite or is an SQLite
    database of something else (a sidt store and an empty database pass)."""
    if not path.exists() or path.stat().st_size == 0:
        return
    uri = path.resolve().as_uri()
    try:
        con = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30)
        try:
            tables = [t for (t,) in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        except sqlite3.OperationalError:   # a WAL store read under another name: no -shm
            con.close()
            con = sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, timeout=30)
    except sqlite3.DatabaseError as exc:
        raise ConfigError(f"{path} is not an SQLite file ({exc}); choose another --store "
                          "path") from None
    try:
        tables = [t for (t,) in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        if tables and not _is_store(con):
            raise ConfigError(f"{str(path)!r} is an SQLite file but not a sidt sweep store "
                              f"(tables: {', '.join(tables[:5])}); choose another --store path")
    except sqlite3.DatabaseError as exc:
        raise ConfigError(f"{path} is not an SQLite file ({exc}); choose another --store "
                          "path") from None
    finally:
        con.close()


def read_runs(path: str | Path):
    """All completed runs as a pandas DataFrame, ordered by plan position ``idx``."""
    import pandas as pd

    read_meta(path)  # checks it is a store
    con = _connect(Path(path), readonly=True)
    try:
        return pd.read_sql_query("SELECT * FROM runs ORDER BY idx", con)
    except (sqlite3.DatabaseError, pd.errors.DatabaseError) as exc:
        raise ConfigError(f"{path} is a damaged sidt store: its runs cannot be read "
                          f"({' '.join(str(exc).split())})") from None
    finally:
        con.close()


class Store:
    """The writer side (the sweep's client process)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.con: sqlite3.Connection | None = None
        self._lock_fd: int | None = None
        self.session: int | None = None
        self.created = False     # whether lock() created the file (discard() removes it)

    # ------------------------------------------------------------------ opening
    def lock(self) -> None:
        """Take an exclusive advisory lock on the store file itself (its inode, so a symlink
        or hard link to the same store cannot let a second writer in; released when the
        process ends, even by SIGKILL; no lock file is left behind).

        The path is checked first: its folder must exist, it must not be a directory, and an
        existing file must be an SQLite database that is empty or a sidt store (such a file
        is refused unmodified)."""
        existing = self.path.exists() and not self.path.is_dir()
        if not existing:
            check_store_path(self.path)
        self.created = not existing
        fd = self._locked_fd()
        if existing:
            try:   # checked under the lock: another writer's file is reported as in use
                check_store_path(self.path)
            except ConfigError:
                os.close(fd)
                raise
        self._lock_fd = fd

    def _locked_fd(self) -> int:
        """A descriptor of the store file (created if new) holding an exclusive flock."""
        import fcntl

        try:
            fd = os.open(self.path, os.O_RDWR | (0 if not self.created else os.O_CREAT), 0o644)
        except OSError as exc:
            raise ConfigError(f"--store {str(self.path)!r} cannot be opened for writing "
                              f"({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            if self.created:
                self.path.unlink(missing_ok=True)
                self.created = False
            raise ConfigError(f"store {str(self.path)!r} is in use by another running sweep "
                              "(lock held); wait for it or choose another --store path") from None
        return fd

    def discard(self) -> None:
        """Close, and remove the store file (and its WAL files) if :meth:`lock` created it."""
        self.close()
        if self.created:
            for suffix in ("", "-wal", "-shm", "-journal"):
                Path(str(self.path) + suffix).unlink(missing_ok=True)
            self.created = False

    def open(self) -> "Store":
        try:
            self.con = _connect(self.path)
            self.con.execute("SELECT count(*) FROM sqlite_master").fetchone()
        except sqlite3.DatabaseError as exc:
            raise ConfigError(f"{self.path} is not an SQLite file ({exc}); choose another "
                              "--store path") from None
        return self

    def close(self) -> None:
        if self.con is not None:
            self.con.close()
            self.con = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def initialized(self) -> bool:
        return _is_store(self.con)

    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self.con.execute("SELECT name, value FROM meta")}

    def initialize(self, plan) -> None:
        """Create the tables and write meta + plan (one transaction)."""
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            for stmt in _SCHEMA.strip().split(";"):
                if stmt.strip():
                    con.execute(stmt)
            meta = {
                "format": FORMAT, "sweep_id": plan.sweep_id, "name": plan.name,
                "scenario": plan.scenario_name, "scenario_digest": plan.scenario_digest,
                "sidt_version": plan.sidt_version, "n_runs": len(plan.runs),
                "axes": plan.axis_names, "shape": plan.shape(), "seed": plan.seed,
                "base": plan.base, "x_star": plan.x_star, "n": plan.n, "dim": plan.dim,
                "trajectory_every": plan.trajectory_every, "sweep_file": plan.text,
                "sweep_path": plan.path, "created_at": time.time(),
            }
            con.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                            [(k, json.dumps(v)) for k, v in meta.items()])
            con.executemany("INSERT INTO plan VALUES (?, ?, ?, ?)",
                            [(r.idx, r.key, json.dumps(r.axes), json.dumps(r.params))
                             for r in plan.runs])
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise

    def _columns(self) -> list[str]:
        if getattr(self, "_cols", None) is None:
            self._cols = [row[1] for row in self.con.execute("PRAGMA table_info(runs)")]
        return self._cols

    def done_keys(self) -> set[str]:
        return {k for (k,) in self.con.execute("SELECT key FROM runs")}

    def count(self) -> int:
        return self.con.execute("SELECT count(*) FROM runs").fetchone()[0]

    # ------------------------------------------------------------------ sessions
    def start_session(self, **info: Any) -> int:
        cur = self.con.execute(
            "INSERT INTO sessions (started_at, scheduler, workers, chunk_size, resume, pending) "
            "VALUES (?, ?, ?, ?, ?, ?)",
            (time.time(), info.get("scheduler"), info.get("workers"), info.get("chunk_size"),
             int(bool(info.get("resume"))), info.get("pending")))
        self.session = cur.lastrowid
        return self.session

    def end_session(self, completed: int, failed: int, wall_s: float) -> None:
        self.con.execute("UPDATE sessions SET finished_at = ?, completed = ?, failed = ?, wall_s = ? "
                         "WHERE id = ?", (time.time(), completed, failed, wall_s, self.session))

    # ------------------------------------------------------------------ writing
    def write_task(self, task: str, out: dict, params_by_key: dict[str, dict],
                   axes_by_key: dict[str, dict], scenario: str, version: str) -> tuple[int, float]:
        """Store the rows of one completed task in one transaction (durable on return).

        Returns (rows inserted, seconds spent).  A key already present is skipped (it can
        only be the same deterministic run reported twice)."""
        from .spec import is_model_param

        t0 = time.perf_counter()
        con = self.con
        rows, trajs = [], []
        extra: set[str] = set()
        now = time.time()
        for r in out["rows"]:
            p = params_by_key[r["key"]]
            h = p["history"]
            vals = {
                **{k: p.get(k) for k in PARAM_COLUMNS if k in p and k != "history"},
                "radius": h.get("radius"),
                "history": axes_by_key[r["key"]].get("history"),
                "history_kind": h["kind"], "history_label": r["history_label"],
                "seed": r["seed"],
            }
            for k, v in p.items():   # expression-model parameters ("costs.c"): a column each
                if is_model_param(k):
                    vals[k] = json.dumps(v) if isinstance(v, list) else v
                    if k not in self._columns():
                        extra.add(k)
            vals.update(status=r["status"], message=r["message"], converged=r["converged"],
                        verdict=r["verdict"])
            for k, v in r["metrics"].items():   # every summary metric, new ones included
                if _NAME.match(k) and k not in vals:
                    vals[k] = json.dumps(v) if isinstance(v, (list, dict)) else v
                    if k not in self._columns():
                        extra.add(k)
            vals.update(wall_time=r["wall_time"], task=task, worker=out.get("worker"),
                        completed_at=now, sidt_version=version, scenario=scenario,
                        params=json.dumps(p, sort_keys=True), summary=json.dumps(r["summary"]))
            rows.append(vals | {"key": r["key"], "idx": r["idx"]})
            if "trajectory" in r:
                times, states, shape = r["trajectory"]
                trajs.append((r["key"], times, states, json.dumps(list(shape))))
        con.execute("BEGIN IMMEDIATE")
        try:
            for k in sorted(extra):          # a metric this sidt reports that is not a column yet
                con.execute(f'ALTER TABLE runs ADD COLUMN "{k}"')
            if extra:
                self._cols = None
            columns = [c for c in self._columns()]
            existing = {k for (k,) in con.execute(
                f"SELECT key FROM runs WHERE key IN ({','.join('?' * len(rows))})",
                [row["key"] for row in rows])} if rows else set()
            fresh = [tuple(row.get(c) for c in columns) for row in rows
                     if row["key"] not in existing]
            con.executemany(_insert_sql(columns), fresh)
            if trajs:
                con.executemany("INSERT OR IGNORE INTO trajectories VALUES (?, ?, ?, ?)",
                                [t for t in trajs if t[0] not in existing])
            store_s = time.perf_counter() - t0
            con.execute("INSERT OR REPLACE INTO tasks VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                        (task, self.session, len(fresh), out.get("compute_s"), store_s,
                         out.get("worker"), out.get("pid"), out.get("finished_at")))
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            self._cols = None
            raise
        return len(fresh), time.perf_counter() - t0


def iter_trajectories(path: str | Path, keys: Iterable[str] | None = None):
    """Yield ``(key, times, states)`` from a store's trajectories table."""
    import numpy as np

    con = _connect(Path(path), readonly=True)
    try:
        q = "SELECT key, times, states, shape FROM trajectories"
        args: list = []
        if keys is not None:
            keys = list(keys)
            q += f" WHERE key IN ({','.join('?' * len(keys))})"
            args = keys
        for key, t, s, shape in con.execute(q, args):
            yield key, np.frombuffer(t, "<f8"), np.frombuffer(s, "<f8").reshape(json.loads(shape))
    finally:
        con.close()

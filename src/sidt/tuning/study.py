"""The Optuna study of a tuning: its storage, and reproducible sampling by *slot*.

Storage.  With a path, the study lives in an SQLite file (Optuna's RDB storage); without
one, in memory.  The client process is the only writer: it holds an exclusive lock on the
file while it runs, and writes each trial only once it has finished, in one transaction
(:meth:`optuna.Study.add_trial`), so a kill at any moment loses only the trials still
running, and a resumed study holds every finished trial once.

Slots.  Trial ``j`` of a tuning is *slot* ``j`` (stored as the user attribute ``slot``).
Its gains are sampled by a fresh sampler seeded with ``(seed, j)`` that sees exactly the
finished trials of the slots ``<= j - lag`` (``lag`` = the number of trials run at once);
slot 0 holds the baseline gains.  The gains of a slot are therefore a function of the seed,
the lag and the results of earlier slots alone, not of which trial finished first, of
interruptions or of the machine: a resumed study samples what an uninterrupted one does,
and reaches the same best value.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import Any, Mapping

from ..errors import ConfigError
from .space import SearchSpace

__all__ = ["StudyStore", "sample_slot", "make_sampler", "STUDY_NAME"]

STUDY_NAME = "sidt-tune"
#: trial states that count as finished (a slot with one of them is done)
_FINISHED = ("COMPLETE", "PRUNED")


def _empty_or_optuna(path: Path) -> bool:
    """Whether ``path`` is an SQLite file with no tables or with Optuna's."""
    import sqlite3

    with open(path, "rb") as fh:
        if fh.read(16) != b"SQLite format 3\x00":
            return False
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        finally:
            con.close()
    except sqlite3.DatabaseError:
        return False
    return not tables or "studies" in tables


def make_sampler(seed: int, slot: int, multi: bool, population: int):
    """TPE (one objective) or NSGA-II (two), seeded for ``slot``."""
    import optuna

    s = (int(seed) * 1_000_003 + int(slot)) % (2 ** 32)
    if multi:
        return optuna.samplers.NSGAIISampler(seed=s, population_size=population)
    return optuna.samplers.TPESampler(seed=s, multivariate=True, n_startup_trials=10)


class StudyStore:
    """An Optuna study in SQLite (or memory), opened for one writer.

    Parameters
    ----------
    path : path, optional
        The SQLite file (created if new); None keeps the study in memory.
    meta : dict
        What defines the tuning (scenario, settings, space, seed, lag): stored in a new
        study, compared with a resumed one.
    directions : list of str
        ``"maximize"`` / ``"minimize"`` per objective.
    resume : bool
        Continue a study the file already holds (else such a file is refused).
    """

    def __init__(self, path: str | Path | None, meta: Mapping[str, Any], directions: list[str],
                 resume: bool = False) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.path = Path(path) if path is not None else None
        self._fd: int | None = None
        self._engine: Any = None
        self._finished: dict[int, Any] | None = None
        try:
            self._open(meta, directions, resume)
        except BaseException:
            self.close()
            raise

    def _open(self, meta: Mapping[str, Any], directions: list[str], resume: bool) -> None:
        import optuna

        if self.path is None:
            storage: Any = optuna.storages.InMemoryStorage()
        else:
            self._lock()
            storage = optuna.storages.RDBStorage(
                f"sqlite:///{self.path.resolve()}",
                engine_kwargs={"connect_args": {"timeout": 60}})
            self._engine = storage.engine
        names = [s.study_name for s in optuna.get_all_study_summaries(storage)] \
            if self.path is not None else []
        if STUDY_NAME in names:
            self.study = optuna.load_study(study_name=STUDY_NAME, storage=storage,
                                           sampler=optuna.samplers.RandomSampler(seed=0))
            self._check_resume(meta, resume)
        else:
            if self.path is not None and names:
                raise ConfigError(f"--store {str(self.path)!r} holds other Optuna studies "
                                  f"({', '.join(names)}), not a sidt tuning; choose another path")
            self.study = optuna.create_study(study_name=STUDY_NAME, storage=storage,
                                             directions=directions,
                                             sampler=optuna.samplers.RandomSampler(seed=0))
            for k, v in meta.items():
                self.study.set_user_attr(k, v)

    def _lock(self) -> None:
        p = self.path
        if p.is_dir():
            raise ConfigError(f"--store {str(p)!r} is a directory; give a file such as study.sqlite")
        if not p.parent.is_dir():
            raise ConfigError(f"--store {str(p)!r}: its folder does not exist")
        try:
            fd = os.open(p, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConfigError(f"--store {str(p)!r} cannot be opened ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ConfigError(f"--store {str(p)!r} is in use by another running sidt tune; "
                              "wait for it or choose another path") from None
        if os.fstat(fd).st_size and not _empty_or_optuna(p):
            os.close(fd)
            raise ConfigError(f"--store {str(p)!r} is not an Optuna study file (another SQLite "
                              "database, or not SQLite at all); choose another path")
        self._fd = fd

    def _check_resume(self, meta: Mapping[str, Any], resume: bool) -> None:
        n = len(self.finished())
        if not resume:
            raise ConfigError(f"--store {str(self.path)!r} already holds a tuning ({n} finished "
                              "trials); pass --resume to continue it, or choose another path")
        old = self.study.user_attrs
        diff = sorted(k for k in meta if old.get(k) != meta[k])
        if diff:
            raise ConfigError(f"--resume: the study in {str(self.path)!r} was made with other "
                              f"{', '.join(diff)}; resume it with the same options (or choose "
                              "another --store path)")

    def close(self) -> None:
        """Close the database and release the lock."""
        if self._engine is not None:
            self._engine.dispose()
            self._engine = None
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def finished(self) -> dict[int, Any]:
        """slot -> the finished (complete or pruned) FrozenTrial of that slot (read from the
        storage once, then kept up to date by :meth:`write`: this process is the only
        writer)."""
        if self._finished is None:
            from optuna.trial import TrialState

            states = tuple(getattr(TrialState, s) for s in _FINISHED)
            self._finished = {}
            for t in self.study.get_trials(deepcopy=False, states=states):
                self._finished.setdefault(int(t.user_attrs["slot"]), t)
        return dict(self._finished)

    def stored(self) -> list[Any]:
        """The finished trials as the storage holds them (with their trial numbers), by slot."""
        self._finished = None
        return [t for _, t in sorted(self.finished().items())]

    def write(self, params: dict, space: SearchSpace, values: list[float] | None,
              attrs: dict[str, Any], system_attrs: dict[str, Any],
              intermediate: dict[int, float] | None = None) -> None:
        """Store one finished trial (complete with ``values``, else pruned) atomically."""
        import optuna
        from optuna.trial import TrialState

        dists = space.distributions()
        trial = optuna.trial.create_trial(
            state=TrialState.COMPLETE if values is not None else TrialState.PRUNED,
            values=values, params={k: params[k] for k in dists},
            distributions=dists, user_attrs=attrs, system_attrs=system_attrs,
            intermediate_values=intermediate or {})
        self.study.add_trial(trial)
        if self._finished is not None:
            self._finished[int(attrs["slot"])] = trial


def sample_slot(store: StudyStore, slot: int, lag: int, space: SearchSpace, seed: int,
                directions: list[str], population: int,
                baseline: Mapping[str, float] | None) -> tuple[dict[str, float], dict[str, Any]]:
    """The gains of ``slot`` and the sampler's system attributes (see the module docstring).

    Needs every slot ``<= slot - lag`` finished (the caller waits for them)."""
    import optuna

    if slot == 0 and baseline is not None and space.contains(baseline):
        return {k: float(baseline[k]) for k in space.names}, {}
    done = store.finished()
    prefix = [done[s] for s in sorted(done) if s <= slot - lag]
    tmp = optuna.create_study(directions=directions, sampler=make_sampler(
        seed, slot, len(directions) > 1, population))
    tmp.add_trials(prefix)
    t = tmp.ask(space.distributions())
    sys_attrs = {k: v for k, v in tmp.trials[-1].system_attrs.items()}
    return dict(t.params), sys_attrs

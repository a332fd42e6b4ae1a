"""Parameter sweeps: a TOML sweep file -> runs chunked into batched simulations on Dask
distributed -> one SQLite row per run -> pandas tables and figures.

Quick use::

    from sidt import sweep
    plan = sweep.load_sweep("delays.toml")          # validated, expanded
    stats = sweep.run_sweep(plan, "delays.sqlite", workers=2)
    df = sweep.read_runs("delays.sqlite")            # pandas DataFrame, one row per run

Command line: ``sidt sweep FILE --store PATH`` and ``sidt sweep-report PATH`` (see
``docs/sweeps.md``).  Importing this package imports none of its modules; each loads
when one of its names is first used.
"""

from __future__ import annotations

from .._lazy import lazy_names

#: public name -> its module (imported when the name is first used)
_WHERE = {"load_report": "report", "SweepStats": "runner", "make_chunks": "runner",
          "run_sweep": "runner", "Axis": "spec", "Run": "spec", "SweepPlan": "spec",
          "load_sweep": "spec", "parse_sweep": "spec", "run_key": "spec",
          "iter_trajectories": "store", "read_meta": "store", "read_runs": "store"}

__all__ = sorted(_WHERE)


__getattr__, __dir__ = lazy_names(__name__, _WHERE, globals())

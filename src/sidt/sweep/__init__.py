"""Parameter sweeps: a TOML sweep file -> runs chunked into batched simulations on Dask
distributed -> one SQLite row per run -> pandas tables and figures.

Quick use::

    from sidt import sweep
    plan = sweep.load_sweep("delays.toml")          # validated, expanded
    stats = sweep.run_sweep(plan, "delays.sqlite", workers=2)
    df = sweep.read_runs("delays.sqlite")            # pandas DataFrame, one row per run

Command line: ``sidt sweep FILE --store PATH`` and ``sidt sweep-report PATH`` (see
``docs/sweeps.md``).  Importing this package does not import Dask or pandas.
"""

from .report import load_report
from .runner import SweepStats, make_chunks, run_sweep
from .spec import Axis, Run, SweepPlan, load_sweep, parse_sweep, run_key
from .store import iter_trajectories, read_meta, read_runs

__all__ = ["Axis", "Run", "SweepPlan", "SweepStats", "iter_trajectories", "load_report",
           "load_sweep", "make_chunks", "parse_sweep", "read_meta", "read_runs", "run_key",
           "run_sweep"]

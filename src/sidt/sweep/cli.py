"""Command line of sweeps: ``sidt sweep`` and ``sidt sweep-report``.

Wired into the main CLI with ``add_parsers(subparsers, parser_class)`` and ``run(args)``;
runnable on its own as ``python -m sidt.sweep.cli sweep ...``.  User errors raise
:class:`sidt.ConfigError` (one line on stderr, exit 2 in :func:`main` and the main CLI).

Exit codes of ``sweep``: 0 every planned run is in the store (diverged runs included: they
are results), 1 some tasks failed or the sweep was interrupted (rerun with ``--resume``),
2 user error.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import sys
from pathlib import Path
from typing import Sequence

__all__ = ["add_parsers", "run", "main", "COMMANDS"]

COMMANDS = ("sweep", "sweep-report")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


def add_parsers(subparsers, parser_class=argparse.ArgumentParser) -> None:
    """Add the ``sweep`` and ``sweep-report`` sub-commands to ``subparsers``.

    The sub-parsers are created by ``subparsers`` itself (so they are of the class given
    to ``add_subparsers``); ``parser_class`` is accepted for symmetry with the main CLI."""
    sw = subparsers.add_parser(
        "sweep", help="run a parameter sweep (Dask) into an SQLite store",
        description="Run every combination of a sweep file's axes, chunked into batched "
                    "simulations on a Dask cluster, storing one row per run.",
        epilog="example: sidt sweep delays.toml --store delays.sqlite (first: --dry-run)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sw.add_argument("sweep_file", metavar="SWEEP.toml", type=Path,
                    help="the sweep file: a TOML file with [sweep] scenario = ..., [base] and "
                         "[axes] (see docs/sweeps.md)")
    sw.add_argument("--store", type=Path, help="SQLite store to write (required unless --dry-run)")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="existing Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    sw.add_argument("--workers", type=_positive_int,
                    help="local worker processes (default: the number of cores)")
    sw.add_argument("--threads-per-worker", type=_positive_int, default=1,
                    help="threads per local worker (default 1; each task uses one numba thread)")
    sw.add_argument("--resume", action="store_true", help="continue a store: skip completed runs")
    sw.add_argument("--dry-run", action="store_true", help="print the number of runs and the plan only")
    sw.add_argument("--chunk-size", type=_positive_int,
                    help="runs per task (one batched simulation); default: ~4 tasks per worker "
                         "thread, at most 32")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("--json", action="store_true", help="print the run statistics as JSON at the end")

    rp = subparsers.add_parser(
        "sweep-report", help="tables and figures from a sweep store",
        description="Aggregate a sweep store: a pandas table per axis combination, d_bar(r), "
                    "ultimate bound vs delay, heatmaps.",
        epilog="example: sidt sweep-report delays.sqlite --out delays-report",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    rp.add_argument("store", metavar="PATH", type=Path,
                    help="the SQLite store a 'sidt sweep --store PATH' wrote")
    rp.add_argument("--json", action="store_true", help="print the aggregates as one JSON object")
    rp.add_argument("--out", type=Path, help="folder for figures and runs.csv "
                                             "(default: STORE-report next to the store)")
    rp.add_argument("--heatmap", nargs=3, action="append", metavar=("METRIC", "X", "Y"),
                    help="heatmap of METRIC over axes X and Y (repeatable); metrics: converged, "
                         "ultimate_bound, consensus_error, ...")
    rp.add_argument("--agg", default="mean", choices=["mean", "max", "min", "median"],
                    help="aggregation over the other axes in heatmaps (default mean)")
    rp.add_argument("--tol-consensus", type=float, default=0.5,
                    help="practical convergence: max final-window consensus error (default 0.5)")
    rp.add_argument("--tol-optimality", type=float, default=0.05,
                    help="practical convergence: max |final mean - x*| (default 0.05)")
    rp.add_argument("--tol-ultimate", type=float, default=1.0,
                    help="practical convergence: max final-window ultimate bound (default 1.0)")


def run(args: argparse.Namespace) -> int:
    """Execute a parsed ``sweep`` or ``sweep-report`` command."""
    if args.command == "sweep":
        return _cmd_sweep(args)
    if args.command == "sweep-report":
        return _cmd_report(args)
    raise ValueError(f"not a sweep command: {args.command!r}")


# ---------------------------------------------------------------------------- sweep
def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _print_plan(plan, args) -> None:
    from .runner import default_chunk_size, default_workers, make_chunks
    from .spec import BATCH_FIELDS, batch_group

    print(f"scenario: {plan.scenario_name} (n = {plan.n}, m = {plan.dim}, x* = "
          f"[{', '.join(f'{v:.4g}' for v in plan.x_star)}]), sidt {plan.sidt_version}")
    if plan.base:
        print("base: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in plan.base.items()))
    print("axes:")
    w = max(len(a.name) for a in plan.axes)
    for f in plan.factors:
        tag = "" if len(f) == 1 else "  (zipped: " + ", ".join(a.name for a in f) + ")"
        for a in f:
            print(f"  {a.name:<{w}} {len(a):5d}  {a.describe()}{tag}")
    groups = {batch_group(r.params) for r in plan.runs}
    print(f"batch groups (runs sharing {', '.join(BATCH_FIELDS)}): {len(groups)}")
    if args.scheduler:
        size = args.chunk_size
        if size:
            print(f"tasks: {len(make_chunks(plan.runs, size))} of <= {size} runs")
        else:
            print("tasks: chunk size chosen from the cluster's worker threads when it starts")
    else:
        threads = (args.workers or default_workers()) * args.threads_per_worker
        size = args.chunk_size or default_chunk_size(len(plan.runs), threads)
        nw, nt = args.workers or default_workers(), args.threads_per_worker
        print(f"tasks: {len(make_chunks(plan.runs, size))} of <= {size} runs on a local cluster of "
              f"{nw} worker{'s' * (nw != 1)} x {nt} thread{'s' * (nt != 1)}")


def _store_status(plan, path: Path) -> str:
    from .store import read_meta

    if not path.exists():
        return f"store {path}: new"
    try:
        meta = read_meta(path)
    except Exception as exc:
        return f"store {path}: exists but unusable ({exc})"
    if meta.get("sweep_id") != plan.sweep_id:
        return f"store {path}: holds another sweep ('{meta.get('name')}'); choose another path"
    from .store import _connect

    con = _connect(path, readonly=True)
    try:
        done = con.execute("SELECT count(*) FROM runs").fetchone()[0]
    except sqlite3.DatabaseError as exc:
        return f"store {path}: damaged ({exc}); choose another path"
    finally:
        con.close()
    return (f"store {path}: this sweep, {done}/{len(plan.runs)} runs done "
            f"({'complete' if done >= len(plan.runs) else f'--resume runs {len(plan.runs) - done}'})")


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from .spec import load_sweep
    from .store import check_store_path

    if args.store is not None and not args.dry_run:
        check_store_path(args.store)   # before the plan is built or anything runs
    plan = load_sweep(args.sweep_file)
    print(f"sweep '{plan.name}': {len(plan.runs)} runs ({plan.shape()})", flush=True)
    if args.dry_run:
        _print_plan(plan, args)
        if args.store is not None:
            print(_store_status(plan, args.store))
        print("dry run: nothing simulated")
        return 0
    if args.store is None:
        raise ConfigError("sweep needs --store PATH (the SQLite file that receives the results)")
    from .runner import run_sweep

    try:
        stats = run_sweep(plan, args.store, scheduler=args.scheduler, workers=args.workers,
                          threads_per_worker=args.threads_per_worker, resume=args.resume,
                          chunk_size=args.chunk_size,
                          progress=not args.no_progress and sys.stderr.isatty(),
                          echo=lambda s: print(s, flush=True))
    except KeyboardInterrupt:
        sys.stderr.write("sidt: interrupted; completed runs are stored: rerun with --resume\n")
        return 130
    d = stats.to_dict()
    if not stats.nothing_to_do:
        rate = d["runs_per_s"] or 0.0
        sc = ", ".join(f"{k} {v}" for k, v in sorted(stats.status_counts.items()))
        print(f"stored {stats.n_completed} runs from {stats.n_tasks} tasks in {stats.wall_s:.2f} s "
              f"({rate:.1f} runs/s; cluster start {stats.startup_s:.1f} s); compute "
              f"{stats.compute_s:.2f} s over {stats.threads} threads, overhead "
              f"{100 * stats.overhead_fraction:.1f}% of the wall time, store writes "
              f"{1e3 * (d['store_s_per_run'] or 0):.2f} ms/run")
        print(f"store {args.store}: {stats.n_done_before + stats.n_completed}/{stats.n_runs} runs"
              + (f" ({sc})" if sc else ""))
    if args.json:
        print(json.dumps(d))
    if stats.failed:
        task, n, msg = stats.failed[0]
        sys.stderr.write(f"sidt: {len(stats.failed)} tasks ({stats.n_failed_runs} runs) failed; "
                         f"first: {msg}; their runs are not stored: fix the cause and rerun with "
                         "--resume\n")
        return 1
    if stats.interrupted:
        sys.stderr.write(f"sidt: interrupted; {stats.n_done_before + stats.n_completed} runs are "
                         "stored: rerun with --resume to finish\n")
        return 1
    return 0


# ---------------------------------------------------------------------------- report
def _cmd_report(args: argparse.Namespace) -> int:
    import pandas as pd

    from ..analysis import Tolerances
    from . import report as R

    tol = Tolerances(args.tol_consensus, args.tol_optimality, args.tol_ultimate)
    rep = R.load_report(args.store, tol)
    for metric, _x, _y in args.heatmap or []:   # validate before writing anything
        R._check_metric(rep, metric)
    out_dir = args.out or args.store.with_name(args.store.stem + "-report")
    aggs = R.aggregates(rep)
    dbar = R.d_bar_table(rep)
    bound = R.bound_table(rep)
    figures: list[str] = []
    if len(rep.runs):
        out_dir.mkdir(parents=True, exist_ok=True)
        rep.runs.drop(columns=["summary", "params"]).to_csv(out_dir / "runs.csv", index=False)
        maps = [tuple(h) for h in args.heatmap or []]
        if not maps:
            ga = rep.group_axes
            if "delay" in ga and "radius" in ga:
                maps = [("converged", "delay", "radius")]
            elif len(ga) >= 2:
                maps = [("converged", ga[0], ga[1])]
        for metric, x, y in maps:
            p = out_dir / f"heatmap-{metric}-{x}-{y}.png"
            figures.append(str(R.plot_heatmap(rep, metric, x, y, p, agg=args.agg)))
        for fn, rows, name in ((R.plot_d_bar, dbar, "d_bar.png"),
                               (R.plot_bound, bound, "ultimate_bound.png")):
            p = fn(rep, rows, out_dir / name)
            if p is not None:
                figures.append(str(p))
    counts = rep.runs["status"].value_counts().to_dict() if len(rep.runs) else {}
    n_runs = int(rep.meta.get("n_runs", 0))
    summary = {
        "store": str(args.store), "name": rep.meta.get("name"), "scenario": rep.meta.get("scenario"),
        "sidt_version": rep.meta.get("sidt_version"), "n_runs": n_runs, "n_done": int(len(rep.runs)),
        "complete": len(rep.runs) >= n_runs, "status_counts": {k: int(v) for k, v in counts.items()},
        "axes": rep.axes, "tolerances": tol.to_dict(), "aggregates": aggs, "d_bar": dbar,
        "ultimate_bound_vs_delay": bound, "figures": figures,
    }
    if args.json:
        print(json.dumps(summary))
        _report_written(figures, out_dir if len(rep.runs) else None)
        return 0
    print(f"store {args.store}: sweep '{summary['name']}' on {summary['scenario']} "
          f"(sidt {summary['sidt_version']}); {summary['n_done']}/{n_runs} runs"
          + ("" if summary["complete"] else " (incomplete: figures show what is stored)"))
    print("status: " + (", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "no runs yet"))
    print(f"verdict tolerances: consensus {tol.consensus:g}, optimality {tol.optimality:g}, "
          f"ultimate {tol.ultimate:g}")
    with pd.option_context("display.max_rows", 200, "display.width", 160,
                           "display.max_columns", 30, "display.float_format", "{:.4g}".format):
        if aggs:
            cols = [*rep.group_axes, "runs", "success", "diverged", "converged",
                    "ultimate_bound_max", "ultimate_bound_median", "consensus_error_max",
                    "optimality_gap_max"]
            print(pd.DataFrame(aggs)[cols].to_string(index=False))
        if dbar:
            print("\nd_bar (largest swept delay with every run at d' <= d converged):")
            df = pd.DataFrame(dbar)
            df["failing"] = [("-" if r["failing_run"] is None else
                              f"history {r['failing_run']['history']} ({r['failing_run']['history_label']}): "
                              f"{r['failing_run']['verdict'][:60]}") for r in dbar]
            print(df.drop(columns=["failing_run"]).to_string(index=False))
    _report_written(figures, out_dir if len(rep.runs) else None)
    return 0


def _report_written(figures: list[str], out_dir: Path | None) -> None:
    """One ``wrote PATH`` line per file on stderr (each figure as PNG and SVG)."""
    for f in figures:
        for p in (Path(f), Path(f).with_suffix(".svg")):
            if p.exists():
                sys.stderr.write(f"wrote {p}\n")
    if out_dir is not None:
        sys.stderr.write(f"wrote {out_dir / 'runs.csv'}\n")


# ---------------------------------------------------------------------------- standalone
class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (as the main CLI)
        sys.stderr.write(f"sidt: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sidt", description="Parameter sweeps of sidt simulations.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_parsers(sub, _Parser)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sidt.sweep.cli sweep|sweep-report ...`` (the same as ``sidt sweep ...``)."""
    from ..errors import SidtError

    args = _build_parser().parse_args(argv)
    try:
        return run(args)
    except SidtError as exc:
        sys.stderr.write(f"sidt: error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

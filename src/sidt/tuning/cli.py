"""``sidt tune SCENARIO``: the command line of :func:`sidt.analysis.tune`.

Wired into the main CLI by :func:`add_parser` and :func:`run`.  Exit codes: 0 the study
holds every requested trial and at least one completed; 1 trials failed, none completed,
or the tuning was interrupted (130 on Ctrl-C; continue it with ``--resume``); 2 a user
error.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run", "read_tune_table"]


def add_parser(sub, cli) -> None:
    """Add ``tune`` to the sub-commands ``sub``; ``cli`` is :mod:`sidt.cli` (its option
    helpers)."""
    tu = cli._sub(sub, "tune", "search the controller gains for the largest delay margin (or the "
                  "smallest bound), verified on held-out histories",
                  "sidt tune paper-convex --objective margin --radius 5 --trials 100 "
                  "--store study.sqlite --out tuned")
    cli._add_scenario(tu)
    tu.add_argument("--objective", default="margin", metavar="OBJ[,effort]",
                    help="margin (maximise the worst d_bar over --radius), ultimate-bound or "
                         "consensus-error (minimise it at --delay, every history converging); "
                         "add ',effort' for a Pareto front with the control effort (default margin)")
    tu.add_argument("--radius", type=cli._positive_list, required=True, metavar="R[,R2,...]",
                    help="radius of the history ball B_r(x*) (several: the worst counts)")
    tu.add_argument("--delay", type=cli._nonneg_float,
                    help="target delay of the bound, consensus error and effort (default: the "
                         "scenario's)")
    tu.add_argument("--trials", type=cli._int_at_least(1), default=50,
                    help="trials in the study (default 50; a resumed study runs the missing ones)")
    tu.add_argument("--store", type=Path, help="SQLite file of the study (Optuna RDB storage; "
                                               "default: in memory)")
    tu.add_argument("--resume", action="store_true", help="continue the study in --store")
    tu.add_argument("--workers", type=cli._int_at_least(0), default=None,
                    help="local Dask workers of one thread each (default: the number of cores); "
                         "0 runs the trials one at a time in this process")
    tu.add_argument("--scheduler", metavar="ADDRESS",
                    help="an existing Dask scheduler, e.g. tcp://host:8786")
    tu.add_argument("--lag", type=cli._int_at_least(1),
                    help="trial j is sampled from the finished trials <= j - LAG (default 1 on one "
                         "worker thread, else 4 per thread); equal --seed and --lag "
                         "give equal trials whatever the workers")
    tu.add_argument("--seed", type=cli._int_at_least(0), default=0,
                    help="seed of the sampler and the tuning histories (held-out: seed + 1)")
    tu.add_argument("--histories", type=cli._int_at_least(0), default=4,
                    help="random tuning histories per radius (default 4; plus the 4 extremes)")
    tu.add_argument("--held-out", type=cli._int_at_least(1), default=None,
                    help="held-out histories per radius (default and minimum: 4x the tuning ones)")
    tu.add_argument("--gains", help="comma-separated gains to search (default: every numeric "
                                    "gain with search bounds; sigma only with the sat switch)")
    tu.add_argument("--bounds", action="append", metavar="NAME=LO:HI[:log|linear]",
                    help="bounds and scale of one gain (repeatable; default: its declaration)")
    tu.add_argument("--constraint", action="append", metavar="NAME",
                    help="switch a constraint on (repeatable): eps>=2n")
    tu.add_argument("--d-max", type=cli._positive_float, default=0.5,
                    help="upper end of the margin's delay scan (default 0.5)")
    tu.add_argument("--grid", type=cli._int_at_least(1), default=25,
                    help="scan intervals on [0, d-max] (default 25)")
    tu.add_argument("--refine", type=cli._int_at_least(0), default=6,
                    help="bisection steps in the bracket (default 6)")
    cli._add_tolerances(tu)
    cli._add_solver(tu)
    cli._add_outputs(tu, "tune-NAME.json, the figures and NAME-tuned.toml")


def read_tune_table(scenario: str) -> dict[str, Any]:
    """The ``[tune]`` table of a scenario file (or built-in scenario); {} if none."""
    from .. import scenarios
    from ..config import parse_toml, read_text

    s = str(scenario)
    if s.endswith((".json", ".nc")) or "#" in s:
        return {}
    path = Path(s) if (s.endswith(".toml") or Path(s).is_file()) else scenarios.path_of(s)
    return dict(parse_toml(read_text(path, "scenario file"), path).get("tune", {}))


def _default_workers() -> int:
    from ..sweep.runner import default_workers

    return default_workers()


def run(args: argparse.Namespace, cli) -> int:
    """Run ``sidt tune`` (``cli`` is :mod:`sidt.cli`)."""
    from ..analysis import tune
    from ..cli_output import _Progress, _progress_on, _write_json, _wrote, _wrote_figure, file_stem
    from ..errors import ConfigError
    from .report import plot_history, plot_pareto, scenario_toml, table_lines, tuned_problem
    from .space import parse_bounds

    problem = cli._load_with_solver(args)
    objectives = [o.strip() for o in args.objective.split(",") if o.strip()]
    workers = args.workers if args.workers is not None else (0 if args.scheduler else
                                                             _default_workers())
    bounds = dict(parse_bounds(b) for b in (args.bounds or []))
    gains = [g.strip() for g in args.gains.split(",") if g.strip()] if args.gains else None
    if args.gains is not None and not gains:
        raise ConfigError("--gains is empty; give comma-separated gain names")
    tol = {"consensus": args.tol_consensus, "optimality": args.tol_optimality,
           "ultimate": args.tol_ultimate}
    with _Progress(_progress_on(args), "tune", args.trials) as bar:
        def on_trial(slot: int, out: dict) -> None:
            v = out["values"]
            bar.note(f"trial {slot}: " + ("pruned" if v is None else
                                          ", ".join(f"{x:.4g}" for x in v)))

        res = tune(problem, objectives=objectives, radii=args.radius, delay=args.delay,
                   trials=args.trials, store=args.store, resume=args.resume, workers=workers,
                   scheduler=args.scheduler, seed=args.seed, histories=args.histories,
                   held_out=args.held_out, tolerances=tol, d_max=args.d_max, n_grid=args.grid,
                   refine=args.refine, tune_table=read_tune_table(args.scenario), gains=gains,
                   bounds=bounds, constraints=args.constraint, lag=args.lag, on_trial=on_trial,
                   on_stage=lambda text: bar.note(text, 0))
    out = res.to_dict()
    if args.out is not None:
        stem = file_stem(problem.name)
        args.out.mkdir(parents=True, exist_ok=True)
        _write_json(args.out / f"tune-{stem}.json", out)
        _wrote_figure(plot_history(out, args.out / f"tune-{stem}-history.png"))
        if out["pareto"]:
            _wrote_figure(plot_pareto(out, args.out / f"tune-{stem}-pareto.png"))
        if out["best"] is not None:
            path = args.out / f"{stem}-tuned.toml"
            path.write_text(scenario_toml(tuned_problem(problem, out).to_dict()))
            _wrote(path)
    if args.json:
        print(json.dumps(out))
    else:
        print("\n".join(table_lines(out)))
    ses = out["session"]
    if ses["interrupted"]:
        sys.stderr.write("sidt: tuning interrupted; continue it with --resume\n")
        return 130
    return 0 if out["best"] is not None and not ses["n_failed"] else 1

"""Command line: ``sidt run | reproduce | margin | bound | check | compare | tune | sweep |
sweep-report | list``.

Exit codes: 0 success, 1 the run diverged (results still written), 2 user error (one line on
stderr, no traceback, nothing written: output folders are checked before any computation).

Files are written only where ``--out`` says (``reproduce`` defaults to ``results``), one
``wrote PATH`` line per file on stderr; figures come as PNG and SVG.  Long commands show a
progress line on stderr when it is a terminal (``--no-progress`` turns it off).  Printed
numbers have 4 significant digits; ``--json`` gives them all.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Sequence

from .cli_output import (_Progress, _check_out, _check_scenario_path, _human, _progress_on,
                         _write_json, _wrote, _wrote_figure, file_stem)
from .errors import SidtError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"sidt: error: {message} (see 'sidt {self.prog.split()[-1]} --help')\n"
                         if " " in self.prog else f"sidt: error: {message} (see 'sidt --help')\n")
        raise SystemExit(2)


def _number(text: str, minimum: float | None = None, positive: bool = False) -> float:
    """A finite number from the command line (argparse type), optionally >= ``minimum`` or > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    if positive and not v > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    if minimum is not None and v < minimum:
        raise argparse.ArgumentTypeError(f"expected a number >= {minimum:g}, got {text!r}")
    return v


def _finite_float(text: str) -> float:
    return _number(text)


def _nonneg_float(text: str) -> float:
    return _number(text, minimum=0.0)


def _positive_float(text: str) -> float:
    return _number(text, positive=True)


def _int_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum``."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {v}")
        return v

    parse.__name__ = f"integer >= {minimum}"
    return parse


def _list_of(item):
    """An argparse type: comma-separated values, each parsed by ``item``."""
    def parse(text: str) -> list[float]:
        try:
            vals = [item(t) for t in text.split(",") if t.strip()]
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"in {text!r}: {exc}") from None
        if not vals:
            raise argparse.ArgumentTypeError("expected at least one number")
        return vals

    parse.__name__ = "list"
    return parse


_delay_list = _list_of(_nonneg_float)
_positive_list = _list_of(_positive_float)


def _delay_spec(text: str) -> tuple[str, list[float]]:
    kind, _, rest = text.partition(":")
    usage = ("use periodic:D0,AMP,OMEGA, random:DMIN,DMAX,HOLD[,SEED] or "
             "sampled:PERIOD[,JITTER[,SEED]]")
    try:
        vals = [_finite_float(v) for v in rest.split(",") if v.strip()]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"bad delay model {text!r} (not all finite numbers); "
                                         f"{usage}") from None
    need = {"periodic": (3, 3), "random": (3, 4), "sampled": (1, 3)}
    if kind not in need or not (need[kind][0] <= len(vals) <= need[kind][1]):
        raise argparse.ArgumentTypeError(f"bad delay model {text!r}; {usage}")
    seed_at = {"random": 3, "sampled": 2}.get(kind)
    if seed_at is not None and len(vals) > seed_at and not (
            vals[seed_at] >= 0 and vals[seed_at] == int(vals[seed_at])):
        raise argparse.ArgumentTypeError(f"bad delay model {text!r}: the seed must be an "
                                         f"integer >= 0, got {vals[seed_at]:g}")
    return kind, vals


def _make_delay_model(spec: tuple[str, list[float]], delay: float | None):
    from .delays import SampledDelay, TimeVaryingDelay

    kind, v = spec
    if kind == "periodic":
        return TimeVaryingDelay.periodic(v[0], v[1], v[2])
    if kind == "random":
        return TimeVaryingDelay.piecewise_random(v[0], v[1], v[2], int(v[3]) if len(v) > 3 else 0)
    return SampledDelay(v[0], delay or 0.0, v[1] if len(v) > 1 else 0.0,
                        int(v[2]) if len(v) > 2 else 0)


def _add_tolerances(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tol-consensus", type=_positive_float, default=0.5,
                   help="practical convergence: max final-window consensus error (default 0.5)")
    p.add_argument("--tol-optimality", type=_positive_float, default=0.05,
                   help="practical convergence: max |final mean - x*| (default 0.05)")
    p.add_argument("--tol-ultimate", type=_positive_float, default=1.0,
                   help="practical convergence: max final-window ultimate bound (default 1.0)")


#: the ``--method`` choices (sidt.integrators.METHODS; written out: importing it costs start-up)
METHOD_NAMES = ("euler", "heun", "rk4", "bs23")


def _add_solver(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-end", type=_positive_float, help="horizon (default: the scenario's)")
    p.add_argument("--final-window", type=_positive_float,
                   help="metrics window (default: the scenario's)")
    p.add_argument("--dt", type=_positive_float, help="step size (default: the scenario's)")
    p.add_argument("--method", choices=METHOD_NAMES,
                   help="integrator: fixed-step euler, heun, rk4, or bs23 (error-controlled "
                        "steps; dt is then the output grid)")
    p.add_argument("--rtol", type=_positive_float, help="bs23's relative tolerance (default 1e-3)")
    p.add_argument("--atol", type=_positive_float, help="bs23's absolute tolerance (default 1e-6)")


def _add_scenario(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="a built-in scenario name (see 'sidt list'), a scenario "
                                    ".toml file, or a result that carries its scenario (a run's "
                                    "summary.json or trajectory.nc; reproduce's summary.json#K)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", dest="set",
                   help="change one scenario field, validated like the file's own (repeatable), "
                        "e.g. --set controller.eps=16 --set costs.c=[1,2,1,2,1]")


def _add_outputs(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--out", type=Path, help=f"write {what} into this folder (default: write "
                                            "no files)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    _add_no_progress(p)


def _add_no_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true",
                   help="no progress display (it is off anyway when stderr is not a terminal)")


def _sub(sub, name: str, help: str, example: str, **kw) -> argparse.ArgumentParser:
    """A sub-command with a one-line help and an example in its ``--help``."""
    return sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                          epilog=f"example: {example}",
                          formatter_class=argparse.RawDescriptionHelpFormatter, **kw)


def _load(args: argparse.Namespace, **over):
    """The scenario of ``args`` with the options' overrides, then its ``--set`` changes."""
    from . import scenarios
    from .overrides import apply_overrides

    return apply_overrides(scenarios.load(args.scenario, **over), args.set)


def _load_with_solver(args: argparse.Namespace):
    over = {k: v for k, v in {"t_end": args.t_end, "final_window": args.final_window,
                              "dt": args.dt, "method": args.method, "rtol": args.rtol,
                              "atol": args.atol}.items() if v is not None}
    return _load(args, **over)


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sidt", description="Simulate the SIDT controller on networked nonlinear "
                "systems with input delay.", epilog="example: sidt run paper-convex --delay 0.03")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = _sub(sub, "run", "simulate one scenario", "sidt run paper-convex --delay 0.03 --out run1")
    _add_scenario(r)
    r.add_argument("--delay", type=_nonneg_float, help="input delay d (default: the scenario's)")
    _add_solver(r)
    r.add_argument("--switch", choices=["sign", "sat"], help="sign term or its boundary layer")
    r.add_argument("--sigma", type=_positive_float, help="boundary-layer width of sat")
    r.add_argument("--delay-model", type=_delay_spec, metavar="SPEC",
                   help="periodic:D0,AMP,OMEGA | random:DMIN,DMAX,HOLD[,SEED] | "
                        "sampled:PERIOD[,JITTER[,SEED]] (the sample's delay is --delay)")
    r.add_argument("--history-input", choices=["feedback", "zero"],
                   help="input applied while t < d: feedback of the history (default) or zero")
    r.add_argument("--out", type=Path, help="write summary.json, trajectory.nc and the figures "
                                            "here (default: write no files)")
    r.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    _add_no_progress(r)

    rp = _sub(sub, "reproduce", "reproduce the paper's two examples",
              "sidt reproduce --out results")
    rp.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results)")
    rp.add_argument("--dt", type=_positive_float, help="step size (default: the scenarios' 1e-3)")
    rp.add_argument("--no-dt-check", action="store_true", help="skip the dt/2 re-runs")
    rp.add_argument("--json", action="store_true", help="print the summary JSON")
    _add_no_progress(rp)

    mg = _sub(sub, "margin", "empirical delay margins d_bar(r) over initial balls",
              "sidt margin paper-convex --radii 0.5,1,2 --histories 8 --out margins")
    _add_scenario(mg)
    mg.add_argument("--radii", type=_positive_list, default=[0.5, 1, 2, 5, 10],
                    help="comma-separated radii (default 0.5,1,2,5,10)")
    mg.add_argument("--histories", type=_int_at_least(0), default=16,
                    help="random histories per radius (default 16; plus 4 extreme patterns)")
    mg.add_argument("--seed", type=_int_at_least(0), default=0, help="seed of the random histories")
    mg.add_argument("--d-max", type=_positive_float, default=0.5,
                    help="upper end of the delay scan (default 0.5)")
    mg.add_argument("--grid", type=_int_at_least(1), default=25,
                    help="scan intervals on [0, d-max] (default 25)")
    mg.add_argument("--refine", type=_int_at_least(0), default=6,
                    help="bisection steps in the bracket (default 6)")
    _add_tolerances(mg)
    _add_solver(mg)
    _add_outputs(mg, "margin-NAME.json and its figure")

    bd = _sub(sub, "bound", "ultimate bound / spread against the delay (and sigma)",
              "sidt bound paper-convex --delays 0,0.01,0.03 --switch sat --sigmas 0.05,0.2")
    _add_scenario(bd)
    bd.add_argument("--delays", type=_delay_list, required=True, help="comma-separated delays")
    bd.add_argument("--sigmas", type=_positive_list,
                    help="comma-separated boundary-layer widths (needs the sat switch)")
    bd.add_argument("--switch", choices=["sign", "sat"], help="default: the scenario's")
    _add_solver(bd)
    _add_outputs(bd, "bound-NAME.json and its figure")

    ck = _sub(sub, "check", "check the theorems' conditions on a region",
              "sidt check paper-nonconvex --radius 2")
    _add_scenario(ck)
    ck.add_argument("--radius", type=_positive_float,
                    help="region radius around x* (default: the history's)")
    ck.add_argument("--samples", type=_int_at_least(1), default=512,
                    help="sample points (default 512)")
    ck.add_argument("--json", action="store_true", help="print the JSON")

    cp = _sub(sub, "compare", "compare controllers over delays",
              "sidt compare paper-convex --controllers sidt,pi-consensus --delays 0,0.03 "
              "--out cmp")
    _add_scenario(cp)
    cp.add_argument("--controllers",
                    default="sidt,gradient-consensus,pi-consensus,zero-gradient-sum,sidt-predictor",
                    help="comma-separated names (default: all of sidt, gradient-consensus, "
                         "pi-consensus, zero-gradient-sum, sidt-predictor)")
    cp.add_argument("--delays", type=_delay_list, default=[0.0, 0.01, 0.03, 0.05],
                    help="comma-separated delays (default 0,0.01,0.03,0.05)")
    cp.add_argument("--time-varying", type=_positive_float, metavar="OMEGA",
                    help="also run d(t) = 3d/4 + d/4 sin(OMEGA t) for each delay (same maximum d)")
    _add_solver(cp)
    _add_outputs(cp, "compare-NAME.json and its figures")

    from .sweep.cli import add_parsers as add_sweep_parsers

    add_sweep_parsers(sub, _Parser)
    from .tuning.cli import add_parser as add_tune_parser

    add_tune_parser(sub, sys.modules[__name__])

    ls = _sub(sub, "list", "list the built-in scenarios", "sidt list --json")
    ls.add_argument("--json", action="store_true", help="print as JSON")
    return p


def _cmd_run(args: argparse.Namespace) -> int:
    from .simulate import simulate

    overrides = {k: v for k, v in {
        "delay": args.delay, "t_end": args.t_end, "final_window": args.final_window, "dt": args.dt,
        "method": args.method, "rtol": args.rtol, "atol": args.atol, "switch": args.switch,
        "sigma": args.sigma, "history_input": args.history_input,
    }.items() if v is not None}
    problem = _load(args, **overrides)
    if args.delay_model is not None:
        problem = problem.with_(delay_model=_make_delay_model(args.delay_model, args.delay))
    _check_run_options(args, problem)
    with _Progress(_progress_on(args), "run") as bar:
        bar.note(f"simulating {problem.name} to t = {problem.t_end:g} (the first run of a "
                 "process compiles or loads the kernel)", 0)
        result = simulate(problem)
    summary = result.summary()
    if args.out is not None:
        _write_run(result, summary, args.out)
    if args.json:
        print(json.dumps(summary))
    else:
        for key in ("scenario", "status", "message", "converged", "verdict", "delay", "dt",
                    "method", "switch", "sigma", "x_star", "final_mean", "consensus_error",
                    "final_spread", "optimality_gap", "ultimate_bound", "cost_gap",
                    "final_window"):
            if key == "sigma" and summary.get("switch") != "sat":
                continue   # the sign law has no boundary layer
            print(f"{key:16s} {_human(summary.get(key))}")
    return 0 if result.success else 1


def _check_run_options(args: argparse.Namespace, problem) -> None:
    """An option that would be silently ignored is an error naming what to do instead."""
    from .errors import ConfigError

    switch = getattr(problem.controller, "switch", None)
    if args.sigma is not None and switch != "sat":
        raise ConfigError(f"--sigma sets the boundary layer of the sat law, but the law here is "
                          f"{switch!r}: add --switch sat (or drop --sigma)")
    if args.delay is not None and args.delay_model is not None \
            and args.delay_model[0] != "sampled":
        raise ConfigError(f"--delay does not apply to --delay-model {args.delay_model[0]} (its "
                          "delay is d(t)); drop --delay")


def _write_run(result, summary: dict, out: Path) -> None:
    """``sidt run --out``: summary.json, trajectory.nc and the states figure."""
    from .plots import plot_result

    out.mkdir(parents=True, exist_ok=True)
    # (with the scenario that ran: `sidt run out/summary.json` runs it again, bit for bit)
    _write_json(out / "summary.json", {**summary, "config": result.config})
    result.to_netcdf(str(out / "trajectory.nc"))
    _wrote(out / "trajectory.nc")
    if result.states.shape[0] > 1:
        _wrote_figure(plot_result(result, out / "states.png"))


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import EXAMPLES, reproduce

    total = sum(len(ex.delays) for ex in EXAMPLES)
    with _Progress(_progress_on(args), "reproduce", total) as bar:
        def note(line: str) -> None:
            if not args.json:
                print(line, flush=True)
            bar.note(line.split(" mean")[0].strip())

        summary = reproduce(args.out, dt=args.dt, check_dt=not args.no_dt_check,
                            progress=note, wrote=_wrote)
    if args.json:
        print(json.dumps(summary))
    return 0 if all(r["status"] == "success" for r in summary["runs"]) else 1


def _cmd_margin(args: argparse.Namespace) -> int:
    from .analysis import Tolerances, delay_margin
    from .plots import plot_margins

    problem = _load_with_solver(args)
    tol = Tolerances(args.tol_consensus, args.tol_optimality, args.tol_ultimate)
    rows = []
    with _Progress(_progress_on(args), "margin", len(args.radii)) as bar:
        for r in args.radii:
            res = delay_margin(problem, r, n_random=args.histories, seed=args.seed,
                               d_max=args.d_max, n_grid=args.grid, refine=args.refine, tol=tol,
                               on_batch=lambda text, r=r: bar.note(f"r = {r:g}, {text}", 0))
            rows.append(res.to_dict())
            bar.note(f"r = {r:g} done")
    out = {"scenario": problem.name, "tolerances": tol.to_dict(), "histories": args.histories,
           "seed": args.seed, "d_max": args.d_max, "dt": problem.solver.dt,
           "t_end": problem.t_end, "radii": rows}
    if args.out is not None:
        stem = file_stem(problem.name)
        args.out.mkdir(parents=True, exist_ok=True)
        _write_json(args.out / f"margin-{stem}.json", out)
        _wrote_figure(plot_margins({problem.name: rows}, args.out / f"margin-{stem}.png",
                                   tol=tol.to_dict()))
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"tolerances: consensus error <= {tol.consensus:.4g}, optimality gap <= "
          f"{tol.optimality:.4g}, ultimate bound <= {tol.ultimate:.4g}")
    print(f"{'r':>6s} {'margin':>8s} {'bracket':>18s} {'sims':>5s} {'time/s':>7s}  failing history: reason")
    for row in rows:
        lo, hi = row["bracket"]
        br = f"[{_human(lo) if lo is not None else '-'}, {_human(hi) if hi is not None else '>d_max'}]"
        print(f"{_human(row['radius']):>6s} {_human(row['margin'], 'none'):>8s} {br:>18s} "
              f"{row['n_simulations']:5d} {row['wall_time']:7.2f}  "
              f"{row['failing_history'] or '-'}: {row['failing_reason'] or '-'}")
    return 0


def _cmd_bound(args: argparse.Namespace) -> int:
    from .analysis import bound_scan
    from .errors import ConfigError
    from .plots import plot_bounds

    problem = _load_with_solver(args)
    switch = args.switch or getattr(problem.controller, "switch", None)
    if args.sigmas and switch != "sat":
        raise ConfigError(f"--sigmas sets the boundary layer of the sat law, but the law here is "
                          f"{switch!r}: add --switch sat (or drop --sigmas)")
    with _Progress(_progress_on(args), "bound", len(args.sigmas or [0])) as bar:
        rows = bound_scan(problem, args.delays, sigmas=args.sigmas, switch=args.switch,
                          on_batch=lambda text: bar.note(text))
    out = {"scenario": problem.name, "t_end": problem.t_end, "final_window": problem.final_window,
           "dt": problem.solver.dt, "rows": rows}
    if args.out is not None:
        stem = file_stem(problem.name)
        args.out.mkdir(parents=True, exist_ok=True)
        _write_json(args.out / f"bound-{stem}.json", out)
        _wrote_figure(plot_bounds(rows, args.out / f"bound-{stem}.png", problem.name))
    if args.json:
        print(json.dumps(out))
        return 0
    sat = any(r["switch"] == "sat" for r in rows)
    print(f"{'d':>7s} " + (f"{'sigma':>6s} " if sat else "") + f"{'status':>9s} {'spread':>9s} "
          f"{'consensus':>9s} {'gap':>9s} {'bound':>9s}")
    for r in rows:
        print(f"{_human(r['delay']):>7s} " + (f"{_human(r['sigma']):>6s} " if sat else "")
              + f"{r['status']:>9s} {_human(r['final_spread']):>9s} "
              f"{_human(r['consensus_error']):>9s} {_human(r['optimality_gap']):>9s} "
              f"{_human(r['ultimate_bound']):>9s}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .analysis.compare import METRICS, compare
    from .controllers import CONTROLLERS
    from .errors import ConfigError
    from .plots import plot_compare

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not names:
        raise ConfigError("--controllers is empty; give comma-separated names from "
                          f"{', '.join(CONTROLLERS)}")
    unknown = [c for c in names if c not in CONTROLLERS]
    if unknown:
        raise ConfigError(f"--controllers: controller kind must be one of "
                          f"{', '.join(CONTROLLERS)}; got {unknown[0]!r}")
    if args.time_varying is not None and not any(d > 0 for d in args.delays):
        raise ConfigError("--time-varying adds d(t) variants of the delays > 0, but --delays "
                          "has none; add a delay > 0 (or drop --time-varying)")
    problem = _load_with_solver(args)
    with _Progress(_progress_on(args), "compare", len(names)) as bar:
        rows = compare(problem, names, args.delays, time_varying_omega=args.time_varying,
                       on_batch=lambda name: bar.note(name))
    out = {"scenario": problem.name, "controllers": names, "delays": args.delays,
           "t_end": problem.t_end, "final_window": problem.final_window, "rows": rows}
    if args.out is not None:
        stem = file_stem(problem.name)
        args.out.mkdir(parents=True, exist_ok=True)
        _write_json(args.out / f"compare-{stem}.json", out)
        for metric in METRICS:
            _wrote_figure(plot_compare(rows, metric, args.out / f"compare-{stem}-{metric}.png",
                                       problem.name))
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{'controller':20s} {'d':>6s} {'kind':>9s} {'status':>9s} {'gap':>9s} {'consensus':>9s} "
          f"{'bound':>9s} {'t_5%':>7s} {'effort':>9s}")
    for r in rows:
        print(f"{r['controller']:20s} {_human(r['delay']):>6s} {r['delay_kind']:>9s} "
              f"{r['status']:>9s} {_human(r['optimality_gap']):>9s} "
              f"{_human(r['consensus_error']):>9s} {_human(r['ultimate_bound']):>9s} "
              f"{_human(r['band_time']):>7s} {_human(r['control_effort']):>9s}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .analysis import check_conditions

    problem = _load(args)
    rep = check_conditions(problem, args.radius, n_samples=args.samples).to_dict()
    if args.json:
        print(json.dumps(rep))
        return 0
    yn = lambda b: "holds" if b else "FAILS"  # noqa: E731
    print(f"region: x* +- {rep['radius']:.4g}  ({rep['n_samples']} samples)")
    print(f"eps >= 2n:        {yn(rep['eps_ok'])} (eps = {_human(rep['eps'], 'none')}, 2n = {rep['eps_required']:.4g})")
    print(f"Assumption 1 (g): {yn(rep['assumption1'])} (min |g| = {min(rep['g_min_abs']):.4g})")
    print(f"Assumption 2 (L): {yn(rep['assumption2'])} (max L = {max(rep['lipschitz']):.4g})")
    print(f"Assumption 3 (m): {yn(rep['assumption3'])} (min curvature = {min(rep['strong_convexity']):.4g})")
    print(f"Assumption 4 (PL): {yn(rep['assumption4'])} (min mu = {min(rep['pl_constant']):.4g})")
    print(f"Theorem 1 applies: {rep['theorem1_applies']}; Theorem 2 applies: {rep['theorem2_applies']}")
    print(f"stationary points of Phi: {_human(rep['stationary_points'])} "
          f"(all global: {rep['all_stationary_global']})")
    for note in rep["notes"]:
        print(f"note: {note}")
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from . import scenarios

    items = []
    for name in scenarios.available():
        prob = scenarios.load(name)
        items.append({"name": name, "n": prob.n, "dim": prob.dim, "description": prob.description})
    if args.json:
        print(json.dumps(items))
    else:
        for it in items:
            first = it["description"].strip().splitlines()[0] if it["description"] else ""
            print(f"{it['name']:18s} n={it['n']:<4d} m={it['dim']:<2d} {first}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sidt`` command."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            rc = _dispatch(args)
        except SidtError as exc:   # one error, one line: the warnings that led to it are dropped
            message = " ".join(str(exc).split())
            sys.stderr.write(f"sidt: error: {message}\n")
            return 2
        except OSError as exc:
            if exc.filename is None:   # not a file the user named: a real failure
                raise
            sys.stderr.write(f"sidt: error: {exc.filename}: {exc.strerror or exc}\n")
            return 2
    _report_warnings(caught)
    return rc


def console() -> int:
    """The ``sidt`` console script: :func:`main`, then skip the interpreter's garbage
    collection at exit.

    The objects numba and scipy leave behind take the collector about half a second to walk
    at shutdown, a third of a warm ``sidt run``.  The command has finished and closed its
    files by then, so they are frozen (:func:`gc.freeze`) and freed without the walk.
    """
    import gc

    rc = main()
    sys.stdout.flush()
    sys.stderr.flush()
    gc.freeze()
    return rc


def _dispatch(args: argparse.Namespace) -> int:
    from .sweep.cli import COMMANDS as SWEEP_COMMANDS, run as run_sweep

    _check_out(getattr(args, "out", None))   # before any computation
    _check_scenario_path(getattr(args, "scenario", None))
    if args.command in SWEEP_COMMANDS:
        return run_sweep(args)
    if args.command == "tune":
        from .tuning.cli import run as run_tune

        return run_tune(args, sys.modules[__name__])
    return {"run": _cmd_run, "reproduce": _cmd_reproduce, "list": _cmd_list,
            "margin": _cmd_margin, "bound": _cmd_bound, "check": _cmd_check,
            "compare": _cmd_compare}[args.command](args)


def _report_warnings(caught: list) -> None:
    """Each distinct warning of a successful command once, one line each."""
    seen = set()
    for w in caught:
        line = " ".join(f"{w.category.__name__}: {w.message}".split())
        if line not in seen:
            seen.add(line)
            sys.stderr.write(f"sidt: warning: {line}\n")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(console())

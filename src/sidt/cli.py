"""Command line: ``sidt run | reproduce | margin | bound | check | compare | sweep |
sweep-report | list``.

Exit codes: 0 success, 1 the run diverged (results still written), 2 user error (one line on
stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from .errors import SidtError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"sidt: error: {message} (see 'sidt {self.prog.split()[-1]} --help')\n"
                         if " " in self.prog else f"sidt: error: {message} (see 'sidt --help')\n")
        raise SystemExit(2)


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    return v


def _float_list(text: str) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not vals:
        raise argparse.ArgumentTypeError("expected at least one number")
    return vals


def _delay_spec(text: str) -> tuple[str, list[float]]:
    kind, _, rest = text.partition(":")
    try:
        vals = [float(v) for v in rest.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"bad delay model {text!r}") from None
    need = {"periodic": (3, 3), "random": (3, 4), "sampled": (1, 3)}
    if kind not in need or not (need[kind][0] <= len(vals) <= need[kind][1]):
        raise argparse.ArgumentTypeError(
            f"bad delay model {text!r}; use periodic:D0,AMP,OMEGA, random:DMIN,DMAX,HOLD[,SEED] "
            "or sampled:PERIOD[,JITTER[,SEED]]")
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
    p.add_argument("--tol-consensus", type=float, default=0.5,
                   help="practical convergence: max final-window consensus error (default 0.5)")
    p.add_argument("--tol-optimality", type=float, default=0.05,
                   help="practical convergence: max |final mean - x*| (default 0.05)")
    p.add_argument("--tol-ultimate", type=float, default=1.0,
                   help="practical convergence: max final-window ultimate bound (default 1.0)")


def _add_solver(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-end", type=float, help="horizon (default: the scenario's)")
    p.add_argument("--final-window", type=float, help="metrics window (default: the scenario's)")
    p.add_argument("--dt", type=float, help="step size (default: the scenario's)")
    p.add_argument("--method", choices=["euler", "heun", "rk4"], help="integrator")


def _load_with_solver(args: argparse.Namespace):
    from . import scenarios

    over = {k: v for k, v in {"t_end": args.t_end, "final_window": args.final_window,
                              "dt": args.dt, "method": args.method}.items() if v is not None}
    return scenarios.load(args.scenario, **over)


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="sidt", description="Simulate the SIDT controller on networked nonlinear "
                "systems with input delay.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="simulate one scenario")
    r.add_argument("scenario", help="built-in scenario name (see 'sidt list') or a .toml file")
    r.add_argument("--delay", type=_positive_float, help="input delay d (default: the scenario's)")
    r.add_argument("--t-end", type=_positive_float, help="horizon")
    r.add_argument("--final-window", type=_positive_float, help="length of the metrics window")
    r.add_argument("--dt", type=_positive_float, help="step size")
    r.add_argument("--method", choices=["euler", "heun", "rk4"], help="integrator")
    r.add_argument("--switch", choices=["sign", "sat"], help="sign term or its boundary layer")
    r.add_argument("--sigma", type=_positive_float, help="boundary-layer width of sat")
    r.add_argument("--delay-model", type=_delay_spec, metavar="SPEC",
                   help="periodic:D0,AMP,OMEGA | random:DMIN,DMAX,HOLD[,SEED] | "
                        "sampled:PERIOD[,JITTER[,SEED]] (the sample's delay is --delay)")
    r.add_argument("--history-input", choices=["feedback", "zero"],
                   help="input applied while t < d: feedback of the history (default) or zero")
    r.add_argument("--out", type=Path, help="write summary.json, trajectory.nc, states.png here")
    r.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    rp = sub.add_parser("reproduce", help="reproduce the paper's two examples")
    rp.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results)")
    rp.add_argument("--dt", type=_positive_float, help="step size (default: the scenarios' 1e-3)")
    rp.add_argument("--no-dt-check", action="store_true", help="skip the dt/2 re-runs")
    rp.add_argument("--json", action="store_true", help="print the summary JSON")

    mg = sub.add_parser("margin", help="empirical delay margins d_bar(r) over initial balls")
    mg.add_argument("scenario")
    mg.add_argument("--radii", type=_float_list, default=[0.5, 1, 2, 5, 10],
                    help="comma-separated radii (default 0.5,1,2,5,10)")
    mg.add_argument("--histories", type=int, default=16, help="random histories per radius (default 16; "
                    "plus 4 extreme patterns)")
    mg.add_argument("--seed", type=int, default=0, help="seed of the random histories")
    mg.add_argument("--d-max", type=float, default=0.5, help="upper end of the delay scan (default 0.5)")
    mg.add_argument("--grid", type=int, default=25, help="scan intervals on [0, d-max] (default 25)")
    mg.add_argument("--refine", type=int, default=6, help="bisection steps in the bracket (default 6)")
    _add_tolerances(mg)
    _add_solver(mg)
    mg.add_argument("--out", type=Path, default=Path("results"), help="folder for margin JSON + figure")
    mg.add_argument("--json", action="store_true", help="print the JSON")

    bd = sub.add_parser("bound", help="ultimate bound / spread against the delay (and sigma)")
    bd.add_argument("scenario")
    bd.add_argument("--delays", type=_float_list, required=True, help="comma-separated delays")
    bd.add_argument("--sigmas", type=_float_list, help="comma-separated sigmas (sat variant)")
    bd.add_argument("--switch", choices=["sign", "sat"], help="default: the scenario's")
    _add_solver(bd)
    bd.add_argument("--out", type=Path, default=Path("results"), help="folder for JSON + figure")
    bd.add_argument("--json", action="store_true", help="print the JSON")

    ck = sub.add_parser("check", help="check the theorems' conditions on a region")
    ck.add_argument("scenario")
    ck.add_argument("--radius", type=float, help="region radius around x* (default: the history's)")
    ck.add_argument("--samples", type=int, default=512, help="sample points (default 512)")
    ck.add_argument("--json", action="store_true", help="print the JSON")

    cp = sub.add_parser("compare", help="compare controllers over delays")
    cp.add_argument("scenario")
    cp.add_argument("--controllers",
                    default="sidt,gradient-consensus,pi-consensus,zero-gradient-sum,sidt-predictor",
                    help="comma-separated names (default: all of sidt, gradient-consensus, "
                         "pi-consensus, zero-gradient-sum, sidt-predictor)")
    cp.add_argument("--delays", type=_float_list, default=[0.0, 0.01, 0.03, 0.05],
                    help="comma-separated delays (default 0,0.01,0.03,0.05)")
    cp.add_argument("--time-varying", type=float, metavar="OMEGA",
                    help="also run d(t) = 3d/4 + d/4 sin(OMEGA t) for each delay (same maximum d)")
    _add_solver(cp)
    cp.add_argument("--out", type=Path, default=Path("results"), help="folder for JSON + figures")
    cp.add_argument("--json", action="store_true", help="print the JSON")

    from .sweep.cli import add_parsers as add_sweep_parsers

    add_sweep_parsers(sub, _Parser)

    ls = sub.add_parser("list", help="list the built-in scenarios")
    ls.add_argument("--json", action="store_true", help="print as JSON")
    return p


def _cmd_run(args: argparse.Namespace) -> int:
    from . import scenarios
    from .simulate import simulate

    overrides = {k: v for k, v in {
        "delay": args.delay, "t_end": args.t_end, "final_window": args.final_window, "dt": args.dt,
        "method": args.method, "switch": args.switch, "sigma": args.sigma,
        "history_input": args.history_input,
    }.items() if v is not None}
    problem = scenarios.load(args.scenario, **overrides)
    if args.delay_model is not None:
        problem = problem.with_(delay_model=_make_delay_model(args.delay_model, args.delay))
    result = simulate(problem)
    summary = result.summary()
    if args.out is not None:
        from .plots import plot_result

        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
        result.to_netcdf(str(args.out / "trajectory.nc"))
        if result.states.shape[0] > 1:
            plot_result(result, args.out / "states.png")
    if args.json:
        print(json.dumps(summary))
    else:
        for key in ("scenario", "status", "message", "delay", "dt", "method", "switch", "x_star",
                    "final_mean", "consensus_error", "final_spread", "optimality_gap",
                    "ultimate_bound", "cost_gap", "final_window"):
            print(f"{key:16s} {summary[key]}")
    return 0 if result.success else 1


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    quiet = args.json
    summary = reproduce(args.out, dt=args.dt, check_dt=not args.no_dt_check,
                        progress=(lambda s: None) if quiet else print)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {args.out / 'REPORT.md'}, {args.out / 'summary.json'} and figures")
    return 0 if all(r["status"] == "success" for r in summary["runs"]) else 1


def _cmd_margin(args: argparse.Namespace) -> int:
    from .analysis import Tolerances, delay_margin
    from .plots import plot_margins

    problem = _load_with_solver(args)
    tol = Tolerances(args.tol_consensus, args.tol_optimality, args.tol_ultimate)
    rows = []
    for r in args.radii:
        res = delay_margin(problem, r, n_random=args.histories, seed=args.seed, d_max=args.d_max,
                           n_grid=args.grid, refine=args.refine, tol=tol)
        rows.append(res.to_dict())
    out = {"scenario": problem.name, "tolerances": tol.to_dict(), "histories": args.histories,
           "seed": args.seed, "d_max": args.d_max, "dt": problem.solver.dt,
           "t_end": problem.t_end, "radii": rows}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"margin-{problem.name}.json").write_text(json.dumps(out, indent=2))
    plot_margins({problem.name: rows}, args.out / f"margin-{problem.name}.png")
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{'r':>6s} {'margin':>8s} {'bracket':>18s} {'sims':>5s} {'time/s':>7s}  failing history: reason")
        for row in rows:
            lo, hi = row["bracket"]
            br = f"[{lo if lo is not None else '-'}, {hi if hi is not None else '>d_max'}]"
            mg = "none" if row["margin"] is None else f"{row['margin']:.4g}"
            print(f"{row['radius']:6g} {mg:>8s} {br:>18s} {row['n_simulations']:5d} "
                  f"{row['wall_time']:7.2f}  {row['failing_history'] or '-'}: {row['failing_reason'] or '-'}")
        print(f"wrote {args.out / f'margin-{problem.name}.json'} and .png")
    return 0


def _cmd_bound(args: argparse.Namespace) -> int:
    from .analysis import bound_scan
    from .plots import plot_bounds

    problem = _load_with_solver(args)
    rows = bound_scan(problem, args.delays, sigmas=args.sigmas, switch=args.switch)
    out = {"scenario": problem.name, "t_end": problem.t_end, "final_window": problem.final_window,
           "dt": problem.solver.dt, "rows": rows}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"bound-{problem.name}.json").write_text(json.dumps(out, indent=2))
    plot_bounds(rows, args.out / f"bound-{problem.name}.png", problem.name)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{'d':>7s} {'sigma':>6s} {'status':>9s} {'spread':>9s} {'consensus':>9s} {'gap':>9s} {'bound':>9s}")
        f = lambda v: "-" if v is None else f"{v:.3g}"  # noqa: E731
        for r in rows:
            print(f"{r['delay']:7g} {r['sigma']:6g} {r['status']:>9s} {f(r['final_spread']):>9s} "
                  f"{f(r['consensus_error']):>9s} {f(r['optimality_gap']):>9s} {f(r['ultimate_bound']):>9s}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .analysis.compare import METRICS, compare
    from .plots import plot_compare

    problem = _load_with_solver(args)
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    rows = compare(problem, names, args.delays, time_varying_omega=args.time_varying)
    out = {"scenario": problem.name, "controllers": names, "delays": args.delays,
           "t_end": problem.t_end, "final_window": problem.final_window, "rows": rows}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"compare-{problem.name}.json").write_text(json.dumps(out, indent=2))
    for metric in METRICS:
        plot_compare(rows, metric, args.out / f"compare-{problem.name}-{metric}.png", problem.name)
    if args.json:
        print(json.dumps(out))
        return 0
    f = lambda v: "-" if v is None else f"{v:.3g}"  # noqa: E731
    print(f"{'controller':20s} {'d':>6s} {'kind':>9s} {'status':>9s} {'gap':>9s} {'consensus':>9s} "
          f"{'bound':>9s} {'t_5%':>7s} {'effort':>9s}")
    for r in rows:
        print(f"{r['controller']:20s} {r['delay']:6g} {r['delay_kind']:>9s} {r['status']:>9s} "
              f"{f(r['optimality_gap']):>9s} "
              f"{f(r['consensus_error']):>9s} {f(r['ultimate_bound']):>9s} {f(r['band_time']):>7s} "
              f"{f(r['control_effort']):>9s}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from . import scenarios
    from .analysis import check_conditions

    problem = scenarios.load(args.scenario)
    rep = check_conditions(problem, args.radius, n_samples=args.samples).to_dict()
    if args.json:
        print(json.dumps(rep))
        return 0
    yn = lambda b: "holds" if b else "FAILS"  # noqa: E731
    print(f"region: x* +- {rep['radius']:.4g}  ({rep['n_samples']} samples)")
    print(f"eps >= 2n:        {yn(rep['eps_ok'])} (eps = {rep['eps']:g}, 2n = {rep['eps_required']:g})")
    print(f"Assumption 1 (g): {yn(rep['assumption1'])} (min |g| = {min(rep['g_min_abs']):.3g})")
    print(f"Assumption 2 (L): {yn(rep['assumption2'])} (max L = {max(rep['lipschitz']):.4g})")
    print(f"Assumption 3 (m): {yn(rep['assumption3'])} (min curvature = {min(rep['strong_convexity']):.4g})")
    print(f"Assumption 4 (PL): {yn(rep['assumption4'])} (min mu = {min(rep['pl_constant']):.4g})")
    print(f"Theorem 1 applies: {rep['theorem1_applies']}; Theorem 2 applies: {rep['theorem2_applies']}")
    print(f"stationary points of Phi: {rep['stationary_points']} (all global: {rep['all_stationary_global']})")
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
    try:
        from .sweep.cli import COMMANDS as SWEEP_COMMANDS, run as run_sweep

        if args.command in SWEEP_COMMANDS:
            return run_sweep(args)
        return {"run": _cmd_run, "reproduce": _cmd_reproduce, "list": _cmd_list,
                "margin": _cmd_margin, "bound": _cmd_bound, "check": _cmd_check,
                "compare": _cmd_compare}[args.command](args)
    except SidtError as exc:
        sys.stderr.write(f"sidt: error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

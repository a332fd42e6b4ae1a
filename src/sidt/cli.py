"""Command line: ``sidt run | reproduce | list``.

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
    r.add_argument("--history-input", choices=["feedback", "zero"],
                   help="input applied while t < d: feedback of the history (default) or zero")
    r.add_argument("--out", type=Path, help="write summary.json, trajectory.nc, states.png here")
    r.add_argument("--json", action="store_true", help="print the summary as one JSON object")

    rp = sub.add_parser("reproduce", help="reproduce the paper's two examples")
    rp.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results)")
    rp.add_argument("--dt", type=_positive_float, help="step size (default: the scenarios' 1e-3)")
    rp.add_argument("--no-dt-check", action="store_true", help="skip the dt/2 re-runs")
    rp.add_argument("--json", action="store_true", help="print the summary JSON")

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
        return {"run": _cmd_run, "reproduce": _cmd_reproduce, "list": _cmd_list}[args.command](args)
    except SidtError as exc:
        sys.stderr.write(f"sidt: error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

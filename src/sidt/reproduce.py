"""``sidt reproduce``: the paper's two numerical examples, figures, REPORT.md and JSON.

For each example the runs use the paper's delays plus d = 0, with the scenario's solver
settings (RK4, dt = 1e-3, horizon 60 s, final window the last 10 s).  Every run is repeated
at dt / 2 and the reported numbers are compared against stated tolerances
(:data:`DT_TOLERANCES`), so the report says whether the step size matters.
"""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .plots import plot_costs, plot_states
from .results import Result
from .scenarios import load
from .simulate import simulate

__all__ = ["EXAMPLES", "DT_TOLERANCES", "KERNEL", "reproduce"]

#: the compiled kernel every reproduction run uses (see :func:`reproduce`)
KERNEL = "general"


@dataclass(frozen=True)
class Example:
    scenario: str
    delays: tuple[float, ...]
    paper_x_star: float
    figures: str


EXAMPLES = (
    Example("paper-convex", (0.0, 0.01, 0.03, 0.05), -1.47, "Figs. 2-3"),
    Example("paper-nonconvex", (0.0, 0.01, 0.02, 0.03), 1.4, "Figs. 4-5"),
)

#: absolute tolerances on the change of each reported number when dt is halved
DT_TOLERANCES = {
    "final_mean": 1e-3,
    "consensus_error": 2e-2,
    "final_spread": 3e-2,
    "ultimate_bound": 2e-2,
    "cost_gap": 2e-2,
}

_COLUMNS = ("final_mean", "consensus_error", "final_spread", "optimality_gap", "ultimate_bound",
            "cost_gap")


def _scalar(v: Any) -> float | None:
    if v is None:
        return None
    return float(np.ravel(v)[0]) if np.ndim(v) else float(v)


def _fmt(v: Any, spec: str = ".4g") -> str:
    s = _scalar(v)
    return "—" if s is None else format(s, spec)


def _dt_check(fine: dict, coarse: dict) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, tol in DT_TOLERANCES.items():
        a, b = _scalar(coarse.get(key)), _scalar(fine.get(key))
        diff = None if a is None or b is None else abs(a - b)
        out[key] = {"dt": a, "dt_half": b, "abs_diff": diff, "tol": tol,
                    "ok": diff is not None and diff <= tol}
    out["ok"] = all(v["ok"] for k, v in out.items() if isinstance(v, dict))
    return out


def reproduce(out: str | Path = "results", *, dt: float | None = None, check_dt: bool = True,
              progress: Any = print, wrote: Any = None) -> dict[str, Any]:
    """Run both examples, write figures, ``REPORT.md`` and ``summary.json`` into ``out``.

    Every run uses the :data:`KERNEL` kernel (``simulate(..., kernel=KERNEL)``): the runs
    with d = 0 need the general kernel, and the fused one would give the same numbers, so
    a fresh install compiles one kernel loop per example (composed with the SIDT law and
    the example's families: about 12 s each on a 2-core Zen 3 VM,
    ``benchmarks/bench_compile.py``).

    ``progress(line)`` is called after each run and ``wrote(path)`` after each file written
    (figures in PNG and SVG).  Returns the JSON-able summary (one entry per run).
    """
    wrote = wrote or (lambda _path: None)
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    runs: list[dict[str, Any]] = []
    figures: list[tuple[str, str]] = []
    for ex in EXAMPLES:
        base = load(ex.scenario)
        step = dt if dt is not None else base.solver.dt
        results: list[Result] = []
        for d in ex.delays:
            prob = base.with_(delay=d, dt=step)
            # one kernel for every run (KERNEL): the d = 0 runs need the general one, the
            # fused kernel gives the same bits (tests/unit/test_kernel_fast.py), these
            # 5-node runs take well under a second either way, and on a fresh install each
            # kernel loop compiles for a minute or so: one loop, not two, is the first wait
            r = simulate(prob, kernel=KERNEL)
            s = r.summary()
            entry = {**s, "paper_x_star": ex.paper_x_star, "config": r.config}
            if check_dt:
                rf = simulate(prob.with_(dt=step / 2), kernel=KERNEL)
                entry["dt_check"] = _dt_check(rf.summary(), s)
            runs.append(entry)
            results.append(r)
            progress(f"{ex.scenario:16s} d = {d:<5g} {s['status']:8s} mean = {_fmt(s['final_mean'], '.5f')} "
                     f"spread = {_fmt(s['final_spread'])}")
        f1 = plot_states(results, outdir / f"{ex.scenario}-states.png",
                         f"{ex.scenario}: states and consensus errors (paper {ex.figures})")
        f2 = plot_costs(results, outdir / f"{ex.scenario}-costs.png",
                        f"{ex.scenario}: local and global costs (paper {ex.figures})")
        figures += [(ex.scenario, f1.name), (ex.scenario, f2.name)]
        for f in (f1, f2):
            wrote(f)
            wrote(f.with_suffix(".svg"))
    summary = {"sidt_version": __version__, "python": platform.python_version(),
               "dt_tolerances": DT_TOLERANCES, "runs": runs}
    (outdir / "summary.json").write_text(json.dumps(summary, indent=2))
    (outdir / "REPORT.md").write_text(_report(runs, figures))
    wrote(outdir / "summary.json")
    wrote(outdir / "REPORT.md")
    return summary


def _report(runs: list[dict[str, Any]], figures: list[tuple[str, str]]) -> str:
    lines = [
        "# sidt: reproduction of the paper's numerical examples",
        "",
        "Generated by `sidt reproduce`. Settings (both examples, as in the paper's Section IV):",
        "5 nodes, Laplacian (NE-G-L), plant x_i' = x_i^2 + u_i(t - d), theta = 0.1, eps = 11, k0 = 0.1,",
        "sign switch, initial history constant x(s) = (-5, -2.5, 0, 2.5, 5) for s in [-d, 0] (r = 5),",
        "feedback computed from the history while t < d (Definition 2), RK4 with dt = "
        f"{runs[0]['dt']:g}, horizon {runs[0]['t_end']:g} s, metrics over the final "
        f"{runs[0]['final_window']:g} s sampled at every step.",
        "",
        "| scenario | d | status | x* (exact) | paper | final mean | consensus error | spread | "
        "optimality gap | ultimate bound | cost gap | dt/2 check |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        chk = r.get("dt_check")
        chk_s = "—" if chk is None else ("ok" if chk["ok"] else "**differs**")
        lines.append(
            f"| {r['scenario']} | {r['delay']:g} | {r['status']} | {_fmt(r['x_star'], '.5f')} | "
            f"{r['paper_x_star']:g} | {_fmt(r['final_mean'], '.5f')} | {_fmt(r['consensus_error'])} | "
            f"{_fmt(r['final_spread'])} | {_fmt(r['optimality_gap'])} | {_fmt(r['ultimate_bound'])} | "
            f"{_fmt(r['cost_gap'])} | {chk_s} |"
        )
    lines += [
        "",
        "Columns: *final mean* is the time average over the final window of the node mean (the",
        "consensus value reached); *consensus error* the max over the window of max_i |x_i - mean|;",
        "*spread* the max over nodes of (max - min) over the window (the chattering amplitude);",
        "*optimality gap* |final mean - x*|; *ultimate bound* the max over the window of",
        "max_i |x_i - x*| (what the paper's limsup bounds); *cost gap* the window average of",
        "Phi(x) - Phi* (it can be negative: off consensus Phi can go below the constrained optimum).",
        "",
        "## Step-size check",
        "",
        "Every run was repeated with dt / 2. Tolerances (absolute): "
        + ", ".join(f"{k} {v:g}" for k, v in DT_TOLERANCES.items()) + ".",
        "",
        "| scenario | d | " + " | ".join(f"Δ {k}" for k in DT_TOLERANCES) + " |",
        "|---|---|" + "---|" * len(DT_TOLERANCES),
    ]
    for r in runs:
        chk = r.get("dt_check")
        if chk is None:
            continue
        cells = []
        for k in DT_TOLERANCES:
            c = chk[k]
            cells.append("—" if c["abs_diff"] is None else
                         f"{c['abs_diff']:.2e}" + ("" if c["ok"] else " (!)"))
        lines.append(f"| {r['scenario']} | {r['delay']:g} | " + " | ".join(cells) + " |")
    lines += ["", "## Figures", ""]
    for scen, name in figures:
        lines.append(f"![{scen}]({name})")
    lines += ["", "## Discussion", "", *_discussion(runs), ""]
    return "\n".join(lines)


def _discussion(runs: list[dict[str, Any]]) -> list[str]:
    conv = [r for r in runs if r["scenario"] == "paper-convex"]
    ncv = [r for r in runs if r["scenario"] == "paper-nonconvex"]
    out = []
    if conv:
        xs = _scalar(conv[0]["x_star"])
        out.append(
            f"* **Optimum.** The convex example's exact optimum is x* = {xs:.4f} (minimise "
            "5x^2 + 15x + 15); the paper's -1.47 is read off its figure. The nonconvex example's "
            f"exact optimum is x* = {_scalar(ncv[0]['x_star']):.5f} (grid scan + refinement; the P-L "
            "costs have a single stationary point of Phi), which the paper rounds to 1.4."
            if ncv else f"* **Optimum.** Exact x* = {xs:.4f}; the paper reports -1.47."
        )
        out.append(
            "* **Delay-free mean.** At d = 0 the consensus and sign terms cancel in the sum over "
            "nodes, so the mean obeys m' = -(k0/n) sum_i (2 x_i + i) = -0.2 m - 0.3 exactly: it "
            "relaxes to -1.5 with rate 0.2 /s whatever the disagreement (checked in the tests)."
        )
    worst = max((r for r in runs if r["final_spread"] is not None),
                key=lambda r: r["final_spread"], default=None)
    if worst is not None:
        out.append(
            "* **Chattering.** With d > 0 the sign term acts on delayed disagreements and the states "
            "settle on a limit cycle around the consensus value instead of converging: the spread "
            f"grows with d, up to {worst['final_spread']:.3g} at d = {worst['delay']:g} "
            f"({worst['scenario']}). The *mean* still lands within "
            + f"{max(_scalar(r['optimality_gap']) for r in runs if r['optimality_gap'] is not None):.2g}"
            " of x*. This is the 'practical' convergence of Theorems 1-2; the paper's plots, at "
            "their resolution, show it as a thin band. The sat boundary layer "
            "(`--switch sat --sigma S`) removes most of it (see `sidt run ... --switch sat`)."
        )
    out.append(
        "* **History convention.** The paper does not state what the actuator applies for "
        "t < d; we use its Definition 2 (the feedback of the initial function, `history_input = "
        "feedback`). With `zero` (actuator idle until the first delayed sample) the first d seconds "
        "drift under x' = x^2, which for x(0) = 5 and d = 0.05 moves the state by about "
        "5^2 * 0.05 / (1 - 5 * 0.05) = 1.7 before control arrives (finite escape time 1/5 s)."
    )
    bad = [r for r in runs if r.get("dt_check") and not r["dt_check"]["ok"]]
    if bad:
        out.append(
            "* **Step size.** Halving dt changed some numbers by more than the stated tolerance "
            "(marked (!) above): " + ", ".join(f"{r['scenario']} d={r['delay']:g}" for r in bad)
            + ". The sign term's chattering cycle is resolved on the step grid, so its amplitude "
            "depends on dt at the level shown."
        )
    else:
        out.append("* **Step size.** Halving dt changed no reported number beyond the stated "
                   "tolerances.")
    return out

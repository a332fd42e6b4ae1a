"""What a tuning shows and writes: the side-by-side table, the figures (optimisation
history; Pareto front with the baseline marked) and the scenario file with the tuned
gains, which every scenario command reads."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..problem import Problem
from .measure import OBJECTIVES

__all__ = ["table_lines", "plot_history", "plot_pareto", "scenario_toml", "tuned_problem"]

_LABEL = {"margin": "margin d_bar", "ultimate-bound": "ultimate bound",
          "consensus-error": "consensus error", "effort": "effort"}


def _num(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.4g}"
    return str(v)


def table_lines(res: dict[str, Any]) -> list[str]:
    """The table of ``sidt tune`` (``res``: :meth:`sidt.analysis.TuneResult.to_dict`)."""
    st, ses = res["settings"], res["session"]
    n = len(res["trials"])
    npr = sum(t["state"] == "pruned" for t in res["trials"])
    radii = ", ".join(_num(r) for r in st["radii"])
    lines = [f"objective: {', '.join(st['objectives'])} (r = {radii}, d = {_num(st['delay'])}; "
             f"tolerances consensus {_num(st['tolerances']['consensus'])}, optimality "
             f"{_num(st['tolerances']['optimality'])}, ultimate {_num(st['tolerances']['ultimate'])})",
             f"study: {n} finished trials ({n - npr} complete, {npr} pruned); this run "
             f"{ses['n_complete'] + ses['n_pruned']} trials, {ses['n_failed']} failed, "
             f"{res['n_simulations']} simulations, {res['wall_time']:.1f} s"
             + (f", {ses['trials_per_s']:.2f} trials/s" if ses["trials_per_s"] else ""),
             "searched: " + ", ".join(f"{g['name']} in [{_num(g['low'])}, {_num(g['high'])}] "
                                      f"{g['scale']}" for g in res["space"]["gains"])
             + (f"; constraints {', '.join(res['space']['constraints'])}"
                if res["space"]["constraints"] else "")]
    best = res["best"]
    if best is None:
        lines.append("no trial completed: every gain set tried was pruned or failed "
                     "(see the trials' reasons in --json)")
        return lines
    base = res["baseline"]
    cols = [("tuned (trial %d)" % best["slot"], best)]
    for r in res["pareto"][1:]:
        if "held_out" in r:
            cols.append((f"pareto (trial {r['slot']})", r))
    cols.append(("baseline", base))
    w = max(12, *(len(c[0]) + 2 for c in cols))
    body: list[tuple[str, list[str]]] = [
        (g, [_num(c[1]["gains"].get(g)) for c in cols]) for g in best["gains"]]
    rows = [("margin", "margin"), ("ultimate_bound", f"bound @ d={_num(st['delay'])}"),
            ("consensus_error", f"consensus @ d={_num(st['delay'])}"),
            ("effort", f"effort @ d={_num(st['delay'])}")]
    for key, label in rows:
        for ens in ("tuning", "held_out"):
            if not all(ens in c[1] for c in cols):
                continue
            name = f"{label} ({'tuning' if ens == 'tuning' else 'held-out'})"
            body.append((name, [_num(c[1][ens].get(key)) for c in cols]))
    if all("conditions" in c[1] for c in cols):
        for key, label in (("eps_ok", "eps >= 2n"), ("theorem1_applies", "Theorem 1 applies"),
                           ("theorem2_applies", "Theorem 2 applies")):
            body.append((label, [_num(c[1]["conditions"][key]) for c in cols]))
    lw = max(len(name) for name, _ in body) + 2
    lines.append("")
    lines.append(" " * lw + "".join(f"{c[0]:>{w}s}" for c in cols))
    lines += [f"{name:{lw}s}" + "".join(f"{v:>{w}s}" for v in vals) for name, vals in body]
    if "margin" in st["objectives"] and best["values"][0] >= st["d_max"]:
        lines.append("")
        lines.append(f"note: the best margin reaches the end of the delay scan (--d-max "
                     f"{_num(st['d_max'])}): the gains tolerate at least that; raise --d-max "
                     "to tell such gains apart")
    if "verdict" in best:
        ho = res["verification"].get("n_histories", {})
        lines.append("")
        lines.append(f"held-out check ({ho.get('held_out')} histories per radius, seed "
                     f"{st['held_out_seed']}, against {ho.get('tuning')} in tuning):")
        for o, v in best["verdict"].items():
            lines.append(f"  {o}: {_VERDICT[v['verdict']]}")
    return lines


_VERDICT = {
    "confirmed": "confirmed: better than the baseline on the tuning and the held-out ensemble",
    "loses held-out": "wins on the tuning ensemble but LOSES on the held-out one (fitted to "
                      "the tuning histories)",
    "no better": "no better than the baseline",
    "tie": "ties the baseline",
}


def _save(fig, path: Path) -> Path:
    from ..plots import _save as save

    return save(fig, path)


def plot_history(res: dict[str, Any], path: str | Path) -> Path:
    """Objective of every trial against its slot, the running best, pruned trials as
    ticks, and the baseline's value on the tuning ensemble."""
    import matplotlib.pyplot as plt

    st = res["settings"]
    o = st["objectives"][0]
    direction, key = OBJECTIVES[o]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    done = [t for t in res["trials"] if t["values"] is not None]
    pruned = [t["slot"] for t in res["trials"] if t["values"] is None]
    xs = [t["slot"] for t in done]
    ys = [t["values"][0] for t in done]
    ax.plot(xs, ys, "o", ms=4, label="complete trial")
    best, run = [], None
    for y in ys:
        run = y if run is None else (max(run, y) if direction == "maximize" else min(run, y))
        best.append(run)
    if xs:
        ax.step(xs, best, where="post", color="C3", label="best so far")
    if pruned:
        lo = min(ys) if ys else 0.0
        ax.plot(pruned, [lo] * len(pruned), "|", color="0.5", ms=10, label="pruned trial")
    b = res["baseline"].get("tuning", {}).get(key)
    if b is not None:
        ax.axhline(b, color="k", ls="--", lw=1, label="baseline gains")
    ax.set_xlabel("trial (slot)")
    ax.set_ylabel(f"{_LABEL[o]} (tuning ensemble)")
    if o != "margin" and ys and min(ys) > 0:
        ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title(f"{res['scenario']}: optimisation history")
    return _save(fig, Path(path))


def plot_pareto(res: dict[str, Any], path: str | Path) -> Path:
    """Two objectives: every complete trial, the Pareto front, the held-out values of the
    verified front points and the baseline (tuning and held-out)."""
    import matplotlib.pyplot as plt

    st = res["settings"]
    (o1, o2) = st["objectives"]
    k1, k2 = OBJECTIVES[o1][1], OBJECTIVES[o2][1]
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    done = [t for t in res["trials"] if t["values"] is not None]
    ax.plot([t["values"][0] for t in done], [t["values"][1] for t in done], "o", ms=3,
            color="0.65", label="trial")
    front = sorted(res["pareto"], key=lambda r: r["values"][0])
    ax.plot([r["values"][0] for r in front], [r["values"][1] for r in front], "o-", ms=5,
            color="C0", label="Pareto front (tuning)")
    ver = [r for r in front if "held_out" in r and r["held_out"].get(k1) is not None
           and r["held_out"].get(k2) is not None]
    if ver:
        ax.plot([r["held_out"][k1] for r in ver], [r["held_out"][k2] for r in ver], "s",
                mfc="none", color="C0", label="verified, held-out")
    base = res["baseline"]
    for ens, mk, lab in (("tuning", "*", "baseline (tuning)"), ("held_out", "P",
                                                                 "baseline (held-out)")):
        v = base.get(ens, {})
        if v.get(k1) is not None and v.get(k2) is not None:
            ax.plot([v[k1]], [v[k2]], mk, ms=12, color="C3", label=lab)
    ax.set_xlabel(_LABEL[o1])
    ax.set_ylabel(_LABEL[o2])
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title(f"{res['scenario']}: Pareto front")
    return _save(fig, Path(path))


def tuned_problem(problem: Problem, res: dict[str, Any]) -> Problem:
    """``problem`` with the best gains, named ``NAME-tuned``."""
    best = res["best"]
    objs = ", ".join(f"{o} {_num(v)}" for o, v in zip(res["settings"]["objectives"],
                                                       best["values"]))
    text = (f"{problem.description.rstrip()}\n\nGains tuned by sidt tune (trial {best['slot']}; "
            f"tuning ensemble: {objs}).").lstrip()
    return problem.with_(name=f"{problem.name}-tuned", description=text, **best["gains"])


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_toml(tables: dict[str, Any]) -> str:
    """A scenario's tables (:meth:`sidt.Problem.to_dict`) as TOML text."""
    top = [f"{k} = {_toml_value(v)}" for k, v in tables.items() if not isinstance(v, dict)]
    out = top[:]
    for k, v in tables.items():
        if isinstance(v, dict):
            out += ["", f"[{k}]", *(f"{kk} = {_toml_value(vv)}" for kk, vv in v.items())]
    return "\n".join(out) + "\n"

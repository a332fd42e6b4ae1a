"""Reading a sweep store: the runs table (pandas), aggregates, d_bar(r), ultimate bound vs
delay, and figures (matplotlib, Agg backend).

* **aggregates** group the runs by every swept axis except ``history`` (the ensemble is
  what is aggregated over): counts per status, the fraction that converged practically, and
  max / median of the final-window metrics;
* **d_bar** per radius (and per combination of the other swept axes): the largest swept
  delay ``d`` such that every run with ``d' <= d`` at that radius converged by the verdict
  (:func:`sidt.analysis.verdict`; tolerances adjustable here, default
  :class:`sidt.analysis.Tolerances`).  ``None`` when the smallest delay already fails;
* **ultimate bound vs d**: max and median over the histories of ``ultimate_bound`` among
  the runs that reached ``t_end`` (diverged runs have no bound; they are counted).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import Tolerances
from ..errors import ConfigError
from .store import PARAM_COLUMNS, read_meta, read_runs

__all__ = ["Report", "load_report", "aggregates", "d_bar_table", "bound_table",
           "plot_heatmap", "plot_d_bar", "plot_bound", "NUMERIC_METRICS"]

NUMERIC_METRICS = ("converged", "success", "diverged", "consensus_error", "final_spread",
                   "optimality_gap", "ultimate_bound", "cost_gap", "t_fail", "wall_time",
                   "final_mean", "phi_star")
AGGS = ("mean", "max", "min", "median")


@dataclass
class Report:
    """A loaded store: ``meta`` (dict), ``runs`` (DataFrame), ``axes`` (swept axis names)."""

    path: Path
    meta: dict
    runs: Any
    tol: Tolerances

    @property
    def axes(self) -> list[str]:
        return list(self.meta.get("axes", []))

    @property
    def group_axes(self) -> list[str]:
        """Swept axes the aggregates are indexed by (all but history)."""
        return [a for a in self.axes if a != "history"]


def load_report(path: str | Path, tol: Tolerances = Tolerances()) -> Report:
    """Read a store; recompute the verdict with ``tol`` from the stored metrics."""
    meta = read_meta(path)
    df = read_runs(path)
    if len(df):
        ok = df["status"] == "success"
        ce = df["consensus_error"].astype(float)
        gap = df["optimality_gap"].astype(float)
        ub = df["ultimate_bound"].astype(float)
        df["converged"] = (ok & (ce <= tol.consensus) & (gap <= tol.optimality)
                           & (ub <= tol.ultimate)).astype(int)
        df["success"] = ok.astype(int)
        df["diverged"] = (df["status"] == "diverged").astype(int)
        for col in ("final_mean", "x_star"):
            if df[col].dtype == object:   # vectors (m > 1) stored as JSON text
                df[col] = df[col].map(lambda v: json.loads(v) if isinstance(v, str) else v)
    return Report(Path(path), meta, df, tol)


def _groupby(df, keys):
    return df.groupby(keys, sort=True, dropna=False) if keys else [((), df)]


def _key_dict(keys, vals) -> dict:
    if not isinstance(vals, tuple):
        vals = (vals,)
    return {k: _py(v) for k, v in zip(keys, vals)}


def _py(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(v) else float(v)
    return v


def aggregates(rep: Report) -> list[dict]:
    """One record per combination of the swept axes except history."""
    df, keys = rep.runs, rep.group_axes
    out = []
    if not len(df):
        return out
    for vals, g in _groupby(df, keys):
        rec = _key_dict(keys, vals)
        rec.update(runs=int(len(g)), success=int(g["success"].sum()),
                   diverged=int(g["diverged"].sum()),
                   singular_gain=int((g["status"] == "singular_gain").sum()),
                   converged=float(g["converged"].mean()))
        for m in ("ultimate_bound", "consensus_error", "optimality_gap", "final_spread"):
            col = g[m].astype(float)
            rec[f"{m}_max"] = _py(col.max()) if col.notna().any() else None
            rec[f"{m}_median"] = _py(col.median()) if col.notna().any() else None
        out.append(rec)
    return out


def d_bar_table(rep: Report) -> list[dict]:
    """d_bar per combination of the swept axes other than delay and history."""
    if "delay" not in rep.axes or not len(rep.runs):
        return []
    keys = [a for a in rep.group_axes if a != "delay"]
    out = []
    for vals, g in _groupby(rep.runs, keys):
        rec = _key_dict(keys, vals)
        per_d = g.groupby("delay")["converged"].agg(["all", "size"]).sort_index()
        dbar, first_fail = None, None
        for d, row in per_d.iterrows():
            if bool(row["all"]):
                dbar = float(d)
            else:
                first_fail = float(d)
                break
        failing = None
        if first_fail is not None:
            bad = g[(g["delay"] == first_fail) & (g["converged"] == 0)].sort_values("idx")
            r0 = bad.iloc[0]
            failing = {"history": _py(r0["history"]), "history_label": r0["history_label"],
                       "status": r0["status"], "verdict": r0["verdict"]
                       if r0["status"] != "success" else _reason(r0, rep.tol)}
        rec.update(d_bar=dbar,
                   first_failing_delay=first_fail, delays=int(len(per_d)),
                   runs=int(len(g)), failing_run=failing)
        out.append(rec)
    return out


def _reason(row, tol: Tolerances) -> str:
    parts = []
    if row["consensus_error"] > tol.consensus:
        parts.append(f"consensus error {row['consensus_error']:.3g} > {tol.consensus:g}")
    if row["optimality_gap"] > tol.optimality:
        parts.append(f"optimality gap {row['optimality_gap']:.3g} > {tol.optimality:g}")
    if row["ultimate_bound"] > tol.ultimate:
        parts.append(f"ultimate bound {row['ultimate_bound']:.3g} > {tol.ultimate:g}")
    return "; ".join(parts) or "converged practically"


def bound_table(rep: Report) -> list[dict]:
    """Ultimate bound against the delay (max / median over histories of successful runs)."""
    if "delay" not in rep.axes or not len(rep.runs):
        return []
    keys = [a for a in rep.group_axes if a != "delay"] + ["delay"]
    out = []
    for vals, g in _groupby(rep.runs, keys):
        rec = _key_dict(keys, vals)
        ub = g.loc[g["status"] == "success", "ultimate_bound"].astype(float)
        rec.update(runs=int(len(g)), success=int(len(ub)), diverged=int(g["diverged"].sum()),
                   ultimate_bound_max=_py(ub.max()) if len(ub) else None,
                   ultimate_bound_median=_py(ub.median()) if len(ub) else None)
        out.append(rec)
    return out


# ---------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def metrics_of(rep: Report) -> list[str]:
    """Numeric metrics of the stored runs (what --heatmap accepts)."""
    import pandas as pd

    df = rep.runs
    skip = set(PARAM_COLUMNS) | set(_model_columns(df)) | {"idx", "completed_at"}
    found = [c for c in df.columns if c not in skip and pd.api.types.is_numeric_dtype(df[c])]
    return found or list(NUMERIC_METRICS)


def _model_columns(df) -> list[str]:
    """The stored expression-model parameters (``costs.c``, ``plant.a``)."""
    from .spec import is_model_param

    return [c for c in df.columns if is_model_param(c)]


def _check_metric(rep: Report, metric: str) -> None:
    valid = metrics_of(rep)
    if metric not in valid:
        raise ConfigError(f"unknown metric '{metric}' for --heatmap; valid: {', '.join(valid)}")


def plot_heatmap(rep: Report, metric: str, x: str, y: str, path: Path, agg: str = "mean") -> Path:
    """Heatmap of ``agg(metric)`` over the axes ``x`` (columns) and ``y`` (rows)."""
    _check_metric(rep, metric)
    valid = [c for c in (*PARAM_COLUMNS, *_model_columns(rep.runs))
             if c in rep.runs.columns and rep.runs[c].nunique() > 1]
    for a in (x, y):
        if a not in valid:
            raise ConfigError(f"--heatmap axis '{a}' does not vary in this sweep; valid: "
                              f"{', '.join(valid) or 'none'}")
    if x == y:
        raise ConfigError("--heatmap needs two different axes")
    if agg not in AGGS:
        raise ConfigError(f"--agg must be one of {', '.join(AGGS)}")
    df = rep.runs.copy()
    df[metric] = df[metric].astype(float)
    table = df.pivot_table(index=y, columns=x, values=metric, aggfunc=agg, dropna=False)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(1.2 + 0.45 * max(4, table.shape[1]),
                                    1.2 + 0.4 * max(4, table.shape[0])))
    data = np.ma.masked_invalid(table.to_numpy(dtype=float))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")
    finite = data.compressed()
    top = float(finite.max()) if finite.size else 1.0
    # the colour scale starts at 0 (a metric's size, not its spread, is what a reader sees)
    im = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap, vmin=min(0.0, top),
                   vmax=max(top, 0.0) or 1.0)
    ax.set_xticks(range(table.shape[1]), [f"{v:.4g}" if isinstance(v, float) else str(v)
                                          for v in table.columns], rotation=60, fontsize=7)
    ax.set_yticks(range(table.shape[0]), [f"{v:.4g}" if isinstance(v, float) else str(v)
                                          for v in table.index], fontsize=7)
    if data.size <= 400:
        for (i, j), v in np.ndenumerate(table.to_numpy(dtype=float)):
            if math.isfinite(v):
                ax.text(j, i, f"{v:.2g}", ha="center", va="center", fontsize=6, color="w")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{agg} {metric} ({rep.meta.get('name')})", fontsize=9)
    fig.colorbar(im, ax=ax, label=f"{agg} {metric}")
    return _save(plt, fig, path)


def _save(plt, fig, path: Path) -> Path:
    """Lay out, write ``path`` (PNG, 120 dpi) and the same figure as SVG next to it (for
    papers), close; return ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    fig.savefig(Path(path).with_suffix(".svg"))
    plt.close(fig)
    return path


def plot_d_bar(rep: Report, rows: list[dict], path: Path) -> Path | None:
    """d_bar against the radius (one line per combination of the other axes)."""
    if not rows or "radius" not in rep.axes:
        return None
    plt = _plt()
    others = [k for k in rep.group_axes if k not in ("delay", "radius")]
    fig, ax = plt.subplots(figsize=(5, 3.6))
    series: dict = {}
    for r in rows:
        series.setdefault(tuple(r[k] for k in others), []).append(r)
    dmin, dmax = float(rep.runs["delay"].min()), float(rep.runs["delay"].max())
    for lab, rs in series.items():
        rs = sorted(rs, key=lambda r: r["radius"])
        rad = [r["radius"] for r in rs]
        dv = [r["d_bar"] if r["d_bar"] is not None else np.nan for r in rs]
        label = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                          for k, v in zip(others, lab)) or r"$\bar d(r)$"
        line, = ax.plot(rad, dv, "o-", label=label)
        ff = [r["first_failing_delay"] if r["first_failing_delay"] is not None else np.nan
              for r in rs]
        ax.plot(rad, ff, "x", color=line.get_color(), ms=5,
                label="first failing delay" if len(series) == 1 else None)
        for r in rs:
            if r["first_failing_delay"] is None and r["d_bar"] is not None:
                ax.annotate("no failure", (r["radius"], r["d_bar"]), fontsize=6,
                            textcoords="offset points", xytext=(2, 4))
    radii = sorted({r["radius"] for r in rows})
    if min(radii) > 0 and max(radii) / min(radii) > 4:
        ax.set_xscale("log")
    ax.set_xticks(radii, [f"{v:g}" for v in radii])
    ax.minorticks_off()
    ax.set_ylim(0, dmax * 1.08)
    ax.set_xlabel("radius r of the initial ball")
    ax.set_ylabel(r"$\bar d(r)$ (all $d' \leq d$ converged)")
    ax.set_title(f"empirical delay margin ({rep.meta.get('name')}; swept d in "
                 f"[{dmin:g}, {dmax:g}])", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


def plot_bound(rep: Report, rows: list[dict], path: Path) -> Path | None:
    """Ultimate bound (max and median over histories) against the delay."""
    if not rows:
        return None
    plt = _plt()
    others = [k for k in rep.group_axes if k != "delay"]
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    series: dict = {}
    for r in rows:
        series.setdefault(tuple(r[k] for k in others), []).append(r)
    for lab, rs in series.items():
        rs = sorted(rs, key=lambda r: r["delay"])
        d = [r["delay"] for r in rs]
        mx = [np.nan if r["ultimate_bound_max"] is None else r["ultimate_bound_max"] for r in rs]
        md = [np.nan if r["ultimate_bound_median"] is None else r["ultimate_bound_median"] for r in rs]
        label = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                          for k, v in zip(others, lab)) or "all runs"
        line, = ax.plot(d, mx, "o-", ms=3, label=f"{label} (max)")
        ax.plot(d, md, "--", color=line.get_color(), lw=0.8)
    ax.axhline(rep.tol.ultimate, color="k", lw=0.6, ls=":", label=f"tolerance {rep.tol.ultimate:g}")
    ax.set_yscale("log")
    ax.set_xlabel("delay d")
    ax.set_ylabel("ultimate bound (max; median dashed)")
    ax.set_title(f"ultimate bound vs delay ({rep.meta.get('name')})", fontsize=9)
    ax.legend(fontsize=6)
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)

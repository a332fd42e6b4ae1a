"""Figures (matplotlib, Agg backend): the paper's Figs. 2-5 and trajectory plots."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .results import Result  # noqa: E402

__all__ = ["plot_states", "plot_costs", "plot_result"]


def _rows(rows: int, cols: int):
    """A rows x cols grid of axes (one column per run)."""
    return plt.subplots(rows, cols, figsize=(3.6 * cols, 2.6 * rows), squeeze=False)


def _save(fig, path: str | Path, title: str = "") -> Path:
    """Title, lay out, write (PNG at 120 dpi, plus the same figure as SVG next to it, for
    papers) and close ``fig``; return the PNG's path."""
    path = Path(path)
    if path.is_dir() or not path.parent.is_dir():
        plt.close(fig)
        from .errors import ConfigError

        raise ConfigError(f"figure path {str(path)!r} " + ("is a directory" if path.is_dir() else
                          "is in a folder that does not exist"))
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    fig.savefig(path.with_suffix(".svg"), bbox_inches="tight")
    plt.close(fig)
    return path


def _title(r: Result) -> str:
    return f"d = {r.problem.delay:g}" + ("" if r.success else f" ({r.status.value})")


def plot_states(results: Sequence[Result], path: str | Path, title: str = "") -> Path:
    """x_i(t) (top row), the consensus errors e_{x_i}(t) = x_i(t) - mean_j x_j(t) (middle
    row) and x_i(t) over the final window, where the metrics are taken (bottom row: the
    zoom shows the chattering amplitude the metrics report); one column per result (the
    paper's Figs. 2 and 4); component 0 for m > 1.  Time in seconds."""
    fig, axes = _rows(3, len(results))
    for c, r in enumerate(results):
        x = r.states[:, :, 0]
        e = r.consensus_errors()[:, :, 0]
        t0 = r.times[-1] - r.problem.final_window if r.problem is not None else r.times[0]
        win = r.times >= t0 - 1e-12
        for i in range(x.shape[1]):
            line, = axes[0, c].plot(r.times, x[:, i], lw=0.8, label=f"$x_{{{i + 1}}}$")
            axes[1, c].plot(r.times, e[:, i], lw=0.8, color=line.get_color())
            axes[2, c].plot(r.times[win], x[win, i], lw=0.8, color=line.get_color())
        xs = r.metrics["x_star"][0]
        for row in (0, 2):
            axes[row, c].axhline(xs, color="k", ls="--", lw=0.7,
                                 label=f"$x^*$ = {xs:.4g}" if row == 0 else None)
        axes[0, c].set_title(_title(r))
        axes[2, c].set_title(f"final window [{t0:.4g}, {r.times[-1]:.4g}] s", fontsize=8)
        for row in range(3):
            axes[row, c].set_xlabel("t (s)")
            axes[row, c].grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("$x_i(t)$")
    axes[1, 0].set_ylabel(r"$e_{x_i}(t) = x_i - \bar{x}$")
    axes[2, 0].set_ylabel("$x_i(t)$, final window")
    axes[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return _save(fig, path, title)


def plot_costs(results: Sequence[Result], path: str | Path, title: str = "") -> Path:
    """phi_i(x_i(t)) (top) and Phi(x(t)) with Phi* (bottom), one column per result
    (the paper's Figs. 3 and 5)."""
    fig, axes = _rows(2, len(results))
    for c, r in enumerate(results):
        loc = r.local_costs()
        for i in range(loc.shape[1]):
            axes[0, c].plot(r.times, loc[:, i], lw=0.8, label=f"$\\phi_{i + 1}$")
        axes[1, c].plot(r.times, loc.sum(axis=1), lw=0.9, label="$\\Phi(x)$")
        axes[1, c].axhline(r.metrics["phi_star"], color="k", ls="--", lw=0.7, label="$\\Phi^*$")
        axes[0, c].set_title(_title(r))
        axes[1, c].set_xlabel("t (s)")
    axes[0, 0].set_ylabel("$\\phi_i(x_i(t))$")
    axes[1, 0].set_ylabel("$\\Phi(x(t))$")
    axes[0, -1].legend(fontsize=7, loc="upper right")
    axes[1, -1].legend(fontsize=7, loc="upper right")
    return _save(fig, path, title)


def plot_result(result: Result, path: str | Path) -> Path:
    """States and consensus errors of one run."""
    return plot_states([result], path, title=result.config["name"])


def plot_margins(rows_by_scenario: dict, path: str | Path, tol: dict | None = None) -> Path:
    """Empirical delay margin d_bar(r) against r (log x axis, linear y axis from 0), one
    line per scenario; the bracket (margin, first failure) is drawn as an error bar, and the
    title names the verdict's tolerances ``tol`` (consensus, optimality, ultimate)."""
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    drawn = False
    for name, rows in rows_by_scenario.items():
        r = np.array([row["radius"] for row in rows if row["margin"]])
        d = np.array([row["margin"] for row in rows if row["margin"]])
        hi = np.array([row["bracket"][1] if row["bracket"][1] is not None else row["margin"]
                       for row in rows if row["margin"]])
        if r.size:
            ax.errorbar(r, d, yerr=[np.zeros_like(d), hi - d], marker="o", capsize=3, label=name)
            drawn = True
        none = [row["radius"] for row in rows if not row["margin"]]
        if none:
            ax.plot(none, np.zeros(len(none)), "x", color="r", clip_on=False,
                    label=f"{name}: no margin (fails at the smallest delay)")
            drawn = True
    radii = sorted({row["radius"] for rows in rows_by_scenario.values() for row in rows})
    ax.set_xscale("log")
    if radii:
        ax.set_xticks(radii, [f"{v:g}" for v in radii])
        ax.minorticks_off()
    ax.set_ylim(bottom=0)
    ax.set_xlabel("initial radius r")
    ax.set_ylabel(r"empirical delay margin $\bar d(r)$ (s)")
    ax.grid(True, which="both", alpha=0.3)
    if drawn:
        ax.legend(fontsize=7, loc="best")
    else:
        ax.text(0.5, 0.5, "no radius has a margin > 0", ha="center", va="center",
                transform=ax.transAxes)
    title = r"delay margin $\bar d(r)$"
    if tol:
        title += (f"\npractical convergence: consensus error <= {tol['consensus']:g}, "
                  f"gap <= {tol['optimality']:g}, bound <= {tol['ultimate']:g}")
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def plot_bounds(rows: list, path: str | Path, title: str = "") -> Path:
    """Final-window residuals (spread, consensus error, optimality gap, ultimate bound)
    against the delay, one line style per sigma."""
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    keys = ("final_spread", "consensus_error", "optimality_gap", "ultimate_bound")
    sigmas = sorted({r["sigma"] for r in rows})
    for ax, key in zip(axes, keys):
        for s in sigmas:
            sel = [r for r in rows if r["sigma"] == s and r[key] is not None]
            label = f"{sel[0]['switch']}" + (f", sigma={s:g}" if sel and sel[0]["switch"] == "sat" else "") \
                if sel else f"sigma={s:g}"
            ax.plot([r["delay"] for r in sel], [r[key] for r in sel], marker="o", ms=3, label=label)
        ax.set_ylim(bottom=0)
        bad = [r["delay"] for r in rows if r["status"] != "success"]
        for d in bad:
            ax.axvline(d, color="r", lw=0.6, alpha=0.5)
        ax.set_xlabel("delay d (s)")
        ax.set_title(key.replace("_", " "))
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    return _save(fig, path, title)


def plot_compare(rows: list, metric: str, path: str | Path, title: str = "") -> Path:
    """One metric of a controller comparison against the delay: one colour per controller,
    solid for constant delays and dashed for the time-varying d(t) variants; the legend sits
    outside the axes so it covers no curve."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    plotted = False
    colours = plt.get_cmap("tab10").colors
    for k, name in enumerate(dict.fromkeys(r["controller"] for r in rows)):
        colour = colours[k % len(colours)]
        for kind, style in (("constant", "-"), ("periodic", "--")):
            sel = [r for r in rows if r["controller"] == name and r[metric] is not None
                   and r.get("delay_kind", "constant") == kind]
            if sel:
                plotted = True
                ax.plot([r["delay"] for r in sel], [r[metric] for r in sel], style, marker="o",
                        ms=4, color=colour,
                        label=name + ("" if kind == "constant" else " (d(t) periodic)"))
        for r in rows:
            if r["controller"] == name and r["status"] not in ("success", "not applicable"):
                ax.axvline(r["delay"], color="r", lw=0.5, alpha=0.4)
    ax.set_xlabel("delay d (s)")
    ax.set_ylabel(metric.replace("_", " ") + (" (s)" if metric == "band_time" else ""))
    ax.grid(True, which="both", alpha=0.3)
    if plotted:
        if metric != "band_time":
            ax.set_yscale("log")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    else:  # every run failed or has no value of this metric: say so instead of a blank plot
        ax.text(0.5, 0.5, f"no run has a value of {metric.replace('_', ' ')}", ha="center",
                va="center", transform=ax.transAxes)
    if title:
        ax.set_title(title)
    return _save(fig, path)

"""Simulation results: status, decimated trajectory, final-window metrics, exports."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

__all__ = ["Status", "Result", "batch_to_xarray"]


class Status(str, Enum):
    """Outcome of a run."""

    SUCCESS = "success"
    DIVERGED = "diverged"
    SINGULAR_GAIN = "singular_gain"


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [_jsonable(x) for x in v.tolist()]
    if isinstance(v, (np.floating, float)):
        return None if not np.isfinite(v) else float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, Enum):
        return v.value
    return v


@dataclass(frozen=True, eq=False)
class Result:
    """What :func:`sidt.simulate` returns.

    Attributes
    ----------
    times : ndarray (S,)
        Saved times (up to the last finite state for a diverged run).
    states : ndarray (S, n, m)
        Saved states ``x_i(t)``.
    status : Status
        ``success``, ``diverged`` or ``singular_gain``.
    message : str
        Human-readable outcome.
    t_fail : float or None
        Time at which the run stopped early (``None`` on success).
    last_state, last_time
        The last finite state reached and its time.
    config : dict
        ``problem.to_dict()`` plus the solver options actually used.
    metrics : dict
        Final-window metrics (``None`` values when the window was not reached).
    problem : Problem
        The problem that was run.
    wall_time : float
        Seconds the compiled kernel ran (this run's share of its call: a batch's time
        divided by its size), without compiling it.
    compile_time : float
        Seconds spent compiling the kernel, or loading it from numba's disk cache, before
        the run (this run's share, as for ``wall_time``; 0.0 when the process already had
        it).  ``wall_time + compile_time`` is the time spent in the kernel call.
    """

    times: np.ndarray
    states: np.ndarray
    status: Status
    message: str
    t_fail: float | None
    last_state: np.ndarray
    last_time: float
    config: dict
    metrics: dict
    problem: Any = field(repr=False, default=None)
    wall_time: float = 0.0
    compile_time: float = 0.0

    @property
    def success(self) -> bool:
        """True if the run reached ``t_end``."""
        return self.status is Status.SUCCESS

    def summary(self) -> dict[str, Any]:
        """All metrics as a flat, JSON-serialisable dict.

        Keys: ``scenario, status, message, t_end, delay, dt, method, switch, sigma,
        history_input, x_star, phi_star, final_mean, consensus_error, final_spread,
        optimality_gap, ultimate_bound, cost_gap, final_window, window_start, converged,
        verdict, t_fail, wall_time``.  Vectors (``x_star``, ``final_mean``) are lists of length m.
        Definitions, over the final window ``[t_end - final_window, t_end]`` sampled at every
        integration step:

        * ``final_mean`` — time average of the node mean (the consensus value reached);
        * ``consensus_error`` — max over the window of ``max_i ||x_i - mean||``;
        * ``final_spread`` — max over nodes and components of (max - min) over the window
          (the chattering amplitude);
        * ``optimality_gap`` — ``||final_mean - x*||``;
        * ``ultimate_bound`` — max over the window of ``max_i ||x_i - x*||``;
        * ``cost_gap`` — time average of ``Phi(x) - Phi*``;
        * ``control_effort`` — ``int_0^T sum_i ||u_i(t)||^2 dt`` of the applied inputs
          (integrated with the method's weights; up to the stop for a diverged run);
        * ``converged`` and ``verdict`` — the practical-convergence verdict with the default
          :class:`sidt.analysis.Tolerances` (consensus error <= 0.5, optimality gap <= 0.05,
          ultimate bound <= 1) and, when it fails, which test failed.  ``status`` =
          ``success`` means only that the run reached ``t_end``.
        """
        from .analysis.verdict import verdict

        cfg = self.config
        judged = verdict(self)
        sim = cfg["simulation"]
        out = {
            "scenario": cfg["name"],
            "status": self.status.value,
            "message": self.message,
            "t_end": sim["t_end"],
            "delay": self.problem.delay if self.problem is not None else cfg["delay"].get("value"),
            "delay_model": cfg["delay"] if "kind" in cfg["delay"] else None,
            "dt": sim["dt"],
            "method": sim["method"],
            "switch": cfg["controller"].get("switch"),
            "sigma": cfg["controller"].get("sigma"),
            "history_input": cfg["history"]["input"],
            **self.metrics,
            "converged": judged.converged,
            "verdict": judged.reason,
            "t_fail": self.t_fail,
            "wall_time": self.wall_time,
        }
        return _jsonable(out)

    def to_json(self) -> str:
        """The summary as one JSON object."""
        return json.dumps(self.summary())

    def to_xarray(self):
        """The trajectory as an ``xarray.Dataset`` with variable ``x`` on (time, node, dim).

        ``attrs`` hold ``status``, ``message``, ``config`` (JSON) and ``summary`` (JSON).
        """
        import xarray as xr

        n, m = self.states.shape[1:]
        ds = xr.Dataset(
            {"x": (("time", "node", "dim"), self.states)},
            coords={"time": self.times, "node": np.arange(n), "dim": np.arange(m)},
        )
        ds["x"].attrs["long_name"] = "node states x_i(t)"
        ds.attrs.update(
            status=self.status.value,
            message=self.message,
            config=json.dumps(_jsonable(self.config)),
            summary=json.dumps(self.summary()),
        )
        return ds

    def to_netcdf(self, path: str) -> None:
        """Write :meth:`to_xarray` to a netCDF file (h5netcdf engine)."""
        from pathlib import Path

        from .errors import ConfigError

        p = Path(path)
        if p.is_dir() or not p.parent.is_dir():
            raise ConfigError(f"to_netcdf: {str(p)!r} " + ("is a directory; give a file name"
                              if p.is_dir() else "is in a folder that does not exist"))
        self.to_xarray().to_netcdf(path, engine="h5netcdf")

    # ------------------------------------------------------------------ conveniences
    def mean(self) -> np.ndarray:
        """Node mean over time, shape (S, m)."""
        return self.states.mean(axis=1)

    def consensus_errors(self) -> np.ndarray:
        """``e_xi(t) = x_i(t) - mean(t)``, shape (S, n, m) (the paper's Figs. 2b/4b)."""
        return self.states - self.mean()[:, None, :]

    def local_costs(self) -> np.ndarray:
        """``phi_i(x_i(t))``, shape (S, n) (Figs. 3a/5a)."""
        costs = self.problem.costs
        return np.array([costs.values(x) for x in self.states])

    def global_cost(self) -> np.ndarray:
        """``Phi(x(t))``, shape (S,) (Figs. 3b/5b)."""
        return self.local_costs().sum(axis=1)


def batch_to_xarray(results: "list[Result]"):
    """Stack the results of one :func:`sidt.simulate_batch` call into an ``xarray.Dataset``
    with variable ``x`` on ``(time, run, node, dim)``.

    Members that stopped early (``diverged``) hold NaN after their last finite sample —
    never silently: the per-run variables ``status``, ``t_fail`` and ``last_time`` say so.
    All members must share the save times (they do within one batch).
    """
    import xarray as xr

    if not results:
        raise ValueError("batch_to_xarray needs at least one result")
    longest = max(results, key=lambda r: r.times.size)
    times = longest.times
    n, m = longest.states.shape[1:]
    x = np.full((times.size, len(results), n, m), np.nan)
    for b, r in enumerate(results):
        k = r.times.size
        if k and not np.allclose(r.times[: min(k, times.size)], times[: min(k, times.size)]):
            # a diverged member's appended last state is off the save grid: keep grid points
            k = int(np.searchsorted(times, r.times[-1], side="right"))
        x[: min(k, times.size), b] = r.states[: min(k, times.size)]
    ds = xr.Dataset(
        {
            "x": (("time", "run", "node", "dim"), x),
            "status": (("run",), np.array([r.status.value for r in results])),
            "t_fail": (("run",), np.array([np.nan if r.t_fail is None else r.t_fail for r in results])),
            "last_time": (("run",), np.array([r.last_time for r in results])),
        },
        coords={"time": times, "run": np.arange(len(results)), "node": np.arange(n),
                "dim": np.arange(m)},
    )
    ds.attrs["summaries"] = json.dumps([r.summary() for r in results])
    return ds

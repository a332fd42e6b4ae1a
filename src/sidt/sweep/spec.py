"""Sweep files (TOML) -> a validated, fully expanded plan of runs.

Format (see ``docs/sweeps.md``)::

    [sweep]
    name = "delay-radius"           # default: the file's stem
    scenario = "paper-convex"       # required: built-in name, or a scenario .toml (relative
                                    # paths are relative to the sweep file)
    seed = 0                        # default seed of random axes and ball histories
    combine = "cross"               # how the [axes] combine: "cross" (default) or "zip"
    trajectory_every = 0.5          # optional: also store x(t) every 0.5 time units

    [base]                          # fixed overrides for every run
    t_end = 60.0
    final_window = 10.0

    [axes]                          # each key one axis (an override, or radius)
    delay = {start = 0.02, stop = 0.4, num = 20}      # linear range (inclusive)
    radius = [0.5, 1, 2, 5, 10]                        # explicit list
    history = {count = 50, seed = 0}                   # histories 0..49 of ball_histories

    [[zip]]                         # axes that vary together (equal lengths); the group is
    k0 = [0.05, 0.1]                # crossed with the [axes] and with other groups
    eps = [11.0, 22.0]

A parameter of an expression plant or cost is an axis (or a [base] entry) under its quoted
dotted name, ``"costs.c" = [1.0, 1.5]`` or ``"plant.a" = {start = 0.5, stop = 2, num = 4}``:
a number for every node, or a list with one number per node.

Every run is described by its *resolved* parameters (all overridable fields, swept or not)
and keyed by a hash of those, of the scenario's content and of the sidt version
(:func:`run_key`); the key does not depend on how a value was written, on the order of the
axes, or on anything about execution.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .axes import (BATCH_FIELDS, MAX_RUNS, Axis, axis_names, batch_group, check_keys,
                   choice_fields, float_fields, gain_fields, integer, is_model_param,
                   model_keys, number, overrides, parse_axis, scalar_value)

__all__ = ["Axis", "Run", "SweepPlan", "load_sweep", "parse_sweep", "run_key", "overrides",
           "float_fields", "choice_fields", "axis_names", "gain_fields", "BATCH_FIELDS",
           "batch_group", "is_model_param"]

_TOP = ("sweep", "base", "axes", "zip")
_SWEEP_KEYS = ("name", "scenario", "seed", "combine", "trajectory_every")


@dataclass(frozen=True)
class Run:
    """One run of a sweep: position in the plan, swept values, resolved parameters, key."""

    idx: int
    axes: dict
    params: dict
    key: str


@dataclass
class SweepPlan:
    """A parsed, validated and expanded sweep."""

    name: str
    path: str | None
    text: str
    scenario_ref: str
    scenario_name: str
    scenario_text: str
    scenario_digest: str
    seed: int
    base: dict
    factors: list                       # list of lists of Axis (len 1 = crossed axis)
    trajectory_every: float | None
    runs: list = field(default_factory=list)
    sidt_version: str = ""
    x_star: list | None = None
    n: int = 0
    dim: int = 0

    @property
    def axes(self) -> list[Axis]:
        return [a for f in self.factors for a in f]

    @property
    def axis_names(self) -> list[str]:
        return [a.name for a in self.axes]

    @property
    def sweep_id(self) -> str:
        """Identity of the sweep: a hash of its run keys (in plan order) and store options."""
        h = hashlib.sha256()
        h.update(json.dumps({"trajectory_every": self.trajectory_every}).encode())
        for r in self.runs:
            h.update(r.key.encode())
        return h.hexdigest()[:32]

    def shape(self) -> str:
        parts = []
        for f in self.factors:
            if len(f) == 1:
                parts.append(f"{len(f[0])} {f[0].name}")
            else:
                parts.append(f"{len(f[0])} ({' = '.join(a.name for a in f)}, zipped)")
        return " x ".join(parts)

    def spec(self) -> dict:
        """What a worker needs besides the runs (small, picklable, JSON-able)."""
        return {"scenario_text": self.scenario_text, "scenario_name": self.scenario_name,
                "scenario_digest": self.scenario_digest, "trajectory_every": self.trajectory_every,
                "sidt_version": self.sidt_version}


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_key(scenario_digest: str, params: dict, version: str) -> str:
    """The stable key of a run: sha256 of its canonical resolved parameters, the scenario's
    content digest and the sidt version (32 hex digits)."""
    blob = _canonical({"scenario": scenario_digest, "params": params, "sidt": version})
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def _resolved_base(problem) -> dict:
    """The overridable fields of a Problem, as plain JSON values."""
    c, s = problem.controller, problem.solver
    out = {
        "delay": float(problem.delay), "t_end": float(problem.t_end),
        "final_window": float(problem.final_window), "history_input": problem.history_input,
        "method": s.method, "dt": float(s.dt), "save_dt": float(s.save_dt),
        "blowup": float(s.blowup),
    }
    if s.method == "bs23":  # (the tolerances only where they are read: the keys of fixed-step
        # runs do not change with them)
        out.update(rtol=float(s.rtol), atol=float(s.atol))
    for k in gain_fields():
        if hasattr(c, k):
            v = getattr(c, k)
            out[k] = v if isinstance(v, str) else float(v)
    return out


def _load_scenario(ref: str, sweep_dir: Path | None):
    from .. import scenarios
    from ..config import read_text

    s = str(ref)
    if s.endswith(".toml") or "/" in s or (sweep_dir and (sweep_dir / s).is_file()):
        p = Path(s)
        if not p.is_absolute() and sweep_dir is not None:
            p = sweep_dir / p
        if not p.exists():
            raise ConfigError(f"[sweep] scenario file {str(p)!r} does not exist; give a built-in "
                              f"name ({', '.join(scenarios.available())}) or a path")
        text, stem = read_text(p, "[sweep] scenario file"), p.stem
    else:
        text, stem = scenarios.path_of(s).read_text(), s
    problem = problem_from_text(text, stem)
    return problem, text, stem


def scenario_digest(text: str, stem: str) -> str:
    """Content hash of a scenario file: its parsed TOML (so comments and layout do not
    count), with the name defaulted to the file's stem as :func:`sidt.scenarios.load` does."""
    data = tomllib.loads(text)
    data.setdefault("name", stem)
    blob = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def problem_from_text(text: str, stem: str):
    """Build the base Problem from a scenario file's text (what workers do too)."""
    from ..config import problem_from_dict

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"scenario {stem}: invalid TOML ({exc})") from None
    data.setdefault("name", stem)
    return problem_from_dict(data)


def _sweep_table(data: dict, path: str | Path | None) -> dict:
    """The [sweep] table checked: scenario, seed, combine, trajectory_every and name."""
    check_keys(data, _TOP, "the sweep file (top level)")
    if "sweep" not in data:
        raise ConfigError("the sweep file needs a [sweep] table with scenario = \"NAME or PATH\"")
    sw = data["sweep"]
    check_keys(sw, _SWEEP_KEYS, "[sweep]")
    if "scenario" not in sw:
        raise ConfigError("[sweep] needs scenario = \"NAME or PATH\" (the base scenario)")
    if not isinstance(sw["scenario"], str):
        raise ConfigError("[sweep] scenario must be a string (built-in name or path)")
    combine = sw.get("combine", "cross")
    if combine not in ("cross", "zip"):
        raise ConfigError(f"[sweep] combine must be \"cross\" or \"zip\", got {combine!r}")
    traj = sw.get("trajectory_every")
    if traj is not None:
        traj = number(traj, "[sweep] trajectory_every")
        if traj < 0:
            raise ConfigError("[sweep] trajectory_every must be >= 0 (0: no trajectories)")
        traj = traj or None
    name = sw.get("name", Path(path).stem if path is not None else "sweep")
    if not isinstance(name, str) or not name:
        raise ConfigError("[sweep] name must be a non-empty string")
    return {"scenario": sw["scenario"], "seed": integer(sw.get("seed", 0), "[sweep] seed"),
            "combine": combine, "trajectory_every": traj, "name": name}


def _base_table(data: dict) -> dict[str, Any]:
    """The [base] overrides, each value checked."""
    base: dict[str, Any] = {}
    for k, v in model_keys(data.get("base", {}), axis_names(), "[base]").items():
        if k == "history" and isinstance(v, dict):
            raise ConfigError("[base] history must be an explicit history (array); a ball ensemble "
                              "{count = N, seed = S} is an axis: put it under [axes]")
        base[k] = scalar_value(k, v, f"[base] {k}")
    return base


def _equal_lengths(axes: list[Axis], where: str) -> None:
    lens = {a.name: len(a) for a in axes}
    if len(set(lens.values())) > 1:
        desc = ", ".join(f"{k}: {v}" for k, v in lens.items())
        raise ConfigError(f"{where} need equal lengths, got {desc}")


def _factors(data: dict, combine: str, seed: int) -> tuple[list, list[str]]:
    """The [axes] and [[zip]] groups as factors (lists of axes that vary together, crossed
    with each other) and where each factor was written."""
    axes_raw = model_keys(data.get("axes", {}), axis_names(), "[axes]")
    axes = [parse_axis(k, v, f"[axes] {k}", seed) for k, v in axes_raw.items()]
    zips_raw = data.get("zip", [])
    if isinstance(zips_raw, dict):
        zips_raw = [zips_raw]
    if not isinstance(zips_raw, list):
        raise ConfigError("zip groups are written [[zip]] (an array of tables)")
    groups = []
    for g, table in enumerate(zips_raw, start=1):
        table = model_keys(table, axis_names(), f"[[zip]] #{g}")
        if not table:
            raise ConfigError(f"[[zip]] #{g} is empty; give two or more axes of equal length")
        grp = [parse_axis(k, v, f"[[zip]] #{g} {k}", seed) for k, v in table.items()]
        _equal_lengths(grp, f"[[zip]] #{g}: zipped axes")
        groups.append(grp)
    zip_labels = [f"[[zip]] #{g}" for g in range(1, len(groups) + 1)]
    if combine == "zip" and axes:
        _equal_lengths(axes, "[sweep] combine = \"zip\": the [axes]")
        factors, labels = [axes] + groups, ["[axes]"] + zip_labels
    else:
        factors, labels = [[a] for a in axes] + groups, ["[axes]"] * len(axes) + zip_labels
    if not factors:
        raise ConfigError("the sweep has no axes; add at least one under [axes] "
                          "(e.g. delay = [0.01, 0.02])")
    total = math.prod(len(f[0]) for f in factors)
    if total > MAX_RUNS:   # before any run is built
        shape = " x ".join(str(len(f[0])) for f in factors)
        raise ConfigError(f"the sweep has {total:.3g} runs ({shape}); one sweep holds at most "
                          f"{MAX_RUNS:.0e}: split it into several sweep files or use fewer values")
    return factors, labels


def _history_axis(factors: list, labels: list[str], base: dict) -> Axis | None:
    """Check that no axis is given twice or also fixed in [base], and that ball histories
    and a radius come together; the history axis (or None)."""
    where: dict[str, str] = {}
    for f, place in zip(factors, labels):
        for a in f:
            if a.name in where:
                raise ConfigError(f"axis '{a.name}' is given twice ({where[a.name]} and {place}); "
                                  "give each axis once")
            where[a.name] = place
            if a.name in base:
                raise ConfigError(f"'{a.name}' is both fixed in [base] and swept in {place}; "
                                  "remove one of them")
    named = {a.name: a for f in factors for a in f}
    hist_axis = named.get("history")
    is_ball = hist_axis is not None and hist_axis.kind == "ball"
    has_radius = "radius" in named or "radius" in base
    if is_ball and not has_radius:
        raise ConfigError("history = {count/indices, seed} picks histories of the ball B_r(x*): "
                          "give radius too (an axis, e.g. radius = [0.5, 1, 2], or in [base])")
    if has_radius and not is_ball:
        raise ConfigError("radius only applies to ball histories: add the axis history = "
                          "{count = N, seed = S} (or remove radius)")
    radii = [base["radius"]] if "radius" in base else list(named["radius"].values) if has_radius else []
    for r in radii:
        if not r > 0:
            raise ConfigError(f"radius must be > 0, got {r:g}")
    return hist_axis


def _checked_base(scenario, base: dict, factors: list):
    """The scenario with the [base] overrides, each axis value tried on it."""
    fixed = {k: (np.asarray(v) if k == "history" else v) for k, v in base.items() if k != "radius"}
    try:
        p0 = scenario.with_(**fixed) if fixed else scenario
    except ConfigError as exc:
        raise ConfigError(f"[base]: {exc}") from None
    for a in [a for f in factors for a in f]:
        if a.name in ("radius",) or (a.name == "history" and a.kind == "ball"):
            continue
        for k, v in enumerate(a.values):
            try:
                p0.with_(**{a.name: np.asarray(v) if a.name == "history" else v})
            except ConfigError as exc:
                raise ConfigError(f"axis '{a.name}' value #{k} ({v!r}): {exc}") from None
    return p0


def _check_grid(idx: int, params: dict) -> None:
    """Whether t_end, final_window and the delay of run ``idx`` lie on its step grid."""
    from ..batch_setup import _steps, delay_steps

    try:
        _steps(params["t_end"], params["dt"], "t_end")
        _steps(params["final_window"], params["dt"], "final_window")
        if not params["final_window"] <= params["t_end"]:
            raise ConfigError(f"final_window = {params['final_window']:g} exceeds t_end = "
                              f"{params['t_end']:g}")
        delay_steps(params["delay"], params["dt"])
    except ConfigError as exc:
        desc = ", ".join(f"{k} = {params[k]:g}" for k in ("delay", "dt", "t_end", "final_window"))
        raise ConfigError(f"run #{idx} ({desc}): {exc}") from None


def _expand_runs(factors: list, base: dict, resolved0: dict, hist_axis: Axis | None,
                 digest: str, version: str) -> list[Run]:
    """Every combination of the factors as a Run with its resolved parameters and key."""
    is_ball = hist_axis is not None and hist_axis.kind == "ball"
    hist0 = ({"kind": "values", "values": base["history"]} if "history" in base
             else {"kind": "scenario"})
    runs: list[Run] = []
    seen: dict[str, int] = {}
    checked: set = set()
    for idx, combo in enumerate(itertools.product(*[range(len(f[0])) for f in factors])):
        swept: dict[str, Any] = {}
        record: dict[str, Any] = {}     # what the plan/report sees: history as an index
        for f, j in zip(factors, combo):
            for a in f:
                swept[a.name] = a.values[j]
                record[a.name] = j if (a.name == "history" and a.kind != "ball") else a.values[j]
        params = dict(resolved0)
        params["history"] = hist0
        params.update({k: v for k, v in swept.items() if k not in ("radius", "history")})
        if is_ball:
            params["history"] = {"kind": "ball", "radius": float(swept.get("radius", base.get("radius"))),
                                 "index": int(swept["history"]), **hist_axis.ball}
        elif "history" in swept:
            params["history"] = {"kind": "values", "values": swept["history"]}
        combo_key = (params["delay"], params["dt"], params["t_end"], params["final_window"])
        if combo_key not in checked:
            checked.add(combo_key)
            _check_grid(idx, params)
        key = run_key(digest, params, version)
        if key in seen:
            raise ConfigError(f"runs #{seen[key]} and #{idx} have identical parameters; "
                              "remove the duplicate values")
        seen[key] = idx
        runs.append(Run(idx, record, params, key))
    return runs


def parse_sweep(data: dict, *, text: str = "", path: str | Path | None = None) -> SweepPlan:
    """Validate a parsed sweep file and expand it into runs."""
    import sidt

    sw = _sweep_table(data, path)
    sweep_dir = Path(path).resolve().parent if path is not None else None
    scenario, scen_text, stem = _load_scenario(sw["scenario"], sweep_dir)
    base = _base_table(data)
    factors, labels = _factors(data, sw["combine"], sw["seed"])
    hist_axis = _history_axis(factors, labels, base)
    resolved0 = _resolved_base(_checked_base(scenario, base, factors))
    resolved0.update({k: v for k, v in base.items() if is_model_param(k)})
    version = sidt.__version__
    digest = scenario_digest(scen_text, stem)
    runs = _expand_runs(factors, base, resolved0, hist_axis, digest, version)
    swept = {a.name for f in factors for a in f}
    if ("sigma" in swept or "sigma" in base) and not any(
            r.params.get("switch") == "sat" for r in runs):
        raise ConfigError("sigma is the boundary layer of the sat law, but every run uses "
                          f"switch = {runs[0].params.get('switch')!r}: add switch = \"sat\" to "
                          "[base] (or sweep switch), or drop sigma")
    return SweepPlan(name=sw["name"], path=str(path) if path is not None else None, text=text,
                     scenario_ref=sw["scenario"], scenario_name=scenario.name,
                     scenario_text=scen_text, scenario_digest=digest, seed=sw["seed"], base=base,
                     factors=factors, trajectory_every=sw["trajectory_every"], runs=runs,
                     sidt_version=version,
                     x_star=np.asarray(scenario.optimum.x_star, float).reshape(-1).tolist(),
                     n=scenario.n, dim=scenario.dim)


def load_sweep(path: str | Path) -> SweepPlan:
    """Read and expand a sweep file."""
    from ..config import parse_toml, read_text

    p = Path(path)
    text = read_text(p, "sweep file")
    return parse_sweep(parse_toml(text, p), text=text, path=p)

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

from ..controllers import declared_gains, gain_names
from ..errors import ConfigError

__all__ = ["Axis", "Run", "SweepPlan", "load_sweep", "parse_sweep", "run_key", "overrides",
           "float_fields", "choice_fields", "axis_names", "gain_fields", "BATCH_FIELDS",
           "batch_group", "is_model_param"]

# The fields are read from the controller registry when a sweep is parsed, so that a
# controller registered at run time has its gains as fields and axes at once.
def gain_fields() -> tuple[str, ...]:
    """Controller gains: every registered controller's declared gains (a run resolves those
    its scenario's controller has)."""
    return tuple(gain_names())


def float_fields() -> tuple[str, ...]:
    """The numeric fields a sweep may fix or sweep."""
    return ("delay", "t_end", "final_window",
            *(k for k, g in declared_gains().items() if g.numeric), "dt", "save_dt", "blowup")


def choice_fields() -> dict[str, tuple[str, ...]]:
    """The choice fields and their choices."""
    return {"history_input": ("feedback", "zero"),
            **{k: g.choices for k, g in declared_gains().items() if not g.numeric},
            "method": ("euler", "heun", "rk4")}


def overrides() -> tuple[str, ...]:
    """Every field a sweep may fix in [base] or sweep as an axis (plus ``radius``)."""
    return (*float_fields(), *choice_fields(), "history")


def axis_names() -> tuple[str, ...]:
    """Every name an axis may have."""
    return (*overrides(), "radius")


#: runs in one batched call must agree on these (simulate_batch shares them)
BATCH_FIELDS = ("t_end", "final_window", "history_input", "method", "dt", "blowup")

def is_model_param(name: Any) -> bool:
    """Whether ``name`` is an expression model's parameter (``plant.NAME``, ``costs.NAME``)."""
    return isinstance(name, str) and name.startswith(("plant.", "costs.")) and \
        name.split(".", 1)[1].isidentifier()


def batch_group(params: dict) -> tuple:
    """What the runs of one batched call share: :data:`BATCH_FIELDS` and the plant's
    parameters (a batch shares one plant; cost parameters may differ)."""
    plant = tuple(sorted((k, json.dumps(v)) for k, v in params.items() if k.startswith("plant.")))
    return (*(params[k] for k in BATCH_FIELDS), *plant)


_TOP = ("sweep", "base", "axes", "zip")
_SWEEP_KEYS = ("name", "scenario", "seed", "combine", "trajectory_every")
_RANGE_KEYS = ("start", "stop", "num", "step", "scale")
_RANDOM_KEYS = ("random", "low", "high", "mean", "std", "count", "seed")
_RANDOM_KINDS = ("uniform", "loguniform", "normal")
_BALL_KEYS = ("count", "indices", "seed", "n_random")


#: most runs one sweep (and one store) may hold; also the most values of one axis (checked
#: before any value is generated)
MAX_RUNS = 10 ** 6


def _count(v: Any, where: str) -> int:
    """A count of values (>= 0, at most :data:`MAX_RUNS`)."""
    n = _integer(v, where, minimum=0)
    if n > MAX_RUNS:
        raise ConfigError(f"{where} = {n:.3g} values; an axis holds at most {MAX_RUNS:.0e}")
    return n


def _valid(keys) -> str:
    return ", ".join(sorted(keys))


def _check_keys(table: Any, allowed, where: str) -> None:
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown key '{unknown[0]}' in {where}; valid keys: {_valid(allowed)}")


def _model_keys(table: Any, allowed, where: str) -> Any:
    """``table`` with ``plant = {a = ..}`` / ``costs = {c = ..}`` (what TOML makes of an
    unquoted ``costs.c = ..``) flattened to ``"costs.c"`` keys, its keys checked against
    ``allowed`` and the expression-model parameter names."""
    if not isinstance(table, dict):
        return _check_keys(table, allowed, where)
    flat: dict[str, Any] = {}
    for k, v in table.items():
        if k in ("plant", "costs") and isinstance(v, dict):
            for name, value in v.items():
                flat[f"{k}.{name}"] = value
        else:
            flat[k] = v
    _check_keys({k: v for k, v in flat.items() if not is_model_param(k)}, allowed, where)
    return flat


def _nice(v: float) -> float:
    """Round a generated range value to 12 significant digits (0.1 * 3 -> 0.3)."""
    return float(f"{float(v):.12g}")


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{where} must be a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ConfigError(f"{where} must be finite, got {v!r}")
    return f


def _integer(v: Any, where: str, minimum: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise ConfigError(f"{where} must be an integer >= {minimum}, got {v!r}")
    return int(v)


# ---------------------------------------------------------------------------- axes
@dataclass(frozen=True)
class Axis:
    """One axis: a name and its values (floats, strings, history indices or arrays).

    ``kind`` is ``list``, ``range``, ``random`` or ``ball`` (history indices into
    :func:`sidt.analysis.ball_histories`, with ``ball = {"n_random", "seed"}``).
    """

    name: str
    values: tuple
    kind: str = "list"
    ball: dict | None = None

    def __len__(self) -> int:
        return len(self.values)

    def describe(self) -> str:
        """A one-line preview of the values."""
        if self.kind == "ball":
            idx = self.values
            span = f"{idx[0]}..{idx[-1]}" if list(idx) == list(range(idx[0], idx[-1] + 1)) else \
                ", ".join(map(str, idx[:6])) + (", ..." if len(idx) > 6 else "")
            return (f"ball_histories indices {span} (n_random = {self.ball['n_random']}, "
                    f"seed = {self.ball['seed']})")
        if self.name == "history":
            return f"{len(self.values)} explicit histories"
        vals = [f"{v:g}" if isinstance(v, float) else str(v) for v in self.values]
        if len(vals) > 8:
            vals = vals[:4] + ["..."] + vals[-3:]
        return f"[{', '.join(vals)}] ({self.kind})"


def _range_values(name: str, spec: dict, where: str) -> list[float]:
    _check_keys(spec, _RANGE_KEYS, where)
    for k in ("start", "stop"):
        if k not in spec:
            raise ConfigError(f"{where} needs {k} (a range is {{start, stop, num}} or "
                              "{start, stop, step}, optionally scale = \"log\")")
    a, b = _number(spec["start"], f"{where}.start"), _number(spec["stop"], f"{where}.stop")
    scale = spec.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ConfigError(f"{where}.scale must be \"linear\" or \"log\", got {scale!r}")
    if ("num" in spec) == ("step" in spec):
        raise ConfigError(f"{where} needs exactly one of num (number of points) or step")
    if "num" in spec:
        num = _count(spec["num"], f"{where}.num")
        if num == 0:
            raise ConfigError(f"axis '{name}' is empty ({where}.num = 0); give num >= 1")
        if scale == "log":
            if a <= 0 or b <= 0:
                raise ConfigError(f"{where}: a log range needs start > 0 and stop > 0")
            vals = np.geomspace(a, b, num)
        else:
            vals = np.linspace(a, b, num)
    else:
        if scale == "log":
            raise ConfigError(f"{where}: a log range is given by num, not step")
        step = _number(spec["step"], f"{where}.step")
        if step <= 0:
            raise ConfigError(f"{where}.step must be > 0, got {step:g}")
        if b < a:
            raise ConfigError(f"axis '{name}' is empty: {where} has stop = {b:g} < start = {a:g}")
        count = _count(math.floor((b - a) / step + 1e-9) + 1, f"{where}: (stop - start) / step")
        vals = a + step * np.arange(count)
    return [_nice(v) for v in vals]


def _random_values(name: str, spec: dict, where: str, default_seed: int) -> list[float]:
    _check_keys(spec, _RANDOM_KEYS, where)
    kind = spec["random"]
    if kind not in _RANDOM_KINDS:
        raise ConfigError(f"{where}.random must be one of {', '.join(_RANDOM_KINDS)}, got {kind!r}")
    if "count" not in spec:
        raise ConfigError(f"{where} needs count (how many samples)")
    count = _count(spec["count"], f"{where}.count")
    if count == 0:
        raise ConfigError(f"axis '{name}' is empty ({where}.count = 0); give count >= 1")
    seed = _integer(spec.get("seed", default_seed), f"{where}.seed")
    rng = np.random.default_rng(seed)
    if kind == "normal":
        extra = sorted(set(spec) & {"low", "high"})
        if extra:
            raise ConfigError(f"{where}: random = \"normal\" takes mean and std, not {extra[0]}")
        mean = _number(spec.get("mean", 0.0), f"{where}.mean")
        std = _number(spec.get("std", 1.0), f"{where}.std")
        if std <= 0:
            raise ConfigError(f"{where}.std must be > 0")
        vals = rng.normal(mean, std, count)
    else:
        extra = sorted(set(spec) & {"mean", "std"})
        if extra:
            raise ConfigError(f"{where}: random = \"{kind}\" takes low and high, not {extra[0]}")
        for k in ("low", "high"):
            if k not in spec:
                raise ConfigError(f"{where} needs {k}")
        lo, hi = _number(spec["low"], f"{where}.low"), _number(spec["high"], f"{where}.high")
        if not lo < hi:
            raise ConfigError(f"{where}: low = {lo:g} must be < high = {hi:g}")
        if kind == "loguniform":
            if lo <= 0:
                raise ConfigError(f"{where}: loguniform needs low > 0")
            vals = np.exp(rng.uniform(math.log(lo), math.log(hi), count))
        else:
            vals = rng.uniform(lo, hi, count)
    return [float(v) for v in vals]


def _ball_axis(spec: dict, where: str, default_seed: int) -> Axis:
    _check_keys(spec, _BALL_KEYS, where)
    if ("count" in spec) == ("indices" in spec):
        raise ConfigError(f"{where} needs exactly one of count (histories 0..count-1) or indices "
                          "(a list of history indices)")
    if "count" in spec:
        count = _count(spec["count"], f"{where}.count")
        if count == 0:
            raise ConfigError(f"axis 'history' is empty ({where}.count = 0); give count >= 1")
        idx = list(range(count))
    else:
        raw = spec["indices"]
        if not isinstance(raw, list):
            raise ConfigError(f"{where}.indices must be a list of integers")
        if not raw:
            raise ConfigError("axis 'history' is empty (indices = []); give at least one index")
        idx = [_integer(i, f"{where}.indices[{k}]") for k, i in enumerate(raw)]
    need = max(0, max(idx) + 1 - 4)   # the first 4 are the extreme patterns
    n_random = _count(spec.get("n_random", need), f"{where}.n_random")
    if n_random < need:
        raise ConfigError(f"{where}: index {max(idx)} needs n_random >= {need} (ball_histories "
                          f"lists 4 extreme patterns, then n_random random ones); got {n_random}")
    seed = _integer(spec.get("seed", default_seed), f"{where}.seed")
    return Axis("history", tuple(idx), "ball", {"n_random": n_random, "seed": seed})


def _history_value(v: Any, where: str) -> list:
    from ..checks import real_array

    return real_array(v, f"{where} (one state per node)", finite=True).tolist()


def _scalar_value(name: str, v: Any, where: str) -> Any:
    if is_model_param(name):
        from ..checks import real_array

        arr = real_array(v, f"{where} (a number, or one per node)", finite=True)
        if arr.ndim > 1:
            raise ConfigError(f"{where} must be a number or a list of numbers (one per node)")
        return float(arr) if arr.ndim == 0 else arr.tolist()
    choices = choice_fields()
    if name in choices:
        if v not in choices[name]:
            raise ConfigError(f"{where} must be one of {', '.join(choices[name])}, got {v!r}")
        return v
    if name == "history":
        return _history_value(v, where)
    return _number(v, where)


def _axis(name: str, spec: Any, where: str, default_seed: int) -> Axis:
    names = axis_names()
    if name not in names and not is_model_param(name):
        raise ConfigError(f"unknown axis '{name}' in {where.rsplit(' ', 1)[0]}; valid axes: "
                          f"{_valid(names)}, or an expression model's parameter as "
                          "\"costs.NAME\" / \"plant.NAME\"")
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"axis '{name}' is empty ({where} = []); give at least one value")
        vals = [_scalar_value(name, v, f"{where}[{k}]") for k, v in enumerate(spec)]
        axis = Axis(name, tuple(vals), "list")
    elif isinstance(spec, dict):
        if name == "history":
            if "random" in spec or "start" in spec:
                raise ConfigError(f"{where}: the history axis is a list of histories or a ball "
                                  "ensemble {count = N, seed = S} (with a radius)")
            return _ball_axis(spec, where, default_seed)
        if name in choice_fields():
            raise ConfigError(f"{where} must be a list of values from "
                              f"{', '.join(choice_fields()[name])}")
        if "random" in spec:
            axis = Axis(name, tuple(_random_values(name, spec, where, default_seed)), "random")
        elif "start" in spec or "stop" in spec:
            axis = Axis(name, tuple(_range_values(name, spec, where)), "range")
        else:
            raise ConfigError(
                f"{where}: an axis table is a range {{start, stop, num | step, scale}} or a "
                f"random sample {{random, low, high, count, seed}}; got keys {_valid(spec)}")
    else:
        raise ConfigError(f"{where} must be a list of values or a table (range / random"
                          f"{' / ball ensemble' if name == 'history' else ''}), got {spec!r}")
    # duplicates would be the same run twice
    seen: dict[str, int] = {}
    for k, v in enumerate(axis.values):
        c = json.dumps(v)
        if c in seen:
            raise ConfigError(f"axis '{name}' has the value {v!r} twice (positions {seen[c]} and "
                              f"{k}); each value once")
        seen[c] = k
    return axis


# ---------------------------------------------------------------------------- runs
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


def parse_sweep(data: dict, *, text: str = "", path: str | Path | None = None) -> SweepPlan:
    """Validate a parsed sweep file and expand it into runs."""
    import sidt
    from ..batch_setup import _steps, delay_steps

    _check_keys(data, _TOP, "the sweep file (top level)")
    if "sweep" not in data:
        raise ConfigError("the sweep file needs a [sweep] table with scenario = \"NAME or PATH\"")
    sw = data["sweep"]
    _check_keys(sw, _SWEEP_KEYS, "[sweep]")
    if "scenario" not in sw:
        raise ConfigError("[sweep] needs scenario = \"NAME or PATH\" (the base scenario)")
    if not isinstance(sw["scenario"], str):
        raise ConfigError("[sweep] scenario must be a string (built-in name or path)")
    sweep_dir = Path(path).resolve().parent if path is not None else None
    seed = _integer(sw.get("seed", 0), "[sweep] seed")
    combine = sw.get("combine", "cross")
    if combine not in ("cross", "zip"):
        raise ConfigError(f"[sweep] combine must be \"cross\" or \"zip\", got {combine!r}")
    traj = sw.get("trajectory_every")
    if traj is not None:
        traj = _number(traj, "[sweep] trajectory_every")
        if traj < 0:
            raise ConfigError("[sweep] trajectory_every must be >= 0 (0: no trajectories)")
        traj = traj or None
    name = sw.get("name", Path(path).stem if path is not None else "sweep")
    if not isinstance(name, str) or not name:
        raise ConfigError("[sweep] name must be a non-empty string")

    scenario, scen_text, stem = _load_scenario(sw["scenario"], sweep_dir)

    # ---- [base]
    base_raw = data.get("base", {})
    base_raw = _model_keys(base_raw, axis_names(), "[base]")
    base: dict[str, Any] = {}
    for k, v in base_raw.items():
        if k == "history" and isinstance(v, dict):
            raise ConfigError("[base] history must be an explicit history (array); a ball ensemble "
                              "{count = N, seed = S} is an axis: put it under [axes]")
        base[k] = _scalar_value(k, v, f"[base] {k}")

    # ---- axes and zip groups
    axes_raw = data.get("axes", {})
    axes_raw = _model_keys(axes_raw, axis_names(), "[axes]")
    axes = [_axis(k, v, f"[axes] {k}", seed) for k, v in axes_raw.items()]
    zips_raw = data.get("zip", [])
    if isinstance(zips_raw, dict):
        zips_raw = [zips_raw]
    if not isinstance(zips_raw, list):
        raise ConfigError("zip groups are written [[zip]] (an array of tables)")
    groups = []
    for g, table in enumerate(zips_raw, start=1):
        table = _model_keys(table, axis_names(), f"[[zip]] #{g}")
        if not table:
            raise ConfigError(f"[[zip]] #{g} is empty; give two or more axes of equal length")
        grp = [_axis(k, v, f"[[zip]] #{g} {k}", seed) for k, v in table.items()]
        lens = {a.name: len(a) for a in grp}
        if len(set(lens.values())) > 1:
            desc = ", ".join(f"{k}: {v}" for k, v in lens.items())
            raise ConfigError(f"[[zip]] #{g}: zipped axes need equal lengths, got {desc}")
        groups.append(grp)
    if combine == "zip" and axes:
        lens = {a.name: len(a) for a in axes}
        if len(set(lens.values())) > 1:
            desc = ", ".join(f"{k}: {v}" for k, v in lens.items())
            raise ConfigError(f"[sweep] combine = \"zip\": the [axes] need equal lengths, got {desc}")
        factors = [axes] + groups
        labels = ["[axes]"] + [f"[[zip]] #{g}" for g in range(1, len(groups) + 1)]
    else:
        factors = [[a] for a in axes] + groups
        labels = ["[axes]"] * len(axes) + [f"[[zip]] #{g}" for g in range(1, len(groups) + 1)]
    if not factors:
        raise ConfigError("the sweep has no axes; add at least one under [axes] "
                          "(e.g. delay = [0.01, 0.02])")
    total = math.prod(len(f[0]) for f in factors)
    if total > MAX_RUNS:   # before any run is built
        shape = " x ".join(str(len(f[0])) for f in factors)
        raise ConfigError(f"the sweep has {total:.3g} runs ({shape}); one sweep holds at most "
                          f"{MAX_RUNS:.0e}: split it into several sweep files or use fewer values")

    # ---- contradictions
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
    hist_axis = next((a for a in axes + [a for g in groups for a in g] if a.name == "history"), None)
    is_ball = hist_axis is not None and hist_axis.kind == "ball"
    has_radius = "radius" in where or "radius" in base
    if is_ball and not has_radius:
        raise ConfigError("history = {count/indices, seed} picks histories of the ball B_r(x*): "
                          "give radius too (an axis, e.g. radius = [0.5, 1, 2], or in [base])")
    if has_radius and not is_ball:
        raise ConfigError("radius only applies to ball histories: add the axis history = "
                          "{count = N, seed = S} (or remove radius)")
    radii = ([base["radius"]] if "radius" in base else
             list(next(a for a in axes + [a for g in groups for a in g] if a.name == "radius").values)
             if has_radius else [])
    for r in radii:
        if not r > 0:
            raise ConfigError(f"radius must be > 0, got {r:g}")

    # ---- validate every value against the scenario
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
    resolved0 = _resolved_base(p0)
    resolved0.update({k: v for k, v in base.items() if is_model_param(k)})
    version = sidt.__version__
    digest = scenario_digest(scen_text, stem)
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
        for k, v in swept.items():
            if k in ("radius", "history"):
                continue
            params[k] = v
        if is_ball:
            params["history"] = {"kind": "ball", "radius": float(swept.get("radius", base.get("radius"))),
                                 "index": int(swept["history"]), **hist_axis.ball}
        elif "history" in swept:
            params["history"] = {"kind": "values", "values": swept["history"]}
        combo_key = (params["delay"], params["dt"], params["t_end"], params["final_window"])
        if combo_key not in checked:
            checked.add(combo_key)
            try:
                _steps(params["t_end"], params["dt"], "t_end")
                _steps(params["final_window"], params["dt"], "final_window")
                if not params["final_window"] <= params["t_end"]:
                    raise ConfigError(f"final_window = {params['final_window']:g} exceeds t_end = "
                                      f"{params['t_end']:g}")
                delay_steps(params["delay"], params["dt"])
            except ConfigError as exc:
                desc = ", ".join(f"{k} = {v:g}" for k, v in zip(
                    ("delay", "dt", "t_end", "final_window"), combo_key))
                raise ConfigError(f"run #{idx} ({desc}): {exc}") from None
        key = run_key(digest, params, version)
        if key in seen:
            raise ConfigError(f"runs #{seen[key]} and #{idx} have identical parameters; "
                              "remove the duplicate values")
        seen[key] = idx
        runs.append(Run(idx, record, params, key))

    if ("sigma" in where or "sigma" in base) and not any(
            r.params.get("switch") == "sat" for r in runs):
        raise ConfigError("sigma is the boundary layer of the sat law, but every run uses "
                          f"switch = {runs[0].params.get('switch')!r}: add switch = \"sat\" to "
                          "[base] (or sweep switch), or drop sigma")
    return SweepPlan(name=name, path=str(path) if path is not None else None, text=text,
                     scenario_ref=sw["scenario"], scenario_name=scenario.name,
                     scenario_text=scen_text, scenario_digest=digest, seed=seed, base=base,
                     factors=factors, trajectory_every=traj, runs=runs, sidt_version=version,
                     x_star=np.asarray(scenario.optimum.x_star, float).reshape(-1).tolist(),
                     n=scenario.n, dim=scenario.dim)


def load_sweep(path: str | Path) -> SweepPlan:
    """Read and expand a sweep file."""
    from ..config import parse_toml, read_text

    p = Path(path)
    text = read_text(p, "sweep file")
    return parse_sweep(parse_toml(text, p), text=text, path=p)

"""Sweep axes: the fields a sweep may fix or sweep, read from the controller registry, and
each axis's values (a list, a range, a random sample or a ball ensemble of histories),
validated and expanded (:func:`parse_axis`)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers import declared_gains, gain_names
from ..errors import ConfigError

__all__ = ["Axis", "MAX_RUNS", "BATCH_FIELDS", "axis_names", "batch_group", "choice_fields",
           "float_fields", "gain_fields", "is_model_param", "overrides", "parse_axis",
           "scalar_value", "model_keys", "check_keys", "integer", "number"]

# The fields are read from the controller registry when a sweep is parsed, so that a
# controller registered at run time has its gains as fields and axes at once.
def gain_fields() -> tuple[str, ...]:
    """Controller gains: every registered controller's declared gains (a run resolves those
    its scenario's controller has)."""
    return tuple(gain_names())


def float_fields() -> tuple[str, ...]:
    """The numeric fields a sweep may fix or sweep."""
    return ("delay", "t_end", "final_window",
            *(k for k, g in declared_gains().items() if g.numeric), "dt", "save_dt", "blowup",
            "rtol", "atol")


def choice_fields() -> dict[str, tuple[str, ...]]:
    """The choice fields and their choices."""
    return {"history_input": ("feedback", "zero"),
            **{k: g.choices for k, g in declared_gains().items() if not g.numeric},
            "method": ("euler", "heun", "rk4", "bs23")}


def overrides() -> tuple[str, ...]:
    """Every field a sweep may fix in [base] or sweep as an axis (plus ``radius``)."""
    return (*float_fields(), *choice_fields(), "history")


def axis_names() -> tuple[str, ...]:
    """Every name an axis may have."""
    return (*overrides(), "radius")


#: runs in one batched call must agree on these (simulate_batch shares them)
#: (rtol, atol: only where a run has them, method bs23)
BATCH_FIELDS = ("t_end", "final_window", "history_input", "method", "dt", "blowup", "rtol",
                "atol")

def is_model_param(name: Any) -> bool:
    """Whether ``name`` is an expression model's parameter (``plant.NAME``, ``costs.NAME``)."""
    return isinstance(name, str) and name.startswith(("plant.", "costs.")) and \
        name.split(".", 1)[1].isidentifier()


def batch_group(params: dict) -> tuple:
    """What the runs of one batched call share: :data:`BATCH_FIELDS` and the plant's
    parameters (a batch shares one plant; cost parameters may differ)."""
    plant = tuple(sorted((k, json.dumps(v)) for k, v in params.items() if k.startswith("plant.")))
    return (*(params.get(k) for k in BATCH_FIELDS), *plant)


_RANGE_KEYS = ("start", "stop", "num", "step", "scale")
_RANDOM_KEYS = ("random", "low", "high", "mean", "std", "count", "seed")
_RANDOM_KINDS = ("uniform", "loguniform", "normal")
_BALL_KEYS = ("count", "indices", "seed", "n_random")


#: most runs one sweep (and one store) may hold; also the most values of one axis (checked
#: before any value is generated)
MAX_RUNS = 10 ** 6


def _count(v: Any, where: str) -> int:
    """A count of values (>= 0, at most :data:`MAX_RUNS`)."""
    n = integer(v, where, minimum=0)
    if n > MAX_RUNS:
        raise ConfigError(f"{where} = {n:.3g} values; an axis holds at most {MAX_RUNS:.0e}")
    return n


def _valid(keys) -> str:
    return ", ".join(sorted(keys))


def check_keys(table: Any, allowed, where: str) -> None:
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown key '{unknown[0]}' in {where}; valid keys: {_valid(allowed)}")


def model_keys(table: Any, allowed, where: str) -> Any:
    """``table`` with ``plant = {a = ..}`` / ``costs = {c = ..}`` (what TOML makes of an
    unquoted ``costs.c = ..``) flattened to ``"costs.c"`` keys, its keys checked against
    ``allowed`` and the expression-model parameter names."""
    if not isinstance(table, dict):
        return check_keys(table, allowed, where)
    flat: dict[str, Any] = {}
    for k, v in table.items():
        if k in ("plant", "costs") and isinstance(v, dict):
            for name, value in v.items():
                flat[f"{k}.{name}"] = value
        else:
            flat[k] = v
    check_keys({k: v for k, v in flat.items() if not is_model_param(k)}, allowed, where)
    return flat


def _nice(v: float) -> float:
    """Round a generated range value to 12 significant digits (0.1 * 3 -> 0.3)."""
    return float(f"{float(v):.12g}")


def number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{where} must be a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ConfigError(f"{where} must be finite, got {v!r}")
    return f


def integer(v: Any, where: str, minimum: int = 0) -> int:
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
    check_keys(spec, _RANGE_KEYS, where)
    for k in ("start", "stop"):
        if k not in spec:
            raise ConfigError(f"{where} needs {k} (a range is {{start, stop, num}} or "
                              "{start, stop, step}, optionally scale = \"log\")")
    a, b = number(spec["start"], f"{where}.start"), number(spec["stop"], f"{where}.stop")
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
        step = number(spec["step"], f"{where}.step")
        if step <= 0:
            raise ConfigError(f"{where}.step must be > 0, got {step:g}")
        if b < a:
            raise ConfigError(f"axis '{name}' is empty: {where} has stop = {b:g} < start = {a:g}")
        count = _count(math.floor((b - a) / step + 1e-9) + 1, f"{where}: (stop - start) / step")
        vals = a + step * np.arange(count)
    return [_nice(v) for v in vals]


def _random_values(name: str, spec: dict, where: str, default_seed: int) -> list[float]:
    check_keys(spec, _RANDOM_KEYS, where)
    kind = spec["random"]
    if kind not in _RANDOM_KINDS:
        raise ConfigError(f"{where}.random must be one of {', '.join(_RANDOM_KINDS)}, got {kind!r}")
    if "count" not in spec:
        raise ConfigError(f"{where} needs count (how many samples)")
    count = _count(spec["count"], f"{where}.count")
    if count == 0:
        raise ConfigError(f"axis '{name}' is empty ({where}.count = 0); give count >= 1")
    seed = integer(spec.get("seed", default_seed), f"{where}.seed")
    rng = np.random.default_rng(seed)
    if kind == "normal":
        extra = sorted(set(spec) & {"low", "high"})
        if extra:
            raise ConfigError(f"{where}: random = \"normal\" takes mean and std, not {extra[0]}")
        mean = number(spec.get("mean", 0.0), f"{where}.mean")
        std = number(spec.get("std", 1.0), f"{where}.std")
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
        lo, hi = number(spec["low"], f"{where}.low"), number(spec["high"], f"{where}.high")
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
    check_keys(spec, _BALL_KEYS, where)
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
        idx = [integer(i, f"{where}.indices[{k}]") for k, i in enumerate(raw)]
    need = max(0, max(idx) + 1 - 4)   # the first 4 are the extreme patterns
    n_random = _count(spec.get("n_random", need), f"{where}.n_random")
    if n_random < need:
        raise ConfigError(f"{where}: index {max(idx)} needs n_random >= {need} (ball_histories "
                          f"lists 4 extreme patterns, then n_random random ones); got {n_random}")
    seed = integer(spec.get("seed", default_seed), f"{where}.seed")
    return Axis("history", tuple(idx), "ball", {"n_random": n_random, "seed": seed})


def _history_value(v: Any, where: str) -> list:
    from ..checks import real_array

    return real_array(v, f"{where} (one state per node)", finite=True).tolist()


def scalar_value(name: str, v: Any, where: str) -> Any:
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
    return number(v, where)


def parse_axis(name: str, spec: Any, where: str, default_seed: int) -> Axis:
    names = axis_names()
    if name not in names and not is_model_param(name):
        raise ConfigError(f"unknown axis '{name}' in {where.rsplit(' ', 1)[0]}; valid axes: "
                          f"{_valid(names)}, or an expression model's parameter as "
                          "\"costs.NAME\" / \"plant.NAME\"")
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"axis '{name}' is empty ({where} = []); give at least one value")
        vals = [scalar_value(name, v, f"{where}[{k}]") for k, v in enumerate(spec)]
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

"""Scenario files (TOML) <-> :class:`sidt.Problem`.

Format (every key optional unless marked; unknown keys are rejected with the valid ones)::

    name = "my-scenario"
    description = "free text"

    [network]                 # exactly one of laplacian / adjacency / edges / topology
    laplacian = [[1, -1], [-1, 1]]
    # adjacency = [[0, 1], [1, 0]]
    # edges = [[0, 1, 1.0]]   # (i, j[, weight]), 0-based; needs n
    # n = 2
    # topology = "ring"       # or grid2d, erdos_renyi, random_geometric, barabasi_albert,
    # n = 1000                #   with that generator's parameters (sidt.topologies)

    [plant]
    kind = "paper"            # "paper" (f = c x^2, g = 1) | "single-integrator" | "linear"
    coefficient = 1.0         # paper: c        | "expression"
    # a = 0.0, b = 1.0        # linear: f = a x, g = b (scalars or one per node)
    # f = "a*x**2 - sin(x)"   # expression: the drift (m > 1: a list in x[0], x[1], ...),
    # g = "1 + 0.5*cos(x)"    #   the input gain, and [plant.params] a = [1, 2, ...] (one
                              #   value per node, or one for all); see sidt.expressions

    [costs]                   # required
    kind = "quadratic-scalar" # Table I: a ||x||^2 + b.x + c
    dim = 1                   # state dimension m
    a = [1, 1]
    b = [1, 2]
    c = [1, 2]
    # kind = "table2": a, c   (||x - c||^2 + a sum sin^2(x - c))
    # kind = "quadratic": Q, b, c   (1/2 x^T Q x + b.x + c)
    # kind = "expression": phi = "(x - c)**2 + 2*sin(x - c)**2", optional grad, and
    #   [costs.params] c = [1, 2, ...]  (gradient and Hessian derived symbolically)

    [controller]
    kind = "sidt"             # or "gradient-consensus" (theta, k0), "zero-gradient-sum" (gamma),
                              # "pi-consensus" (alpha, beta, k0), "sidt-predictor" (as sidt)
    theta = 0.1
    eps = 11.0
    k0 = 0.1
    switch = "sign"           # or "sat"
    sigma = 0.05

    [delay]
    value = 0.03
    # kind = "periodic": d0, amplitude, omega, phase  (d(t) = d0 + amplitude sin(omega t + phase))
    # kind = "piecewise-random": d_min, d_max, hold, seed
    # kind = "sampled": period, value (delay of the sample), jitter, seed  (zero-order hold)
    # actuator = [0.01, 0.02]   # per-node actuator delays (instead of value)
    # edge = 0.01               # per-edge communication delay, or [[i, j, tau], ...]

    [history]
    kind = "constant"         # or "samples" (times, values)
    value = [-5, 5]
    input = "feedback"        # or "zero"

    [tune]                    # read by `sidt tune` only (sidt.tuning.space)
    gains = ["theta", "eps", "k0"]
    constraints = ["eps>=2n"]
    bounds = {eps = [10.0, 40.0, "linear"]}

    [simulation]
    t_end = 60.0
    final_window = 10.0
    method = "rk4"            # euler, heun, rk4; or "bs23": error-controlled steps (dt is
    dt = 0.001                #   then the output grid) within these tolerances:
    rtol = 1e-3               #   (read by bs23 only)
    atol = 1e-6
    save_dt = 0.01
    blowup = 1e6
    kinks = "step"            # or "locate": split steps at the law's kinks (accuracy, sat)
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from . import checks
from . import costs as costs_mod
from . import plants as plants_mod
from .controllers import CONTROLLERS
from .controllers import make as make_controller
from .errors import ConfigError
from .history import History
from .network import Network
from .problem import SOLVER_FIELDS, Problem, SolverOptions

__all__ = ["problem_from_dict", "load_toml", "read_text", "parse_toml"]

_TOP = {"name", "description", "network", "plant", "costs", "controller", "delay", "history",
        "simulation", "tune"}
_SECTIONS = {
    "network": {"laplacian", "adjacency", "edges", "n", "topology"},
    "plant": {"kind", "coefficient", "a", "b"},
    "delay": {"value", "kind", "d0", "amplitude", "omega", "phase", "d_min", "d_max", "hold", "actuator", "edge",
              "seed", "period", "jitter"},
    "history": {"kind", "value", "times", "values", "input"},
    "simulation": {"t_end", "final_window", "method", "dt", "save_dt", "blowup", "kinks", "rtol",
                   "atol"},
}
_COST_KEYS = {
    "quadratic-scalar": {"kind", "dim", "a", "b", "c"},
    "table2": {"kind", "dim", "a", "c"},
    "quadratic": {"kind", "dim", "Q", "b", "c"},
    "expression": {"kind", "dim", "phi", "grad", "params"},
}
_EXPRESSION_PLANT_KEYS = {"kind", "f", "g", "params"}


def _check_keys(section: dict, allowed: set[str], where: str) -> None:
    if not isinstance(section, dict):
        raise ConfigError(f"[{where}] must be a table, got {type(section).__name__}")
    unknown = sorted(set(section) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown key '{unknown[0]}' in [{where}]; valid keys: {', '.join(sorted(allowed))}"
        )


_NUM, _INT, _COUNT, _STR, _ARR = "number", "integer", "count", "string", "array"
#: the type of every scenario field (a ``[controller]`` gain is a number, its switch a string)
_TYPES: dict[str, dict[str, str]] = {
    "top level": {"name": _STR, "description": _STR},
    "network": {"n": _COUNT, "laplacian": _ARR, "adjacency": _ARR, "edges": "edges",
                "topology": _STR},
    "plant": {"kind": _STR, "coefficient": _ARR, "a": _ARR, "b": _ARR},
    "costs": {"kind": _STR, "dim": _COUNT, "a": _ARR, "b": _ARR, "c": _ARR, "Q": _ARR},
    "delay": {**{k: _NUM for k in ("value", "d0", "amplitude", "omega", "phase", "d_min",
                                   "d_max", "hold", "period", "jitter")},
              "kind": _STR, "seed": _INT, "actuator": _ARR, "edge": "edge"},
    "history": {"kind": _STR, "value": _ARR, "times": _ARR, "values": _ARR, "input": _STR},
    "simulation": {"t_end": _NUM, "final_window": _NUM, "dt": _NUM, "save_dt": _NUM,
                   "blowup": _NUM, "method": _STR, "kinks": _STR, "rtol": _NUM, "atol": _NUM},
    "controller": {"kind": _STR, "switch": _STR},
}


def _check_edge_list(v: Any, where: str, length: tuple[int, ...], what: str) -> None:
    """Each entry a list of ``length`` items: integer node indices, then a number."""
    if not isinstance(v, list):
        raise ConfigError(f"{where} must be a list of {what}, got {checks.short(v)}")
    for k, e in enumerate(v):
        if not isinstance(e, list) or len(e) not in length:
            raise ConfigError(f"{where}[{k}] must be {what}, got {checks.short(e)}")
        checks.integer(e[0], f"{where}[{k}][0] (node)", minimum=0)
        checks.integer(e[1], f"{where}[{k}][1] (node)", minimum=0)
        if len(e) == 3:
            checks.real(e[2], f"{where}[{k}][2]")


def _check_value(kind: str, v: Any, where: str) -> None:
    if kind == _NUM:
        checks.real(v, where)
    elif kind in (_INT, _COUNT):
        checks.integer(v, where, minimum=1 if kind == _COUNT else 0)
    elif kind == _STR:
        checks.text(v, where)
    elif kind == _ARR:
        checks.real_array(v, where, finite=True)
    elif kind == "edges":
        _check_edge_list(v, where, (2, 3), "[i, j] or [i, j, weight]")
    elif isinstance(v, list):   # [delay] edge: a number or [[i, j, tau], ...]
        _check_edge_list(v, where, (3,), "[i, j, tau]")
    else:
        checks.real(v, where)


def _check_types(data: dict[str, Any]) -> None:
    """Refuse a value of the wrong type in any known field, naming it (before anything is
    built, so no bare ``float()`` or numpy error reaches the user)."""
    for section, types in _TYPES.items():
        sec = data if section == "top level" else data.get(section, {})
        if not isinstance(sec, dict):
            raise ConfigError(f"[{section}] must be a table, got {checks.short(sec)}")
        topology = section == "network" and "topology" in sec
        for key, v in sec.items():
            kind = types.get(key, _NUM if section == "controller" else None)
            if kind is None or (topology and key != "topology"):
                continue   # unknown keys are reported later; topology parameters by build
            where = key if section == "top level" else f"[{section}] {key}"
            _check_value(kind, v, where)


def _network(sec: dict) -> Network:
    if isinstance(sec, dict) and "topology" in sec:
        from .topologies import build

        params = {k: v for k, v in sec.items() if k != "topology"}
        return build(sec["topology"], **params)  # validates the parameter names
    _check_keys(sec, _SECTIONS["network"], "network")
    given = [k for k in ("laplacian", "adjacency", "edges") if k in sec]
    if len(given) != 1:
        raise ConfigError("[network] needs exactly one of laplacian, adjacency, edges or topology")
    if "laplacian" in sec:
        return Network.from_laplacian(sec["laplacian"])
    if "adjacency" in sec:
        return Network.from_adjacency(sec["adjacency"])
    if "n" not in sec:
        raise ConfigError("[network] edges needs n (the number of nodes)")
    return Network.from_edges(sec["n"], sec["edges"])


def _plant(sec: dict, n: int, dim: int | None = None) -> plants_mod.Plant:
    kind = sec.get("kind", "paper") if isinstance(sec, dict) else None
    if kind == "expression":
        _check_keys(sec, _EXPRESSION_PLANT_KEYS, "plant] (kind = expression")
        if "f" not in sec:
            raise ConfigError("[plant] kind = expression needs f (the drift, e.g. f = \"x**2\")")
        return plants_mod.expression(n, sec["f"], sec.get("g", "1"), sec.get("params"), dim=dim)
    _check_keys(sec, _SECTIONS["plant"], "plant")
    if kind == "paper":
        return plants_mod.paper(n, sec.get("coefficient", 1.0))
    if kind == "single-integrator":
        return plants_mod.single_integrator(n)
    if kind == "linear":
        return plants_mod.linear(n, sec.get("a", 0.0), sec.get("b", 1.0))
    raise ConfigError(f"[plant] kind must be paper, single-integrator, linear or expression; "
                      f"got {kind!r} (plants from Python functions: sidt.plants.custom)")


def _costs(sec: dict, n: int) -> costs_mod.Costs:
    kind = sec.get("kind")
    if kind not in _COST_KEYS:
        raise ConfigError(f"[costs] kind must be one of {', '.join(_COST_KEYS)}; got {kind!r}")
    _check_keys(sec, _COST_KEYS[kind], "costs")
    dim = int(sec.get("dim", 1))
    if kind == "expression":
        if "phi" not in sec:
            raise ConfigError("[costs] kind = expression needs phi (the local cost, e.g. "
                              "phi = \"(x - c)**2\")")
        return costs_mod.expression(n, sec["phi"], dim, sec.get("params"), sec.get("grad"))
    if kind == "quadratic-scalar":
        return costs_mod.quadratic_scalar(n, sec.get("a", 1.0), sec.get("b", 0.0), sec.get("c", 0.0), dim=dim)
    if kind == "table2":
        return costs_mod.table2(n, sec.get("a", 0.0), sec.get("c", 0.0), dim=dim)
    if "Q" not in sec:
        raise ConfigError("[costs] kind = quadratic needs Q")
    return costs_mod.quadratic(n, sec["Q"], sec.get("b", 0.0), sec.get("c", 0.0))


_DELAY_KEYS = {
    "constant": {"kind", "value", "actuator", "edge"},
    "periodic": {"kind", "d0", "amplitude", "omega", "phase"},
    "piecewise-random": {"kind", "d_min", "d_max", "hold", "seed"},
    "sampled": {"kind", "period", "value", "jitter", "seed"},
}


def delay_model_from_dict(sec: dict) -> Any:
    """The [delay] table: ``value`` alone (constant) or ``kind`` = periodic (d0, amplitude,
    omega, phase), piecewise-random (d_min, d_max, hold, seed) or sampled (period, value =
    the delay of the sample, jitter, seed).  Returns None for a constant delay."""
    from .delays import SampledDelay, TimeVaryingDelay

    kind = sec.get("kind", "constant")
    if kind not in _DELAY_KEYS:
        raise ConfigError(f"[delay] kind must be one of {', '.join(_DELAY_KEYS)}; got {kind!r}")
    _check_keys(sec, _DELAY_KEYS[kind], f"delay] (kind = {kind}")
    try:
        if kind == "constant":
            return None
        if kind == "periodic":
            return TimeVaryingDelay.periodic(float(sec["d0"]), float(sec["amplitude"]),
                                             float(sec["omega"]), float(sec.get("phase", 0.0)))
        if kind == "piecewise-random":
            return TimeVaryingDelay.piecewise_random(float(sec["d_min"]), float(sec["d_max"]),
                                                     float(sec["hold"]), int(sec.get("seed", 0)))
        return SampledDelay(float(sec["period"]), float(sec.get("value", 0.0)),
                            float(sec.get("jitter", 0.0)), int(sec.get("seed", 0)))
    except KeyError as exc:
        raise ConfigError(f"[delay] kind = {kind} needs {exc.args[0]}") from None


def problem_from_dict(data: dict[str, Any]) -> Problem:
    """Build a Problem from a parsed scenario (see the module docstring for the format)."""
    _check_keys(data, _TOP, "top level")
    if not isinstance(data.get("tune", {}), dict):   # (read by sidt tune: sidt.tuning.space)
        raise ConfigError(f"[tune] must be a table, got {checks.short(data['tune'])}")
    _check_types(data)
    for key in ("network", "costs"):
        if key not in data:
            raise ConfigError(f"scenario needs a [{key}] table")
    net = _network(data["network"])
    n = net.n
    costs = _costs(data["costs"], n)
    plant = _plant(data.get("plant", {}), n, costs.dim)
    csec = dict(data.get("controller", {}))
    if not isinstance(csec, dict):
        raise ConfigError("[controller] must be a table")
    kind = csec.pop("kind", "sidt")
    if kind in CONTROLLERS:
        _check_keys(csec, {f.name for f in dataclasses.fields(CONTROLLERS[kind])}, "controller")
    ctrl = make_controller(kind, **csec)
    dsec = data.get("delay", {})
    _check_keys(dsec, _SECTIONS["delay"], "delay")
    delay_model = delay_model_from_dict(dsec)
    actuator, edge = dsec.get("actuator"), dsec.get("edge")
    if isinstance(edge, list):  # [[i, j, tau], ...]: what node i receives from j
        import scipy.sparse as sp

        try:
            rows, cols, vals = zip(*[(int(a), int(b), float(c)) for a, b, c in edge])
        except (TypeError, ValueError):
            raise ConfigError("[delay] edge must be a number or a list of [i, j, tau]") from None
        bad = [k for k, (a, b) in enumerate(zip(rows, cols)) if max(a, b) >= net.n]
        if bad:
            raise ConfigError(f"[delay] edge[{bad[0]}] names a node outside 0..{net.n - 1}")
        edge = sp.csr_matrix((vals, (rows, cols)), shape=(net.n, net.n))
    hsec = data.get("history", {})
    _check_keys(hsec, _SECTIONS["history"], "history")
    hkind = hsec.get("kind", "constant")
    if hkind == "constant":
        hist = History.constant(hsec.get("value", 0.0))
    elif hkind == "samples":
        if "times" not in hsec or "values" not in hsec:
            raise ConfigError("[history] kind = samples needs times and values")
        hist = History.from_samples(hsec["times"], hsec["values"])
    else:
        raise ConfigError(f"[history] kind must be constant or samples; got {hkind!r}")
    ssec = data.get("simulation", {})
    _check_keys(ssec, _SECTIONS["simulation"], "simulation")
    solver = SolverOptions(**{k: ssec[k] for k in SOLVER_FIELDS if k in ssec})
    return Problem(
        network=net, plant=plant, costs=costs, controller=ctrl,
        delay=float(dsec.get("value", 0.0)) if delay_model is None else 0.0,
        delay_model=delay_model, actuator_delays=actuator, edge_delays=edge, history=hist,
        history_input=hsec.get("input", "feedback"),
        t_end=float(ssec.get("t_end", 60.0)), final_window=float(ssec.get("final_window", 10.0)),
        name=str(data.get("name", "custom")), description=str(data.get("description", "")),
        solver=solver,
    )


def load_toml(path: str | Path) -> Problem:
    """Read a scenario file."""
    if not isinstance(path, (str, Path)):
        raise ConfigError(f"a scenario file is a path, got {checks.short(path)}")
    p = Path(path)
    data = parse_toml(read_text(p, "scenario file"), p)
    data.setdefault("name", p.stem)
    return problem_from_dict(data)


def read_text(path: Path, what: str) -> str:
    """The text of a UTF-8 file, or a one-line ConfigError (missing, a directory, not
    readable, not UTF-8)."""
    if path.is_dir():
        raise ConfigError(f"{what} {str(path)!r} is a directory; give a .toml file")
    if not path.exists():
        raise ConfigError(f"{what} {str(path)!r} does not exist")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{what} {str(path)!r} cannot be read ({exc.strerror})") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {str(path)!r} is not UTF-8 text (byte 0x{raw[exc.start]:02x} "
                          f"at offset {exc.start}); save it as UTF-8") from None


def parse_toml(text: str, where: str | Path) -> dict[str, Any]:
    """Parse TOML text, or a one-line ConfigError naming ``where``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: invalid TOML ({exc})") from None

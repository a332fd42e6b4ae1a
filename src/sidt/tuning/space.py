"""The search space of a gain tuning: which gains, their bounds and scales, constraints.

Defaults come from the controller's declaration (:class:`sidt.controllers.Gain`: its
``search`` bounds and ``scale``); every numeric gain with search bounds is searched, except
``sigma`` under the ``sign`` switch (the sign law does not read it).  Overrides come from a
scenario file's ``[tune]`` table and from the command line (which wins)::

    [tune]
    gains = ["theta", "eps", "k0"]          # the gains to search (others keep their value)
    constraints = ["eps>=2n"]               # the theorems' eps >= 2n
    [tune.bounds]
    eps = [10.0, 40.0, "linear"]            # [low, high] or [low, high, "log" | "linear"]

A constraint narrows the bounds it speaks about (``eps>=2n`` raises eps's lower bound to
2n), so every sampled gain set satisfies it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

from .. import checks
from ..errors import ConfigError

__all__ = ["GainRange", "SearchSpace", "CONSTRAINTS", "build_space", "parse_bounds"]

#: the constraints a tuning can switch on, with what they mean
CONSTRAINTS = {"eps>=2n": "eps >= 2n, the switching-gain condition of Theorems 1 and 2"}
SCALES = ("log", "linear")
_TUNE_KEYS = ("gains", "constraints", "bounds")


@dataclass(frozen=True)
class GainRange:
    """One searched gain: ``low <= value <= high`` on a ``log`` or ``linear`` scale."""

    name: str
    low: float
    high: float
    scale: str = "log"

    def __post_init__(self) -> None:
        where = f"bounds of {self.name}"
        lo = checks.real(self.low, f"{where} (low)")
        hi = checks.real(self.high, f"{where} (high)")
        if not lo < hi:
            raise ConfigError(f"{where}: low must be < high, got [{lo:g}, {hi:g}]")
        if self.scale not in SCALES:
            raise ConfigError(f"scale of {self.name} must be log or linear, got {self.scale!r}")
        if self.scale == "log" and not lo > 0:
            raise ConfigError(f"{where}: a log scale needs low > 0, got {lo:g} (use linear)")

    def to_dict(self) -> dict[str, Any]:
        """As a dict."""
        return asdict(self)


@dataclass(frozen=True)
class SearchSpace:
    """The searched gains (in order) and the constraints switched on."""

    ranges: tuple[GainRange, ...]
    constraints: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """The searched gains' names."""
        return tuple(r.name for r in self.ranges)

    def distributions(self) -> dict[str, Any]:
        """Optuna distributions of the gains."""
        from optuna.distributions import FloatDistribution

        return {r.name: FloatDistribution(r.low, r.high, log=r.scale == "log")
                for r in self.ranges}

    def contains(self, gains: Mapping[str, float]) -> bool:
        """Whether every searched gain of ``gains`` lies within its bounds."""
        return all(r.low <= float(gains[r.name]) <= r.high for r in self.ranges)

    def to_dict(self) -> dict[str, Any]:
        """As a dict (JSON)."""
        return {"gains": [r.to_dict() for r in self.ranges], "constraints": list(self.constraints)}


def parse_bounds(text: str) -> tuple[str, list]:
    """``NAME=LOW:HIGH[:log|linear]`` (the ``--bounds`` option) as ``(name, [low, high,
    scale?])``."""
    name, eq, rest = text.partition("=")
    parts = rest.split(":")
    if not eq or not name.strip() or len(parts) not in (2, 3):
        raise ConfigError(f"--bounds {text!r}: expected NAME=LOW:HIGH[:log|linear], for "
                          "example eps=10:40:linear")
    try:
        vals: list = [float(parts[0]), float(parts[1])]
    except ValueError:
        raise ConfigError(f"--bounds {text!r}: LOW and HIGH must be numbers") from None
    if len(parts) == 3:
        vals.append(parts[2].strip())
    return name.strip(), vals


def _range(name: str, given: Any, default: GainRange | None) -> GainRange:
    if not isinstance(given, (list, tuple)) or len(given) not in (2, 3):
        raise ConfigError(f"[tune.bounds] {name} must be [low, high] or [low, high, "
                          f"\"log\"|\"linear\"], got {checks.short(given)}")
    scale = given[2] if len(given) == 3 else (default.scale if default else "log")
    return GainRange(name, given[0], given[1], scale)


def build_space(controller: Any, n: int, *, table: Mapping[str, Any] | None = None,
                gains: Sequence[str] | None = None, bounds: Mapping[str, Any] | None = None,
                constraints: Sequence[str] | None = None) -> SearchSpace:
    """The search space for ``controller`` on an ``n``-node network.

    Parameters
    ----------
    controller
        A declared controller (its declaration gives the gains, bounds and scales).
    n : int
        Number of nodes (for ``eps>=2n``).
    table : mapping, optional
        The scenario's ``[tune]`` table (``gains``, ``constraints``, ``bounds``).
    gains, bounds, constraints : optional
        Command-line overrides of the table's entries (``bounds`` merges per gain).
    """
    table = dict(table or {})
    unknown = sorted(set(table) - set(_TUNE_KEYS))
    if unknown:
        raise ConfigError(f"unknown key '{unknown[0]}' in [tune]; valid keys: "
                          f"{', '.join(_TUNE_KEYS)}")
    decl = controller.declaration
    searchable = [g for g in decl.gains if g.numeric and g.search is not None
                  and not (g.name == "sigma" and getattr(controller, "switch", None) == "sign")]
    names = list(gains if gains is not None else table.get("gains", [g.name for g in searchable]))
    if not names or not all(isinstance(x, str) for x in names):
        raise ConfigError(f"the gains to tune must be a non-empty list of names of "
                          f"{decl.name!r}'s gains: {', '.join(decl.gain_names)}")
    for name in names:
        g = decl.gain(name)   # ConfigError listing the valid ones
        if not g.numeric:
            raise ConfigError(f"gain {name!r} is a choice ({', '.join(g.choices)}), not a number "
                              "to tune; set it with --set controller.NAME=VALUE")
    over = dict(table.get("bounds", {}) or {})
    if not isinstance(over, dict):
        raise ConfigError("[tune.bounds] must be a table of NAME = [low, high(, scale)]")
    over.update(bounds or {})
    extra = sorted(set(over) - set(names))
    if extra:
        raise ConfigError(f"bounds given for {extra[0]!r}, which is not tuned; tuned gains: "
                          f"{', '.join(names)}")
    ranges = []
    for name in names:
        g = decl.gain(name)
        default = GainRange(name, *g.search, g.scale) if g.search else None
        if name in over:
            r = _range(name, over[name], default)
        elif default is None:
            raise ConfigError(f"gain {name!r} declares no search bounds; give them with "
                              f"--bounds {name}=LOW:HIGH")
        else:
            r = default
        if g.minimum is not None and (r.low < g.minimum or (g.strict and r.low <= g.minimum)):
            raise ConfigError(f"bounds of {name}: the gain must be {'>' if g.strict else '>='} "
                              f"{g.minimum:g}, got low = {r.low:g}")
        ranges.append(r)
    cons = tuple(constraints if constraints is not None else table.get("constraints", []))
    for c in cons:
        if c not in CONSTRAINTS:
            raise ConfigError(f"unknown constraint {c!r}; valid: {', '.join(CONSTRAINTS)}")
    if "eps>=2n" in cons:
        if "eps" in names:
            ranges = _raise_low(ranges, "eps", 2.0 * n)
        elif not getattr(controller, "eps", -math.inf) >= 2.0 * n:
            raise ConfigError(f"constraint eps>=2n: eps is not tuned and its value "
                              f"{getattr(controller, 'eps', None)} is below 2n = {2 * n}; tune eps "
                              "or set it with --set controller.eps=VALUE")
    return SearchSpace(tuple(ranges), cons)


def _raise_low(ranges: list[GainRange], name: str, low: float) -> list[GainRange]:
    out = []
    for r in ranges:
        if r.name == name:
            if r.high < low:
                raise ConfigError(f"constraint {name}>={low:g} cannot hold within the bounds "
                                  f"[{r.low:g}, {r.high:g}] of {name}; raise its high bound")
            r = GainRange(name, max(r.low, low), r.high, r.scale) if r.low < low else r
            if math.isclose(r.low, r.high):
                raise ConfigError(f"constraint {name}>={low:g} leaves no room in [{r.low:g}, "
                                  f"{r.high:g}]")
        out.append(r)
    return out

"""``--set SECTION.KEY=VALUE``: change one field of a scenario from the command line.

A value is read as a TOML value (``16``, ``1e-3``, ``[1, 2, 1, 2, 1]``, ``"sat"``); text
that is not valid TOML is taken as a string, so ``controller.switch=sat`` works without
quotes.  The changes are applied to the scenario's tables (:meth:`sidt.Problem.to_dict`)
and the result is read back by :func:`sidt.config.problem_from_dict`, so every value is
validated exactly as the same field of a scenario file, and a key the section does not
have is refused with the valid ones listed.

Changing a ``kind`` (``controller.kind``, ``costs.kind``, ``delay.kind``,
``history.kind``) drops the keys of that section the new kind does not have; setting one
way of giving the network (``laplacian``, ``adjacency``, ``edges``, ``topology``) drops
the others.
"""

from __future__ import annotations

import tomllib
from typing import Any, Sequence

from .errors import ConfigError
from .problem import Problem

__all__ = ["parse_assignment", "apply_overrides", "valid_keys"]

_NETWORK_FORMS = ("laplacian", "adjacency", "edges", "topology")
_TOP_KEYS = ("name", "description")
_HISTORY_KEYS = {"constant": {"kind", "value", "input"},
                 "samples": {"kind", "times", "values", "input"}}


def parse_assignment(text: str) -> tuple[str, str, Any]:
    """Split ``SECTION.KEY=VALUE`` (or ``name=VALUE`` / ``description=VALUE``) into
    ``(section, key, value)``; ``section`` is ``""`` for a top-level key.

    Raises
    ------
    ConfigError
        If the text has no ``=`` or no ``SECTION.KEY`` before it.
    """
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError(f"--set {text!r}: expected SECTION.KEY=VALUE, for example "
                          "controller.eps=16")
    lhs, _, rhs = text.partition("=")
    lhs = lhs.strip()
    if lhs in _TOP_KEYS:
        section, key = "", lhs
    else:
        section, dot, key = lhs.partition(".")
        if not dot or not section or not key or "." in key:
            raise ConfigError(f"--set {text!r}: expected SECTION.KEY=VALUE (one dot), for "
                              "example controller.eps=16 or costs.c=[1,2,1,2,1]")
    return section, key, _value(rhs.strip())


def _value(text: str) -> Any:
    """A TOML value, or the text itself where it is not one."""
    if text == "":
        raise ConfigError("--set: the value after '=' is empty")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def valid_keys(section: str, table: dict[str, Any]) -> list[str]:
    """The keys ``section`` accepts, given its current table (its ``kind`` decides for
    controller, costs and delay)."""
    from . import config
    from .controllers import CONTROLLERS

    if section == "controller":
        cls = CONTROLLERS.get(table.get("kind", "sidt"))
        return sorted({"kind", *(cls.declaration.gain_names if cls else ())})
    if section == "costs":
        return sorted(config._COST_KEYS.get(table.get("kind"), {"kind"}))
    if section == "delay":
        kind = table.get("kind", "constant")
        return sorted(config._DELAY_KEYS.get(kind, {"kind"}) | {"kind"})
    if section == "history":
        return sorted(_HISTORY_KEYS.get(table.get("kind", "constant"), {"kind", "input"}))
    if section in config._SECTIONS:
        return sorted(config._SECTIONS[section])
    raise ConfigError(f"--set: unknown section {section!r}; valid: "
                      f"{', '.join(sorted(_sections()))} (or name=, description=)")


def _sections() -> set[str]:
    from . import config

    return {"controller", "costs", *config._SECTIONS}


def _assign(data: dict[str, Any], section: str, key: str, value: Any) -> None:
    """Write one assignment into the scenario tables ``data`` (in place)."""
    if section == "":
        data[key] = value
        return
    if section not in _sections():
        valid_keys(section, {})   # raises, listing the sections
    table = dict(data.get(section, {}))
    if key == "kind" or (section == "network" and key in _NETWORK_FORMS):
        new = {**table, key: value}
        if section == "network":
            table = {k: v for k, v in table.items() if k not in _NETWORK_FORMS and k != "n"}
            if key == "edges" and "n" in data.get("network", {}):
                table["n"] = data["network"]["n"]
        else:
            keep = set(valid_keys(section, new))
            table = {k: v for k, v in table.items() if k in keep}
        table[key] = value
    else:
        if not (section == "network" and "topology" in table):  # (topology parameters:
            allowed = valid_keys(section, table)                 #  the generator checks)
            if key not in allowed:
                raise ConfigError(f"--set {section}.{key}: [{section}] has no key {key!r}; "
                                  f"valid keys: {', '.join(allowed)}")
        table[key] = value
    data[section] = table


def apply_overrides(problem: Problem, assignments: Sequence[str] | None) -> Problem:
    """``problem`` with every ``SECTION.KEY=VALUE`` of ``assignments`` applied, in order
    (see the module docstring); the problem itself when there are none.

    Raises
    ------
    ConfigError
        For a malformed assignment, an unknown section or key (listing the valid ones), or
        a value the scenario's field refuses (the message names the field).
    """
    if not assignments:
        return problem
    from .config import problem_from_dict

    data = problem.to_dict()
    for text in assignments:
        section, key, value = parse_assignment(text)
        _assign(data, section, key, value)
    try:
        return problem_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"--set {', '.join(assignments)}: {exc}") from None

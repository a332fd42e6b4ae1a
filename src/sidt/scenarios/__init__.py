"""Built-in scenarios (TOML files shipped with the package) and loading by name or path.

``load(name_or_path, **overrides)`` accepts Problem fields (``delay``, ``t_end``,
``final_window``, ``history``, ``history_input``), controller gains (``theta``, ``eps``,
``k0``, ``switch``, ``sigma``) and solver settings (``method``, ``dt``, ``save_dt``,
``blowup``) as overrides.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from ..config import load_toml
from ..errors import ConfigError
from ..problem import Problem

__all__ = ["load", "available", "path_of"]


def available() -> list[str]:
    """Names of the built-in scenarios."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def path_of(name: str) -> Path:
    """Path of a built-in scenario file."""
    p = resources.files(__name__) / f"{name}.toml"
    if not p.is_file():
        raise ConfigError(f"unknown scenario {name!r}; built-ins: {', '.join(available())} "
                          "(or give a path to a .toml file)")
    return Path(str(p))


def load(name_or_path: str | Path, **overrides: Any) -> Problem:
    """Load a built-in scenario by name, or a scenario file by path, then apply overrides."""
    s = str(name_or_path)
    path = Path(s) if (s.endswith(".toml") or Path(s).is_file()) else path_of(s)
    problem = load_toml(path)
    return problem.with_(**overrides) if overrides else problem

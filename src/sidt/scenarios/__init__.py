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
    """Load a built-in scenario by name, or a file by path, then apply overrides.

    The file is a scenario (``.toml``) or a result that carries its scenario: a run's
    ``summary.json`` (``sidt run --out``), its ``trajectory.nc``, or ``sidt reproduce``'s
    ``summary.json``, which holds several runs: ``summary.json#K`` picks run K (0-based).
    Read back, a result's scenario runs the same bits.
    """
    s = str(name_or_path)
    base, _, index = s.rpartition("#") if s.rpartition("#")[0].endswith(".json") else (s, "", "")
    if base.endswith((".json", ".nc")):
        problem = _from_result(Path(base), index)
    else:
        path = Path(s) if (s.endswith(".toml") or Path(s).is_file()) else path_of(s)
        problem = load_toml(path)
    return problem.with_(**overrides) if overrides else problem


def _from_result(path: Path, index: str) -> Problem:
    """The scenario a result file carries (see :func:`load`)."""
    import json

    from ..config import problem_from_dict

    if not path.is_file():
        raise ConfigError(f"result file {str(path)!r} does not exist")
    try:
        if path.suffix == ".nc":
            import h5py

            with h5py.File(path, "r") as fh:
                raw = fh.attrs.get("config")
            data = None if raw is None else json.loads(
                raw.decode() if isinstance(raw, bytes) else str(raw))
        else:
            data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:  # (UnicodeDecodeError and JSON errors included)
        raise ConfigError(f"{path}: cannot read it as a sidt result ({type(exc).__name__})") from None
    if path.suffix == ".nc":
        if data is None:
            raise ConfigError(f"{path}: no 'config' attribute (not a sidt trajectory file)")
        config = data
    else:
        config = _pick_run(data, path, index)
    if not isinstance(config, dict):
        raise ConfigError(f"{path}: its 'config' is not a scenario table")
    return problem_from_dict(config)


def _pick_run(data: Any, path: Path, index: str) -> Any:
    """The scenario of a run summary, or of run ``index`` of a reproduce summary."""
    if isinstance(data, dict) and "config" in data and not index:
        return data["config"]
    runs = data.get("runs") if isinstance(data, dict) else None
    if not isinstance(runs, list):
        raise ConfigError(f"{path}: no scenario in it (a sidt summary.json has 'config' or "
                          "'runs')")
    if not index:
        raise ConfigError(f"{path} holds {len(runs)} runs; pick one as {path}#K "
                          f"(K = 0 .. {len(runs) - 1})")
    if not index.isdigit() or int(index) >= len(runs):
        raise ConfigError(f"{path}#{index}: K must be one of 0 .. {len(runs) - 1}")
    run = runs[int(index)]
    if not isinstance(run, dict) or "config" not in run:
        raise ConfigError(f"{path}#{index}: that run has no 'config'")
    return run["config"]

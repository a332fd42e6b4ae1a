"""What the command line shows and writes: safe file names, output-folder checks before
any computation, one ``wrote PATH`` line per file, numbers for people, and the progress
line on an interactive stderr (used by :mod:`sidt.cli`)."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path
from typing import Any

__all__ = ["file_stem"]

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def file_stem(name: str) -> str:
    """A scenario name made safe as part of a file name: no path separators, no leading
    dots (``"../x"`` -> ``"x"``), so outputs stay inside ``--out``."""
    stem = _UNSAFE.sub("_", str(name)).strip("._-")
    return stem[:100] or "scenario"


def _check_out(path: Path | None, flag: str = "--out") -> None:
    """Refuse an output folder that cannot be created or written, before any computation."""
    from .errors import ConfigError

    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{flag} {str(path)!r} is an existing file, not a folder; give a folder")
    parent = path
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"{flag} {str(path)!r} cannot be created: {str(parent)!r} is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{flag} {str(path)!r} is not writable (no permission on "
                          f"{str(parent)!r})")


def _check_scenario_path(scenario: str | None) -> None:
    """A folder given as the scenario is named as such (not as an unknown scenario)."""
    from .errors import ConfigError

    if scenario is not None and Path(scenario).is_dir():
        raise ConfigError(f"scenario {scenario!r} is a directory; give a built-in name (see "
                          "'sidt list') or a scenario .toml file")


def _wrote(path: Path) -> None:
    sys.stderr.write(f"wrote {path}\n")


def _write_json(path: Path, obj: Any) -> None:
    path.write_text(json.dumps(obj, indent=2))
    _wrote(path)


def _wrote_figure(png: Path) -> None:
    """Report a figure and its vector copy (``plots`` writes both)."""
    for p in (png, png.with_suffix(".svg")):
        if p.exists():
            _wrote(p)


def _human(v: Any, none: str = "-") -> str:
    """A value for people: numbers to 4 significant digits, lists element-wise."""
    if v is None:
        return none
    if isinstance(v, bool) or isinstance(v, str):
        return str(v)
    if isinstance(v, (int, float)):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_human(x, none) for x in v) + "]"
    return str(v)


def _progress_on(args: argparse.Namespace) -> bool:
    """Progress is shown on an interactive stderr unless ``--no-progress``."""
    return not getattr(args, "no_progress", False) and sys.stderr.isatty()


class _Progress:
    """A live progress line on stderr (spinner, what runs now, count, elapsed time) that
    keeps moving while a long call runs; a no-op when disabled."""

    def __init__(self, enabled: bool, label: str, total: int | None = None):
        self.enabled, self.label, self.total = enabled, label, total
        self._bar = self._task = None

    def __enter__(self) -> "_Progress":
        if self.enabled:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, SpinnerColumn,
                                       TextColumn, TimeElapsedColumn)

            self._bar = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TimeElapsedColumn(),
                                 console=Console(stderr=True), transient=True)
            self._bar.start()
            self._task = self._bar.add_task(f"{self.label}: starting (the first run compiles "
                                            "or loads the kernel)", total=self.total)
        return self

    def note(self, text: str, advance: int = 1) -> None:
        """Show ``text`` as what runs now and advance the count by ``advance``."""
        if self._bar is not None:
            self._bar.update(self._task, description=f"{self.label}: {text}", advance=advance)

    def __exit__(self, *exc: Any) -> None:
        if self._bar is not None:
            self._bar.stop()

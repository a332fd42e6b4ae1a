"""The disk cache of generated model modules, and their import.

A module is named by a hash of its source and sidt's version (:func:`source_hash`) and lives
in ``$SIDT_CACHE_DIR/expressions`` (default ``~/.cache/sidt``, as :mod:`sidt._cache`; a
temporary directory when that cannot be written).  numba caches the compiled functions next
to sidt's other kernels, so a second process imports the module and loads the machine code
without compiling.  An index (``expressions/index/<request key>``) records which module a
model's description produced, so that process finds it without sympy (:func:`lookup`).
This module imports neither sympy nor numba.  The only state kept is a per-process memo
of the modules imported.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

__all__ = ["cache_directory", "source_hash", "load_module", "request_key", "lookup",
           "remember"]

_MODULES: dict[str, ModuleType] = {}


def cache_directory() -> Path:
    """Where generated model modules live: ``$SIDT_CACHE_DIR/expressions`` (default
    ``~/.cache/sidt/expressions``, as :mod:`sidt._cache`), created if needed; a directory
    under the system's temporary directory when that one cannot be written."""
    base = Path(os.environ.get("SIDT_CACHE_DIR") or Path.home() / ".cache" / "sidt")
    target = base / "expressions"
    try:
        target.mkdir(parents=True, exist_ok=True)
        if os.access(target, os.W_OK):
            return target
    except OSError:
        pass
    fallback = Path(tempfile.gettempdir()) / f"sidt-expressions-{os.getuid()}"
    fallback.mkdir(parents=True, exist_ok=True)
    return fallback


def source_hash(source: str) -> str:
    """The key of a generated module: sha256 of its source (which names sidt's version)."""
    from .. import __version__

    return hashlib.sha256(f"{__version__}\n{source}".encode()).hexdigest()[:20]


def _write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a unique temporary file and an atomic rename, so
    that concurrent writers (sweep workers) never expose a partial file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}-")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


@functools.lru_cache(maxsize=1)
def _generator_digest() -> str:
    """Digest of this package's source: a model's request key changes with the generator."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(path.read_bytes())
    return h.hexdigest()


def request_key(request: dict) -> str:
    """The key of a model as requested (its kind, texts, parameter names and dimension),
    for this sidt version and this generator: what :func:`lookup` finds a module by
    without deriving or generating anything."""
    from .. import __version__

    blob = json.dumps(request, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(f"{__version__}\n{_generator_digest()}\n{blob}".encode()).hexdigest()[:32]


def lookup(key: str) -> tuple[ModuleType, Path, str] | None:
    """The generated module recorded for a request key (:func:`remember`), or None.  A
    second process thereby imports its model without sympy."""
    try:
        digest = (cache_directory() / "index" / key).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None
    if len(digest) != 20 or any(c not in "0123456789abcdef" for c in digest):
        return None
    path = cache_directory() / f"sidt_expr_{digest}.py"
    if not path.is_file():
        return None
    mod, path, found = _import(digest, path)
    return (mod, path, found) if getattr(mod, "SOURCE_HASH", None) == digest else None


def remember(key: str, digest: str) -> None:
    """Record that the request ``key`` generated the module ``digest`` (best effort)."""
    index = cache_directory() / "index"
    try:
        index.mkdir(exist_ok=True)
        _write(index / key, digest + "\n")
    except OSError:
        pass


def load_module(source: str) -> tuple[ModuleType, Path, str]:
    """Write ``source`` to the cache (once) and import it; memoised per process.

    Returns
    -------
    module, path, hash
    """
    digest = source_hash(source)
    path = cache_directory() / f"sidt_expr_{digest}.py"
    if digest not in _MODULES:
        text = source + f'\nSOURCE_HASH = "{digest}"\n'
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            _write(path, text)
    return _import(digest, path)


def _import(digest: str, path: Path) -> tuple[ModuleType, Path, str]:
    """Import the generated module ``digest`` from ``path`` (once per process)."""
    mod = _MODULES.get(digest)
    if mod is not None:
        return mod, Path(mod.__file__), digest
    name = f"sidt_expr_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    _MODULES[digest] = mod
    return mod, path, digest

"""Where numba caches sidt's compiled kernels.

numba invalidates a cached function only when *its own* source file changes, but the
kernels inline the model hooks and controller laws from other modules: after editing a
controller, a stale kernel would silently run the old law.  sidt therefore keys the cache
directory on a digest of all of its modules that hold compiled code:
``$SIDT_CACHE_DIR`` (default ``~/.cache/sidt``) ``/numba-<digest>``.  Setting
``NUMBA_CACHE_DIR`` yourself overrides this (then you own its invalidation).  Only the
three most recent digests are kept.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

__all__ = ["configure_numba_cache"]

_KEEP = 3


def _digest(package_dir: Path) -> str:
    """Digest of every sidt module that holds compiled (numba) code."""
    h = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        data = path.read_bytes()
        if b"njit" in data:
            h.update(str(path.relative_to(package_dir)).encode())
            h.update(data)
    return h.hexdigest()[:16]


def configure_numba_cache() -> str | None:
    """Point numba's cache at a directory keyed on sidt's source digest; return it.

    Without importing numba: when it is not imported yet, the directory goes to numba
    through ``NUMBA_CACHE_DIR`` (which numba reads when it is imported, and processes that
    sidt starts inherit); when it is, through ``numba.config``."""
    if os.environ.get("NUMBA_CACHE_DIR") and "_SIDT_CACHE_SET" not in os.environ:
        return None
    base = Path(os.environ.get("SIDT_CACHE_DIR") or Path.home() / ".cache" / "sidt")
    target = base / f"numba-{_digest(Path(__file__).resolve().parent)}"
    try:
        target.mkdir(parents=True, exist_ok=True)
        old = sorted((p for p in base.glob("numba-*") if p != target and p.is_dir()),
                     key=lambda p: p.stat().st_mtime, reverse=True)
        for stale in old[_KEEP - 1:]:
            shutil.rmtree(stale, ignore_errors=True)
        os.utime(target)
    except OSError:
        return None  # read-only home: numba's default (next to the sources)
    os.environ["NUMBA_CACHE_DIR"] = str(target)
    os.environ["_SIDT_CACHE_SET"] = "1"  # (ours, not the user's: a child recomputes it)
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = str(target)
    return str(target)

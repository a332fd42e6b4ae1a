"""Compact serialisation of per-node data in configurations (scenarios, results, stores)."""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

__all__ = ["MAX_LISTED", "digest", "compact"]

#: lists longer than this are replaced by their length and digest in configurations
MAX_LISTED = 10_000


def digest(*arrays: np.ndarray) -> str:
    """SHA-256 of the arrays' bytes, in order."""
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def compact(obj: Any) -> Any:
    """Replace very long (per-node) lists by ``{"length", "sha256"}`` so configs of
    million-node problems stay small; shorter ones are kept verbatim."""
    if isinstance(obj, dict):
        return {k: compact(v) for k, v in obj.items()}
    if isinstance(obj, list):
        if len(obj) > MAX_LISTED:
            return {"length": len(obj), "sha256": digest(np.asarray(obj, dtype=float))}
        return obj
    return obj

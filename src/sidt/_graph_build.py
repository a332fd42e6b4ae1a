"""Shared pieces of the graph generators (:mod:`sidt.topologies`,
:mod:`sidt.random_graphs`): argument checks, the edge budget, and CSR assembly from node
pairs without forming an n x n array."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from .errors import ConfigError
from .network import Network

#: Refuse graphs expected to have more undirected edges than this (the CSR arrays alone
#: would take 2 |E| * 16 bytes = 6 GiB); lower the density instead.
MAX_EDGES = 2 * 10**8


# ---------------------------------------------------------------------- argument checks
def _int(value: Any, name: str, field: str, minimum: int) -> int:
    """``value`` as an int >= ``minimum``, or a ConfigError naming ``name: field``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or value != int(value):
        raise ConfigError(f"{name}: {field} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ConfigError(f"{name}: {field} must be an integer >= {minimum}, got {int(value)}")
    return int(value)


def _weight(value: Any, name: str) -> float:
    """A finite, positive edge weight."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name}: weight must be a positive number, got {value!r}")
    w = float(value)
    if not (math.isfinite(w) and w > 0):
        raise ConfigError(
            f"{name}: weight must be a positive finite number, got {w:g}; a zero weight is no "
            "edge and a negative one is not allowed"
        )
    return w


def _rng(seed: Any, name: str) -> np.random.Generator:
    """``numpy.random.default_rng(seed)`` for an int >= 0 or a Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ConfigError(
            f"{name}: seed must be a non-negative integer (or a numpy Generator), got {seed!r}"
        )
    return np.random.default_rng(int(seed))


def _check_edge_budget(expected: float, name: str, hint: str) -> None:
    if expected > MAX_EDGES:
        gib = expected * 2 * 16 / 2**30
        raise ConfigError(
            f"{name}: the graph would have about {expected:.3g} edges ({gib:.0f} GiB of CSR "
            f"arrays), more than sidt.topologies.MAX_EDGES = {MAX_EDGES:.0e}; {hint}"
        )


# ---------------------------------------------------------------------- CSR assembly
def _sorted_unique(x: np.ndarray) -> np.ndarray:
    """Sorted distinct values of the int64 array ``x`` (sort + mask; much faster than
    ``numpy.unique`` on 10^7 keys here)."""
    s = np.sort(x)
    if s.size < 2:
        return s
    keep = np.empty(s.size, dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def _pair_keys(n: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Key ``min * n + max`` of each undirected pair (``u != v``)."""
    u = np.asarray(u, dtype=np.int64)
    v = np.asarray(v, dtype=np.int64)
    return np.minimum(u, v) * n + np.maximum(u, v)


def _csr_from_keys(n: int, keys: np.ndarray) -> sp.csr_matrix:
    """Canonical symmetric CSR pattern (data 1) of the pairs with sorted, distinct keys
    ``i * n + j`` (``i < j``): the upper triangle is read off the keys directly, the lower
    one is its transpose (a counting sort), merged row by row.  O(n + |E|)."""
    rows, cols = np.divmod(keys, n)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    upper = sp.csr_matrix((np.ones(keys.size), cols, indptr), shape=(n, n))
    return sp.csr_matrix(upper + upper.T)


def _csr_from_pairs(n: int, u: np.ndarray, v: np.ndarray) -> sp.csr_matrix:
    """Canonical symmetric CSR pattern of the undirected edges ``(u[e], v[e])``, ``u != v``
    (an edge listed twice is kept once)."""
    return _csr_from_keys(n, _sorted_unique(_pair_keys(n, u, v)))


def _network(mat: sp.csr_matrix, weight: float) -> Network:
    """Validated Network from a CSR pattern, every edge with weight ``weight``."""
    return Network.from_csr(mat.indptr, mat.indices, np.full(mat.indices.size, weight))


def _is_connected(mat: sp.csr_matrix) -> bool:
    """Whether the symmetric pattern ``mat`` is connected (one search from node 0)."""
    reached = breadth_first_order(mat, 0, directed=True, return_predecessors=False)
    return reached.size == mat.shape[0]

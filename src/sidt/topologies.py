"""Seeded generators of large communication graphs, built directly as CSR arrays.

Every generator returns a validated :class:`sidt.Network` and works in O(n + |E|) time and
memory with vectorised numpy (the preferential attachment of :func:`barabasi_albert` is a
short compiled loop); no n x n array is ever formed, so 10^6 nodes are routine.  The random
generators take a ``seed`` and give identical CSR arrays for identical arguments.

Generators
----------
ring              k-regular ring lattice (each node linked to its k nearest on each side)
grid2d            rows x cols lattice, optionally periodic (torus)
erdos_renyi       G(n, p), made connected by resampling or by a spanning ring
random_geometric  points uniform in the unit cube, linked when closer than a radius
barabasi_albert   preferential attachment, m edges per new node

:data:`TOPOLOGIES` maps names to generators and :func:`build` calls one by name with keyword
parameters, checking the names (for scenario files)::

    net = sidt.topologies.build("ring", n=10**6, k=2)

Node numbering is 0-based; see each generator for its order.
"""

from __future__ import annotations

import inspect
from typing import Any, Callable

import numpy as np

from ._graph_build import (MAX_EDGES, _check_edge_budget, _csr_from_pairs, _int,  # noqa: F401
                           _network, _weight)
from .errors import ConfigError
from .network import Network
from .random_graphs import barabasi_albert, erdos_renyi, random_geometric

__all__ = [
    "TOPOLOGIES", "build", "ring", "grid2d", "erdos_renyi", "random_geometric",
    "barabasi_albert",
]

def ring(n: int, k: int = 1, weight: float = 1.0) -> Network:
    """The k-regular ring lattice: node ``i`` is linked to ``i +- 1, ..., i +- k`` (mod n).

    Parameters
    ----------
    n : int
        Number of nodes, at least ``2 k + 1`` (so the ``2 k`` neighbours are distinct).
    k : int, default 1
        Neighbours on each side; every node has degree ``2 k``.  ``k = 1`` is the cycle.
    weight : float, default 1.0
        Weight of every edge (positive).

    Returns
    -------
    Network
        ``n`` nodes, ``n k`` edges; deterministic (no seed).

    Raises
    ------
    ConfigError
        If ``k < 1``, ``n < 2 k + 1`` or the weight is not positive.

    Examples
    --------
    >>> ring(6, k=2).degrees().tolist()
    [4, 4, 4, 4, 4, 4]
    """
    k = _int(k, "ring", "k", 1)
    n = _int(n, "ring", "n", 3)
    w = _weight(weight, "ring")
    if n < 2 * k + 1:
        raise ConfigError(
            f"ring: n = {n} is too small for k = {k}; the 2k = {2 * k} neighbours of a node "
            f"are distinct only for n >= 2k + 1 = {2 * k + 1}; lower k or raise n"
        )
    _check_edge_budget(n * k, "ring", "lower k")
    offsets = np.concatenate([np.arange(-k, 0), np.arange(1, k + 1)])
    cols = np.arange(n, dtype=np.int64)[:, None] + offsets  # (n, 2k), increasing per row
    cols %= n  # wrapping rotates each row; re-sort the (short) rows
    cols.sort(axis=1)
    indptr = np.arange(0, 2 * k * n + 1, 2 * k, dtype=np.int64)
    return Network.from_csr(indptr, cols.reshape(-1), np.full(2 * k * n, w))


def grid2d(rows: int, cols: int, periodic: bool = False, weight: float = 1.0) -> Network:
    """The ``rows x cols`` square lattice (4-neighbour), optionally wrapped into a torus.

    Node ``r * cols + c`` sits in row ``r`` and column ``c`` (row-major order) and is linked
    to its left, right, upper and lower neighbours.

    Parameters
    ----------
    rows, cols : int
        Lattice size, ``rows * cols >= 2`` nodes.
    periodic : bool, default False
        Link the last row to the first and the last column to the first (a torus, every node
        of degree 4).  Needs ``rows >= 3`` and ``cols >= 3``.
    weight : float, default 1.0
        Weight of every edge (positive).

    Returns
    -------
    Network
        Without ``periodic``: corners have degree 2, other border nodes 3, interior nodes 4
        (a single row or column is a path).  With ``periodic``: all degrees 4.

    Raises
    ------
    ConfigError
        If a size is not a positive integer, the grid has one node, or ``periodic`` is
        asked for with fewer than 3 rows or columns (the wrap-around edge would repeat an
        edge or be a self-loop).
    """
    rows = _int(rows, "grid2d", "rows", 1)
    cols = _int(cols, "grid2d", "cols", 1)
    w = _weight(weight, "grid2d")
    if not isinstance(periodic, (bool, np.bool_)):
        raise ConfigError(f"grid2d: periodic must be true or false, got {periodic!r}")
    if rows * cols < 2:
        raise ConfigError("grid2d: rows * cols must be at least 2 (a network needs 2 nodes)")
    if periodic and (rows < 3 or cols < 3):
        raise ConfigError(
            f"grid2d: periodic=True needs rows >= 3 and cols >= 3, got rows = {rows}, "
            f"cols = {cols}; with fewer the wrap-around edge repeats an edge or is a "
            "self-loop; use periodic=False"
        )
    n = rows * cols
    _check_edge_budget(2 * n, "grid2d", "use fewer rows or columns")
    node = np.arange(n, dtype=np.int64).reshape(rows, cols)
    if periodic:
        right = (node, np.roll(node, -1, axis=1))
        down = (node, np.roll(node, -1, axis=0))
    else:
        right = (node[:, :-1], node[:, 1:])
        down = (node[:-1, :], node[1:, :])
    u = np.concatenate([right[0].ravel(), down[0].ravel()])
    v = np.concatenate([right[1].ravel(), down[1].ravel()])
    return _network(_csr_from_pairs(n, u, v), w)


# ---------------------------------------------------------------------- registry
#: Generators by name, for :func:`build` and scenario files.
TOPOLOGIES: dict[str, Callable[..., Network]] = {
    "ring": ring,
    "grid2d": grid2d,
    "erdos_renyi": erdos_renyi,
    "random_geometric": random_geometric,
    "barabasi_albert": barabasi_albert,
}


def build(name: str, **params: Any) -> Network:
    """Build the topology ``name`` from keyword parameters, checking their names.

    Parameters
    ----------
    name : str
        A key of :data:`TOPOLOGIES`.
    **params
        Keyword arguments of that generator (see its docstring).

    Returns
    -------
    Network

    Raises
    ------
    ConfigError
        If ``name`` is unknown, a parameter name is not one of the generator's, or a required
        parameter is missing (the message lists the valid ones); or the generator rejects a
        value.

    Examples
    --------
    >>> build("grid2d", rows=3, cols=4).n
    12
    """
    if not isinstance(name, str) or name not in TOPOLOGIES:
        raise ConfigError(f"topology must be one of {', '.join(TOPOLOGIES)}; got {name!r}")
    fn = TOPOLOGIES[name]
    sig = inspect.signature(fn)
    valid = list(sig.parameters)
    unknown = [k for k in params if k not in sig.parameters]
    if unknown:
        raise ConfigError(
            f"topology {name!r} has no parameter {', '.join(map(repr, unknown))}; valid "
            f"parameters: {', '.join(valid)}"
        )
    missing = [k for k, prm in sig.parameters.items()
               if prm.default is inspect.Parameter.empty and k not in params]
    if missing:
        raise ConfigError(
            f"topology {name!r} needs parameter {', '.join(missing)} (valid parameters: "
            f"{', '.join(valid)})"
        )
    return fn(**params)

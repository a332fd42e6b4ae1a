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
import math
import numbers
from typing import Any, Callable

import numba as nb
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .errors import ConfigError
from .network import Network

__all__ = [
    "TOPOLOGIES", "build", "ring", "grid2d", "erdos_renyi", "random_geometric",
    "barabasi_albert",
]

#: Refuse graphs expected to have more undirected edges than this (the CSR arrays alone
#: would take 2 |E| * 16 bytes = 6 GiB); lower the density instead.
MAX_EDGES = 2 * 10**8

#: Below this number of node pairs n (n - 1) / 2, :func:`erdos_renyi` tests every pair.
_PAIRWISE_LIMIT = 4_000_000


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


# ---------------------------------------------------------------------- generators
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


def _gnp_keys(n: int, p: float, rng: np.random.Generator) -> np.ndarray:
    """One G(n, p) sample as the sorted pair keys ``i * n + j`` (``i < j``) of its edges."""
    n_pairs = n * (n - 1) // 2
    if n_pairs <= _PAIRWISE_LIMIT or p > 0.5:
        # every pair tested with one uniform, in blocks of whole rows of <= ~4e6 pairs
        # (row i holds the pairs (i, i+1), ..., (i, n-1))
        per_row = np.arange(n - 1, 0, -1, dtype=np.int64)
        start = np.concatenate([[0], np.cumsum(per_row)])  # first pair of each row
        out = []
        i0 = 0
        while i0 < n - 1:
            i1 = max(i0 + 1, int(np.searchsorted(start, start[i0] + _PAIRWISE_LIMIT, "right")) - 1)
            i1 = min(i1, n - 1)
            hit = np.flatnonzero(rng.random(int(start[i1] - start[i0])) < p) + start[i0]
            row = np.searchsorted(start, hit, "right") - 1
            out.append(row * n + row + 1 + (hit - start[row]))
            i0 = i1
        return np.concatenate(out)
    # sparse regime: the edge count is Binomial(N, p); given the count, the edge set is a
    # uniform subset of that size.  Each round draws as many uniform pairs as are still
    # missing and keeps the new distinct ones; it never overshoots and treats all pairs
    # alike, so the final set is uniform.  p <= 1/2 makes every round at least halve the
    # shortfall (in expectation); a sparse graph needs two or three rounds.
    target = int(rng.binomial(n_pairs, p))
    keys = np.empty(0, dtype=np.int64)
    while keys.size < target:
        need = target - keys.size
        a = rng.integers(0, n, size=need, dtype=np.int64)
        b = rng.integers(0, n, size=need, dtype=np.int64)
        ok = a != b
        new = _sorted_unique(_pair_keys(n, a[ok], b[ok]))
        if keys.size:
            pos = np.searchsorted(keys, new)
            seen = keys[np.minimum(pos, keys.size - 1)] == new
            new, pos = new[~seen], pos[~seen]
            keys = np.insert(keys, pos, new)
        else:
            keys = new
    return keys


def erdos_renyi(
    n: int,
    p: float | None = None,
    *,
    mean_degree: float | None = None,
    seed: int | np.random.Generator = 0,
    connect: str = "resample",
    max_tries: int = 20,
    weight: float = 1.0,
) -> Network:
    """A connected Erdos-Renyi graph G(n, p): each pair of nodes linked independently.

    Parameters
    ----------
    n : int
        Number of nodes (>= 2).
    p : float, optional
        Edge probability in (0, 1].  Give exactly one of ``p`` and ``mean_degree``.
    mean_degree : float, optional
        Expected degree ``p (n - 1)``; sets ``p = mean_degree / (n - 1)``.
    seed : int or numpy.random.Generator, default 0
        Seed of the random stream; equal arguments give identical graphs.
    connect : {"resample", "ring"}, default "resample"
        How connectivity is ensured.  ``"resample"``: draw up to ``max_tries`` samples from
        the seeded stream and return the first connected one, so the result is G(n, p)
        conditioned on being connected.  ``"ring"``: draw one sample and add the edges of a
        spanning cycle through the nodes in a random order (edges already present are kept
        once); the mean degree then grows by up to 2 and every degree is >= 2.
    max_tries : int, default 20
        Samples drawn by ``"resample"`` before giving up.
    weight : float, default 1.0
        Weight of every edge (positive).

    Returns
    -------
    Network

    Raises
    ------
    ConfigError
        For invalid parameters; and with ``"resample"`` when a connected sample is hopeless
        (checked before sampling from the expected number of isolated nodes
        ``n (1 - p)^(n - 1)``: a sample is connected with probability at most about
        ``exp(-n (1 - p)^(n - 1))``) or none of the ``max_tries`` samples was connected.
        The message suggests ``mean_degree`` above ``ln n`` or ``connect="ring"``.

    Notes
    -----
    For ``n (n - 1) / 2 <= 4e6`` pairs each pair is tested with one uniform draw; above, the
    number of edges is drawn from Binomial(n (n - 1) / 2, p) and that many distinct pairs are
    drawn uniformly, in O(|E|) time and memory.  Both give exactly G(n, p) (different
    streams, so the two regimes are not comparable sample by sample).  G(n, p) is connected
    with high probability once ``mean_degree`` exceeds ``ln n`` by a few units
    (about ``exp(-exp(-c))`` for ``mean_degree = ln n + c``).
    """
    name = "erdos_renyi"
    n = _int(n, name, "n", 2)
    if (p is None) == (mean_degree is None):
        raise ConfigError(
            f"{name}: give exactly one of p and mean_degree (p = mean_degree / (n - 1))"
        )
    if p is not None:
        if isinstance(p, bool) or not isinstance(p, numbers.Real) or not 0 < float(p) <= 1:
            raise ConfigError(f"{name}: p must be a probability in (0, 1], got {p!r}")
        prob = float(p)
    else:
        if (isinstance(mean_degree, bool) or not isinstance(mean_degree, numbers.Real)
                or not 0 < float(mean_degree) <= n - 1):
            raise ConfigError(
                f"{name}: mean_degree must be a number in (0, n - 1] = (0, {n - 1}], "
                f"got {mean_degree!r}"
            )
        prob = float(mean_degree) / (n - 1)
    if connect not in ("resample", "ring"):
        raise ConfigError(f"{name}: connect must be 'resample' or 'ring', got {connect!r}")
    max_tries = _int(max_tries, name, "max_tries", 1)
    w = _weight(weight, name)
    rng = _rng(seed, name)
    n_pairs = n * (n - 1) // 2
    _check_edge_budget(prob * n_pairs, name, "lower p or mean_degree")
    suggest = math.ceil(math.log(n) + 3)
    hint = (f"raise mean_degree above ln(n) = {math.log(n):.1f} (e.g. mean_degree = {suggest}, "
            f"connected with probability ~95%) or pass connect='ring' to add a spanning ring")

    if connect == "ring":
        keys = _gnp_keys(n, prob, rng)
        order = rng.permutation(n)
        cycle = _pair_keys(n, order, np.roll(order, -1))
        return _network(_csr_from_keys(n, _sorted_unique(np.concatenate([keys, cycle]))), w)

    isolated = n * math.exp((n - 1) * math.log1p(-prob)) if prob < 1 else 0.0
    p_conn = math.exp(-isolated)
    if 1.0 - (1.0 - p_conn) ** max_tries < 1e-3:
        raise ConfigError(
            f"{name}: with n = {n} and p = {prob:.3g} (mean degree {prob * (n - 1):.3g}) a "
            f"sample has about {isolated:.3g} isolated nodes and is connected with probability "
            f"about {p_conn:.2g}; {hint}"
        )
    for _ in range(max_tries):
        mat = _csr_from_keys(n, _gnp_keys(n, prob, rng))
        if _is_connected(mat):
            return _network(mat, w)
    raise ConfigError(
        f"{name}: none of {max_tries} samples with n = {n}, p = {prob:.3g} (mean degree "
        f"{prob * (n - 1):.3g}, seed {seed!r}) was connected; {hint}, or raise max_tries"
    )


def _unit_ball_volume(dim: int) -> float:
    return math.pi ** (dim / 2) / math.gamma(dim / 2 + 1)


def random_geometric(
    n: int,
    radius: float,
    seed: int | np.random.Generator = 0,
    dim: int = 2,
    *,
    periodic: bool = False,
    weight: float = 1.0,
) -> Network:
    """A random geometric graph: ``n`` points uniform in ``[0, 1)^dim``, linked when their
    Euclidean distance is at most ``radius``.

    Parameters
    ----------
    n : int
        Number of nodes (>= 2).
    radius : float
        Connection radius (> 0).  The graph is connected with high probability above about
        ``r_c = (ln n / (n V_dim))^(1/dim)`` (``V_dim`` the volume of the unit ball; for
        dim = 2, ``sqrt(ln n / (pi n))``), with a margin for the boundary unless periodic.
    seed : int or numpy.random.Generator, default 0
        Seed; the points are ``numpy.random.default_rng(seed).random((n, dim))``, numbered
        by grid cell (see Notes).
    dim : int, default 2
        Dimension of the cube.
    periodic : bool, default False
        Measure distances on the torus (no boundary effects).
    weight : float, default 1.0
        Weight of every edge (positive).

    Returns
    -------
    Network

    Raises
    ------
    ConfigError
        For invalid parameters, or when the sample is disconnected; the message gives
        ``r_c`` and suggests a larger radius (or another seed).

    Notes
    -----
    Pairs come from :meth:`scipy.spatial.cKDTree.query_pairs`, in O(n log n + |E|).

    Nodes are numbered so that neighbours get nearby indices (cache locality in the
    simulation kernels and in validation): the points are stably sorted by the cell
    ``floor(x / radius)`` of a grid of side ``radius``, first coordinate slowest, i.e.
    ``order = numpy.lexsort(cell.T[::-1])`` and node ``i`` is point ``order[i]``.
    """
    from scipy.spatial import cKDTree

    name = "random_geometric"
    n = _int(n, name, "n", 2)
    dim = _int(dim, name, "dim", 1)
    if isinstance(radius, bool) or not isinstance(radius, numbers.Real) or not (
            math.isfinite(radius) and radius > 0):
        raise ConfigError(f"{name}: radius must be a positive number, got {radius!r}")
    radius = float(radius)
    if not isinstance(periodic, (bool, np.bool_)):
        raise ConfigError(f"{name}: periodic must be true or false, got {periodic!r}")
    w = _weight(weight, name)
    rng = _rng(seed, name)
    vol = _unit_ball_volume(dim)
    _check_edge_budget(n * (n - 1) / 2 * min(1.0, vol * radius**dim), name, "use a smaller radius")
    if periodic and radius >= 0.5:
        raise ConfigError(
            f"{name}: with periodic=True the radius must be below 0.5, got {radius:g}"
        )
    points = rng.random((n, dim))
    cell = np.floor(points / radius).astype(np.int64)
    points = points[np.lexsort(cell.T[::-1])]
    tree = cKDTree(points, boxsize=1.0 if periodic else None)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    mat = _csr_from_pairs(n, pairs[:, 0], pairs[:, 1])
    if not _is_connected(mat):
        ncomp, labels = connected_components(mat, directed=True, connection="weak")
        other = int(np.flatnonzero(labels != labels[0])[0])
        r_c = (math.log(n) / (n * vol)) ** (1.0 / dim)
        raise ConfigError(
            f"{name}: n = {n}, radius = {radius:g} (seed {seed!r}) gives a disconnected graph "
            f"({ncomp} components; node {other} cannot be reached from node 0); use a larger "
            f"radius: connectivity needs about r_c = (ln n / (n V_d))^(1/d) = {r_c:.3g}, "
            f"try radius = {1.5 * r_c:.3g} or more (or another seed)"
        )
    return _network(mat, w)


@nb.njit(cache=True)
def _attach(n, m, u, src, dst, rep, mark):  # pragma: no cover - compiled
    """Preferential attachment with the pre-drawn uniforms ``u``; returns how many were used,
    or -1 when ``u`` ran out (the caller retries with more)."""
    ne = 0
    nr = 0
    for leaf in range(1, m + 1):  # initial star: hub 0 linked to 1..m
        src[ne] = 0
        dst[ne] = leaf
        ne += 1
        rep[nr] = 0
        rep[nr + 1] = leaf
        nr += 2
    pos = 0
    for s in range(m + 1, n):
        got = 0
        while got < m:
            if pos >= u.size:
                return -1
            r = int(u[pos] * nr)
            pos += 1
            if r >= nr:
                r = nr - 1
            t = rep[r]  # uniform over edge endpoints: proportional to degree
            if mark[t] != s:
                mark[t] = s
                src[ne] = s
                dst[ne] = t
                ne += 1
                got += 1
        for e in range(ne - m, ne):  # degrees grow only after all m targets are picked
            rep[nr] = dst[e]
            rep[nr + 1] = s
            nr += 2
    return pos


def barabasi_albert(
    n: int, m: int, seed: int | np.random.Generator = 0, weight: float = 1.0
) -> Network:
    """A Barabasi-Albert preferential-attachment graph.

    Starts from a star (node 0 linked to nodes ``1..m``); each further node ``s = m+1, ...,
    n-1`` links to ``m`` distinct earlier nodes, each drawn with probability proportional to
    its current degree (the construction of :func:`networkx.barabasi_albert_graph`, with a
    different random stream).

    Parameters
    ----------
    n : int
        Number of nodes, ``n > m``.
    m : int
        Edges added per new node (>= 1); the minimum degree is ``m`` and the graph has
        ``m (n - m)`` edges.  ``m = 1`` gives a tree.
    seed : int or numpy.random.Generator, default 0
        Seed; equal arguments give identical graphs.
    weight : float, default 1.0
        Weight of every edge (positive).

    Returns
    -------
    Network
        Connected by construction; degrees follow a power law with exponent about 3.

    Raises
    ------
    ConfigError
        For invalid parameters.

    Notes
    -----
    The uniforms are drawn with numpy and consumed by a compiled (numba) loop, O(n m) time;
    the first call in a fresh environment compiles it (about a second; cached on disk).
    """
    name = "barabasi_albert"
    m = _int(m, name, "m", 1)
    n = _int(n, name, "n", 2)
    if n <= m:
        raise ConfigError(
            f"{name}: n must be larger than m, got n = {n}, m = {m}; raise n or lower m"
        )
    w = _weight(weight, name)
    rng = _rng(seed, name)
    n_edges = m * (n - m)
    _check_edge_budget(n_edges, name, "lower m")
    src = np.empty(n_edges, dtype=np.int64)
    dst = np.empty(n_edges, dtype=np.int64)
    rep = np.empty(2 * n_edges, dtype=np.int64)
    size = n_edges + n_edges // 8 + 1024
    state = rng.bit_generator.state
    while True:
        u = rng.random(size)
        mark = np.full(n, -1, dtype=np.int64)
        if _attach(n, m, u, src, dst, rep, mark) >= 0:
            break
        # rare (many rejected duplicates): redraw a longer stream with the same start, so the
        # result depends only on the seed
        rng.bit_generator.state = state
        size *= 2
    return _network(_csr_from_pairs(n, src, dst), w)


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

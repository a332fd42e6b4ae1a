"""The seeded random graph generators of :mod:`sidt.topologies`: Erdős–Rényi G(n, p),
random geometric graphs in the unit cube and Barabási–Albert preferential attachment,
built directly as CSR arrays in O(n + |E|) (see :mod:`sidt.topologies`)."""

from __future__ import annotations

import math
import numbers

import numba as nb
import numpy as np
from scipy.sparse.csgraph import connected_components

from ._graph_build import (_int, _weight, _rng, _check_edge_budget, _sorted_unique, _pair_keys, _csr_from_keys, _csr_from_pairs, _network, _is_connected)
from .errors import ConfigError
from .network import Network

__all__ = ["erdos_renyi", "random_geometric", "barabasi_albert"]

#: Below this number of node pairs n (n - 1) / 2, :func:`erdos_renyi` tests every pair.
_PAIRWISE_LIMIT = 4_000_000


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

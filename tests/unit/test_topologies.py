"""Large-network support: sparse-only validation, Network.from_csr, sidt.topologies."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import pdist, squareform

import sidt
from sidt import ConfigError, Network
from sidt import topologies as T

BIG = 10**6


# ---------------------------------------------------------------------- helpers
def assert_canonical(net: Network) -> None:
    """CSR invariants every Network must satisfy: dtypes, sorted rows, no diagonal,
    symmetric, positive weights, connected."""
    assert net.indptr.dtype == np.int64 and net.indices.dtype == np.int64
    assert net.weights.dtype == np.float64
    assert net.indptr[0] == 0 and net.indptr[-1] == net.indices.size == net.weights.size
    rows = np.repeat(np.arange(net.n), net.degrees())
    same_row = rows[1:] == rows[:-1]
    assert np.all(np.diff(net.indices)[same_row] > 0), "indices not strictly sorted per row"
    assert not np.any(net.indices == rows), "diagonal entry"
    assert np.all(net.weights > 0)
    A = net.adjacency()
    assert (A != A.T).nnz == 0, "not symmetric"
    assert connected_components(A, directed=False)[0] == 1


def csr_equal(a: Network, b: Network) -> bool:
    return (np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
            and np.array_equal(a.weights, b.weights))


def expected_bytes(n: int, n_edges: int) -> int:
    return (n + 1) * 8 + 2 * n_edges * 16


# ---------------------------------------------------------------------- ring
@pytest.mark.parametrize("n, k", [(3, 1), (5, 2), (7, 3), (10, 1), (10, 4), (101, 5)])
def test_ring_degrees_and_neighbours(n, k):
    net = T.ring(n, k=k)
    assert_canonical(net)
    assert net.n == n and net.n_edges == n * k
    assert np.all(net.degrees() == 2 * k)
    for i in (0, n // 2, n - 1):
        want = sorted({(i + o) % n for o in range(-k, k + 1) if o})
        assert net.indices[net.indptr[i]:net.indptr[i + 1]].tolist() == want
    assert net.memory_bytes() == expected_bytes(n, n * k)


def test_ring_weight_and_errors():
    assert np.all(T.ring(6, weight=2.5).weights == 2.5)
    with pytest.raises(ConfigError, match=r"ring: n = 4 is too small for k = 2.*n >= 2k \+ 1 = 5"):
        T.ring(4, k=2)
    with pytest.raises(ConfigError, match="ring: k must be an integer >= 1"):
        T.ring(10, k=0)
    with pytest.raises(ConfigError, match="ring: n must be an integer >= 3, got 2.5"):
        T.ring(2.5)
    with pytest.raises(ConfigError, match="ring: weight must be a positive finite number"):
        T.ring(5, weight=0.0)


def test_ring_million_nodes_memory():
    """10^6 nodes: CSR of exactly (n+1)*8 + 2|E|*16 bytes, and construction (validation
    included) never allocates anything close to a dense n x n array."""
    T.ring(10)  # warm-up outside the traced region
    tracemalloc.start()
    try:
        net = T.ring(BIG)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert net.n == BIG and net.n_edges == BIG
    assert net.memory_bytes() == expected_bytes(BIG, BIG) == 40_000_008
    assert np.all(net.degrees() == 2)
    assert net.indices[:2].tolist() == [1, BIG - 1] and net.indices[-2:].tolist() == [0, BIG - 2]
    # temporaries of a few CSR sizes (measured ~3.6x); a dense row alone would be 8 MB per
    # node, the full matrix 8 TB
    assert peak < 8 * net.memory_bytes()


def test_million_node_constructors_are_sparse_only():
    """from_adjacency / from_laplacian / from_csr on 10^6-node sparse input, accepting and
    rejecting: any densification would need terabytes and fail."""
    ring = T.ring(BIG, k=2)
    A, L = ring.adjacency(), ring.laplacian()
    for net in (Network.from_adjacency(A), Network.from_laplacian(L),
                Network.from_csr(A.indptr, A.indices, A.data)):
        assert csr_equal(net, ring)
    bad = A.copy()
    bad.data[bad.indptr[0]] = 3.0  # entry [0,1] (row 0 is 1, 2, n-2, n-1): now asymmetric
    with pytest.raises(ConfigError, match=r"not symmetric: entry \[0,1\] = 3 but \[1,0\] = 1"):
        Network.from_adjacency(bad)
    with pytest.raises(ConfigError, match=r"not symmetric: entry \[0,1\] = 3 but \[1,0\] = 1"):
        Network.from_csr(bad.indptr, bad.indices, bad.data)
    # cut the cycle at (0, 1) and (h, h + 1): two arcs
    coo = T.ring(BIG).adjacency().tocoo()
    h = BIG // 2
    cut = np.zeros(coo.nnz, bool)
    for i, j in ((0, 1), (h, h + 1)):
        cut |= ((coo.row == i) & (coo.col == j)) | ((coo.row == j) & (coo.col == i))
    two = sp.csr_matrix((coo.data[~cut], (coo.row[~cut], coo.col[~cut])), shape=coo.shape)
    msg = r"disconnected graph \(2 components; node 1 cannot be reached from node 0\)"
    with pytest.raises(ConfigError, match=msg):
        Network.from_adjacency(two)
    with pytest.raises(ConfigError, match=msg):
        Network.from_laplacian(sp.diags(np.asarray(two.sum(axis=1)).ravel()) - two)


# ---------------------------------------------------------------------- grid
@pytest.mark.parametrize("rows, cols", [(2, 2), (3, 4), (5, 7), (10, 10)])
def test_grid_degrees(rows, cols):
    net = T.grid2d(rows, cols)
    assert_canonical(net)
    assert net.n == rows * cols
    assert net.n_edges == rows * (cols - 1) + cols * (rows - 1)
    deg = net.degrees().reshape(rows, cols)
    corners = deg[[0, 0, -1, -1], [0, -1, 0, -1]]
    assert np.all(corners == 2)
    border = np.concatenate([deg[0, 1:-1], deg[-1, 1:-1], deg[1:-1, 0], deg[1:-1, -1]])
    assert np.all(border == 3)
    assert np.all(deg[1:-1, 1:-1] == 4)
    # row-major numbering: node r*cols + c is linked to its lattice neighbours
    r, c = rows // 2, cols // 2
    i = r * cols + c
    want = sorted(rr * cols + cc for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1))
                  if 0 <= rr < rows and 0 <= cc < cols)
    assert net.indices[net.indptr[i]:net.indptr[i + 1]].tolist() == want


@pytest.mark.parametrize("rows, cols", [(3, 3), (3, 5), (8, 6)])
def test_grid_periodic_all_degree_four(rows, cols):
    net = T.grid2d(rows, cols, periodic=True)
    assert_canonical(net)
    assert np.all(net.degrees() == 4) and net.n_edges == 2 * rows * cols
    assert set(net.indices[net.indptr[0]:net.indptr[1]].tolist()) == {1, cols - 1, cols,
                                                                         (rows - 1) * cols}


def test_grid_line_and_errors():
    line = T.grid2d(1, 5)
    assert line.degrees().tolist() == [1, 2, 2, 2, 1]
    with pytest.raises(ConfigError, match="periodic=True needs rows >= 3 and cols >= 3"):
        T.grid2d(2, 5, periodic=True)
    with pytest.raises(ConfigError, match="rows \\* cols must be at least 2"):
        T.grid2d(1, 1)
    with pytest.raises(ConfigError, match="grid2d: cols must be an integer >= 1"):
        T.grid2d(3, 0)


# ---------------------------------------------------------------------- random generators
RANDOM_CASES = [
    ("erdos_renyi", dict(n=300, p=0.05)),              # every pair tested
    ("erdos_renyi", dict(n=3000, mean_degree=12)),     # 4.5e6 pairs: sampled edge set
    ("erdos_renyi", dict(n=500, mean_degree=2, connect="ring")),
    ("random_geometric", dict(n=400, radius=0.12)),
    ("random_geometric", dict(n=300, radius=0.3, dim=3, periodic=True)),
    ("barabasi_albert", dict(n=500, m=1)),
    ("barabasi_albert", dict(n=2000, m=3)),
]


@pytest.mark.parametrize("name, params", RANDOM_CASES)
def test_random_generators_seeded(name, params):
    a = T.build(name, seed=7, **params)
    b = T.build(name, seed=7, **params)
    c = T.build(name, seed=8, **params)
    assert_canonical(a)
    assert csr_equal(a, b), "same seed must give an identical CSR"
    assert not csr_equal(a, c), "another seed should give another graph"
    assert a.memory_bytes() == expected_bytes(a.n, a.n_edges)
    gen = np.random.default_rng(7)
    assert csr_equal(a, T.build(name, seed=gen, **params))  # a Generator is used as is


def test_erdos_renyi_statistics():
    # both regimes: edge count and degree close to p * pairs and p * (n - 1)
    for n, p in ((400, 0.04), (3000, 0.004)):
        nets = [T.erdos_renyi(n, p, seed=s) for s in range(6)]
        pairs = n * (n - 1) / 2
        mean_edges = np.mean([g.n_edges for g in nets])
        assert abs(mean_edges - p * pairs) < 4 * np.sqrt(p * pairs / 6)
    dense = T.erdos_renyi(40, 0.9, seed=1)
    assert dense.n_edges > 0.8 * 780
    full = T.erdos_renyi(12, 1.0)
    assert np.all(full.degrees() == 11)


def test_erdos_renyi_ring_connects():
    net = T.erdos_renyi(2000, mean_degree=1.0, seed=3, connect="ring")
    assert_canonical(net)
    assert net.degrees().min() >= 2
    assert 2000 * 1.2 < net.n_edges < 2000 * 1.8  # ~n/2 random edges + the n ring edges


def test_erdos_renyi_errors():
    with pytest.raises(ConfigError, match=r"exactly one of p and mean_degree"):
        T.erdos_renyi(10)
    with pytest.raises(ConfigError, match=r"exactly one of p and mean_degree"):
        T.erdos_renyi(10, 0.5, mean_degree=3)
    with pytest.raises(ConfigError, match=r"p must be a probability in \(0, 1\]"):
        T.erdos_renyi(10, 1.5)
    with pytest.raises(ConfigError, match=r"connect must be 'resample' or 'ring'"):
        T.erdos_renyi(10, 0.5, connect="tree")
    # hopeless: refused before sampling, with the fix in the message
    with pytest.raises(ConfigError, match=r"connected with probability about .*raise "
                                          r"mean_degree above ln\(n\) = 9\.2.*connect='ring'"):
        T.erdos_renyi(10_000, mean_degree=3)
    # possible but unlucky: every try disconnected
    with pytest.raises(ConfigError, match=r"none of 1 samples .* was connected.*max_tries"):
        T.erdos_renyi(60, mean_degree=3.5, seed=0, max_tries=1)
    with pytest.raises(ConfigError, match="seed must be a non-negative integer"):
        T.erdos_renyi(10, 0.5, seed=-1)


def test_random_geometric_edges_match_positions():
    """The documented numbering lets one recompute the points: edges are exactly the pairs
    at distance <= radius (checked by brute force)."""
    n, radius, seed = 300, 0.15, 11
    net = T.random_geometric(n, radius, seed=seed)
    pts = np.random.default_rng(seed).random((n, 2))
    cell = np.floor(pts / radius).astype(np.int64)
    pts = pts[np.lexsort(cell.T[::-1])]
    close = squareform(pdist(pts)) <= radius
    np.fill_diagonal(close, False)
    np.testing.assert_array_equal(net.adjacency().toarray() > 0, close)


def test_random_geometric_disconnected_suggests_radius():
    with pytest.raises(ConfigError, match=r"gives a disconnected graph .*use a larger radius: "
                                          r"connectivity needs about r_c = .* try radius ="):
        T.random_geometric(500, 0.02)
    with pytest.raises(ConfigError, match="radius must be a positive number"):
        T.random_geometric(50, -0.1)


def test_barabasi_albert_structure():
    n, m = 3000, 3
    net = T.barabasi_albert(n, m, seed=5)
    assert_canonical(net)
    assert net.n_edges == m * (n - m)
    deg = net.degrees()
    assert deg.min() == m and deg.max() > 10 * m  # hubs
    # node s > m links to m earlier nodes (its smallest m neighbours are < s)
    for s in (m + 1, n // 2, n - 1):
        nb = net.indices[net.indptr[s]:net.indptr[s + 1]]
        assert np.sum(nb < s) == m
    tree = T.barabasi_albert(200, 1, seed=1)
    assert tree.n_edges == 199
    with pytest.raises(ConfigError, match="n must be larger than m"):
        T.barabasi_albert(3, 3)


# ---------------------------------------------------------------------- registry
def test_registry_and_build():
    assert set(T.TOPOLOGIES) == {"ring", "grid2d", "erdos_renyi", "random_geometric",
                                 "barabasi_albert"}
    assert csr_equal(T.build("grid2d", rows=3, cols=4, periodic=True),
                     T.grid2d(3, 4, periodic=True))
    with pytest.raises(ConfigError, match=r"topology must be one of ring, grid2d, .*; got 'torus'"):
        T.build("torus", n=4)
    with pytest.raises(ConfigError, match=r"topology 'ring' has no parameter 'degree'; valid "
                                          r"parameters: n, k, weight"):
        T.build("ring", n=10, degree=2)
    with pytest.raises(ConfigError, match=r"topology 'grid2d' needs parameter cols"):
        T.build("grid2d", rows=3)


def test_edge_budget():
    with pytest.raises(ConfigError, match="MAX_EDGES"):
        T.erdos_renyi(10**6, 0.5)


# ---------------------------------------------------------------------- Network.from_csr
def test_from_csr_matches_from_adjacency_and_owns_arrays():
    A = T.grid2d(4, 5).adjacency()
    ptr, idx, w = A.indptr.copy(), A.indices.copy(), 2.0 * A.data
    net = Network.from_csr(ptr, idx, w)
    assert csr_equal(net, Network.from_adjacency(sp.csr_matrix((w, idx, ptr), shape=A.shape)))
    assert not np.may_share_memory(net.indices, idx) and not np.may_share_memory(net.weights, w)
    fast = Network.from_csr(ptr.astype(np.int64), idx.astype(np.int64), w, validate=False)
    assert csr_equal(fast, net)
    assert not np.may_share_memory(fast.weights, w)
    # unsorted rows and duplicates are canonicalised (duplicates summed, zeros dropped)
    ptr2 = np.array([0, 3, 5, 6])
    idx2 = np.array([2, 1, 1, 0, 0, 0])
    w2 = np.array([1.0, 0.5, 0.5, 1.0, 0.0, 1.0])
    path = Network.from_csr(ptr2, idx2, w2)
    assert path.indices.tolist() == [1, 2, 0, 0] and path.weights.tolist() == [1.0, 1.0, 1.0, 1.0]


@pytest.mark.parametrize("args, msg", [
    (([0, 1], [1], [1.0, 2.0]), "weights has 2 entries but indices has 1"),
    (([0], [], []), r"indptr must have n \+ 1 >= 2 entries"),
    (([0, 1, 1], [1, 0], [1.0, 1.0]), r"indptr must start at 0 and end at len\(indices\) = 2"),
    (([0, 2, 1, 2], [1, 2], [1.0, 1.0]), r"indptr must be non-decreasing; indptr\[2\] = 1"),
    (([0, 1, 2], [1, 2], [1.0, 1.0]), r"indices\[1\] = 2 names a node outside 0..1"),
    (([0, 1, 2], [1.0, 0.0], [1.0, 1.0]), "indices must hold integers"),
    (([0, 1, 2], [1, 0], [1.0, np.nan]), r"weights\[1\] = nan is not finite"),
    (([0, 1, 2], [0, 0], [1.0, 1.0]), "adjacency has a self-loop at node 0"),
    (([0, 1, 2], [1, 0], [-1.0, -1.0]), "adjacency entry \\[0,1\\] = -1 is negative"),
    (([0, 1, 2], [1, 0], [1.0, 2.0]),
     r"adjacency is not symmetric: entry \[0,1\] = 1 but \[1,0\] = 2"),
    (([0, 0, 0], [], []), r"disconnected graph \(2 components; node 1 cannot be reached"),
    (([0, 0], [], []), "single node"),
])
def test_from_csr_errors(args, msg):
    with pytest.raises(ConfigError, match=msg):
        Network.from_csr(*args)


def test_from_adjacency_does_not_modify_caller_matrix():
    A = sp.csr_matrix((np.array([1.0, 0.0, 1.0, 1.0]), np.array([1, 2, 0, 1]),
                       np.array([0, 2, 3, 4])), shape=(3, 3))
    before = (A.data.copy(), A.indices.copy(), A.indptr.copy())
    with pytest.raises(ConfigError):
        Network.from_adjacency(A)
    assert all(np.array_equal(x, y) for x, y in zip(before, (A.data, A.indices, A.indptr)))


# ---------------------------------------------------------------------- sparse == dense verdicts
TOL = 1e-12


def dense_verdict(A: np.ndarray) -> str:
    """Reference decision with plain dense numpy, in the documented order of checks."""
    n = A.shape[0]
    if np.any(np.diag(A) != 0):
        return "self-loop"
    if np.any(A < 0):
        return "negative"
    if np.any(np.abs(A - A.T) > TOL * max(1.0, np.abs(A).max(initial=0.0))):
        return "asymmetric"
    # reachability by boolean matrix powers (not Laplacian eigenvalues: a 1e-14 edge gives an
    # eigenvalue no threshold can tell from 0, yet it connects)
    reach = (A + A.T > 0) | np.eye(n, dtype=bool)
    for _ in range(n):
        reach = (reach.astype(int) @ reach.astype(int)) > 0
    if not reach[0].all():
        return "disconnected"
    if n == 1:
        return "single node"
    return "ok"


def sparse_verdict(make) -> str:
    try:
        make()
    except ConfigError as exc:
        msg = str(exc)
        for key, cat in (("self-loop", "self-loop"), ("negative", "negative"),
                         ("is positive", "negative"), ("not symmetric", "asymmetric"),
                         ("disconnected", "disconnected"), ("single node", "single node")):
            if key in msg:
                return cat
        raise
    return "ok"


def check_all_constructors(A: np.ndarray) -> None:
    want = dense_verdict(A)
    S = sp.csr_matrix(A)
    assert sparse_verdict(lambda: Network.from_adjacency(S)) == want
    assert sparse_verdict(lambda: Network.from_adjacency(sp.coo_matrix(A))) == want
    assert sparse_verdict(lambda: Network.from_csr(S.indptr, S.indices, S.data)) == want
    if want not in ("self-loop",):
        # the Laplacian of the same weights (the diagonal carries the row sums)
        off = A - np.diag(np.diag(A))
        L = np.diag(off.sum(axis=1)) - off
        lw = sparse_verdict(lambda: Network.from_laplacian(sp.csr_matrix(L)))
        asym_l = np.any(np.abs(L - L.T) > 1e-9 * max(1.0, np.abs(L).max()))
        if asym_l:
            assert lw == "asymmetric"
        elif want != "asymmetric":
            assert lw == want


EXAMPLES = {
    "path": np.array([[0, 1, 0], [1, 0, 2], [0, 2, 0]], float),
    "asymmetric": np.array([[0, 1, 0], [2, 0, 1], [0, 1, 0]], float),
    "one-way": np.array([[0, 1, 1], [1, 0, 0], [0, 0, 0]], float),
    "tiny one-way": np.array([[0, 1, 1e-14], [1, 0, 1], [0, 1, 0]], float),
    "disconnected": np.kron(np.eye(2), np.ones((2, 2)) - np.eye(2)),
    "isolated": np.array([[0, 1, 0], [1, 0, 0], [0, 0, 0]], float),
    "negative": np.array([[0, -1, 0], [-1, 0, 1], [0, 1, 0]], float),
    "self-loop": np.array([[1, 1], [1, 0]], float),
    "single": np.zeros((1, 1)),
    "empty pair": np.zeros((2, 2)),
}


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_sparse_verdict_matches_dense_examples(name):
    check_all_constructors(EXAMPLES[name])


@st.composite
def small_matrices(draw):
    n = draw(st.sampled_from([1, 2, 3, 3, 4, 4, 5, 6, 7]))
    vals = st.sampled_from([0.0, 0.0, 0.0, 1.0, 2.0, 0.5, -1.0, 1e-14])
    A = np.array(draw(st.lists(vals, min_size=n * n, max_size=n * n)), float).reshape(n, n)
    kind = draw(st.sampled_from(["raw", "one-way", "symmetric", "symmetric-nonneg",
                                 "symmetric-nonneg"]))
    if kind == "one-way":  # valid weights, possibly not symmetric
        A = np.abs(A)
        np.fill_diagonal(A, 0.0)
        if draw(st.booleans()):
            A = np.maximum(A, A.T)
            i, j = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
            if i != j:
                A[i, j] = draw(vals.map(abs))  # one entry changed: asymmetric unless equal
    elif kind != "raw":
        A = np.triu(A, 1)
        A = A + A.T
        if kind == "symmetric-nonneg":
            A = np.abs(A)
        if draw(st.booleans()):  # sometimes a self-loop
            i = draw(st.integers(0, n - 1))
            A[i, i] = draw(st.sampled_from([0.0, 1.0]))
    return A


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_matrices())
def test_sparse_verdict_matches_dense_random(A):
    check_all_constructors(A)


@pytest.mark.parametrize("net", [
    T.ring(12, k=2, weight=0.5),
    T.grid2d(4, 5, periodic=True),
    T.erdos_renyi(60, 0.1, seed=2),
    Network.from_edges(4, [(2, 0, 1.5), (0, 1, 0.25), (3, 1, 2.0), (2, 3, 1.0)]),
], ids=["ring_k2", "torus", "gnp", "weighted"])
def test_to_dict_lists_the_upper_triangle(net):
    """``Network.to_dict``'s edge list is the upper triangle of the adjacency, in scipy's
    order and with Python numbers, and it rebuilds the same network."""
    coo = sp.triu(net.adjacency(), k=1).tocoo()
    expected = [[int(i), int(j), float(w)] for i, j, w in zip(coo.row, coo.col, coo.data)]
    d = net.to_dict()
    assert d["n"] == net.n and d["edges"] == expected
    assert all(type(i) is int and type(j) is int and type(w) is float for i, j, w in d["edges"])
    back = Network.from_edges(d["n"], d["edges"])
    np.testing.assert_array_equal(back.indptr, net.indptr)
    np.testing.assert_array_equal(back.indices, net.indices)
    np.testing.assert_array_equal(back.weights, net.weights)

"""Weighted undirected communication graphs.

A :class:`Network` stores the symmetric adjacency matrix of the graph in CSR form (row
pointers, column indices, weights; no diagonal).  The compiled kernels iterate over these
arrays directly, so the work per step is O(n + |E|) and no dense n x n matrix is ever formed
once the network exists.

Networks are built from a Laplacian, an adjacency matrix, an edge list, a networkx graph or
raw CSR arrays (:meth:`Network.from_csr`, the fast path used by :mod:`sidt.topologies`);
every constructor validates its input and raises :class:`sidt.ConfigError` naming the check
that failed and where.

Validation is sparse throughout: symmetry is checked by comparing the CSR structure with its
transpose, connectivity by a breadth-first search from node 0
(:func:`scipy.sparse.csgraph.breadth_first_order`; components are counted with
:func:`~scipy.sparse.csgraph.connected_components` only for the error message); no n x n array
is formed for sparse input, so a 10^6-node ring is validated in about 0.05 s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from . import checks
from .errors import ConfigError

__all__ = ["Network"]


def _as_sparse(matrix: Any, field: str) -> sp.csr_matrix:
    """Return ``matrix`` as a float CSR matrix, checking it is square and finite."""
    if sp.issparse(matrix):
        # copy: the in-place clean-up below must not touch the caller's arrays
        mat = sp.csr_matrix(matrix, dtype=float, copy=True)
    else:
        arr = checks.real_array(matrix, field)
        if arr.ndim != 2:
            raise ConfigError(f"{field} must be 2-dimensional, got an array of shape {arr.shape}")
        mat = sp.csr_matrix(arr)
    if mat.shape[0] != mat.shape[1]:
        raise ConfigError(f"{field} must be square, got shape {mat.shape}")
    if mat.shape[0] < 1:
        raise ConfigError(f"{field} must have at least one node")
    if not np.all(np.isfinite(mat.data)):
        raise ConfigError(f"{field} has non-finite entries; replace NaN/inf by numbers")
    mat.sum_duplicates()
    mat.eliminate_zeros()
    return mat


def _symmetric_transpose(mat: sp.csr_matrix, tol: float) -> sp.csr_matrix | None:
    """The transpose of the canonical CSR ``mat`` if it has the same sparsity pattern and
    weights equal to within ``tol`` (relative to ``max(1, max|a_ij|)``), else ``None``.

    O(n + nnz): one counting-sort transpose and array comparisons; the common (symmetric)
    case never forms ``mat - mat.T``.
    """
    t = mat.T.tocsr()  # counting sort: rows come out with sorted column indices
    if not (np.array_equal(t.indptr, mat.indptr) and np.array_equal(t.indices, mat.indices)):
        return None
    if mat.data.size and not np.array_equal(t.data, mat.data):
        scale = max(1.0, float(np.abs(mat.data).max()))
        if float(np.abs(t.data - mat.data).max()) > tol * scale:
            return None
    return t


def _first_asymmetric_pair(mat: sp.csr_matrix, tol: float) -> tuple[int, int] | None:
    diff = (mat - mat.T).tocoo()
    bad = np.abs(diff.data) > tol * max(1.0, float(np.abs(mat.data).max(initial=0.0)))
    if not np.any(bad):
        return None
    rows, cols = diff.row[bad], diff.col[bad]
    order = np.lexsort((cols, rows))
    return int(rows[order[0]]), int(cols[order[0]])


#: above this many nodes an edge list too short to connect them is refused before anything
#: of size n is allocated (smaller ones get the full connectivity report)
_MANY_NODES = 10 ** 6


def _edge_list(edges: Any) -> list:
    """``edges`` as a list (a string, a mapping or a non-iterable is refused)."""
    if isinstance(edges, (str, bytes, dict)) or not hasattr(edges, "__iter__"):
        raise ConfigError(f"edges must be a list of (i, j) or (i, j, weight), got {checks.short(edges)}")
    return list(edges)


def _index_array(values: Any, field: str) -> np.ndarray:
    """``values`` as a 1-D integer array (not copied when it already is one)."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ConfigError(f"{field} must be 1-dimensional, got an array of shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ConfigError(f"{field} must hold integers, got dtype {arr.dtype}")
    return arr.astype(np.int64, copy=False)


def _own(arr: np.ndarray, original: Any, dtype: type) -> np.ndarray:
    """A C-contiguous array of ``dtype`` equal to ``arr`` that shares no memory with
    ``original`` (copies only when needed)."""
    out = np.ascontiguousarray(arr, dtype=dtype)
    if isinstance(original, np.ndarray) and np.may_share_memory(out, original):
        out = out.copy()
    return out


@dataclass(frozen=True, eq=False)
class Network:
    """A connected, weighted, undirected graph on ``n`` nodes.

    Parameters
    ----------
    indptr, indices, weights : numpy.ndarray
        CSR arrays of the symmetric adjacency matrix (without diagonal): the neighbours of
        node ``i`` are ``indices[indptr[i]:indptr[i+1]]`` with weights
        ``weights[indptr[i]:indptr[i+1]]``.  Use the ``from_*`` constructors rather than
        building these by hand; they validate.

    Notes
    -----
    Node indices are 0-based in Python; the paper numbers nodes from 1.
    """

    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_adjacency(cls, adjacency: Any, *, tol: float = 1e-12) -> "Network":
        """Build from a (dense or sparse) weighted adjacency matrix.

        Checks: square, finite, no self-loops (zero diagonal), non-negative weights,
        symmetric (undirected), connected.
        """
        mat = _as_sparse(adjacency, "adjacency")
        return cls._from_canonical_adjacency(mat, tol)

    @classmethod
    def _from_canonical_adjacency(cls, mat: sp.csr_matrix, tol: float) -> "Network":
        """Self-loop check, then :meth:`_from_offdiagonal`; ``mat`` is a canonical float CSR
        matrix (sorted indices, no duplicates, no explicit zeros) that may be modified."""
        diag = mat.diagonal()
        loops = np.flatnonzero(diag != 0)
        if loops.size:
            i = int(loops[0])
            raise ConfigError(
                f"adjacency has a self-loop at node {i} (entry [{i},{i}] = {diag[i]:g}); "
                "set the diagonal to zero"
            )
        return cls._from_offdiagonal(mat, "adjacency", tol)

    @classmethod
    def from_laplacian(cls, laplacian: Any, *, tol: float = 1e-9) -> "Network":
        """Build from a graph Laplacian ``L = D - A``.

        Checks: square, finite, symmetric, non-positive off-diagonal entries (non-negative
        weights), zero row sums, connected.
        """
        mat = _as_sparse(laplacian, "laplacian")
        scale = max(1.0, float(np.abs(mat.data).max(initial=0.0)))
        pair = None
        if _symmetric_transpose(mat, tol) is None:
            pair = _first_asymmetric_pair(mat, tol)
        if pair is not None:
            i, j = pair
            raise ConfigError(
                f"laplacian is not symmetric: entry [{i},{j}] = {mat[i, j]:g} but "
                f"[{j},{i}] = {mat[j, i]:g}; an undirected graph needs L[i,j] == L[j,i]"
            )
        sums = np.asarray(mat.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(sums) > tol * scale)
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                f"laplacian row {i} sums to {sums[i]:g}, not 0; a Laplacian has "
                "L[i,i] = sum of the weights of node i's edges"
            )
        off = mat - sp.diags(mat.diagonal())
        off = sp.csr_matrix(-off)
        off.eliminate_zeros()
        return cls._from_offdiagonal(off, "laplacian", tol, negated=True)

    @classmethod
    def from_edges(
        cls,
        n: int,
        edges: Iterable[Sequence[float]],
        weights: Sequence[float] | None = None,
    ) -> "Network":
        """Build from an edge list.

        Parameters
        ----------
        n : int
            Number of nodes.
        edges : iterable of (i, j) or (i, j, w)
            Undirected edges with 0-based node indices; a third entry is the weight.
            Each edge is listed once; listing both (i, j) and (j, i) adds the weights.
        weights : sequence of float, optional
            Weights of the edges (default 1), if not given as third entries.
        """
        n = checks.integer(n, "n", minimum=1)
        rows, cols, vals = [], [], []
        edge_list = _edge_list(edges)
        if n > _MANY_NODES and len(edge_list) < n - 1:   # before anything of size n is allocated
            raise ConfigError(f"n = {n} nodes cannot be connected by {len(edge_list)} edges (a "
                              "connected network needs at least n - 1); check n")
        if weights is not None and len(weights) != len(edge_list):
            raise ConfigError(
                f"weights has {len(weights)} entries but edges has {len(edge_list)}; give one weight per edge"
            )
        for k, e in enumerate(edge_list):
            if isinstance(e, (str, bytes, dict)) or not hasattr(e, "__len__") or len(e) not in (2, 3):
                raise ConfigError(f"edges[{k}] = {checks.short(e)} must be (i, j) or (i, j, weight)")
            e = tuple(e)
            i = checks.integer(e[0], f"edges[{k}][0] (a node)")
            j = checks.integer(e[1], f"edges[{k}][1] (a node)")
            if not (0 <= i < n and 0 <= j < n):
                raise ConfigError(f"edges[{k}] = {e!r} names a node outside 0..{n - 1}")
            if len(e) == 3 and weights is not None:
                raise ConfigError(f"edges[{k}] has a weight and weights= was given too; use one")
            w = (checks.real(e[2], f"edges[{k}][2] (the weight)") if len(e) == 3 else
                 1.0 if weights is None else checks.real(weights[k], f"weights[{k}]"))
            if i == j:
                raise ConfigError(f"edges[{k}] = {e!r} is a self-loop at node {int(i)}; remove it")
            if w < 0:
                raise ConfigError(f"edges[{k}] has negative weight {w:g}; weights must be >= 0")
            rows += [int(i), int(j)]
            cols += [int(j), int(i)]
            vals += [w, w]
        mat = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        return cls.from_adjacency(mat)

    @classmethod
    def from_csr(
        cls,
        indptr: Any,
        indices: Any,
        weights: Any,
        *,
        validate: bool = True,
        tol: float = 1e-12,
    ) -> "Network":
        """Build from the CSR arrays of a symmetric adjacency matrix (the fast path).

        Parameters
        ----------
        indptr : array_like of int, shape (n + 1,)
            Row pointers: the entries of row ``i`` are ``indptr[i]:indptr[i+1]``.
        indices : array_like of int, shape (nnz,)
            Column (neighbour) index of each stored entry, in ``0..n-1``.
        weights : array_like of float, shape (nnz,)
            Weight of each stored entry.  Both directions of every edge are stored.
        validate : bool, default True
            Run the full checks of :meth:`from_adjacency` (no self-loops, non-negative
            weights, symmetric, connected, n >= 2), all sparse, O(n + nnz).  With ``False``
            only the array lengths are checked and the arrays are used as they are: pass it
            only for arrays that are already canonical (sorted indices per row, no
            duplicates, no zeros) and valid; a violation then gives wrong results, not an
            error.
        tol : float, default 1e-12
            Symmetry tolerance, relative to ``max(1, max |weight|)``.

        Returns
        -------
        Network
            With int64 ``indptr``/``indices`` and float64 ``weights`` that share no memory with
            the inputs.

        Raises
        ------
        ConfigError
            If the arrays are malformed (lengths, pointers, indices out of range, non-finite
            weights) or, with ``validate``, the graph fails a check; the messages for the
            graph checks are those of :meth:`from_adjacency`.

        Notes
        -----
        Unsorted rows and duplicate entries are accepted when validating (duplicates are
        summed, as in :meth:`from_adjacency`); zero weights are dropped (they are not edges).
        Cost for a ring of 10^6 nodes: about 0.05 s and 2-3 times the CSR size in
        temporary memory.
        """
        ptr = _index_array(indptr, "indptr")
        idx = _index_array(indices, "indices")
        try:
            w = np.asarray(weights, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"weights must be a 1-D numeric array: {exc}") from None
        if w.ndim != 1:
            raise ConfigError(f"weights must be 1-dimensional, got an array of shape {w.shape}")
        if ptr.size < 2:
            raise ConfigError(
                f"indptr must have n + 1 >= 2 entries (n = number of nodes), got {ptr.size}"
            )
        n = ptr.size - 1
        if w.size != idx.size:
            raise ConfigError(
                f"weights has {w.size} entries but indices has {idx.size}; give one weight "
                "per stored entry"
            )
        if ptr[0] != 0 or ptr[-1] != idx.size:
            raise ConfigError(
                f"indptr must start at 0 and end at len(indices) = {idx.size}; got "
                f"indptr[0] = {int(ptr[0])}, indptr[-1] = {int(ptr[-1])}"
            )
        if not validate:
            return cls(indptr=_own(ptr, indptr, np.int64), indices=_own(idx, indices, np.int64),
                       weights=_own(w, weights, np.float64))
        steps = np.diff(ptr)
        if np.any(steps < 0):
            k = int(np.flatnonzero(steps < 0)[0])
            raise ConfigError(
                f"indptr must be non-decreasing; indptr[{k + 1}] = {int(ptr[k + 1])} < "
                f"indptr[{k}] = {int(ptr[k])}"
            )
        if idx.size:
            out = (idx < 0) | (idx >= n)
            if np.any(out):
                k = int(np.flatnonzero(out)[0])
                raise ConfigError(f"indices[{k}] = {int(idx[k])} names a node outside 0..{n - 1}")
        finite = np.isfinite(w)
        if not np.all(finite):
            k = int(np.flatnonzero(~finite)[0])
            raise ConfigError(
                f"weights[{k}] = {w[k]} is not finite; replace NaN/inf by numbers"
            )
        mat = sp.csr_matrix((w, idx, ptr), shape=(n, n), copy=True)
        mat.sum_duplicates()  # sorts and sums only if needed (checked in O(nnz))
        mat.eliminate_zeros()
        return cls._from_canonical_adjacency(mat, tol)

    @classmethod
    def from_networkx(cls, graph: Any, weight: str = "weight") -> "Network":
        """Build from an undirected networkx graph (edge attribute ``weight``, default 1).

        Nodes are numbered in the order ``graph.nodes`` lists them.
        """
        import networkx as nx

        if not isinstance(graph, nx.Graph):
            raise ConfigError(f"from_networkx needs a networkx graph, got {type(graph).__name__}")
        if graph.is_directed():
            raise ConfigError("graph is directed; SIDT needs an undirected graph (use graph.to_undirected())")
        if nx.number_of_selfloops(graph):
            u = next(iter(nx.selfloop_edges(graph)))[0]
            raise ConfigError(f"graph has a self-loop at node {u!r}; remove it")
        mat = nx.to_scipy_sparse_array(graph, weight=weight, format="csr", dtype=float)
        return cls.from_adjacency(sp.csr_matrix(mat))

    @classmethod
    def _from_offdiagonal(
        cls, mat: sp.csr_matrix, field: str, tol: float, negated: bool = False
    ) -> "Network":
        neg = mat.data < 0
        if np.any(neg):
            coo = mat.tocoo()
            k = int(np.flatnonzero(coo.data < 0)[0])
            i, j = int(coo.row[k]), int(coo.col[k])
            if negated:
                raise ConfigError(
                    f"laplacian entry [{i},{j}] = {-coo.data[k]:g} is positive: the edge weight "
                    "would be negative; off-diagonal Laplacian entries must be <= 0"
                )
            raise ConfigError(
                f"{field} entry [{i},{j}] = {coo.data[k]:g} is negative; edge weights must be >= 0"
            )
        mat.sum_duplicates()  # canonical form (no-op when already canonical)
        t = _symmetric_transpose(mat, tol)
        if t is None:
            pair = _first_asymmetric_pair(mat, tol)
            if pair is not None:
                i, j = pair
                raise ConfigError(
                    f"{field} is not symmetric: entry [{i},{j}] = {mat[i, j]:g} but "
                    f"[{j},{i}] = {mat[j, i]:g}; an undirected graph needs equal weights both ways"
                )
            # asymmetric only below tol (e.g. a tiny one-way entry): symmetrise exactly so the
            # consensus terms cancel to the last bit
            mat = sp.csr_matrix(0.5 * (mat + mat.T))
        elif not np.array_equal(t.data, mat.data):
            # same pattern, weights equal to within tol: average entrywise (same values as
            # 0.5 * (A + A^T), without the sparse matrix sum)
            mat = sp.csr_matrix((0.5 * (mat.data + t.data), mat.indices, mat.indptr),
                                shape=mat.shape)
        mat.eliminate_zeros()
        mat.sort_indices()
        n = mat.shape[0]
        # the pattern is symmetric now: a search from node 0 along the stored (out-)edges finds
        # its component; count the components only when that is not everything
        reached = breadth_first_order(mat, 0, directed=True, return_predecessors=False)
        ncomp, labels = (1, None) if reached.size == n else connected_components(
            mat, directed=True, connection="weak")
        if ncomp > 1:
            other = int(np.flatnonzero(labels != labels[0])[0])
            raise ConfigError(
                f"{field} describes a disconnected graph ({ncomp} components; node {other} "
                "cannot be reached from node 0); the consensus constraint needs a connected graph"
            )
        if n == 1:
            raise ConfigError(f"{field} has a single node; a network needs at least 2 nodes")
        return cls(
            indptr=np.ascontiguousarray(mat.indptr, dtype=np.int64),
            indices=np.ascontiguousarray(mat.indices, dtype=np.int64),
            weights=np.ascontiguousarray(mat.data, dtype=np.float64),
        )

    # ------------------------------------------------------------------ views
    @property
    def n(self) -> int:
        """Number of nodes."""
        return int(self.indptr.size - 1)

    @property
    def n_edges(self) -> int:
        """Number of undirected edges."""
        return int(self.indices.size // 2)

    def adjacency(self) -> sp.csr_matrix:
        """The weighted adjacency matrix as a scipy CSR matrix."""
        return sp.csr_matrix((self.weights, self.indices, self.indptr), shape=(self.n, self.n))

    def laplacian(self) -> sp.csr_matrix:
        """The Laplacian ``D - A`` as a scipy CSR matrix."""
        adj = self.adjacency()
        deg = np.asarray(adj.sum(axis=1)).ravel()
        return sp.csr_matrix(sp.diags(deg) - adj)

    def memory_bytes(self) -> int:
        """Bytes held by the CSR arrays: ``(n + 1) * 8 + 2 |E| * (8 + 8)`` for int64 indices and
        float64 weights."""
        return int(self.indptr.nbytes + self.indices.nbytes + self.weights.nbytes)

    def degrees(self) -> np.ndarray:
        """Number of neighbours of each node, ``|N_i|``."""
        return np.diff(self.indptr)

    def to_dict(self) -> dict[str, Any]:
        """A JSON/TOML-friendly description (edge list with weights).

        Each undirected edge once, as ``[i, j, w]`` with ``i < j``: the stored entries above
        the diagonal in their stored order (row-major, as ``scipy.sparse.triu`` of
        :meth:`adjacency` lists them)."""
        rows = np.repeat(np.arange(self.n), np.diff(self.indptr))
        up = self.indices > rows
        return {
            "n": self.n,
            "edges": [[i, j, w] for i, j, w in zip(rows[up].tolist(), self.indices[up].tolist(),
                                                   self.weights[up].tolist())],
        }

"""Range-limited communication graph (disk graph) that switches as the robots move.

Source: 000_591438af36df7527.txt, "Multi-robot systems: communication graph": robots i and j can
talk when their distance is at most the communication range r. The graph is rebuilt at every
tick from the positions, so it switches as robots move in and out of range.

Example::

    g = CommGraph.from_positions(np.array([[0, 0, 0], [1, 0, 0], [5, 0, 0]]), range=2.0)
    g.neighbours(0)        # array([1])
    g.is_connected()       # False
"""

from __future__ import annotations

import builtins
from dataclasses import dataclass, field
from functools import cached_property

import networkx as nx
import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
from scipy.spatial import cKDTree


_DENSE_MAX = 64  # up to this many agents the disk graph comes from a dense distance matrix


@dataclass(frozen=True, eq=False)
class CommGraph:
    """Undirected graph over agents 0..n-1; ``edges`` is (E, 2) int with i < j, sorted.

    The neighbours are held in compressed rows (CSR): the neighbours of agent i are
    ``indices[indptr[i]:indptr[i + 1]]``, sorted; nothing is kept per agent, so building a graph
    of thousands of robots is a few array operations.
    """

    n: int
    edges: np.ndarray
    range: float = float("inf")
    indptr: np.ndarray = field(default_factory=lambda: np.zeros(1, np.int64), repr=False)
    indices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)

    @staticmethod
    def from_positions(positions: np.ndarray, range: float, active: np.ndarray | None = None) -> "CommGraph":
        """Disk graph: an edge between i and j when ``|p_i - p_j| <= range`` (cKDTree pairs).

        ``active`` (bool, n) removes agents that are out of the run (a crashed agent process).
        """
        pos = np.asarray(positions, dtype=float)
        if pos.ndim != 2:
            raise ValueError(f"positions: expected an (N, 2) or (N, 3) array, got shape {pos.shape}")
        n = len(pos)
        if n < 2 or range <= 0:
            edges = np.zeros((0, 2), dtype=np.int64)
        elif n <= _DENSE_MAX:
            # a few dozen robots: one distance matrix is cheaper than building a tree (the squares
            # summed axis by axis, as the dot product of the difference with itself), and its
            # nonzeros come out sorted (row-major: by row, then column): the rows of the graph
            d2 = None
            for k in builtins.range(pos.shape[1]):
                col = pos[:, k]
                dk = col[:, None] - col[None, :]
                d2 = dk * dk if d2 is None else d2 + dk * dk
            close = np.sqrt(d2) <= range
            np.fill_diagonal(close, False)
            if active is not None:
                close &= active[:, None] & active[None, :]
            r, c = np.nonzero(close)
            upper = r < c
            edges = np.stack([r[upper], c[upper]], -1).astype(np.int64, copy=False)
            indptr = np.zeros(n + 1, np.int64)
            np.cumsum(np.bincount(r, minlength=n), out=indptr[1:])
            return CommGraph(n=n, edges=edges, range=range, indptr=indptr, indices=c.astype(np.int64, copy=False))._with_rows(r)
        else:
            edges = cKDTree(pos).query_pairs(range, output_type="ndarray").astype(np.int64)
            if active is not None and len(edges):
                edges = edges[active[edges[:, 0]] & active[edges[:, 1]]]
            return CommGraph._from_unique_pairs(n, edges, range)
        return CommGraph.from_edges(n, edges, range)

    @staticmethod
    def from_edges(n: int, edges: np.ndarray, range_: float = float("inf")) -> "CommGraph":
        """The graph of undirected ``edges`` (pairs in any order; duplicates are dropped)."""
        e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        if len(e):
            e = np.sort(e, axis=1)
            e = e[np.lexsort((e[:, 1], e[:, 0]))]
            e = e[np.r_[True, np.any(e[1:] != e[:-1], axis=1)]]  # drop duplicates
        return CommGraph._from_unique_pairs(n, e, range_)

    @staticmethod
    def _from_unique_pairs(n: int, e: np.ndarray, range_: float) -> "CommGraph":
        """From distinct pairs (i, j), i < j, in any order: the sorted edge list and the rows."""
        if not len(e):
            return CommGraph(n=n, edges=np.zeros((0, 2), np.int64), range=range_, indptr=np.zeros(n + 1, np.int64),
                             indices=np.zeros(0, np.int64))
        key = e[:, 0] * n + e[:, 1]  # i * n + j: sorting the keys sorts by (i, j)
        key.sort()
        edges = np.stack([key // n, key % n], -1)
        both = np.concatenate([key, edges[:, 1] * n + edges[:, 0]])  # every edge both ways
        both.sort()
        src, dst = np.divmod(both, n)
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
        return CommGraph(n=n, edges=edges, range=range_, indptr=indptr, indices=dst)._with_rows(src)

    def _with_rows(self, rows: np.ndarray) -> "CommGraph":
        """This graph with ``rows`` (computed by its builder) set, as the property would compute it."""
        self.__dict__["rows"] = rows.astype(np.int64, copy=False)  # a cached_property's slot
        return self

    def neighbours(self, i: int) -> np.ndarray:
        """Sorted indices of the one-hop neighbours of agent i."""
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    def degree(self) -> np.ndarray:
        return np.diff(self.indptr)

    def has_edge(self, i: int, j: int) -> bool:
        a = self.neighbours(i)
        k = np.searchsorted(a, j)
        return bool(k < len(a) and a[k] == j)

    def has_edges(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """``has_edge`` for arrays of pairs (i, j), at once."""
        i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
        keys = self.directed_keys
        at = np.minimum(np.searchsorted(keys, i * self.n + j), max(len(keys) - 1, 0))
        return (keys[at] == i * self.n + j) if len(keys) else np.zeros(len(i), bool)

    @cached_property
    def rows(self) -> np.ndarray:
        """The row of each entry of ``indices``: (rows[p], indices[p]) are the directed edges."""
        return np.repeat(np.arange(self.n, dtype=np.int64), np.diff(self.indptr))

    @cached_property
    def directed_keys(self) -> np.ndarray:
        """``i * n + j`` of every directed edge, sorted (the rows, flattened)."""
        return self.rows * self.n + self.indices

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        data = np.ones(2 * len(self.edges))
        rows = np.concatenate([self.edges[:, 0], self.edges[:, 1]])
        cols = np.concatenate([self.edges[:, 1], self.edges[:, 0]])
        return sp.csr_matrix((data, (rows, cols)), shape=(self.n, self.n))

    def laplacian(self) -> np.ndarray:
        a = self.adjacency.toarray()
        return np.diag(a.sum(axis=1)) - a

    def components(self) -> list[np.ndarray]:
        """Connected components, each a sorted index array, ordered by their smallest member."""
        count, labels = csgraph.connected_components(self.adjacency, directed=False)
        comps = [np.flatnonzero(labels == c) for c in range(count)]
        return sorted(comps, key=lambda c: int(c[0]))

    def n_components(self) -> int:
        return int(csgraph.connected_components(self.adjacency, directed=False)[0]) if self.n else 0

    def is_connected(self) -> bool:
        return self.n > 0 and self.n_components() == 1

    def algebraic_connectivity(self) -> float:
        """Second-smallest eigenvalue of the graph Laplacian (0 when disconnected)."""
        if self.n < 2:
            return 0.0
        w = np.linalg.eigvalsh(self.laplacian())
        return float(max(w[1], 0.0))

    def diameter(self) -> float:
        """Longest shortest path in hops; inf when the graph is disconnected."""
        if not self.is_connected():
            return float("inf")
        d = csgraph.shortest_path(self.adjacency, unweighted=True, directed=False)
        return float(d.max())

    def to_networkx(self) -> nx.Graph:
        g = nx.Graph()
        g.add_nodes_from(range(self.n))
        g.add_edges_from(map(tuple, self.edges.tolist()))
        return g

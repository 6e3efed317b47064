"""Directed communication graph of the followers and the leader's pinning (Assumption 3: a spanning
tree rooted at the leader)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from .._validation import as_float_array
from ..params import Param
from ..registry import GRAPH_BUILDERS, form

__all__ = ["Graph"]


@dataclass(frozen=True, eq=False)
class Graph:
    """Weighted digraph over ``n`` followers plus leader pinning.

    Parameters
    ----------
    adjacency : array_like, shape (n, n)
        ``adjacency[i, j] > 0`` when follower ``i`` receives from follower ``j``; zero diagonal.
    pinning : array_like, shape (n,)
        ``pinning[i] > 0`` when follower ``i`` receives the leader (the diagonal of B).

    Notes
    -----
    Construction checks Assumption 3 of the paper: the extended graph has a spanning tree rooted
    at the leader, i.e. every follower is reachable from the leader along received edges. Then
    H = L + B is nonsingular.
    """

    adjacency: np.ndarray
    pinning: np.ndarray
    _csr: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a = as_float_array("adjacency", self.adjacency)
        if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
            raise ValueError(f"adjacency: expected a non-empty square matrix, got shape {a.shape}")
        n = a.shape[0]
        b = as_float_array("pinning", self.pinning)
        if b.shape != (n,):
            raise ValueError(f"pinning: expected shape ({n},) to match adjacency, got {b.shape}")
        if np.any(a < 0):
            raise ValueError("adjacency: weights must be >= 0")
        if np.any(np.diag(a) != 0):
            raise ValueError("adjacency: the diagonal must be zero (no self-loops)")
        if np.any(b < 0):
            raise ValueError("pinning: entries must be >= 0")
        object.__setattr__(self, "adjacency", a)
        object.__setattr__(self, "pinning", b)
        unreached = self._unreached_from_leader()
        if unreached:
            names = ", ".join(str(i + 1) for i in unreached)
            raise ValueError(
                "graph: no spanning tree rooted at the leader (Assumption 3): "
                f"follower(s) {names} cannot be reached from the leader"
            )
        indptr = np.zeros(n + 1, dtype=np.int64)
        rows, cols = np.nonzero(a)
        np.add.at(indptr, rows + 1, 1)
        indptr = np.cumsum(indptr)
        object.__setattr__(self, "_csr", (indptr, cols.astype(np.int64), a[rows, cols].copy()))

    def _unreached_from_leader(self) -> list[int]:
        n = self.n
        reached = set(np.flatnonzero(self.pinning > 0).tolist())
        frontier = list(reached)
        # Information flows j -> i when adjacency[i, j] > 0.
        listeners = [np.flatnonzero(self.adjacency[:, j] > 0).tolist() for j in range(n)]
        while frontier:
            j = frontier.pop()
            for i in listeners[j]:
                if i not in reached:
                    reached.add(i)
                    frontier.append(i)
        return sorted(set(range(n)) - reached)

    # ----------------------------------------------------------------- builders
    @classmethod
    def from_laplacian(cls, laplacian, pinning) -> Graph:
        """Build from the Laplacian L = D - A and the pinning diagonal (or matrix) B."""
        lap = as_float_array("laplacian", laplacian)
        if lap.ndim != 2 or lap.shape[0] != lap.shape[1]:
            raise ValueError(f"laplacian: expected a square matrix, got shape {lap.shape}")
        adjacency = -lap.copy()
        np.fill_diagonal(adjacency, 0.0)
        if np.any(adjacency < 0):
            raise ValueError("laplacian: off-diagonal entries must be <= 0")
        if not np.allclose(np.diag(lap), adjacency.sum(axis=1)):
            raise ValueError("laplacian: each diagonal entry must equal minus its row's off-diagonal sum")
        b = as_float_array("pinning", pinning)
        if b.ndim == 2:
            if not np.allclose(b, np.diag(np.diag(b))):
                raise ValueError("pinning: a matrix B must be diagonal")
            b = np.diag(b)
        return cls(adjacency, b)

    @classmethod
    def from_edges(cls, n: int, edges: Iterable, leader: Iterable[int] = (0,)) -> Graph:
        """Build from edges ``(j, i)`` or ``(j, i, weight)`` meaning "i receives from j".

        Followers are numbered from 0; ``leader`` lists the followers that receive the leader.
        """
        if int(n) != n or n < 1:
            raise ValueError(f"n: expected a positive integer, got {n!r}")
        a = np.zeros((n, n))
        for k, edge in enumerate(edges):
            if len(edge) not in (2, 3):
                raise ValueError(f"edges[{k}]: expected (source, target) or (source, target, weight)")
            j, i = int(edge[0]), int(edge[1])
            w = float(edge[2]) if len(edge) == 3 else 1.0
            if not (0 <= i < n and 0 <= j < n):
                raise ValueError(f"edges[{k}]: follower index out of range 0..{n - 1}: {edge!r}")
            if i == j:
                raise ValueError(f"edges[{k}]: self-loop {edge!r}")
            if not np.isfinite(w) or w <= 0:
                raise ValueError(f"edges[{k}]: weight must be finite and > 0, got {w}")
            if a[i, j] != 0:
                raise ValueError(f"edges[{k}]: duplicate edge {j} -> {i} (give each edge once, with its weight)")
            a[i, j] = w
        b = np.zeros(n)
        for i in leader:
            if not 0 <= int(i) < n:
                raise ValueError(f"leader: follower index out of range 0..{n - 1}: {i!r}")
            b[int(i)] = 1.0
        return cls(a, b)

    @classmethod
    @form(GRAPH_BUILDERS, "chain")
    def chain(cls, n: int) -> Graph:
        """Leader -> 0 -> 1 -> ... -> n-1."""
        return cls.from_edges(n, [(i, i + 1) for i in range(n - 1)], leader=(0,))

    @classmethod
    @form(GRAPH_BUILDERS, "star")
    def star(cls, n: int) -> Graph:
        """Leader -> 0, and every other follower receives from follower 0."""
        return cls.from_edges(n, [(0, i) for i in range(1, n)], leader=(0,))

    @classmethod
    @form(GRAPH_BUILDERS, "random_tree", seed=(Param("integer", nonnegative=True), 0))
    def random_tree(cls, n: int, seed: int | None = None) -> Graph:
        """A random tree rooted at follower 0 (which hears the leader); seeded for repeatability."""
        rng = np.random.default_rng(seed)
        parents = [int(rng.integers(0, i)) for i in range(1, n)]
        return cls.from_edges(n, [(p, i + 1) for i, p in enumerate(parents)], leader=(0,))

    @classmethod
    @form(
        GRAPH_BUILDERS,
        "random_digraph",
        extra_edges=Param("integer", nonnegative=True),
        seed=(Param("integer", nonnegative=True), 0),
    )
    def random_digraph(cls, n: int, extra_edges: int | None = None, seed: int | None = None) -> Graph:
        """A random directed graph with a spanning tree rooted at the leader; seeded.

        A random tree rooted at follower 0 (which hears the leader) guarantees Assumption 3;
        ``extra_edges`` further distinct directed edges (default ``n``) are drawn among the
        followers, so agents hear different numbers of neighbours and the graph has cycles.
        """
        if int(n) != n or n < 1:
            raise ValueError(f"n: expected a positive integer, got {n!r}")
        n = int(n)
        extra = n if extra_edges is None else extra_edges
        if int(extra) != extra or extra < 0:
            raise ValueError(f"extra_edges: expected an integer >= 0, got {extra_edges!r}")
        available = n * (n - 1) - (n - 1)
        if extra > available:
            raise ValueError(f"extra_edges: a graph of {n} followers has room for {available} more edges, not {extra}")
        rng = np.random.default_rng(seed)
        edges = {(int(rng.integers(0, i)), i) for i in range(1, n)}
        tree = sorted(edges, key=lambda e: e[1])
        added: list[tuple[int, int]] = []
        while len(added) < extra:
            # Batches of candidates keep this fast for large n; duplicates and self-loops are skipped.
            for j, i in rng.integers(0, n, size=(max(16, 2 * (extra - len(added))), 2)):
                edge = (int(j), int(i))
                if j != i and edge not in edges:
                    edges.add(edge)
                    added.append(edge)
                    if len(added) == extra:
                        break
        return cls.from_edges(n, tree + added, leader=(0,))

    # ------------------------------------------------------------- properties
    @property
    def n(self) -> int:
        """Number of followers."""
        return self.adjacency.shape[0]

    @property
    def degree(self) -> np.ndarray:
        """In-degree matrix D (diagonal of row sums of A)."""
        return np.diag(self.adjacency.sum(axis=1))

    @property
    def laplacian(self) -> np.ndarray:
        """L = D - A."""
        return self.degree - self.adjacency

    @property
    def pinning_matrix(self) -> np.ndarray:
        """B = diag(b_1 .. b_n)."""
        return np.diag(self.pinning)

    @property
    def H(self) -> np.ndarray:
        """H = L + B, nonsingular under Assumption 3."""
        return self.laplacian + self.pinning_matrix

    @property
    def neighbours(self) -> list[list[int]]:
        """``neighbours[i]``: the followers that ``i`` receives from (N_i)."""
        indptr, indices, _ = self._csr
        return [indices[indptr[i] : indptr[i + 1]].tolist() for i in range(self.n)]

    @property
    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(indptr, indices, weights): the received edges of each follower in CSR form."""
        return self._csr

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot import Graph
from mascot.cases import paper_graph


def test_paper_graph_matrices_and_spectrum():
    g = paper_graph()
    assert g.neighbours == [[], [0], [1], [1]]
    np.testing.assert_array_equal(g.laplacian, [[0, 0, 0, 0], [-1, 1, 0, 0], [0, -1, 1, 0], [0, -1, 0, 1]])
    np.testing.assert_array_equal(g.pinning_matrix, np.diag([1, 0, 0, 0]))
    # H is lower triangular with unit diagonal: every eigenvalue is 1.
    np.testing.assert_allclose(np.linalg.eigvals(g.H), np.ones(4))


def test_laplacian_of_undirected_cycle_has_known_spectrum():
    n = 6
    edges = [(i, (i + 1) % n) for i in range(n)] + [((i + 1) % n, i) for i in range(n)]
    g = Graph.from_edges(n, edges, leader=[0])
    eig = np.sort(np.linalg.eigvalsh(g.laplacian))
    expected = np.sort(2 - 2 * np.cos(2 * np.pi * np.arange(n) / n))
    np.testing.assert_allclose(eig, expected, atol=1e-12)


def test_no_spanning_tree_is_rejected_with_the_unreached_followers():
    with pytest.raises(ValueError, match=r"spanning tree rooted at the leader.*follower\(s\) 3, 4"):
        Graph.from_edges(4, [(0, 1)], leader=[0])
    with pytest.raises(ValueError, match="Assumption 3"):
        Graph(np.zeros((2, 2)), [0, 0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(adjacency=[[0, 1], [1, 0]], pinning=[1, 0, 0]), "pinning: expected shape"),
        (dict(adjacency=[[0, -1], [1, 0]], pinning=[1, 0]), "adjacency: weights must be >= 0"),
        (dict(adjacency=[[1, 0], [1, 0]], pinning=[1, 0]), "adjacency: the diagonal"),
        (dict(adjacency=[[0, np.nan], [1, 0]], pinning=[1, 0]), "adjacency: every entry must be finite"),
        (dict(adjacency=[[0, 1, 0], [1, 0, 0]], pinning=[1, 0]), "adjacency: expected a non-empty square"),
    ],
)
def test_bad_graph_inputs_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Graph(**kwargs)


def test_from_laplacian_checks_row_sums():
    with pytest.raises(ValueError, match="laplacian: each diagonal entry"):
        Graph.from_laplacian([[1, 0], [-1, 1]], [1, 0])


def test_builders():
    assert Graph.chain(4).neighbours == [[], [0], [1], [2]]
    assert Graph.star(4).neighbours == [[], [0], [0], [0]]
    with pytest.raises(ValueError, match=r"edges\[0\]: self-loop"):
        Graph.from_edges(3, [(1, 1)])
    with pytest.raises(ValueError, match=r"edges\[1\]: follower index out of range"):
        Graph.from_edges(3, [(0, 1), (1, 7)])


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**31 - 1))
def test_random_trees_satisfy_assumption_3(n, seed):
    g = Graph.random_tree(n, seed=seed)
    np.testing.assert_allclose(g.laplacian.sum(axis=1), 0.0)
    assert sum(len(nb) for nb in g.neighbours) == n - 1
    # Assumption 3 makes H nonsingular; for a tree H is triangular up to ordering with unit diagonal.
    assert abs(np.linalg.det(g.H)) > 0.5
    indptr, indices, weights = g.csr
    assert indptr[-1] == n - 1 and np.all(weights == 1)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 40), seed=st.integers(0, 2**31 - 1), data=st.data())
def test_random_digraphs_have_a_spanning_tree_and_the_asked_edges(n, seed, data):
    extra = data.draw(st.integers(0, min(3 * n, (n - 1) ** 2)))
    g = Graph.random_digraph(n, extra_edges=extra, seed=seed)
    indptr, indices, _ = g.csr
    assert indptr[-1] == n - 1 + extra
    assert not np.any(indices == np.repeat(np.arange(n), np.diff(indptr)))  # no self-loops
    # Assumption 3 holds: every eigenvalue of H has a positive real part.
    assert np.linalg.eigvals(g.H).real.min() > 0
    again = Graph.random_digraph(n, extra_edges=extra, seed=seed)
    np.testing.assert_array_equal(again.adjacency, g.adjacency)


def test_random_digraph_rejects_bad_sizes():
    with pytest.raises(ValueError, match="extra_edges: a graph of 3 followers has room for 4"):
        Graph.random_digraph(3, extra_edges=5)
    with pytest.raises(ValueError, match="n: expected a positive integer"):
        Graph.random_digraph(0)
    g = Graph.random_digraph(3000, seed=1)
    assert g.csr[0][-1] == 2 * 3000 - 1

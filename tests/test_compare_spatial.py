import numpy as np
import pytest
import scipy.sparse as sp

from intrashape.compare.spatial import (
    contiguity,
    cycle_graph,
    greedy_colouring,
    knn_graph,
    mesh_adjacency,
    split_into_components,
    template_graph,
)


def test_cycle_graph_is_a_ring():
    W = cycle_graph(10)
    assert np.all(np.asarray(W.sum(axis=1)).ravel() == 2)
    assert W[0, 9] == 1 and W[0, 1] == 1 and W[0, 2] == 0
    with pytest.raises(ValueError):
        cycle_graph(2)


def test_knn_graph_symmetric_and_local():
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    X = np.c_[np.cos(t), np.sin(t)]
    W = knn_graph(X, k=2)
    assert abs(W - W.T).sum() == 0
    assert W[0, 1] == 1 and W[0, 39] == 1 and W[0, 20] == 0


def test_mesh_adjacency_edges():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    W = mesh_adjacency(pts, np.array([[0, 1, 2], [1, 2, 3]]))
    assert W.nnz == 10  # 5 undirected edges
    assert W[0, 3] == 0 and set(W.data) == {1.0}


def test_template_graph_picks_outline_mesh_or_knn():
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    assert (template_graph(np.c_[np.cos(t), np.sin(t)]) != cycle_graph(12)).nnz == 0
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    assert template_graph(pts, np.array([[0, 1, 2], [1, 2, 3]])).nnz == 10
    assert template_graph(np.c_[np.cos(t), np.sin(t), 0 * t], k=2)[0, 1] == 1


def test_greedy_colouring_is_proper():
    rng = np.random.default_rng(0)
    W = knn_graph(rng.normal(size=(300, 3)), k=6)
    col = greedy_colouring(W)
    i, j = W.nonzero()
    assert np.all(col[i] != col[j])
    assert col.max() < 13


def test_contiguity_and_component_split():
    W = cycle_graph(20)
    labels = np.zeros(20, dtype=int)
    labels[[2, 3, 4, 10, 11]] = 1  # group 1 in two pieces: 3 + 2
    c = contiguity(labels, W)
    # group 0 is {12..19, 0, 1} (10 points) and {5..9} (5); group 1 is {2, 3, 4} and {10, 11}
    np.testing.assert_allclose(c["per_group"], [10 / 15, 3 / 5])
    assert c["n_components"].tolist() == [2, 2]
    new = split_into_components(labels, W)
    assert len(np.unique(new)) == 4
    assert contiguity(new, W)["minimum"] == 1.0
    # components smaller than 3 are absorbed by their best-connected neighbour
    merged = split_into_components(labels, W, min_size=3)
    assert len(np.unique(merged)) == 3
    assert contiguity(merged, W)["minimum"] == 1.0


def test_adjacency_validation():
    with pytest.raises(ValueError, match="symmetric"):
        contiguity(np.zeros(3, dtype=int), sp.csr_matrix(np.triu(np.ones((3, 3)), 1)))
    with pytest.raises(ValueError, match="shape"):
        contiguity(np.zeros(4, dtype=int), cycle_graph(5))

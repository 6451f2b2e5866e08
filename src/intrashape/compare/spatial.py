"""Neighbour graphs of template points and the contiguity of point groups.

Helpers for the spatial constraints that Lu et al. list as future work (Sec. 6.2, "To further
develop shape comparison method"): a region found by biclustering should be a connected piece
of the template's outline or surface. The graph is a sparse symmetric adjacency matrix over the
M template points (index k = template point k).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from intrashape.geometry.meshes import mesh_graph
from intrashape.validate import check_points

__all__ = [
    "contiguity",
    "cycle_graph",
    "greedy_colouring",
    "knn_graph",
    "mesh_adjacency",
    "split_into_components",
    "template_graph",
]


def _as_adjacency(graph, n: int) -> sp.csr_matrix:
    """Validate a graph as a symmetric (n, n) CSR adjacency matrix with an empty diagonal."""
    if not sp.issparse(graph):
        graph = np.asarray(graph)
        if graph.ndim != 2:
            raise ValueError(f"graph must be a 2-D (n, n) adjacency matrix, got {graph.ndim}-D")
    W = sp.csr_matrix(graph, dtype=float)
    if W.shape != (n, n):
        raise ValueError(f"graph must have shape ({n}, {n}), got {W.shape}")
    if W.nnz and (not np.all(np.isfinite(W.data)) or W.data.min() < 0):
        raise ValueError("graph weights must be finite and non-negative")
    if abs(W - W.T).sum() > 1e-9 * max(1.0, abs(W).sum()):
        raise ValueError("graph must be symmetric (an undirected neighbour graph)")
    W = W.tolil()
    W.setdiag(0)
    W = W.tocsr()
    W.eliminate_zeros()
    return W


def cycle_graph(n_points: int) -> sp.csr_matrix:
    """Neighbour graph of a closed ordered outline: point k touches k-1 and k+1 (mod n).

    Parameters
    ----------
    n_points : int
        Number of template points M (at least 3).

    Returns
    -------
    (n_points, n_points) scipy.sparse.csr_matrix
        Symmetric 0/1 adjacency.

    Raises
    ------
    ValueError
        If ``n_points < 3``.
    """
    if n_points < 3:
        raise ValueError(f"a closed outline needs at least 3 points, got {n_points}")
    i = np.arange(n_points)
    j = (i + 1) % n_points
    W = sp.coo_matrix((np.ones(n_points), (i, j)), shape=(n_points, n_points))
    return (W + W.T).tocsr()


def knn_graph(points, k: int = 6) -> sp.csr_matrix:
    """Symmetrised k-nearest-neighbour graph of template points (a surface proxy in 3D).

    Parameters
    ----------
    points : (n_points, dim) float array
        Template point positions.
    k : int
        Neighbours per point; an edge is kept if either end lists the other.

    Returns
    -------
    (n_points, n_points) scipy.sparse.csr_matrix
        Symmetric 0/1 adjacency.

    Raises
    ------
    ValueError
        If points is not 2-D or ``k`` is not in ``[1, n_points - 1]``.
    """
    X = check_points(points, "points")
    n = X.shape[0]
    if not 1 <= k < n:
        raise ValueError(f"k must be in [1, {n - 1}], got {k}")
    _, idx = cKDTree(X).query(X, k=k + 1)
    rows = np.repeat(np.arange(n), k)
    cols = idx[:, 1:].ravel()
    W = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n)).tocsr()
    W = ((W + W.T) > 0).astype(float)
    return sp.csr_matrix(W)


def mesh_adjacency(points, faces) -> sp.csr_matrix:
    """Edge graph of a triangle mesh over the template vertices, as 0/1 adjacency.

    Parameters
    ----------
    points : (n_points, 3) float array
        Template vertices.
    faces : (n_faces, 3) int array
        Triangles as vertex indices.

    Returns
    -------
    (n_points, n_points) scipy.sparse.csr_matrix
        Symmetric 0/1 adjacency (the edges of :func:`intrashape.geometry.meshes.mesh_graph`).

    Raises
    ------
    ValueError
        From :func:`intrashape.geometry.meshes.mesh_graph` for malformed faces.
    """
    W = mesh_graph(np.asarray(points, dtype=float), np.asarray(faces))
    return sp.csr_matrix((W > 0).astype(float))


def template_graph(points, faces=None, *, k: int = 6) -> sp.csr_matrix:
    """Neighbour graph of template points: outline cycle (2D), mesh edges, or k-NN (clouds).

    Parameters
    ----------
    points : (n_points, dim) float array
        Template points in order (2D: an ordered closed outline).
    faces : (n_faces, 3) int array or None
        Triangles of a 3D template mesh.
    k : int
        Neighbours for a 3D template without faces.

    Returns
    -------
    (n_points, n_points) scipy.sparse.csr_matrix
    """
    pts = check_points(points, "points", min_points=3)
    if pts.shape[1] == 2:
        return cycle_graph(len(pts))
    if faces is not None:
        return mesh_adjacency(pts, faces)
    return knn_graph(pts, k)


def greedy_colouring(graph) -> np.ndarray:
    """Proper vertex colouring by the greedy largest-degree-first rule.

    No two adjacent vertices share a colour, so the labels of one colour class can be updated
    together without interacting through the graph term (used by the Potts-regularised column
    step of :class:`~intrashape.compare.coclustering.CrossAssociations`).

    Parameters
    ----------
    graph : (n, n) sparse or dense symmetric adjacency

    Returns
    -------
    (n,) int array
        Colour of each vertex, ``0 .. n_colours - 1``.
    """
    W = sp.csr_matrix(graph)
    n = W.shape[0]
    indptr, indices = W.indptr, W.indices
    deg = np.diff(indptr)
    colour = np.full(n, -1, dtype=np.int64)
    for v in np.argsort(-deg, kind="stable"):
        used = colour[indices[indptr[v] : indptr[v + 1]]]
        used = used[used >= 0]
        c = 0
        if used.size:
            taken = np.zeros(used.max() + 2, dtype=bool)
            taken[used] = True
            c = int(np.argmin(taken))
        colour[v] = c
    return colour


def _component_labels(labels: np.ndarray, W: sp.csr_matrix) -> np.ndarray:
    """Label the connected components of the subgraphs induced by each group."""
    same = labels[W.indices] == np.repeat(labels, np.diff(W.indptr))
    Wg = sp.csr_matrix((W.data * same, W.indices.copy(), W.indptr.copy()), shape=W.shape)
    Wg.eliminate_zeros()
    _, comp = connected_components(Wg, directed=False)
    return comp


def contiguity(labels, graph) -> dict:
    """Fraction of each group lying in its largest connected component of the graph.

    Parameters
    ----------
    labels : (n_points,) int array
        Group of each template point (e.g. ``column_labels_`` of a cross-association).
    graph : (n_points, n_points) sparse or dense symmetric adjacency

    Returns
    -------
    dict
        ``per_group`` : (n_groups,) float array, in ``np.unique(labels)`` order;
        ``n_components`` : (n_groups,) int array;
        ``weighted`` : float, the size-weighted mean of ``per_group`` (1 = every group is one
        connected piece); ``minimum`` : float.
    """
    labels = np.asarray(labels)
    W = _as_adjacency(graph, labels.size)
    comp = _component_labels(labels, W)
    groups = np.unique(labels)
    frac = np.empty(groups.size)
    ncomp = np.empty(groups.size, dtype=np.int64)
    for t, g in enumerate(groups):
        _, counts = np.unique(comp[labels == g], return_counts=True)
        frac[t] = counts.max() / counts.sum()
        ncomp[t] = counts.size
    sizes = np.array([np.sum(labels == g) for g in groups])
    return {
        "per_group": frac,
        "n_components": ncomp,
        "weighted": float(np.sum(frac * sizes) / sizes.sum()),
        "minimum": float(frac.min()),
    }


def split_into_components(labels, graph, *, min_size: int = 1) -> np.ndarray:
    """Split every group into its connected components; absorb components below ``min_size``.

    This is the "segment first, then cluster the pieces" remedy of Sec. 6.2 applied after the
    fact: a group scattered over the template becomes several contiguous groups. A component
    smaller than ``min_size`` joins the neighbouring component it shares most edges with
    (repeated until none is left or a small component has no neighbour).

    Parameters
    ----------
    labels : (n_points,) int array
    graph : (n_points, n_points) sparse or dense symmetric adjacency
    min_size : int
        Smallest component kept on its own.

    Returns
    -------
    (n_points,) int array
        New labels ``0 .. n_groups - 1``; each group is connected in the graph (except a small
        isolated component with no neighbour at all).
    """
    labels = np.asarray(labels)
    W = _as_adjacency(graph, labels.size)
    comp = _component_labels(labels, W)
    if min_size > 1:
        # Each round every small component joins the neighbour it shares most edges with;
        # simultaneous joins are chained through a union (connected components of the joins).
        for _ in range(labels.size):
            _, comp = np.unique(comp, return_inverse=True)
            sizes = np.bincount(comp)
            n_comp = sizes.size
            C = sp.csr_matrix((np.ones(comp.size), (np.arange(comp.size), comp)))
            between = sp.csr_matrix(C.T @ W @ C)
            between = sp.csr_matrix(between - sp.diags(between.diagonal()))
            between.eliminate_zeros()
            small = np.flatnonzero(sizes < min_size)
            src_c, dst_c = [], []
            for s in small:
                row = between.getrow(s)
                if row.nnz:
                    src_c.append(s)
                    dst_c.append(row.indices[np.argmax(row.data)])
            if not src_c:
                break  # the remaining small components have no neighbour at all
            J = sp.coo_matrix((np.ones(len(src_c)), (src_c, dst_c)), shape=(n_comp, n_comp))
            n_new, merged = connected_components(J, directed=False)
            if n_new == n_comp:
                break
            comp = merged[comp]
    _, out = np.unique(comp, return_inverse=True)
    return out

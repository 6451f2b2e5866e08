"""Hierarchical clustering of rough restorations and bottom-up enlargement (Sec. 4.1).

References
----------
.. [1] Lu et al., Sec. 4.1 (Figs. 11-12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster import hierarchy
from scipy.spatial.distance import squareform

from intrashape.validate import check_choice

LINKAGES = ("average", "complete", "single", "ward", "weighted", "centroid", "median")


@dataclass(frozen=True)
class Clustering:
    """Result of :func:`cluster_shapes`.

    Attributes
    ----------
    linkage : (n_samples - 1, 4) float array
        SciPy linkage matrix over Euclidean distances between restored shape vectors.
    labels : (n_samples,) int array
        Cluster of each sample, numbered 1, 2, ... in order of first appearance.
    cut_height : float
        Height at which the dendrogram was cut (for the figure).
    """

    linkage: np.ndarray
    labels: np.ndarray
    cut_height: float


def masked_distances(X: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Euclidean distances between shape vectors over the entries both samples trust.

    Parameters
    ----------
    X : (n_samples, n_features) float array
    weights : (n_samples, n_features) float array in [0, 1]
        Trust in each entry (1: measured and fitting the group; 0: missing or corrupted).

    Returns
    -------
    (n_samples, n_samples) float array
        ``d_ij = sqrt(n_features sum_k w_ik w_jk (x_ik - x_jk)^2 / sum_k w_ik w_jk)``: the
        Euclidean distance of the full vectors when every weight is 1, and otherwise its
        estimate from the entries both trust, so that two samples damaged in the same place
        are not close because of their restorations (Sec. 4.1: "raw 3D measurements should not
        be used ... since some of them may be incomplete").
    """
    X = np.asarray(X, dtype=float)
    W = np.clip(np.asarray(weights, dtype=float), 0.0, 1.0)
    if W.shape != X.shape:
        raise ValueError(f"weights must have the shape of X {X.shape}, got {W.shape}")
    wx, wx2 = W * X, W * X * X
    num = wx2 @ W.T - 2.0 * (wx @ wx.T) + W @ wx2.T
    den = W @ W.T
    d2 = X.shape[1] * np.maximum(num, 0.0) / np.maximum(den, 1e-12)
    d2[den <= 1e-12] = np.inf
    np.fill_diagonal(d2, 0.0)
    return np.sqrt(d2)


def cluster_shapes(
    X: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    method: str = "average",
    n_clusters: int | None = None,
    height: float | None = None,
) -> Clustering:
    """Hierarchical clustering of shapes with the Euclidean distance (Sec. 4.1).

    Parameters
    ----------
    X : (n_samples, n_features) float array
        One row a roughly restored shape vector (a column of A from the rough restoration).
    weights : (n_samples, n_features) float array, optional
        Trust per entry: distances over the entries both samples trust
        (:func:`masked_distances`); None is the plain Euclidean distance.
    method : str
        Linkage, one of ``LINKAGES``.
    n_clusters : int, optional
        Cut into this many clusters.
    height : float, optional
        Cut at this height (in the units of X). Exactly one of ``n_clusters`` and ``height``.

    Returns
    -------
    Clustering

    Raises
    ------
    ValueError
        On fewer than 2 samples, non-finite input, an unknown linkage or an invalid cut.
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[0] < 2:
        raise ValueError(f"need at least 2 samples as rows of a 2-D array, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("shape vectors contain NaN or infinite values")
    check_choice(method, "linkage", LINKAGES)
    if (n_clusters is None) == (height is None):
        raise ValueError("give exactly one of n_clusters and height")
    if weights is None:
        linkage = hierarchy.linkage(X, method=method, metric="euclidean")
    else:
        d = masked_distances(X, weights)
        d[~np.isfinite(d)] = np.nanmax(np.where(np.isfinite(d), d, np.nan)) * 2.0
        linkage = hierarchy.linkage(squareform(d, checks=False), method=method)
    if n_clusters is not None:
        if not 1 <= n_clusters <= len(X):
            raise ValueError(f"n_clusters must be in [1, {len(X)}], got {n_clusters}")
        raw = hierarchy.fcluster(linkage, n_clusters, criterion="maxclust")
        merge_heights = linkage[:, 2]
        k = len(X) - n_clusters
        upper = merge_heights[k] if k < len(merge_heights) else merge_heights[-1]
        lower = merge_heights[k - 1] if k > 0 else 0.0
        cut = 0.5 * (lower + upper)
    else:
        if not height > 0:
            raise ValueError(f"height must be positive, got {height}")
        raw = hierarchy.fcluster(linkage, height, criterion="distance")
        cut = float(height)
    _, first = np.unique(raw, return_index=True)
    order = raw[np.sort(first)]
    relabel = {old: new for new, old in enumerate(order, start=1)}
    labels = np.array([relabel[r] for r in raw], dtype=np.int64)
    return Clustering(linkage, labels, float(cut))


def enlarge_clusters(
    linkage: np.ndarray, labels: np.ndarray, min_size: int
) -> dict[int, np.ndarray]:
    """The group of samples used to refine each cluster, enlarged bottom-up to ``min_size``.

    Sec. 4.1: "for a certain sample, which is one leaf node in the dendrogram, the scope of the
    cluster used for recovery can be gradually enlarged". For each cluster we take the smallest
    dendrogram node containing all its members and climb towards the root until the node holds
    at least ``min_size`` samples; the refinement group is that node's leaves.

    Parameters
    ----------
    linkage : (n_samples - 1, 4) float array
    labels : (n_samples,) int array
    min_size : int

    Returns
    -------
    dict of int to (n_group,) int array
        Sorted sample indices of each cluster's refinement group (a superset of the cluster).
    """
    labels = np.asarray(labels)
    n = len(labels)
    parent = np.full(2 * n - 1, -1)
    children = {}
    for k, (a, b) in enumerate(linkage[:, :2].astype(int)):
        parent[a] = parent[b] = n + k
        children[n + k] = (a, b)

    def leaves(node):
        stack, out = [node], []
        while stack:
            x = stack.pop()
            if x < n:
                out.append(x)
            else:
                stack.extend(children[x])
        return out

    def ancestors(node):
        path = [node]
        while parent[path[-1]] >= 0:
            path.append(parent[path[-1]])
        return path

    groups = {}
    for label in np.unique(labels):
        members = np.flatnonzero(labels == label)
        common = set(ancestors(members[0]))
        for m in members[1:]:
            common &= set(ancestors(m))
        node = min(common, key=lambda x: len(leaves(x)))
        while len(leaves(node)) < min_size and parent[node] >= 0:
            node = parent[node]
        groups[int(label)] = np.sort(np.array(leaves(node)))
    return groups


@dataclass(frozen=True)
class GroupClustering:
    """Result of :func:`cluster_restorations`.

    Attributes
    ----------
    clustering : Clustering
        Over the unflagged samples only (``members``).
    members : (n_unflagged,) int array
        Sample indices the dendrogram's leaves refer to.
    labels : (n_samples,) int array
        Cluster of every sample; a flagged sample joins the cluster of its nearest unflagged one.
    groups : dict of int to (n_group,) int array
        Sample indices (unflagged) of each cluster's refinement group, enlarged to ``min_size``.
    """

    clustering: Clustering
    members: np.ndarray
    labels: np.ndarray
    groups: dict[int, np.ndarray]


def cluster_restorations(
    X: np.ndarray,
    flagged: np.ndarray | None = None,
    *,
    weights: np.ndarray | None = None,
    method: str = "average",
    n_clusters: int | None = 2,
    height: float | None = None,
    min_size: int = 4,
) -> GroupClustering:
    """Cluster rough restorations and plan each cluster's refinement group (Sec. 4.1.1).

    Parameters
    ----------
    X : (n_samples, n_features) float array
        Rough restorations, one row a sample.
    flagged : (n_samples,) bool array, optional
        Samples kept out of the hierarchy (restored from the rest of the group); each joins the
        cluster of the unflagged sample nearest to it.
    weights : (n_samples, n_features) float array, optional
        Trust per entry (:func:`masked_distances`).
    method, n_clusters, height
        See :func:`cluster_shapes`; ``height`` wins when both are given. ``n_clusters`` is
        capped at the number of unflagged samples.
    min_size : int
        Smallest refinement group, see :func:`enlarge_clusters`.

    Returns
    -------
    GroupClustering
    """
    X = np.asarray(X, dtype=float)
    flagged = np.zeros(len(X), dtype=bool) if flagged is None else np.asarray(flagged, bool)
    members = np.flatnonzero(~flagged)
    w = None if weights is None else np.asarray(weights, dtype=float)[members]
    if height is not None:
        clustering = cluster_shapes(X[members], weights=w, method=method, height=height)
    else:
        clustering = cluster_shapes(
            X[members], weights=w, method=method, n_clusters=min(int(n_clusters), len(members))
        )
    labels = np.zeros(len(X), dtype=np.int64)
    labels[members] = clustering.labels
    if flagged.any():
        full = np.ones_like(X) if weights is None else np.asarray(weights, dtype=float)
        d = masked_distances(X, full)
        for k in np.flatnonzero(flagged):
            labels[k] = labels[members[np.argmin(d[k, members])]]
    local = enlarge_clusters(clustering.linkage, clustering.labels, min_size)
    groups = {label: members[idx] for label, idx in local.items()}
    return GroupClustering(clustering, members, labels, groups)

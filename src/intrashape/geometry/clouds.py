"""Point clouds as surfaces: local planes and the foot point of a query on the sampled surface.

A point cloud is a noisy sampling of a surface. Taking the nearest *point* as a template
point's partner (Algorithm 1) copies the sample's noise and its sampling pattern into the data
matrix; the foot point on a plane fitted to the query's neighbourhood does not (one step of the
moving-least-squares projection of Alexa et al. [1]_): noise along the normal averages out over
the neighbours and the tangential position is the query's own.

References
----------
.. [1] M. Alexa, J. Behr, D. Cohen-Or, S. Fleishman, D. Levin and C. T. Silva, "Computing and
   rendering point set surfaces", IEEE TVCG 9(1), 2003.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from intrashape.validate import check_points

__all__ = ["local_planes", "project_to_cloud"]


def local_planes(points: np.ndarray, neighbours: np.ndarray, weights: np.ndarray | None = None):
    """Weighted centroid and unit normal of each neighbourhood (total least squares plane).

    Parameters
    ----------
    points : (n, 3) float array
    neighbours : (q, k) int array
        Indices into ``points``.
    weights : (q, k) float array, optional
        Non-negative; uniform if None.

    Returns
    -------
    centroid, normal : (q, 3) float arrays
        The normal is the eigenvector of the smallest eigenvalue of the weighted covariance
        (unoriented).
    """
    nb = points[neighbours]
    w = np.ones(neighbours.shape) if weights is None else np.asarray(weights, dtype=float)
    w = w / np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
    centroid = np.einsum("qk,qkd->qd", w, nb)
    dev = nb - centroid[:, None, :]
    cov = np.einsum("qk,qka,qkb->qab", w, dev, dev)
    normal = np.linalg.eigh(cov)[1][:, :, 0]
    return centroid, normal


def project_to_cloud(queries: np.ndarray, points: np.ndarray, *, k: int = 20, tree=None):
    """Foot point of each query on the surface sampled by a (noisy) 3D point cloud.

    Two passes: an unweighted plane through the query's ``k`` nearest points gives a first foot
    point; the ``k`` points nearest that foot, Gaussian-weighted by their distance to it (width
    half the k-th distance), give the plane the query is projected onto. The second pass keeps
    an off-surface query from favouring the noisy points displaced towards it.

    Parameters
    ----------
    queries : (q, 3) float array
        E.g. deformed template points.
    points : (n, 3) float array
        The cloud, ``n >= 3``.
    k : int
        Neighbours per plane (about 20 suits the workflow's 20,000-point samples at noise of
        0.5 % of the RMS radius; measured on the 12 faces: partners 0.0016 RMS radii from the
        true surface, against 0.0035 for the nearest noisy point).
    tree : scipy.spatial.cKDTree, optional
        Over ``points``.

    Returns
    -------
    foot : (q, 3) float array
    nearest : (q,) float array
        Distance of each query to its nearest cloud point (the coverage test of null points).
    """
    queries = check_points(queries, "queries", dim=3)
    points = check_points(points, "points", dim=3, min_points=3)
    tree = cKDTree(points) if tree is None else tree
    k = int(min(max(k, 3), len(points)))
    d0, nb = tree.query(queries, k=k)
    centroid, normal = local_planes(points, nb)
    foot = queries - np.einsum("ij,ij->i", queries - centroid, normal)[:, None] * normal
    d, nb = tree.query(foot, k=k)
    h = np.maximum(d[:, -1:], 1e-12) / 2.0
    centroid, normal = local_planes(points, nb, np.exp(-0.5 * (d / h) ** 2))
    foot = queries - np.einsum("ij,ij->i", queries - centroid, normal)[:, None] * normal
    return foot, d0[:, 0]

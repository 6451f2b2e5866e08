"""Rotation-invariant local descriptors of closed 2D outlines and their matching costs.

Used by the coarse stage of the outline correspondence (:mod:`intrashape.deform.outline`):
shape context, inner-distance shape context (for articulated shapes) and the multi-scale
turning angle. Every angle is measured from the local tangent, so the descriptors do not
depend on the outline's rotation; they do depend on its orientation (traversal direction).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import shortest_path

from intrashape.geometry.polygons import points_in_polygon, segments_cross

__all__ = [
    "chi2_cost",
    "inner_distance_shape_context",
    "inner_distances",
    "shape_context",
    "turning_descriptor",
]


def _tangent_angles(points: np.ndarray, window: int = 2) -> np.ndarray:
    """Tangent direction (radians) at each point of a closed, evenly resampled outline."""
    d = np.roll(points, -window, axis=0) - np.roll(points, window, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def _log_polar_histograms(dist, angle, valid, n_r, n_theta, r_inner, r_outer) -> np.ndarray:
    """Soft log-polar histograms (bilinear in log r and angle), each row summing to 1.

    ``dist``, ``angle``, ``valid`` are (n, k); ``dist`` is already in units of the mean
    distance. Returns (n, n_r * n_theta).
    """
    n = dist.shape[0]
    log_r = (np.log(np.maximum(dist, 1e-12)) - np.log(r_inner)) / (
        np.log(r_outer) - np.log(r_inner)
    )
    log_r *= n_r - 1
    valid = valid & (log_r > -1) & (log_r < n_r)
    log_r = np.clip(log_r, 0, n_r - 1)
    r0 = np.floor(log_r).astype(int)
    fr = log_r - r0
    r1 = np.minimum(r0 + 1, n_r - 1)
    turn = np.mod(angle, 2 * np.pi) / (2 * np.pi) * n_theta
    t0 = np.floor(turn).astype(int) % n_theta
    ft = turn - np.floor(turn)
    t1 = (t0 + 1) % n_theta
    hist = np.zeros((n, n_r * n_theta))
    rows = np.broadcast_to(np.arange(n)[:, None], dist.shape)
    weight = valid.astype(float)
    for rr, wr in ((r0, 1 - fr), (r1, fr)):
        for tt, wt in ((t0, 1 - ft), (t1, ft)):
            np.add.at(hist, (rows, rr * n_theta + tt), weight * wr * wt)
    hist /= np.maximum(hist.sum(axis=1, keepdims=True), 1e-12)
    return hist


def shape_context(
    points: np.ndarray,
    *,
    n_r: int = 5,
    n_theta: int = 12,
    r_inner: float = 0.125,
    r_outer: float = 2.0,
    tangent_window: int = 2,
) -> np.ndarray:
    """Rotation-invariant shape context of every point of a closed outline.

    Parameters
    ----------
    points : (n, 2) float array
        Closed outline, evenly resampled in arc length.
    n_r, n_theta : int
        Log-radial and angular bins.
    r_inner, r_outer : float
        Radial range, in units of the mean pairwise distance.
    tangent_window : int
        The tangent is estimated from the points this many steps before and after.

    Returns
    -------
    (n, n_r * n_theta) float array
        Soft histograms of (distance, angle from the tangent) to all other points, each
        summing to 1.

    References
    ----------
    .. [1] S. Belongie, J. Malik, J. Puzicha, "Shape matching and object recognition using
       shape contexts", IEEE PAMI 24(4), 2002.
    """
    diff = points[None, :, :] - points[:, None, :]
    dist = np.linalg.norm(diff, axis=2)
    angle = (
        np.arctan2(diff[..., 1], diff[..., 0]) - _tangent_angles(points, tangent_window)[:, None]
    )
    return _log_polar_histograms(
        dist / dist.mean(), angle, dist > 1e-9, n_r, n_theta, r_inner, r_outer
    )


def inner_distances(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inner distances and inner angles between the vertices of a closed outline.

    Parameters
    ----------
    points : (n, 2) float array
        The polygon's vertices (the graph nodes).

    Returns
    -------
    dist : (n, n) float array
        Length of the shortest path inside the polygon (visibility graph, Floyd-Warshall).
    angle : (n, n) float array
        Direction (radians) of the first step of the path from i towards j.

    Notes
    -----
    Two vertices see each other if their segment crosses no polygon edge and its midpoint lies
    inside (even-odd rule, which also decides where a coarse polygon of nearly touching parts
    is not simple). Neighbours along the outline always see each other, so the graph is
    connected. O(n^3) time.
    """
    n = len(points)
    e1, e2 = points, np.roll(points, -1, axis=0)
    iu, ju = np.triu_indices(n, 2)
    visible = np.zeros((n, n), bool)
    chunk = max(1, 300_000 // n)
    for s in range(0, len(iu), chunk):
        i, j = iu[s : s + chunk], ju[s : s + chunk]
        crossing = segments_cross(points[i][:, None], points[j][:, None], e1[None], e2[None])
        ok = ~crossing.any(axis=1) & points_in_polygon(0.5 * (points[i] + points[j]), points)
        visible[i[ok], j[ok]] = True
    ring = np.arange(n)
    visible[ring, (ring + 1) % n] = True
    visible |= visible.T
    euclid = np.linalg.norm(points[:, None] - points[None], axis=2)
    dist, pred = shortest_path(
        np.where(visible, euclid, 0.0), method="FW", directed=False, return_predecessors=True
    )
    first = pred.T.copy()  # the node after i on the path i -> j is pred[j, i]
    own = np.broadcast_to(np.arange(n)[None, :], (n, n))
    first[first < 0] = own[first < 0]
    step = points[first] - points[:, None, :]
    return dist, np.arctan2(step[..., 1], step[..., 0])


def inner_distance_shape_context(
    points: np.ndarray,
    *,
    n_r: int = 5,
    n_theta: int = 12,
    r_inner: float = 0.125,
    r_outer: float = 2.0,
    tangent_window: int = 2,
) -> np.ndarray:
    """Inner-distance shape context: shape context with distances and angles inside the shape.

    Parameters
    ----------
    points : (n, 2) float array
        Closed outline, evenly resampled in arc length.
    n_r, n_theta, r_inner, r_outer, tangent_window
        As in :func:`shape_context`; distances in units of the mean inner distance.

    Returns
    -------
    (n, n_r * n_theta) float array

    References
    ----------
    .. [1] H. Ling, D. W. Jacobs, "Shape classification using the inner-distance", IEEE PAMI
       29(2), 2007.
    """
    dist, angle = inner_distances(points)
    finite = np.isfinite(dist)
    valid = finite & (dist > 1e-9)
    dist = np.where(finite, dist, 0.0) / dist[finite].mean()
    angle = angle - _tangent_angles(points, tangent_window)[:, None]
    return _log_polar_histograms(dist, angle, valid, n_r, n_theta, r_inner, r_outer)


def turning_descriptor(
    points: np.ndarray, scales=(0.01, 0.02, 0.04, 0.08, 0.16), n_ref: int | None = None
) -> np.ndarray:
    """Multi-scale turning angle: the tangent change across windows of several lengths.

    Parameters
    ----------
    points : (n, 2) float array
        Closed outline, evenly resampled in arc length.
    scales : sequence of float
        Half-window lengths as fractions of ``n_ref`` points.
    n_ref : int, optional
        Points per perimeter that define the windows (default ``n``): pass the template's
        count so that a sample resampled at the same spacing uses windows of the same length.

    Returns
    -------
    (n, 2 * len(scales)) float array
        Per scale, (cos, sin) of the signed angle between the chords entering and leaving the
        point.
    """
    n_ref = len(points) if n_ref is None else int(n_ref)
    out = []
    for scale in scales:
        k = max(1, int(round(scale * n_ref)))
        d_in = points - np.roll(points, k, axis=0)
        d_out = np.roll(points, -k, axis=0) - points
        a = np.arctan2(d_out[:, 1], d_out[:, 0]) - np.arctan2(d_in[:, 1], d_in[:, 0])
        out += [np.cos(a), np.sin(a)]
    return np.column_stack(out)


def chi2_cost(h: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Chi-square cost between histograms, (n, b) x (m, b) -> (n, m), in [0, 1]."""
    num = (h[:, None, :] - g[None, :, :]) ** 2
    den = h[:, None, :] + g[None, :, :]
    return 0.5 * np.sum(np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0), axis=2)

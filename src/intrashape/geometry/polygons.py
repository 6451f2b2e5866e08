"""Closed 2D polygons: simplicity, point-in-polygon and segment crossing tests (vectorised)."""

from __future__ import annotations

import numpy as np

from intrashape.validate import check_points

__all__ = ["is_simple_polygon", "points_in_polygon", "segments_cross"]


def _orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Twice the signed area of the triangles (p, q, r), broadcast over leading axes."""
    return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
        r[..., 0] - p[..., 0]
    )


def segments_cross(a1, a2, b1, b2) -> np.ndarray:
    """Whether segments a1-a2 and b1-b2 cross at an interior point of both (strictly).

    Parameters
    ----------
    a1, a2, b1, b2 : (..., 2) float arrays
        Segment end points; the leading axes broadcast.

    Returns
    -------
    (...) bool array
    """
    o1, o2 = _orient(a1, a2, b1), _orient(a1, a2, b2)
    o3, o4 = _orient(b1, b2, a1), _orient(b1, b2, a2)
    return (o1 * o2 < 0) & (o3 * o4 < 0)


def _segments_touch(a1, a2, b1, b2, tol: float) -> np.ndarray:
    """Closed segments intersect, touching included; (k, 2) arrays -> (k,) bool."""
    o1, o2 = _orient(a1, a2, b1), _orient(a1, a2, b2)
    o3, o4 = _orient(b1, b2, a1), _orient(b1, b2, a2)
    proper = (o1 * o2 < -tol * tol) & (o3 * o4 < -tol * tol)

    def on_segment(p, q, r, o):
        lo, hi = np.minimum(p, q) - tol, np.maximum(p, q) + tol
        return (np.abs(o) <= tol) & np.all((lo <= r) & (r <= hi), axis=-1)

    touch = on_segment(a1, a2, b1, o1) | on_segment(a1, a2, b2, o2)
    touch |= on_segment(b1, b2, a1, o3) | on_segment(b1, b2, a2, o4)
    return proper | touch


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test.

    Parameters
    ----------
    points : (k, 2) float array
    polygon : (n, 2) float array
        Closed polygon, the last vertex connecting back to the first.

    Returns
    -------
    (k,) bool array
    """
    x, y = points[:, 0:1], points[:, 1:2]
    x1, y1 = polygon[None, :, 0], polygon[None, :, 1]
    x2, y2 = np.roll(polygon[:, 0], -1)[None], np.roll(polygon[:, 1], -1)[None]
    straddle = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return (np.sum(straddle & (x < x_cross), axis=1) % 2) == 1


def is_simple_polygon(points: np.ndarray, tol: float = 1e-12) -> bool:
    """True if the closed polygon has no self-intersection.

    Consecutive duplicate vertices are dropped first; two non-adjacent edges that touch or
    cross, or adjacent edges that fold back onto each other (a spike of zero width), make the
    polygon non-simple.

    Parameters
    ----------
    points : (n, 2) float array
    tol : float
        Tolerance of the orientation tests.

    Returns
    -------
    bool

    Notes
    -----
    All edge pairs with overlapping bounding boxes are tested, in chunks: O(n^2) time and
    O(n) memory per chunk row.
    """
    p = check_points(points, "points", dim=2)
    p = p[np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1) > tol]
    n = len(p)
    if n < 3:
        return False
    a, b = p, np.roll(p, -1, axis=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = b - a
    d_next = np.roll(d, -1, axis=0)
    cross = d[:, 0] * d_next[:, 1] - d[:, 1] * d_next[:, 0]
    scale = np.linalg.norm(d, axis=1) * np.linalg.norm(d_next, axis=1)
    if np.any((np.abs(cross) <= 1e-9 * scale) & (np.sum(d * d_next, axis=1) < 0)):
        return False
    index = np.arange(n)
    chunk = max(1, 200_000 // n)
    for start in range(0, n, chunk):
        i = index[start : start + chunk, None]
        j = index[None, :]
        candidate = (j > i + 1) & ~((i == 0) & (j == n - 1))
        candidate &= np.all(lo[i] <= hi[j], axis=-1) & np.all(lo[j] <= hi[i], axis=-1)
        ii, jj = np.nonzero(candidate)
        if len(ii) and _segments_touch(a[ii + start], b[ii + start], a[jj], b[jj], tol).any():
            return False
    return True

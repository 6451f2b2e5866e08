"""Ordered closed 2D contours: signed area, arc length, resampling, gaps and distances.

A contour is an ``(n, dim)`` array of ordered points; the last connects back to the first and
is not repeated. A *gap* is a segment much longer than the rest: an outline with a missing arc
(a 2D ``cut``) rather than part of the outline.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from intrashape.validate import check_points

__all__ = [
    "GAP_FACTOR",
    "contour_arclength",
    "contour_distances",
    "contour_gaps",
    "insert_measured_arcs",
    "points_at_arclength",
    "project_to_contour",
    "resample_contour",
    "resample_outline",
    "signed_area",
]

#: A contour segment longer than this many median segments is a gap (see contour_gaps).
GAP_FACTOR = 10.0


def signed_area(contour: np.ndarray) -> float:
    """Signed area of a closed 2D polygon (shoelace formula); positive when counter-clockwise.

    Parameters
    ----------
    contour : (n, 2) float array
        Ordered vertices; the last connects back to the first.

    Returns
    -------
    float
    """
    x, y = contour[:, 0], contour[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def contour_arclength(contour: np.ndarray) -> tuple[np.ndarray, float]:
    """Cumulative arc length along an ordered closed contour.

    Parameters
    ----------
    contour : (n, dim) float array
        Ordered points; the last connects back to the first.

    Returns
    -------
    s : (n,) float64 array
        Arc length of each point from point 0.
    length : float
        Total perimeter.

    Raises
    ------
    ValueError
        Not (n, 2 or 3) finite points, or fewer than 3 of them.
    """
    c = check_points(contour, "contour")
    if len(c) < 3:
        raise ValueError(f"contour needs at least 3 points, got {len(c)}")
    seg = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg[:-1])])
    return s, float(seg.sum())


def points_at_arclength(contour: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points of a closed polyline at arc lengths ``s`` from point 0 (taken modulo its length).

    Parameters
    ----------
    contour : (n, dim) float array
        Ordered closed contour.
    s : (k,) float array

    Returns
    -------
    (k, dim) float64 array
    """
    start, length = contour_arclength(contour)
    closed = np.vstack([contour, contour[:1]])
    arc = np.concatenate([start, [length]])
    s = np.mod(np.asarray(s, dtype=float), length)
    return np.column_stack([np.interp(s, arc, closed[:, k]) for k in range(closed.shape[1])])


def _project_to_contour(contour: np.ndarray, s: np.ndarray, length: float, query: np.ndarray):
    """Arc-length parameter of the closest point on the polygon for each query point."""
    n = len(contour)
    nxt = np.roll(contour, -1, axis=0)
    seg = nxt - contour
    seglen2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-30)
    _, near = cKDTree(contour).query(query)
    best_s = np.empty(len(query))
    best_d = np.full(len(query), np.inf)
    for cand in (near, (near - 1) % n):  # the two segments touching the nearest vertex
        t = np.einsum("ij,ij->i", query - contour[cand], seg[cand]) / seglen2[cand]
        t = np.clip(t, 0.0, 1.0)
        foot = contour[cand] + t[:, None] * seg[cand]
        d = np.linalg.norm(query - foot, axis=1)
        better = d < best_d
        best_d[better] = d[better]
        best_s[better] = (s[cand] + t * np.sqrt(seglen2[cand]))[better]
    return np.mod(best_s, length)


def project_to_contour(contour: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Arc-length position (from point 0) of the closest point of a closed polyline.

    Parameters
    ----------
    contour : (n, dim) float array
        Ordered closed contour.
    points : (k, dim) float array

    Returns
    -------
    (k,) float64 array in [0, perimeter)
    """
    c = check_points(contour, "contour")
    s, length = contour_arclength(c)
    return _project_to_contour(c, s, length, check_points(points, "points", dim=c.shape[1]))


def contour_distances(contour: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Arc-length (geodesic) distances along a closed contour between two point sets.

    Parameters
    ----------
    contour : (n, dim) float array
        Ordered closed contour.
    a : (k, dim) float array
        Points, projected onto the contour.
    b : (K, dim) float array
        Points, projected onto the contour.

    Returns
    -------
    (k, K) float64 array
        ``min(|s_a - s_b|, L - |s_a - s_b|)``.
    """
    c = check_points(contour, "contour")
    s, length = contour_arclength(c)
    sa = _project_to_contour(c, s, length, check_points(a, "a"))
    sb = _project_to_contour(c, s, length, check_points(b, "b"))
    diff = np.abs(sa[:, None] - sb[None, :])
    return np.minimum(diff, length - diff)


def contour_gaps(points: np.ndarray, factor: float = GAP_FACTOR) -> np.ndarray:
    """Segments of an ordered closed 2D contour that are gaps in the outline, not part of it.

    A contour traced from an image or resampled along its length has nearly even spacing; an
    outline with a missing arc (a 2D ``cut``, a contour digitised only where the object is
    preserved) has one segment, from the arc's last point back to the first, much longer than
    the rest.

    Parameters
    ----------
    points : (n, 2) float array
        Ordered closed contour; segment i runs from point i to point i + 1 (mod n).
    factor : float
        A segment longer than ``factor`` times the median segment length is a gap.

    Returns
    -------
    (n,) bool array
    """
    seg = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
    return seg > factor * max(float(np.median(seg)), 1e-12)


def resample_contour(points: np.ndarray, n_points: int) -> np.ndarray:
    """Resample a closed ordered 2D contour at ``n_points`` points evenly spaced in arc length.

    Parameters
    ----------
    points : (n, 2) float array
        Ordered closed contour (the first point is not repeated at the end).
    n_points : int

    Returns
    -------
    (n_points, 2) float array, starting at ``points[0]``.

    Raises
    ------
    ValueError
        If the contour has zero length.
    """
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    if arc[-1] <= 0:
        raise ValueError("contour has zero length")
    targets = np.linspace(0.0, arc[-1], n_points, endpoint=False)
    return np.column_stack([np.interp(targets, arc, closed[:, k]) for k in range(2)])


def resample_outline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Resample an ordered closed contour at an even ``spacing``, leaving its gaps empty.

    Parameters
    ----------
    points : (n, 2) float array
        Ordered closed contour, possibly with gaps (:func:`contour_gaps`): a lost arc of a 2D
        ``cut`` must not be bridged by resampled points, or it would look like a chord across
        the loss.
    spacing : float
        Target distance between consecutive points along the outline.

    Returns
    -------
    (k, 2) float64 array
        Ordered points; with gaps, each stretch between two gaps is resampled from its first to
        its last point and the stretches follow each other in order.
    """
    pts = np.asarray(points, dtype=np.float64)
    gap = contour_gaps(pts)
    if not gap.any():
        _, length = contour_arclength(pts)
        return resample_contour(pts, max(3, int(round(length / spacing))))
    start = (int(np.flatnonzero(gap)[0]) + 1) % len(pts)
    pts, gap = np.roll(pts, -start, axis=0), np.roll(gap, -start)
    ends = np.flatnonzero(gap)  # each stretch ends at a point whose next segment is a gap
    pieces, first = [], 0
    for end in ends:
        run = pts[first : end + 1]
        seg = np.linalg.norm(np.diff(run, axis=0), axis=1)
        t = np.concatenate([[0.0], np.cumsum(seg)])
        k = max(2, int(round(t[-1] / spacing)) + 1) if len(run) > 1 else 1
        u = np.linspace(0.0, t[-1], k)
        pieces.append(np.column_stack([np.interp(u, t, run[:, j]) for j in range(2)]))
        first = end + 1
    return np.concatenate(pieces)


def insert_measured_arcs(
    points: np.ndarray,
    kept: np.ndarray,
    outline: np.ndarray,
    *,
    bridged: np.ndarray | None = None,
    max_fraction: float = 0.25,
) -> np.ndarray:
    """A restored outline that follows the measured outline between kept partners.

    ``points`` are a sample's restored points in template order; where two consecutive rows
    are both kept measurements (partners on the sample's own ``outline``), a polyline through
    the rows alone cuts across whatever part of the measured outline lies between them (a
    tail the template lacks, a skipped bend). This inserts the outline's own vertices there,
    so that a kept stretch is exported exactly as measured and only repaired rows depart from
    the measurement. A run of ``bridged`` rows between two kept rows (missing rows that were
    only interpolated across a gap, not restored from the group) is replaced by the measured
    outline between the two kept rows, which crosses the gap by its own chord: the measured
    stretches up to the gap's ends are kept, as in the input.

    Parameters
    ----------
    points : (M, 2) float array
        Restored points in template (cyclic) order, in the coordinates of ``outline``.
    kept : (M,) bool array
        Rows that are kept measurements: they lie on ``outline``.
    outline : (n, 2) float array
        The sample's ordered closed outline, its gap segments included as ordinary segments.
    bridged : (M,) bool array, optional
        Rows (not kept) that a run of them between kept rows may be replaced by the measured
        outline; default none.
    max_fraction : float
        An arc longer than this share of the perimeter between two consecutive kept rows is
        not inserted (the rows then do not follow each other along the outline); twice this
        across a bridged run.

    Returns
    -------
    (L, 2) float64 array
        The rows in template order (a replaced bridged run left out) with, after every kept
        row whose next kept row follows it, the outline vertices strictly between them along
        the rows' direction of travel.
    """
    p = check_points(points, "points", dim=2)
    c = check_points(outline, "outline", dim=2)
    m = len(p)
    kept = np.asarray(kept, dtype=bool)
    bridged = np.zeros(m, bool) if bridged is None else np.asarray(bridged, dtype=bool) & ~kept
    for name, a in (("kept", kept), ("bridged", bridged)):
        if a.shape != (m,):
            raise ValueError(f"{name} must have shape ({m},), got {a.shape}")
    s, length = contour_arclength(c)
    rows = np.flatnonzero(kept)
    if len(rows) < 3 or length <= 0:
        return p.copy()
    u = np.full(m, np.nan)
    u[rows] = _project_to_contour(c, s, length, p[rows])
    nxt = np.roll(np.arange(m), -1)
    pairs = np.flatnonzero(kept & kept[nxt])
    if len(pairs) == 0:
        return p.copy()
    step = np.mod(u[nxt[pairs]] - u[pairs] + 0.5 * length, length) - 0.5 * length
    direction = 1.0 if np.median(step) >= 0 else -1.0
    arcs, dropped = {}, np.zeros(m, bool)
    for k in rows:
        j, between = (k + 1) % m, []
        while bridged[j] and j != k:
            between.append(j)
            j = (j + 1) % m
        if not kept[j] or j == k:
            continue
        arc = np.mod(direction * (u[j] - u[k]), length)
        limit = max_fraction * length * (2.0 if between else 1.0)
        if arc <= 0 or arc > limit:
            continue
        ahead = np.mod(direction * (s - u[k]), length)  # each vertex's distance along travel
        inside = np.flatnonzero((ahead > 1e-9 * length) & (ahead < arc - 1e-9 * length))
        arcs[k] = c[inside[np.argsort(ahead[inside])]]
        dropped[between] = True
    pieces = []
    for k in range(m):
        if not dropped[k]:
            pieces.append(p[k : k + 1])
        if k in arcs:
            pieces.append(arcs[k])
    return np.concatenate(pieces, axis=0)

"""Point sampling: farthest points, seeded subsets, and the reduction of large scans."""

from __future__ import annotations

import numpy as np

from intrashape.geometry.curves import contour_gaps, resample_outline
from intrashape.geometry.meshes import cluster_vertices, decimate_quadric
from intrashape.geometry.surface import Surface

__all__ = ["CLUSTER_ABOVE", "farthest_point_sample", "reduce_shape", "subsample"]

#: Meshes with more triangles than this are reduced by vertex clustering, not decimation.
CLUSTER_ABOVE = 100_000


def farthest_point_sample(points: np.ndarray, n_points: int, rng) -> np.ndarray:
    """Indices of ``n_points`` points spread uniformly by farthest-point sampling.

    Parameters
    ----------
    points : (n, dim) float array
    n_points : int
        Capped at ``n``.
    rng : numpy.random.Generator or int
        Chooses the first point (an int is used as a seed).

    Returns
    -------
    (n_points,) int array, in the order chosen.
    """
    rng = np.random.default_rng(rng)
    n_points = min(n_points, len(points))
    chosen = np.empty(n_points, dtype=np.int64)
    chosen[0] = rng.integers(len(points))
    # squared distances coordinate by coordinate, in the order of a row sum (the same bits as
    # np.sum((points - p) ** 2, axis=1); 5-7x faster on 240,000 points in 2D and 3D)
    columns = np.ascontiguousarray(np.asarray(points, dtype=float).T)
    dist, step = np.empty(len(points)), np.empty(len(points))

    def squared(k, out):
        np.subtract(columns[0], columns[0, k], out=out)
        np.multiply(out, out, out=out)
        for c in columns[1:]:
            np.subtract(c, c[k], out=step)
            np.multiply(step, step, out=step)
            np.add(out, step, out=out)
        return out

    squared(chosen[0], dist)
    near = np.empty(len(points))
    for k in range(1, n_points):
        chosen[k] = int(np.argmax(dist))
        np.minimum(dist, squared(chosen[k], near), out=dist)
    return chosen


def subsample(
    points: np.ndarray, max_points: int, rng: np.random.Generator, how: str = "fps"
) -> np.ndarray:
    """Sorted indices of at most ``max_points`` points: farthest points or a random subset.

    Parameters
    ----------
    points : (n, dim) float array
    max_points : int
    rng : numpy.random.Generator
    how : {"fps", "random"}

    Returns
    -------
    (min(n, max_points),) int array, sorted; all indices when ``n <= max_points``.
    """
    n = len(points)
    if n <= max_points:
        return np.arange(n)
    if how == "fps":
        return np.sort(farthest_point_sample(points, max_points, rng))
    return np.sort(rng.choice(n, size=max_points, replace=False))


def reduce_shape(
    points: np.ndarray, faces: np.ndarray | None, max_points: int, *, seed: int = 0
) -> Surface:
    """Reduce a large scan to at most about ``max_points`` points before alignment and matching.

    Meshes of up to ``CLUSTER_ABOVE`` (100,000) triangles are simplified by quadric edge
    collapse (:func:`intrashape.geometry.meshes.decimate_quadric`; boundaries and topology
    kept), which keeps the surface within a small fraction of an edge length of the input.
    Its cost grows with the size of the input, so larger meshes are reduced by vertex
    clustering instead (:func:`intrashape.geometry.meshes.cluster_vertices`), which stays well
    within the matching threshold of the input but gives irregular triangles: they serve the
    nearest-point searches of Algorithm 1, not export. 2D contours are resampled evenly in arc
    length (:func:`intrashape.geometry.curves.resample_outline`, gaps left empty); 3D point
    clouds without faces are subsampled uniformly at random (seeded). Shapes already small
    enough are returned unchanged. Times of each reducer: ``benchmarks/RESULTS_scale.md``.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None
    max_points : int
    seed : int

    Returns
    -------
    Surface
        The reduced points and faces (within a few percent of ``max_points`` vertices).
    """
    points = np.asarray(points, dtype=float)
    if len(points) <= max_points:
        return Surface(points, faces)
    if faces is not None and len(faces) and points.shape[1] == 3:
        if len(faces) > CLUSTER_ABOVE:
            return cluster_vertices(points, np.asarray(faces, dtype=np.int64), max_points)
        return decimate_quadric(points, faces, max_points)
    if points.shape[1] == 2:
        # an ordered contour: resampling keeps the order and the spacing even (a random subset
        # would open false gaps), and leaves a real gap empty
        seg = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
        length = float(seg[~contour_gaps(points)].sum())
        return Surface(resample_outline(points, length / max_points), None)
    keep = np.sort(np.random.default_rng(seed).permutation(len(points))[:max_points])
    return Surface(points[keep], None)

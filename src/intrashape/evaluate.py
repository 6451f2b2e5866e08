"""Errors of restored shapes against known truth (Sec. 3.4.1).

``densify_surface`` and ``contour_gaps`` live in the geometry layer and are re-exported here.

References
----------
.. [1] Lu et al., Sec. 3.4.1.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from intrashape.geometry.curves import GAP_FACTOR, contour_gaps
from intrashape.geometry.meshes import densify_surface

__all__ = [
    "GAP_FACTOR",
    "QUERY_POINTS",
    "ShapeDistance",
    "contour_gaps",
    "densify_surface",
    "distance_to_shape",
    "restoration_error",
    "surface_samples",
    "symmetric_distance",
]


#: At most about this many points sample a mesh for the means of :func:`symmetric_distance`.
QUERY_POINTS = 2_000_000


class ShapeDistance:
    """Distances from points to a reference surface (mesh), closed 2D contour or point cloud.

    To a triangle mesh the distance is exact (closest point on the triangles, Open3D's
    bounding-volume hierarchy, in single precision about the reference's centroid, so the
    error is about 1e-7 of its extent); to a 2D contour it is the distance to a dense sampling
    (:func:`densify_surface`: steps of at most 1/4,000 of the outline's length, gaps left
    open); to a point cloud, the distance to the nearest point.

    Parameters
    ----------
    reference : (n_ref, dim) float array
    faces : (n_faces, 3) int array or None
    """

    def __init__(self, reference: np.ndarray, faces: np.ndarray | None = None):
        reference = np.asarray(reference, dtype=float)
        self._scene = None
        if faces is not None and len(faces) and reference.shape[1] == 3:
            import open3d as o3d

            self._origin = reference.mean(axis=0)
            self._scene = o3d.t.geometry.RaycastingScene()
            self._scene.add_triangles(
                o3d.core.Tensor((reference - self._origin).astype(np.float32)),
                o3d.core.Tensor(np.asarray(faces).astype(np.uint32)),
            )
        else:
            self._tree = cKDTree(densify_surface(reference, faces))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(n,) distances of the (n, dim) ``points`` to the reference."""
        points = np.asarray(points, dtype=float)
        if self._scene is None:
            return self._tree.query(points)[0]
        import open3d as o3d

        query = o3d.core.Tensor((points - self._origin).astype(np.float32))
        return self._scene.compute_distance(query).numpy().astype(float)


def surface_samples(points: np.ndarray, faces: np.ndarray | None) -> np.ndarray:
    """Points spread over a shape for its mean distance to another (:func:`symmetric_distance`).

    A mesh is sampled by :func:`densify_surface` with 4 steps per edge, fewer on a mesh so
    fine that this would exceed :data:`QUERY_POINTS` (its vertices alone at the finest); a
    contour as :func:`densify_surface`; a cloud is its points.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None

    Returns
    -------
    (n_samples, dim) float array
    """
    if faces is None or not len(faces):
        return densify_surface(points, faces)
    steps = 4
    while steps > 1 and len(faces) * (steps + 1) * (steps + 2) // 2 > QUERY_POINTS:
        steps -= 1
    if steps == 1:
        return np.asarray(points, dtype=float)[np.unique(faces)]
    return densify_surface(points, faces, subdivisions=steps)


def distance_to_shape(
    points: np.ndarray, reference: np.ndarray, reference_faces: np.ndarray | None = None
) -> np.ndarray:
    """Distance from each point to the reference surface (mesh), contour or point cloud.

    Parameters
    ----------
    points : (n, dim) float array
    reference : (n_ref, dim) float array
    reference_faces : (n_faces, 3) int array or None

    Returns
    -------
    (n,) float array
        Exact to a mesh's triangles, else as :class:`ShapeDistance`.
    """
    return ShapeDistance(reference, reference_faces)(points)


def symmetric_distance(
    points: np.ndarray,
    faces: np.ndarray | None,
    reference: np.ndarray,
    reference_faces: np.ndarray | None = None,
) -> float:
    """Mean symmetric surface distance between two shapes, in their (common) units.

    ``0.5 * (mean_x d(x, reference) + mean_y d(y, shape))``, the means over points spread
    over each shape (:func:`surface_samples`) and the distances as :class:`ShapeDistance`
    (exact to a mesh): a shape missing part of the reference is penalised by the second term,
    one with extra or displaced parts by the first.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None
        Triangles of ``points`` (3D), None for a closed 2D contour or a point cloud.
    reference : (n_ref, dim) float array
    reference_faces : (n_ref_faces, 3) int array or None

    Returns
    -------
    float
    """
    return _symmetric(
        points, faces, ShapeDistance(reference, reference_faces),
        surface_samples(reference, reference_faces),
    )  # fmt: skip


def _symmetric(points, faces, to_reference: ShapeDistance, reference_samples) -> float:
    """Symmetric mean distance of a shape to a reference given by its distance and samples."""
    there = to_reference(surface_samples(points, faces)).mean()
    back = ShapeDistance(points, faces)(reference_samples).mean()
    return 0.5 * float(there + back)


def restoration_error(
    arrays: dict,
    truth_points: np.ndarray,
    truth_faces: np.ndarray | None = None,
    *,
    damaged_points: np.ndarray | None = None,
    damaged_faces: np.ndarray | None = None,
    restored_faces: np.ndarray | None = None,
) -> dict[str, float]:
    """Distances to the undamaged original before and after restoration.

    Parameters
    ----------
    arrays : dict
        A sample's exported arrays (input coordinates): ``points`` (exported shape),
        ``restored`` (the column of A), ``measured`` (the column of D, null points substituted)
        and ``observed`` (per-point flags); in 2D optionally ``outline``, the exported outline
        of the shape files, which the symmetric distance after then measures.
    truth_points : (n, dim) float array
        The undamaged original, in the same input coordinates.
    truth_faces : (n_faces, 3) int array or None
    damaged_points, damaged_faces : arrays, optional
        The damaged input file's shape; with them the symmetric distances are reported too.
    restored_faces : (n_faces, 3) int array or None
        The template's triangles over the exported points (3D meshes).

    Returns
    -------
    dict
        ``missing_fraction``; ``before_all`` / ``after_all``: mean distance of the measured and
        of the exported points to the original's surface over all template points;
        ``before_missing`` / ``after_missing``: the same over the null points only;
        ``restored_all``: the unmerged restoration; ``symmetric_before`` /
        ``symmetric_after``: :func:`symmetric_distance` from the damaged input file and from
        the exported shape to the original. All in input units.
    """
    to_truth = ShapeDistance(truth_points, truth_faces)
    observed = np.asarray(arrays["observed"], dtype=bool)
    missing = ~observed

    def mean(points, where=None):
        d = to_truth(points)
        if where is not None:
            d = d[where]
        return float(d.mean()) if len(d) else float("nan")

    out = {
        "missing_fraction": float(missing.mean()),
        "before_all": mean(arrays["measured"]),
        "after_all": mean(arrays["points"]),
        "restored_all": mean(arrays["restored"]),
        "before_missing": mean(arrays["measured"], missing),
        "after_missing": mean(arrays["points"], missing),
    }
    if damaged_points is not None:
        # The original's distance and samples serve every distance above and here.
        truth_samples = surface_samples(truth_points, truth_faces)
        out["symmetric_before"] = _symmetric(damaged_points, damaged_faces, to_truth, truth_samples)
        outline = arrays.get("outline")
        exported = arrays["points"] if outline is None else outline
        out["symmetric_after"] = _symmetric(
            exported, None if outline is not None else restored_faces, to_truth, truth_samples
        )
    return out

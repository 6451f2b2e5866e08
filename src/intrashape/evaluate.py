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
    "contour_gaps",
    "densify_surface",
    "distance_to_shape",
    "restoration_error",
    "symmetric_distance",
]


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
        Approximated on a dense sampling of the reference (:func:`densify_surface`); the
        discretisation error is below an eighth of the longest edge.
    """
    dense = densify_surface(reference, reference_faces)
    return cKDTree(dense).query(np.asarray(points, dtype=float))[0]


def symmetric_distance(
    points: np.ndarray,
    faces: np.ndarray | None,
    reference: np.ndarray,
    reference_faces: np.ndarray | None = None,
) -> float:
    """Mean symmetric surface distance between two shapes, in their (common) units.

    ``0.5 * (mean_x d(x, reference) + mean_y d(y, shape))`` over dense samplings of both
    surfaces (:func:`densify_surface`): a shape missing part of the reference is penalised by
    the second term, one with extra or displaced parts by the first.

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
    dense = densify_surface(reference, reference_faces)
    return _symmetric(densify_surface(points, faces), dense, cKDTree(dense))


def _symmetric(a: np.ndarray, b: np.ndarray, b_tree: cKDTree) -> float:
    """Symmetric mean distance between dense samplings ``a`` and ``b`` (tree over ``b``)."""
    return 0.5 * float(b_tree.query(a)[0].mean() + cKDTree(a).query(b)[0].mean())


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
    dense = densify_surface(truth_points, truth_faces)
    tree = cKDTree(dense)
    observed = np.asarray(arrays["observed"], dtype=bool)
    missing = ~observed

    def mean(points, where=None):
        d = tree.query(np.asarray(points, dtype=float))[0]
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
        # The original's dense sampling and tree serve every distance above and here.
        out["symmetric_before"] = _symmetric(
            densify_surface(damaged_points, damaged_faces), dense, tree
        )
        outline = arrays.get("outline")
        exported = arrays["points"] if outline is None else outline
        out["symmetric_after"] = _symmetric(
            densify_surface(exported, None if outline is not None else restored_faces),
            dense,
            tree,
        )
    return out

"""Nearest-neighbour correspondences with a threshold, null points and their substitution.

Algorithm 1 and Sec. 3.2.2 of the paper: a template point whose deformed position has no
sample point within ``max_distance`` is a null (missing) point; null points are substituted
by points on the sample's bounding box or convex hull for the data matrix (Fig. 4f).

References
----------
.. [1] Lu et al., Algorithm 1, Sec. 3.2.2 and Fig. 4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from intrashape.contour import order_preserving_match
from intrashape.geometry.clouds import project_to_cloud
from intrashape.geometry.meshes import densify_surface
from intrashape.validate import (
    check_choice,
    check_mask,
    check_points,
    check_positive,
    check_same_dim,
)

SUBSTITUTIONS = ("bbox", "hull", "template")


@dataclass(frozen=True)
class Correspondence:
    """Result of :func:`match_points`.

    Attributes
    ----------
    points : (n_template, dim) float array
        For each template point, its nearest sample point (null points: the deformed template
        point itself, until :func:`substitute_null_points` replaces it).
    observed : (n_template,) bool array
        True where a partner was found within ``max_distance``; False marks a null point.
    distance : (n_template,) float array
        Distance from each deformed template point to its nearest sample point.
    index : (n_template,) int array
        Index of the nearest sample point (meaningful where observed; with ``sample_faces``
        an index into the densified surface).
    """

    points: np.ndarray
    observed: np.ndarray
    distance: np.ndarray
    index: np.ndarray

    @property
    def missing_fraction(self) -> float:
        """Fraction of template points that are null points."""
        return float(1.0 - self.observed.mean())


def match_points(
    deformed_template: np.ndarray,
    sample_points: np.ndarray,
    *,
    max_distance: float,
    sample_faces: np.ndarray | None = None,
    ordered: bool = False,
) -> Correspondence:
    """Nearest sample point of every deformed template point, with a distance threshold.

    With ``sample_faces`` the partner is the nearest point of the sample's surface, not only of
    its vertices: the triangles are covered by a barycentric grid fine enough (a quarter of
    ``max_distance``) that a coarse scan does not turn its vertex spacing into false null
    points. A 3D point cloud (no faces) is a noisy sampling of a surface: the partner is the
    foot point on the plane of the nearby cloud points
    (:func:`intrashape.geometry.clouds.project_to_cloud`), not the nearest noisy point, and the
    null test uses the distance to the nearest point.

    Parameters
    ----------
    deformed_template : (n_template, dim) float array
        Template sampling points after the deformation towards the sample (Algorithm 1).
    sample_points : (n_sample, dim) float array
        The sample, in the same (normalised, aligned) frame.
    max_distance : float
        Template points with no sample point within this distance are null (missing) points.
    sample_faces : (n_faces, 3) int array, optional
        Triangles of a mesh sample.
    ordered : bool
        2D only: both are ordered closed contours, and the partners are found by the
        order-preserving alignment of :func:`intrashape.contour.order_preserving_match` (null
        cost ``max_distance``) instead of independent nearest neighbours, so that partners
        keep the template's order along the contour; ``index`` is then the sample point
        nearest each partner.

    Returns
    -------
    Correspondence

    Raises
    ------
    ValueError
        On shape mismatch, non-finite input or a non-positive threshold.
    """
    deformed_template = check_points(deformed_template, "deformed_template")
    sample_points = check_points(sample_points, "sample_points", min_points=1)
    check_same_dim(deformed_template, sample_points, "deformed_template", "sample_points")
    check_positive(max_distance, "max_distance")
    if sample_faces is not None and len(sample_faces):
        edges = sample_points[sample_faces] - sample_points[np.roll(sample_faces, 1, axis=1)]
        longest = float(np.percentile(np.linalg.norm(edges, axis=2), 90))
        steps = int(np.clip(np.ceil(longest / (max_distance / 4)), 1, 8))
        if steps > 1:
            sample_points = densify_surface(sample_points, sample_faces, subdivisions=steps)
    if ordered:
        if sample_points.shape[1] != 2 or sample_faces is not None:
            raise ValueError("ordered matching needs 2D contours (no faces)")
        points, observed, distance = order_preserving_match(
            deformed_template, sample_points, null_cost=max_distance
        )
        index = cKDTree(sample_points).query(points)[1]
        return Correspondence(points, observed, distance, index)
    tree = cKDTree(sample_points)
    distance, index = tree.query(deformed_template)
    observed = distance <= max_distance
    partners = sample_points[index]
    if sample_points.shape[1] == 3 and sample_faces is None and len(sample_points) >= 3:
        partners = project_to_cloud(deformed_template, sample_points, tree=tree)[0]
    points = np.where(observed[:, None], partners, deformed_template)
    return Correspondence(points, observed, distance, index)


def grow_null_region(
    template_points: np.ndarray, observed: np.ndarray, margin: float
) -> np.ndarray:
    """Also mark as null the observed template points within ``margin`` of a null point.

    Next to a hole, a deformed template point finds a partner on the hole's rim within the
    threshold although its true partner was cut away: the rim band is matched, but wrongly.
    Treating that band as missing keeps those wrong partners out of Omega.

    Parameters
    ----------
    template_points : (n, dim) float array
        The (undeformed) template sampling points, where neighbourhood is measured.
    observed : (n,) bool array
    margin : float
        Width of the band, in the units of ``template_points``; 0 changes nothing.

    Returns
    -------
    (n,) bool array
        The new observed flags.
    """
    observed = np.asarray(observed, dtype=bool)
    if margin <= 0 or observed.all() or not observed.any():
        return observed.copy()
    dist = cKDTree(template_points[~observed]).query(template_points[observed])[0]
    grown = observed.copy()
    grown[np.flatnonzero(observed)[dist <= margin]] = False
    return grown


def substitute_null_points(
    points: np.ndarray,
    observed: np.ndarray,
    sample_points: np.ndarray,
    method: str = "bbox",
) -> np.ndarray:
    """Replace null points by nearby points on the sample's bounding box or convex hull.

    Sec. 3.2.2: "null points could be substituted with nearby points on the object's convex
    hull or bounding box for actual calculation" (Fig. 4f).

    Parameters
    ----------
    points : (n_template, dim) float array
        Corresponded points; the rows where ``observed`` is False are replaced.
    observed : (n_template,) bool array
    sample_points : (n_sample, dim) float array
        The sample whose bounding box or hull receives the null points.
    method : {"bbox", "hull", "template"}
        "bbox": project onto the nearest face of the axis-aligned bounding box;
        "hull": project onto the nearest facet plane of the convex hull (clipped into the box);
        "template": keep the deformed template position.

    Returns
    -------
    (n_template, dim) float array
        A new array; ``points`` is not modified.
    """
    check_choice(method, "substitution", SUBSTITUTIONS)
    points = check_points(points, "points", copy=True)
    observed = check_mask(np.asarray(observed, dtype=bool), (len(points),), "observed")
    null = ~observed
    if method == "template" or not null.any():
        return points
    lo = sample_points.min(axis=0)
    hi = sample_points.max(axis=0)
    if method == "bbox":
        p = np.clip(points[null], lo, hi)
        gaps = np.concatenate([p - lo, hi - p], axis=1)
        face = np.argmin(gaps, axis=1)
        axis = face % points.shape[1]
        value = np.where(face < points.shape[1], lo[axis], hi[axis])
        p[np.arange(len(p)), axis] = value
        points[null] = p
        return points
    hull = ConvexHull(sample_points)
    normals = hull.equations[:, :-1]
    offsets = hull.equations[:, -1]
    p = points[null]
    signed = p @ normals.T + offsets
    nearest = np.argmin(np.abs(signed), axis=1)
    projected = p - signed[np.arange(len(p)), nearest, None] * normals[nearest]
    points[null] = np.clip(projected, lo, hi)
    return points

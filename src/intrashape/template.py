"""The template: its choice, region of interest and uniform sampling (Sec. 3.2.1).

The template's representative point sets ``P_{S_T}`` at the low and the high resolution are
:class:`~intrashape.geometry.surface.Surface` records; the sampling itself (isotropic
remeshing, arc-length resampling, farthest points) is in the geometry layer.

References
----------
.. [1] Lu et al., Sec. 3.2.1.
"""

from __future__ import annotations

import numpy as np

from intrashape.geometry.curves import resample_contour
from intrashape.geometry.meshes import crop_mesh, remesh_uniform
from intrashape.geometry.sampling import farthest_point_sample
from intrashape.geometry.surface import Surface

__all__ = ["choose_template", "roi_mask", "sample_template"]


def choose_template(point_counts: dict[str, int], exclude=()) -> str:
    """The ``auto`` template: the sample with the most points, ties broken by sheet order.

    Parameters
    ----------
    point_counts : dict of str to int
        Number of points (vertices, contour points or foreground pixels) per sample, in sheet
        order. More points of the same acquisition means more surface: the "relatively
        complete sample" the paper picks by hand.
    exclude : iterable of str
        Samples that may not be the template (e.g. the ones scheduled for synthetic damage).

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If no candidate is left.
    """
    exclude = set(exclude)
    candidates = [
        (count, -order, sid)
        for order, (sid, count) in enumerate(point_counts.items())
        if sid not in exclude
    ]
    if not candidates:
        raise ValueError("no sample is eligible as the template")
    return max(candidates)[2]


def roi_mask(points: np.ndarray, roi: dict | None) -> np.ndarray:
    """Which points lie in the region of interest.

    Parameters
    ----------
    points : (n, dim) float array
        Normalised template coordinates.
    roi : dict or None
        ``None`` (everything), ``{"box": {"min": [...], "max": [...]}}`` or
        ``{"sphere": {"center": [...], "radius": r}}``, in normalised template coordinates.

    Returns
    -------
    (n,) bool array
    """
    if not roi:
        return np.ones(len(points), dtype=bool)
    dim = points.shape[1]
    if "box" in roi:
        lo = np.asarray(roi["box"]["min"], dtype=float)
        hi = np.asarray(roi["box"]["max"], dtype=float)
        if lo.shape != (dim,) or hi.shape != (dim,):
            raise ValueError(f"roi box min/max must have {dim} coordinates")
        return np.all((points >= lo) & (points <= hi), axis=1)
    if "sphere" in roi:
        centre = np.asarray(roi["sphere"]["center"], dtype=float)
        if centre.shape != (dim,):
            raise ValueError(f"roi sphere center must have {dim} coordinates")
        return np.linalg.norm(points - centre, axis=1) <= float(roi["sphere"]["radius"])
    raise ValueError(f"roi must have a 'box' or a 'sphere', got keys {sorted(roi)}")


def sample_template(
    points: np.ndarray,
    faces: np.ndarray | None,
    n_points: int,
    *,
    roi: dict | None = None,
    seed: int = 0,
) -> Surface:
    """Crop the template to its region of interest and sample it uniformly (Sec. 3.2.1).

    Parameters
    ----------
    points : (n, dim) float array
        Normalised template: a closed ordered contour (2D), mesh vertices or a point cloud (3D).
    faces : (n_faces, 3) int array or None
        Triangles for a 3D mesh; None for contours and point clouds.
    n_points : int
        Target number of sampling points (exact for contours and point clouds, to within a few
        percent for meshes).
    roi : dict, optional
        Region of interest, see :func:`roi_mask`.
    seed : int
        Seed of farthest-point sampling (point clouds).

    Returns
    -------
    Surface
        The template's representative point set at this resolution, in normalised template
        coordinates; with triangles for meshes, so restored shapes can be exported as meshes.

    Raises
    ------
    ValueError
        If the region of interest leaves too few points.
    """
    points = np.asarray(points, dtype=float)
    if n_points < points.shape[1] + 1:
        raise ValueError(f"resolution must be at least {points.shape[1] + 1}, got {n_points}")
    if points.shape[1] == 2:
        sampled = resample_contour(points, n_points)
        keep = roi_mask(sampled, roi)
        if keep.sum() < 3:
            raise ValueError("the region of interest keeps fewer than 3 contour points")
        return Surface(sampled[keep], None)
    keep = roi_mask(points, roi)
    points, faces = crop_mesh(points, faces, keep)
    if len(points) < 4:
        raise ValueError("the region of interest keeps fewer than 4 template points")
    if faces is not None and len(faces):
        return remesh_uniform(points, faces, n_points)
    if len(points) < n_points:  # farthest points would silently stop at len(points)
        raise ValueError(
            f"the point-cloud template has {len(points)} points (after reduction and ROI), "
            f"fewer than the {n_points} asked; lower the resolution or choose a denser template"
        )
    return Surface(points[farthest_point_sample(points, n_points, seed)], None)

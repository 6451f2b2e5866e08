"""The template: its choice, region of interest and uniform sampling (Sec. 3.2.1).

The template's representative point sets ``P_{S_T}`` at the low and the high resolution are
:class:`~intrashape.geometry.surface.Surface` records; the sampling itself (isotropic
remeshing, arc-length resampling, farthest points) is in the geometry layer.

References
----------
.. [1] Lu et al., Sec. 3.2.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from intrashape.align import align_rigid
from intrashape.geometry.curves import contour_gaps, resample_contour, resample_outline
from intrashape.geometry.meshes import crop_mesh, densify_surface, remesh_uniform
from intrashape.geometry.sampling import farthest_point_sample
from intrashape.geometry.surface import Surface
from intrashape.normalize import rms_radius

__all__ = ["TemplateChoice", "consensus_template", "group_mean", "roi_mask", "sample_template"]


@dataclass(frozen=True)
class TemplateChoice:
    """Result of :func:`consensus_template`.

    Attributes
    ----------
    index : int
        The chosen sample.
    score : (n,) float array
        Consensus score of every sample (NaN where it was not a final candidate): the median,
        over the other samples, of their mean distance to it after rigid alignment, in RMS
        radii. Lower is more typical and more complete.
    coarse_score : (n,) float array
        The same score in the frame of the provisional reference (every sample).
    provisional : int
        The provisional reference (medoid of the shape distributions).
    """

    index: int
    score: np.ndarray
    coarse_score: np.ndarray
    provisional: int


def _consensus_points(points, faces, n_points, seed):
    """Evenly spread (n_points, dim) points of a normalised shape (2D gaps left empty)."""
    if points.shape[1] == 2:
        seg = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
        return resample_outline(points, float(seg[~contour_gaps(points)].sum()) / n_points)
    dense = densify_surface(points, faces, subdivisions=2) if faces is not None else points
    return dense[farthest_point_sample(dense, n_points, seed)]


def _distance_histogram(points, bins=32):
    d = np.linalg.norm(points[:, None] - points[None], axis=2)[np.triu_indices(len(points), 1)]
    h, _ = np.histogram(d, bins=bins, range=(0.0, 4.0))  # unit RMS radius: distances < 4
    return h / max(h.sum(), 1)


def _aligned(moving, fixed, seed, mirror):
    """``moving`` rigidly aligned to ``fixed`` (multi-start ICP; also its mirror image)."""
    best = None
    for flip in (1.0, -1.0) if mirror else (1.0,):
        pts = moving * np.array([flip] + [1.0] * (moving.shape[1] - 1))
        result = align_rigid(pts, fixed, max_iter=30, max_points=600, seed=seed)
        if best is None or result.rms < best[0]:
            best = (result.rms, result.transform.apply(pts))
    return best[1]


def consensus_template(
    shapes,
    *,
    candidates=None,
    n_points: int = 300,
    n_final: int = 6,
    mirror: bool | None = None,
    tolerance: float = 0.05,
    seed: int = 0,
) -> TemplateChoice:
    """The template by group consensus: the most typical and complete sample (Sec. 3.2.1).

    The paper picks "a relatively complete sample" by hand. Point counts or file sizes do not
    say which one that is (a damaged scan may be the densest); the group does: a good template
    is close to every other sample, and a damaged or odd one is far from most of them.

    Parameters
    ----------
    shapes : sequence of (points, faces or None)
        Every sample, normalised (Eq. 8): (n_i, dim) points and (m_i, 3) triangles or None.
    candidates : sequence of int, optional
        Samples that may be chosen (default all), e.g. only the meshes of a group that mixes
        meshes and point clouds.
    n_points : int
        Points per shape for the comparison (evenly spread; gaps of 2D outlines stay empty).
    n_final : int
        Candidates scored with direct alignments of every sample to them.
    mirror : bool, optional
        Also align each sample's mirror image (default: True for 2D, False for 3D).
    tolerance : float
        Scores within this share of the best are a tie, won by the first sample in the given
        order (the sheet's). Adding a scan moves every score a little; without the tolerance
        a near-tie could flip, and a new template means new correspondences for the whole
        group.
    seed : int

    Returns
    -------
    TemplateChoice

    Raises
    ------
    ValueError
        With fewer than 2 shapes or no candidate.

    Notes
    -----
    Score of a candidate T: the median over the other samples j of the mean distance of j's
    points to T's points after aligning j rigidly to T (:func:`intrashape.align.align_rigid`).
    Every part of j that T lacks (a hole, a gap, a bite, an odd outline) adds to it, and the
    median over j makes the score robust to the odd samples of the group. For speed, every
    sample is first aligned to a provisional reference (the medoid of the distance
    histograms, which need no alignment) and scored in that frame; the ``n_final`` best are
    scored again with direct alignments, and the lowest score wins (near-ties, within
    ``tolerance``, to the earliest sample).
    """
    if len(shapes) < 2:
        raise ValueError(f"need at least 2 shapes to choose a template, got {len(shapes)}")
    n = len(shapes)
    pool = list(range(n)) if candidates is None else [int(k) for k in candidates]
    if not pool:
        raise ValueError("no sample is eligible as the template")
    pts = [_consensus_points(p, f, n_points, seed) for p, f in shapes]
    mirror = pts[0].shape[1] == 2 if mirror is None else bool(mirror)
    hist = np.array([_distance_histogram(p) for p in pts])
    l1 = np.abs(hist[:, None] - hist[None]).sum(axis=2)
    provisional = int(np.argmin(np.median(l1, axis=1)))
    frame = [
        p if j == provisional else _aligned(p, pts[provisional], seed, mirror)
        for j, p in enumerate(pts)
    ]
    coarse = np.full(n, np.nan)
    for t in pool:
        tree = cKDTree(frame[t])
        coarse[t] = np.median([tree.query(frame[j])[0].mean() for j in range(n) if j != t])
    final = [pool[k] for k in np.argsort(coarse[pool], kind="stable")[: max(1, n_final)]]
    score = np.full(n, np.nan)
    for t in final:
        tree = cKDTree(pts[t])
        score[t] = np.median(
            [
                tree.query(_aligned(pts[j], pts[t], seed, mirror))[0].mean()
                for j in range(n)
                if j != t
            ]
        )
    best = float(np.nanmin(score))
    near = np.flatnonzero(score <= (1.0 + tolerance) * best)  # NaN compares False
    return TemplateChoice(int(near[0]), score, coarse, provisional)


def group_mean(shapes: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The groupwise template: the mean of a group's restored shapes (beyond the paper).

    The restored shapes are in dense correspondence with the template and in its frame, so
    their point-wise mean is a template every sample has contributed to (``restore.iterations``,
    issue 8; the paper's Sec. 6 notes its joint method "works not iteratively"). Averaging
    shapes whose parts do not coincide (articulated limbs, a rotated outline) shrinks the
    mean, so it is rescaled about its centroid to the RMS radius of ``reference``.

    Parameters
    ----------
    shapes : (n_samples, n_points, dim) float array
        Restored shapes, point j of every sample corresponding to template point j.
    reference : (n_points, dim) float array
        The template points the shapes correspond to (whose RMS radius the mean keeps).

    Returns
    -------
    (n_points, dim) float array

    Raises
    ------
    ValueError
        If there is no shape, the shapes do not match ``reference`` or are not finite.
    """
    shapes, reference = np.asarray(shapes, dtype=float), np.asarray(reference, dtype=float)
    if shapes.ndim != 3 or len(shapes) == 0 or shapes.shape[1:] != reference.shape:
        raise ValueError(
            f"shapes must be (n_samples, {reference.shape[0]}, {reference.shape[-1]}) "
            f"with at least one sample, got {shapes.shape}"
        )
    if not np.isfinite(shapes).all():
        raise ValueError("the restored shapes hold non-finite coordinates")
    mean = shapes.mean(axis=0)
    centre = mean.mean(axis=0)
    spread = rms_radius(mean)
    if spread <= 1e-12:
        raise ValueError("the mean of the restored shapes is a single point")
    return centre + (mean - centre) * (rms_radius(reference) / spread)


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

"""Template choice, region-of-interest crop and uniform sampling (Sec. 3.2.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intrashape.evaluate import contour_gaps
from intrashape.geodesic import contour_arclength


@dataclass(frozen=True)
class SampledTemplate:
    """The template's representative point set P_{S_T} at one resolution.

    Attributes
    ----------
    points : (n_points, dim) float array
        Uniformly spread sampling points in normalised template coordinates.
    faces : (n_faces, 3) int array or None
        Triangles over ``points`` (3D meshes), so restored shapes can be exported as meshes.
    """

    points: np.ndarray
    faces: np.ndarray | None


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


def crop_mesh(points, faces, keep):
    """Keep the vertices in ``keep`` and the triangles whose three vertices are all kept.

    Returns
    -------
    points : (n_kept, dim) float array
    faces : (n_faces_kept, 3) int array, re-indexed
    """
    keep = np.asarray(keep, dtype=bool)
    new_index = np.full(len(points), -1)
    new_index[keep] = np.arange(keep.sum())
    if faces is None:
        return points[keep], None
    kept_faces = faces[keep[faces].all(axis=1)]
    return points[keep], new_index[kept_faces]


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
        Ordered closed contour, possibly with gaps (:func:`intrashape.evaluate.contour_gaps`):
        a lost arc of a 2D ``cut`` must not be bridged by resampled points, or it would look
        like a chord across the loss.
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


def remesh_uniform(points: np.ndarray, faces: np.ndarray, n_points: int) -> SampledTemplate:
    """Isotropic remeshing of a triangle mesh to about ``n_points`` evenly spread vertices.

    Uses pymeshlab's quadric decimation (when the input is finer than the target) and then
    its explicit isotropic remeshing with the target edge length that a mesh of
    equilateral triangles of the same area and ``n_points`` vertices would have, corrected once
    by the count of the first pass. The result has ``n_points`` vertices to within a few
    percent (boundaries make the count inexact); every vertex lies on the input surface.

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array
    n_points : int

    Returns
    -------
    SampledTemplate
    """
    import pymeshlab

    def area(p, f):
        return (
            0.5
            * np.linalg.norm(
                np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]), axis=1
            ).sum()
        )

    edge = np.sqrt(2.0 * area(points, faces) / (np.sqrt(3.0) * n_points))
    best = None
    for _ in range(3):
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points, face_matrix=faces))
        if len(faces) > 2 * n_points:
            # Isotropic remeshing keeps boundary vertices at their input spacing; a quadric
            # decimation towards the target first coarsens the boundary too.
            ms.meshing_decimation_quadric_edge_collapse(
                targetfacenum=2 * n_points, preserveboundary=False, preservetopology=True
            )
        ms.meshing_isotropic_explicit_remeshing(iterations=6, targetlen=pymeshlab.PureValue(edge))
        ms.meshing_remove_unreferenced_vertices()
        mesh = ms.current_mesh()
        count = mesh.vertex_number()
        if best is None or abs(count - n_points) < abs(best.vertex_number() - n_points):
            best = mesh
        edge *= np.sqrt(count / n_points)
    mesh = best
    return SampledTemplate(mesh.vertex_matrix().astype(float), mesh.face_matrix().astype(np.int64))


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
    dist = np.sum((points - points[chosen[0]]) ** 2, axis=1)
    for k in range(1, n_points):
        chosen[k] = int(np.argmax(dist))
        np.minimum(dist, np.sum((points - points[chosen[k]]) ** 2, axis=1), out=dist)
    return chosen


def decimate_quadric(points: np.ndarray, faces: np.ndarray, max_points: int) -> SampledTemplate:
    """Quadric edge collapse (pymeshlab) of a triangle mesh to about ``max_points`` vertices.

    Boundaries and topology are preserved; its cost grows with the input's size (see
    :func:`reduce_shape`).

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array
    max_points : int

    Returns
    -------
    SampledTemplate
    """
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points, face_matrix=faces))
    ms.meshing_decimation_quadric_edge_collapse(
        targetfacenum=2 * max_points,
        preserveboundary=True,
        preservetopology=True,
        planarquadric=True,
    )
    ms.meshing_remove_unreferenced_vertices()
    mesh = ms.current_mesh()
    return SampledTemplate(mesh.vertex_matrix().astype(float), mesh.face_matrix().astype(np.int64))


def _cluster_vertices(points: np.ndarray, faces: np.ndarray, target: int) -> SampledTemplate:
    """Vertex clustering (Rossignac and Borrel 1993) of a triangle mesh to about ``target``.

    See :func:`reduce_shape`: grid cells of the vertices are merged at their mean (rim vertices
    only with rim vertices), collapsed and repeated triangles dropped, the cell edge corrected
    over up to four passes towards ``target`` vertices.
    """
    n = len(points)
    # Rim vertices: the ends of the edges that belong to one triangle only.
    edge = np.concatenate(
        [
            np.minimum(faces[:, i], faces[:, j]) * n + np.maximum(faces[:, i], faces[:, j])
            for i, j in ((0, 1), (1, 2), (2, 0))
        ]
    )
    edge.sort()
    repeated = edge[1:] == edge[:-1]
    single = np.ones(len(edge), dtype=bool)
    single[1:] &= ~repeated
    single[:-1] &= ~repeated
    rim = edge[single]
    on_rim = np.zeros(n, dtype=np.int64)
    on_rim[rim // n] = 1
    on_rim[rim % n] = 1
    # First cell edge from the mesh area (estimated on at most ~100,000 triangles).
    some = faces[:: max(1, len(faces) // 100_000)]
    corner = points[some[:, 0]]
    cross = np.cross(points[some[:, 1]] - corner, points[some[:, 2]] - corner)
    area = 0.5 * np.linalg.norm(cross, axis=1).sum() * len(faces) / len(some)
    cell = np.sqrt(area / target)
    lowest = points.min(axis=0)
    best = None
    for _ in range(4):
        cells = np.floor((points - lowest) / cell).astype(np.int64)
        size = cells.max(axis=0) + 1
        key = ((cells[:, 0] * size[1] + cells[:, 1]) * size[2] + cells[:, 2]) * 2 + on_rim
        label = np.unique(key, return_inverse=True)[1].ravel()
        count = int(label.max()) + 1
        if best is None or abs(count - target) < abs(best[1] - target):
            best = (label, count)
        if abs(count - target) <= 0.01 * target:
            break
        cell *= np.sqrt(count / target)
    label, count = best
    members = np.bincount(label, minlength=count)
    merged = (
        np.column_stack(
            [np.bincount(label, weights=points[:, k], minlength=count) for k in range(3)]
        )
        / members[:, None]
    )
    new_faces = label[faces]
    a, b, c = new_faces.T
    new_faces = new_faces[(a != b) & (b != c) & (a != c)]
    s = np.sort(new_faces, axis=1)
    first = np.unique((s[:, 0] * count + s[:, 1]) * count + s[:, 2], return_index=True)[1]
    new_faces = new_faces[np.sort(first)]
    used = np.zeros(count, dtype=bool)
    used[new_faces] = True
    return SampledTemplate(merged[used], (np.cumsum(used) - 1)[new_faces])


def reduce_shape(
    points: np.ndarray, faces: np.ndarray | None, max_points: int, *, seed: int = 0
) -> SampledTemplate:
    """Reduce a large scan to at most about ``max_points`` points before alignment and matching.

    Meshes of up to 100,000 triangles are simplified by pymeshlab's quadric edge collapse
    (boundaries and topology kept), which keeps the surface within a small fraction of an edge
    length of the input. Its cost grows with the size of the input, not of the output (15 to
    20 s for a 480,000-vertex scan on the benchmark machine, ``benchmarks/RESULTS_scale.md``),
    so larger meshes are reduced by vertex clustering instead (Rossignac and Borrel 1993),
    vectorised with numpy (well under a second there): the vertices are binned in a grid of
    cubic cells, the vertices of each occupied cell are merged into one at their mean, and the
    triangles are re-indexed, those that collapse or repeat being dropped. Boundary vertices
    are merged only with boundary vertices, so the rim does not shrink. The cell edge starts
    at the side of a square of area ``mesh area / max_points`` and is corrected by the vertex
    counts of up to three more passes. The clustered surface stays well within the matching
    threshold of the input, but its triangles are irregular and may be non-manifold: it serves
    the nearest-point searches of Algorithm 1, not export. 2D contours are resampled evenly in
    arc length (:func:`resample_outline`, gaps left empty); 3D point clouds without faces are
    subsampled uniformly at random (seeded). Shapes already small enough are returned
    unchanged.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None
    max_points : int
    seed : int

    Returns
    -------
    SampledTemplate
        The reduced points and faces (within a few percent of ``max_points`` vertices).
    """
    points = np.asarray(points, dtype=float)
    if len(points) <= max_points:
        return SampledTemplate(points, faces)
    if faces is not None and len(faces) and points.shape[1] == 3:
        if len(faces) > 100_000:
            return _cluster_vertices(points, np.asarray(faces, dtype=np.int64), max_points)
        return decimate_quadric(points, faces, max_points)
    if points.shape[1] == 2:
        # an ordered contour: resampling keeps the order and the spacing even (a random subset
        # would open false gaps), and leaves a real gap empty
        seg = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
        length = float(seg[~contour_gaps(points)].sum())
        return SampledTemplate(resample_outline(points, length / max_points), None)
    keep = np.sort(np.random.default_rng(seed).permutation(len(points))[:max_points])
    return SampledTemplate(points[keep], None)


def sample_template(
    points: np.ndarray,
    faces: np.ndarray | None,
    n_points: int,
    *,
    roi: dict | None = None,
    seed: int = 0,
) -> SampledTemplate:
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
    SampledTemplate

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
        return SampledTemplate(sampled[keep], None)
    keep = roi_mask(points, roi)
    points, faces = crop_mesh(points, faces, keep)
    if len(points) < 4:
        raise ValueError("the region of interest keeps fewer than 4 template points")
    if faces is not None and len(faces):
        return remesh_uniform(points, faces, n_points)
    return SampledTemplate(points[farthest_point_sample(points, n_points, seed)], None)

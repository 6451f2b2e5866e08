"""Seeded synthetic damage with known ground truth (Sec. 3.4.1, Figs. 6-7).

The paper verifies its restoration on intact faces from which "a certain facial area" is cut
down at random; the holes are either filled "using smooth surfaces" (Fig. 6) or the missing part
"corresponds to a plane on the surface of its bounding box" (Fig. 7). This module makes such
damage reproducibly, and always returns the truth (which points were damaged) with the result.

Two functions:

``select_region``  a contiguous region of ``round(fraction * n)`` points around a random centre
                   (3D / unordered points), or a contiguous arc of an ordered closed 2D contour.
``damage_shape``   apply one of four damage modes to that region:
                   ``"cut"`` removes it, ``"smooth"`` refills it with a smooth patch spanning the
                   hole, ``"plane"`` moves it onto a face of the bounding box of the intact part,
                   ``"bite"`` corrupts the shape but leaves it closed: a disk-shaped notch taken
                   out of a 2D outline, or a smooth inward dent in a 3D surface.

All randomness comes from the ``rng`` argument (a ``numpy.random.Generator``); the same seed gives
the same damage. Input arrays are never modified.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
from scipy.spatial import cKDTree

from intrashape.geometry.clouds import local_planes
from intrashape.geometry.meshes import (
    harmonic_extension,
    mesh_graph,
    neighbour_graph,
    unanchored_nodes,
)
from intrashape.validate import check_faces, check_points

__all__ = ["Damage", "select_region", "damage_shape", "MODES"]

MODES = ("cut", "smooth", "plane", "bite")

#: Neighbours per point of the k-NN graph used for point clouds without faces.
KNN_NEIGHBOURS = 8

#: Depth of a 3D bite (dent) at its centre, in units of the dent's radius.
DENT_DEPTH = 0.3

#: Neighbours of the local PCA plane that gives a point-cloud normal (3D bite).
NORMAL_NEIGHBOURS = 16


@dataclass(frozen=True)
class Damage:
    """A damaged copy of a shape and its ground truth.

    Attributes
    ----------
    points : (n_kept, dim) float array
        The damaged points. For ``"cut"`` only the points outside the region remain
        (``n_kept = n_original - region.sum()``); for ``"smooth"`` and ``"plane"`` every point is
        kept (``n_kept = n_original``) and the region's points have been moved.
    faces : (n_faces, 3) int64 array or None
        Triangles indexing ``points`` (re-indexed after a cut), or None when none were given.
    region : (n_original,) bool array
        True for the damaged points of the original shape (the known truth).
    kept : (n_kept,) int64 array
        ``points[k]`` comes from original point ``kept[k]``; ``arange(n_original)`` unless cut.
    mode : str
        The damage mode, one of ``MODES``.
    plane : tuple (axis, side) or None
        For ``"plane"``: the bounding-box face used, ``axis`` in ``0..dim-1`` and ``side`` in
        ``{"min", "max"}``; None for the other modes.
    disk : tuple (centre, radius) or None
        For ``"bite"``: the centre (a point of the original shape, ``(dim,)`` array) and the
        radius of the bite (Euclidean in 2D and for point clouds, geodesic on meshes); None for
        the other modes.

    Notes
    -----
    For a 2D ``"bite"`` the damaged contour has new points on the bite's arc; ``kept`` is -1
    for them (they come from no original point).
    """

    points: np.ndarray
    faces: np.ndarray | None
    region: np.ndarray
    kept: np.ndarray
    mode: str = ""
    plane: tuple[int, str] | None = None
    disk: tuple[np.ndarray, float] | None = None


# --------------------------------------------------------------------------------------------
# validation helpers


def _check_points(points) -> np.ndarray:
    return check_points(points, "points", copy=True)


def _check_faces(faces, n_points: int, dim: int) -> np.ndarray | None:
    if faces is None:
        return None
    if dim != 3:
        raise ValueError(f"faces are only supported for 3D points, got {dim}D points")
    return check_faces(faces, n_points, float_ok=False)


def _check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(
            "rng must be a numpy.random.Generator (e.g. numpy.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    return rng


def _region_size(n: int, dim: int, fraction) -> int:
    try:
        fraction = float(fraction)
    except (TypeError, ValueError):
        raise ValueError(f"fraction must be a number in (0, 1), got {fraction!r}") from None
    if not (0.0 < fraction < 1.0):
        raise ValueError(f"fraction must lie strictly between 0 and 1, got {fraction}")
    size = int(round(fraction * n))
    if size < 1:
        raise ValueError(
            f"fraction {fraction} of {n} points selects no point; use a larger fraction"
        )
    if n - size < dim + 1:
        raise ValueError(
            f"fraction {fraction} of {n} points leaves {n - size} intact points; at least "
            f"dim + 1 = {dim + 1} must remain"
        )
    return size


# --------------------------------------------------------------------------------------------
# graphs


# --------------------------------------------------------------------------------------------
# region selection


def select_region(points, fraction, rng, *, ordered=False, faces=None) -> np.ndarray:
    """Choose a random contiguous region of a shape.

    Parameters
    ----------
    points : (n_points, dim) float array
        The shape, ``dim`` 2 or 3.
    fraction : float
        Share of the points to select, ``0 < fraction < 1``; the region has
        ``round(fraction * n_points)`` points and at least ``dim + 1`` points must stay outside.
    rng : numpy.random.Generator
        Source of the random centre.
    ordered : bool, optional
        True if ``points`` is an ordered closed 2D contour: the region is then a contiguous arc
        of consecutive points (with wrap-around) starting at a random point.
    faces : (n_faces, 3) int array, optional
        Triangles of a 3D mesh. When given, "nearest" means the shortest path along the mesh
        edges (Dijkstra on edge lengths), so the region is always connected on the mesh graph.
        Without faces it is the Euclidean distance to the centre.

    Returns
    -------
    region : (n_points,) bool array
        True for the selected points.

    Raises
    ------
    ValueError
        If the points, fraction, rng or faces are invalid, if ``ordered`` is used with 3D points
        or faces, or if no mesh component is large enough to hold the region.

    Notes
    -----
    Unordered: a centre point is drawn uniformly and the ``round(fraction * n)`` points nearest
    to it (ties broken by index) form the region, "cutting down a certain area randomly"
    (Sec. 3.4.1). With faces the region is a prefix of the Dijkstra order from the centre, hence
    connected: every selected vertex's shortest-path predecessor is nearer and also selected.
    The centre is drawn among vertices whose connected component has more vertices than the
    region, so that the hole always has a fixed boundary.
    """
    pts = _check_points(points)
    n, dim = pts.shape
    rng = _check_rng(rng)
    tri = _check_faces(faces, n, dim)
    size = _region_size(n, dim, fraction)
    region = np.zeros(n, dtype=bool)
    if ordered:
        if dim != 2:
            raise ValueError(f"ordered=True is for closed 2D contours, got {dim}D points")
        if tri is not None:
            raise ValueError("ordered=True (closed 2D contour) cannot be combined with faces")
        start = int(rng.integers(n))
        region[(start + np.arange(size)) % n] = True
        return region
    _, d = _centre_distances(pts, tri, rng, size, fraction)
    order = np.lexsort((np.arange(n), d))
    region[order[:size]] = True
    return region


def _centre_distances(pts, tri, rng, size, fraction) -> tuple[int, np.ndarray]:
    """A random centre point and every point's distance to it (see `select_region` Notes)."""
    n = len(pts)
    if tri is None:
        centre = int(rng.integers(n))
        return centre, np.linalg.norm(pts - pts[centre], axis=1)
    graph = mesh_graph(pts, tri)
    _, labels = csgraph.connected_components(graph, directed=False)
    counts = np.bincount(labels)
    candidates = np.flatnonzero(counts[labels] > size)
    if candidates.size == 0:
        raise ValueError(
            f"no connected mesh component has more than {size} vertices; the region "
            f"(fraction {fraction} of {n}) would not be bounded by intact vertices"
        )
    centre = int(candidates[rng.integers(candidates.size)])
    return centre, csgraph.dijkstra(graph, directed=False, indices=centre)


# --------------------------------------------------------------------------------------------
# damage modes


def _cut(points, faces, region):
    kept = np.flatnonzero(~region).astype(np.int64)
    new_points = points[kept]
    new_faces = None
    if faces is not None:
        keep_face = ~np.any(region[faces], axis=1)
        remap = np.full(len(points), -1, dtype=np.int64)
        remap[kept] = np.arange(len(kept))
        new_faces = remap[faces[keep_face]]
    return new_points, new_faces, kept


def _harmonic_fill(points: np.ndarray, graph: sp.csr_matrix, region: np.ndarray) -> np.ndarray:
    """Solve the graph Laplace equation on the region with all other points fixed."""
    graph = graph.tocsr().copy()
    graph.data[:] = 1.0
    # every connected piece of the region must touch a fixed point, or the system is singular
    cut_off = unanchored_nodes(graph, ~region)
    if cut_off.any():
        pieces = csgraph.connected_components(graph[cut_off][:, cut_off], directed=False)[0]
        raise ValueError(
            f"{pieces} part(s) of the region have no intact neighbour on the "
            "graph; the smooth patch is undefined (the mesh/point cloud is disconnected there)"
        )
    return harmonic_extension(points, ~region, graph)


def _hermite_fill(points: np.ndarray, region: np.ndarray) -> np.ndarray:
    """Replace the arc of a closed contour by a cubic Hermite curve between its ends."""
    n = len(points)
    inside = np.flatnonzero(region)
    # the arc's first index: the region point whose predecessor is not in the region
    start = int(inside[~region[(inside - 1) % n]][0])
    size = len(inside)
    a, b = (start - 1) % n, (start + size) % n
    p0, p1 = points[a], points[b]
    chord = float(np.linalg.norm(p1 - p0))

    def unit(v):
        norm = np.linalg.norm(v)
        return v / norm if norm > 0 else (p1 - p0) / max(chord, 1e-300)

    # neighbouring tangents taken on the intact side of each arc end
    t0 = unit(points[a] - points[(a - 1) % n]) * chord
    t1 = unit(points[(b + 1) % n] - points[b]) * chord
    t = (np.arange(1, size + 1) / (size + 1))[:, None]
    h00 = 2 * t**3 - 3 * t**2 + 1
    h10 = t**3 - 2 * t**2 + t
    h01 = -2 * t**3 + 3 * t**2
    h11 = t**3 - t**2
    filled = points.copy()
    filled[(start + np.arange(size)) % n] = h00 * p0 + h10 * t0 + h01 * p1 + h11 * t1
    return filled


def _plane_fill(points: np.ndarray, region: np.ndarray, plane=None):
    """Move the region onto one face of the bounding box of the intact points."""
    intact = points[~region]
    lo, hi = intact.min(axis=0), intact.max(axis=0)
    if plane is None:
        mid = 0.5 * (lo + hi)
        half = np.maximum(0.5 * (hi - lo), 1e-300)
        offset = (points[region].mean(axis=0) - mid) / half
        axis = int(np.argmax(np.abs(offset)))
        side = "max" if offset[axis] >= 0 else "min"
    else:
        axis, side = plane
    moved = points.copy()
    block = np.clip(points[region], lo, hi)
    block[:, axis] = hi[axis] if side == "max" else lo[axis]
    moved[region] = block
    return moved, (axis, side)


def _circle_crossings(points: np.ndarray, centre: np.ndarray, radius: float):
    """Where each segment of a closed polygon crosses a circle.

    Segment i runs from point i (included, t = 0) to point i + 1 (excluded, t = 1). Returns the
    number of crossings per segment and the two roots ``t1 <= t2`` of
    ``|p_i + t (p_{i+1} - p_i) - centre| = radius`` (meaningful where the count is > 0).
    """
    v = np.roll(points, -1, axis=0) - points
    w = points - centre
    a = np.einsum("ij,ij->i", v, v)
    b = 2.0 * np.einsum("ij,ij->i", w, v)
    c = np.einsum("ij,ij->i", w, w) - radius**2
    disc = b * b - 4.0 * a * c
    real = (disc > 0) & (a > 0)
    root = np.sqrt(np.where(real, disc, 0.0))
    a2 = 2.0 * np.where(a > 0, a, 1.0)
    t1, t2 = (-b - root) / a2, (-b + root) / a2
    count = (real & (t1 >= 0) & (t1 < 1)).astype(int) + (real & (t2 >= 0) & (t2 < 1))
    return count, t1, t2


def _inside_polygon(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Even-odd (ray casting) test of a 2D point against a closed polygon."""
    x, y = point
    xi, yi = polygon[:, 0], polygon[:, 1]
    xj, yj = np.roll(xi, -1), np.roll(yi, -1)
    crosses = (yi > y) != (yj > y)
    x_cross = xi + (y - yi) * (xj - xi) / np.where(crosses, yj - yi, 1.0)
    return bool(np.count_nonzero(crosses & (x < x_cross)) % 2)


def _bite_contour(points: np.ndarray, size: int, rng: np.random.Generator):
    """Take a disk-shaped bite out of a closed 2D contour (see `damage_shape` Notes)."""
    n = len(points)
    spacing = float(np.median(np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)))
    for c in rng.permutation(n):
        centre = points[c]
        d = np.linalg.norm(points - centre, axis=1)
        ds = np.sort(d)
        # the first distance clearly beyond the size-th: ties (symmetric outlines) go inside
        beyond = size + int(np.searchsorted(ds[size:], ds[size - 1] * (1 + 1e-9) + 1e-300))
        if beyond >= n - 2:
            continue
        radius = 0.5 * float(ds[beyond - 1] + ds[beyond])
        count, t1, t2 = _circle_crossings(points, centre, radius)
        if count.sum() != 2:
            continue  # the disk clips the outline more than once
        inside = d < radius
        idx = np.flatnonzero(inside)
        start = int(idx[~inside[(idx - 1) % n]][0])
        stop = (start + len(idx) - 1) % n
        before = (start - 1) % n
        entry = points[before] + t1[before] * (points[start] - points[before])
        leave = points[stop] + t2[stop] * (points[(stop + 1) % n] - points[stop])
        a0 = float(np.arctan2(*(entry - centre)[::-1]))
        a1 = float(np.arctan2(*(leave - centre)[::-1]))
        ccw = (a1 - a0) % (2 * np.pi)
        sweeps = [
            s
            for s in (ccw, ccw - 2 * np.pi)
            if _inside_polygon(
                centre + radius * np.array([np.cos(a0 + s / 2), np.sin(a0 + s / 2)]), points
            )
        ]
        if len(sweeps) != 1:
            continue  # numerically ambiguous side of the arc
        sweep = sweeps[0]
        n_seg = max(1, int(round(radius * abs(sweep) / spacing)))
        ang = a0 + sweep * np.linspace(0.0, 1.0, n_seg + 1)
        arc = centre + radius * np.column_stack([np.cos(ang), np.sin(ang)])
        arc_kept = np.full(len(arc), -1, dtype=np.int64)
        if start <= stop:
            head, tail = np.arange(start), np.arange(stop + 1, n)
            new = np.concatenate([points[head], arc, points[tail]])
            kept = np.concatenate([head, arc_kept, tail])
        else:  # the stretch wraps past the first point
            mid = np.arange(stop + 1, start)
            new = np.concatenate([points[mid], arc])
            kept = np.concatenate([mid, arc_kept])
        return new, inside, kept, (centre.copy(), radius)
    raise ValueError(
        f"no point of the contour is the centre of a disk holding {size} consecutive points "
        "that crosses the outline only twice; use a smaller fraction for a bite"
    )


def _outward_normals(points: np.ndarray, faces, where: np.ndarray, centre: int) -> np.ndarray:
    """Unit normals at the points ``where``, oriented away from the centroid on average.

    With faces: area-weighted vertex normals of the mesh, one sign for the whole mesh (the
    sign of the faces' total flux away from the centroid). Without: the normal of the local
    PCA plane of the `NORMAL_NEIGHBOURS` nearest points, each made to agree with the normal
    at the centre, then all flipped together if they point towards the centroid on average.
    """
    centroid = points.mean(axis=0)
    if faces is not None:
        tri = points[faces]
        face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # |n| = 2 * area
        if np.einsum("ij,ij->", face_n, tri.mean(axis=1) - centroid) < 0:
            face_n = -face_n
        normals = np.zeros_like(points)
        for k in range(3):
            np.add.at(normals, faces[:, k], face_n)
        normals = normals[where]
    else:
        k = min(NORMAL_NEIGHBOURS, len(points) - 1)
        tree = cKDTree(points)
        query = np.concatenate([[centre], where])
        _, nb = tree.query(points[query], k=k + 1)
        normals = local_planes(points, nb)[1]
        normals *= np.where(normals @ normals[0] < 0, -1.0, 1.0)[:, None]
        normals = normals[1:]
        if np.einsum("ij,ij->", normals, points[where] - centroid) < 0:
            normals = -normals
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, norm, out=np.zeros_like(normals), where=norm > 0)


def _dent(points: np.ndarray, faces, size: int, fraction, rng: np.random.Generator):
    """Push a random patch of a 3D surface inward by a smooth bump (see `damage_shape` Notes)."""
    n = len(points)
    centre, d = _centre_distances(points, faces, rng, size, fraction)
    order = np.lexsort((np.arange(n), d))
    region = np.zeros(n, dtype=bool)
    region[order[:size]] = True
    radius = float(d[order[size]])
    where = np.flatnonzero(region)
    bump = DENT_DEPTH * radius * (1.0 - (d[where] / radius) ** 2) ** 2
    moved = points.copy()
    moved[where] -= bump[:, None] * _outward_normals(points, faces, where, centre)
    return moved, region, (points[centre].copy(), radius)


def _check_plane(plane, dim: int):
    if plane is None:
        return None
    try:
        axis, side = plane
    except (TypeError, ValueError):
        raise ValueError(f"plane must be (axis, 'min' | 'max'), got {plane!r}") from None
    if not isinstance(axis, (int, np.integer)) or not (0 <= int(axis) < dim):
        raise ValueError(f"plane axis must be an integer in 0..{dim - 1}, got {axis!r}")
    if side not in ("min", "max"):
        raise ValueError(f"plane side must be 'min' or 'max', got {side!r}")
    return int(axis), side


def damage_shape(
    points, faces=None, *, fraction, mode, rng, ordered=False, region=None, plane=None
) -> Damage:
    """Damage a shape in a random contiguous region, keeping the truth.

    Parameters
    ----------
    points : (n_points, dim) float array
        The intact shape, ``dim`` 2 or 3. Never modified.
    faces : (n_faces, 3) int array, optional
        Triangles of a 3D mesh. Used for a connected (geodesic) region, for the smooth patch,
        and re-indexed after a cut. Never modified.
    fraction : float
        Share of the points to damage, ``0 < fraction < 1`` (see `select_region`).
    mode : {"cut", "smooth", "plane", "bite"}
        ``"cut"``: the region is removed. For a mesh, the region's vertices and every face
        touching one are dropped and the faces re-indexed; for an ordered contour the arc is
        dropped, so the closed polygon closes across the chord between the arc ends.
        ``"smooth"``: every point is kept, the region's points are moved onto a smooth patch
        spanning the hole (Fig. 6, "holes are filled using smooth surfaces"): harmonic (graph
        Laplace) interpolation with the hole boundary fixed, on the mesh edge graph when faces
        are given, else on a symmetric k-NN graph (k = `KNN_NEIGHBOURS`); for an ordered 2D
        contour a cubic Hermite curve between the arc ends whose end tangents are the
        neighbouring intact edge directions scaled by the chord length.
        ``"plane"``: every point is kept, the region's points are moved onto one face of the
        axis-aligned bounding box of the intact points (Fig. 7, "the missing part ... corresponds
        to a plane on the surface of its bounding box"); see Notes for the rule.
        ``"bite"``: a corruption that changes the shape but leaves it closed (see Notes). An
        ordered 2D contour (``ordered=True``) loses the part of the shape inside a disk centred
        on a random outline point; the stretch of outline inside the disk is replaced by the
        disk's arc inside the shape, so the outline stays closed and simple and has a notch.
        A 3D mesh or point cloud keeps every point; the points within a radius of a random
        centre (geodesic on a mesh, Euclidean in a cloud) are pushed inward along the surface
        normal by a smooth bump, a dent.
    rng : numpy.random.Generator
        Source of randomness (the region's centre or start).
    ordered : bool, optional
        True if ``points`` is an ordered closed 2D contour (region = an arc).
    region : (n_points,) bool array, optional
        Use this region instead of drawing one (then ``rng`` is not used; ``fraction`` is still
        validated). Must leave at least ``dim + 1`` points. Not with ``"bite"``, whose region
        is the disk it draws.
    plane : tuple (axis, side), optional
        For ``mode="plane"``: force the bounding-box face, e.g. ``(2, "min")`` for the back of a
        face looking along +z. Default: the rule in Notes.

    Returns
    -------
    Damage
        Damaged points/faces, the region (truth) and the kept indices; for ``"bite"`` also
        the disk (centre, radius).

    Raises
    ------
    ValueError
        On invalid inputs (see `select_region`), an unknown mode, a smooth patch that is
        undefined because part of the region has no intact neighbour on the graph, a 2D bite
        of points that are not an ordered contour, a bite with a given region, or a 2D bite
        for which no outline point is a valid centre.

    Notes
    -----
    Plane rule: let ``lo, hi`` be the bounding box of the intact points (outside the region) and
    ``c`` the region's centroid. For each axis ``a`` the normalised offset
    ``o_a = (c_a - (lo_a + hi_a) / 2) / ((hi_a - lo_a) / 2)`` says how far out the region lies
    along ``a``; the axis with the largest ``|o_a|`` is used, on side ``"max"`` if
    ``o_a >= 0`` else ``"min"``. Each region point's coordinate ``a`` is set to that face
    (``hi_a`` or ``lo_a``) and its other coordinates are clipped into ``[lo, hi]``, so all
    region points lie on that face of the box.

    Harmonic fill: with the uniform graph Laplacian ``L = Deg - W``, the region's coordinates
    ``X_r`` solve ``L_rr X_r = -L_rb X_b`` (scipy.sparse), i.e. each filled point is the mean
    of its graph neighbours. A hole in a flat surface is refilled exactly in its plane.

    2D bite: with ``k = round(fraction * n)``, outline points are tried as centres in a random
    order (``rng.permutation``); the radius ``R`` lies half-way between the k-th smallest
    distance from the centre and the next larger one, so the disk holds ``k`` outline points
    (a few more when distances tie, as on a symmetric outline). The first centre whose circle
    crosses the closed polygon exactly twice is used: the disk then clips one contiguous
    stretch of outline points (the region) and nothing else, and the shape loses exactly the
    disk's intersection with it. The stretch is replaced by the arc
    from the entry to the exit crossing that lies inside the shape, sampled at the outline's
    median point spacing (both crossings included). Centres whose disk clips the outline
    several times (thin parts, parts that nearly touch) are rejected.

    3D bite: the centre and the ``k`` nearest points (region) are drawn as in `select_region`;
    ``R`` is the distance of the (k+1)-th nearest point. A region point at distance ``r`` moves
    by ``DENT_DEPTH * R * (1 - (r / R)**2)**2`` against its outward unit normal: for a mesh the
    area-weighted vertex normal, for a cloud the normal of the local PCA plane of its
    `NORMAL_NEIGHBOURS` nearest points (see `_outward_normals` for the orientation: away from
    the centroid on average). The displacement and its slope vanish at ``r = R``.
    """
    pts = _check_points(points)
    n, dim = pts.shape
    tri = _check_faces(faces, n, dim)
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    plane = _check_plane(plane, dim)
    if plane is not None and mode != "plane":
        raise ValueError(f"plane is only used with mode='plane', got mode={mode!r}")
    if mode == "bite":
        return _bite(pts, tri, fraction, rng, ordered=ordered, region=region)
    if region is None:
        reg = select_region(pts, fraction, rng, ordered=ordered, faces=tri)
    else:
        _region_size(n, dim, fraction)  # validates fraction; the given region sets the size
        reg = np.asarray(region)
        if reg.shape != (n,) or reg.dtype != bool:
            raise ValueError(f"region must be an ({n},) bool array, got {reg.shape} {reg.dtype}")
        reg = reg.copy()
        if not reg.any():
            raise ValueError("region selects no point")
        if n - int(reg.sum()) < dim + 1:
            raise ValueError(f"region leaves fewer than dim + 1 = {dim + 1} intact points")
        if ordered and dim != 2:
            raise ValueError(f"ordered=True is for closed 2D contours, got {dim}D points")
    if mode == "cut":
        new_points, new_faces, kept = _cut(pts, tri, reg)
        return Damage(new_points, new_faces, reg, kept, mode)
    kept = np.arange(n, dtype=np.int64)
    if mode == "smooth":
        if ordered:
            inside = np.flatnonzero(reg)
            n_starts = int(np.count_nonzero(~reg[(inside - 1) % n]))
            if n_starts != 1:
                raise ValueError(
                    f"region must be one contiguous arc of the contour, got {n_starts}"
                )
            filled = _hermite_fill(pts, reg)
        else:
            graph = neighbour_graph(pts, tri, k=KNN_NEIGHBOURS)
            filled = _harmonic_fill(pts, graph, reg)
        return Damage(filled, tri, reg, kept, mode)
    moved, used = _plane_fill(pts, reg, plane)
    return Damage(moved, tri, reg, kept, mode, used)


def _bite(pts, tri, fraction, rng, *, ordered, region) -> Damage:
    """The ``"bite"`` mode of `damage_shape`, on validated points and faces."""
    n, dim = pts.shape
    if region is not None:
        raise ValueError("mode='bite' draws its own disk-shaped region; do not pass region")
    rng = _check_rng(rng)
    size = _region_size(n, dim, fraction)
    if dim == 2:
        if not ordered:
            raise ValueError(
                "a 2D bite needs an ordered closed contour (ordered=True), got unordered points"
            )
        new, reg, kept, disk = _bite_contour(pts, size, rng)
        return Damage(new, None, reg, kept, "bite", disk=disk)
    if ordered:
        raise ValueError(f"ordered=True is for closed 2D contours, got {dim}D points")
    moved, reg, disk = _dent(pts, tri, size, fraction, rng)
    return Damage(moved, tri, reg, np.arange(n, dtype=np.int64), "bite", disk=disk)

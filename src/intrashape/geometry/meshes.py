"""Triangle meshes: edge graph, rim, area, crop, dense samples, simplification and remeshing.

The three ways the workflow simplifies a mesh: vertex clustering (very large scans), quadric
decimation (large scans) and isotropic remeshing (the template's uniform sampling).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from intrashape.geometry.curves import contour_gaps
from intrashape.geometry.surface import Surface
from intrashape.validate import check_faces, check_points

__all__ = [
    "cluster_vertices",
    "crop_mesh",
    "decimate_quadric",
    "densify_surface",
    "drop_debris",
    "harmonic_extension",
    "mesh_area",
    "mesh_graph",
    "neighbour_graph",
    "nonmanifold_edges",
    "remesh_uniform",
    "rim_vertices",
    "unanchored_nodes",
]


def mesh_graph(vertices: np.ndarray, faces: np.ndarray, *, rings: int = 1) -> sparse.csr_matrix:
    """Sparse graph of mesh edges weighted by Euclidean length.

    Parameters
    ----------
    vertices : (n_vertices, 3) or (n_vertices, 2) float array
    faces : (n_faces, 3) int array
    rings : int
        1: mesh edges only. 2: also chords between vertices two edges apart (k-ring graph for
        larger values), which lowers the metrication error of shortest paths.

    Returns
    -------
    (n_vertices, n_vertices) scipy.sparse.csr_matrix
        Symmetric, entry (i, j) = |v_i - v_j| for connected pairs (at least 1e-15, so that
        coincident vertices stay connected).

    Raises
    ------
    ValueError
        Bad vertices or faces, or ``rings < 1``.
    """
    v = check_points(vertices, "vertices")
    f = check_faces(faces, len(v))
    if int(rings) < 1:
        raise ValueError(f"rings must be >= 1, got {rings}")
    n = len(v)
    i = np.concatenate([f[:, 0], f[:, 1], f[:, 2]])
    j = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    adj = sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64)
    reach = adj.copy()
    step = adj.copy()
    for _ in range(int(rings) - 1):
        step = (step @ adj > 0).astype(np.float64)
        reach = ((reach + step) > 0).astype(np.float64)
    reach.setdiag(0)
    reach.eliminate_zeros()
    coo = reach.tocoo()
    lengths = np.linalg.norm(v[coo.row] - v[coo.col], axis=1)
    lengths = np.maximum(lengths, 1e-15)  # keep coincident vertices connected
    return sparse.csr_matrix((lengths, (coo.row, coo.col)), shape=(n, n))


def neighbour_graph(
    points: np.ndarray, faces: np.ndarray | None = None, *, ordered: bool = False, k: int = 8
) -> sparse.csr_matrix:
    """Unweighted symmetric neighbour graph of sampling points (template points, mostly).

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None
        With triangles: the mesh edges.
    ordered : bool
        Without triangles: True for an ordered closed contour (each point joined to the next),
        False for a point cloud (each point joined to its ``k`` nearest neighbours).
    k : int

    Returns
    -------
    (n, n) scipy.sparse.csr_matrix
        1.0 on every edge, symmetric, no self loops.
    """
    pts = check_points(points, "points")
    n = len(pts)
    if faces is not None:
        return (mesh_graph(pts, faces) > 0).astype(np.float64).tocsr()
    if ordered:
        i = np.arange(n)
        j = (i + 1) % n
    else:
        from scipy.spatial import cKDTree

        _, idx = cKDTree(pts).query(pts, k=min(int(k) + 1, n))
        i = np.repeat(np.arange(n), idx.shape[1] - 1)
        j = idx[:, 1:].ravel()
    adj = sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64)
    adj.setdiag(0)
    adj.eliminate_zeros()
    return adj


def rim_vertices(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Boundary vertices of a triangle mesh: the ends of the edges that belong to one triangle.

    Parameters
    ----------
    faces : (n_faces, 3) int array
    n_vertices : int

    Returns
    -------
    (n_vertices,) bool array
    """
    n = int(n_vertices)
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
    on_rim = np.zeros(n, dtype=bool)
    on_rim[rim // n] = True
    on_rim[rim % n] = True
    return on_rim


def mesh_area(points: np.ndarray, faces: np.ndarray) -> float:
    """Total area of a triangle mesh.

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array

    Returns
    -------
    float
    """
    corner = points[faces[:, 0]]
    cross = np.cross(points[faces[:, 1]] - corner, points[faces[:, 2]] - corner)
    return 0.5 * np.linalg.norm(cross, axis=1).sum()


def crop_mesh(points, faces, keep):
    """Keep the vertices in ``keep`` and the triangles whose three vertices are all kept.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None
    keep : (n,) bool array

    Returns
    -------
    points : (n_kept, dim) float array
    faces : (n_faces_kept, 3) int array, re-indexed, or None
    """
    keep = np.asarray(keep, dtype=bool)
    new_index = np.full(len(points), -1)
    new_index[keep] = np.arange(keep.sum())
    if faces is None:
        return points[keep], None
    kept_faces = faces[keep[faces].all(axis=1)]
    return points[keep], new_index[kept_faces]


#: Samples along a closed 2D outline in :func:`densify_surface` (at least).
CONTOUR_SAMPLES = 4000


def densify_surface(points: np.ndarray, faces: np.ndarray | None, *, subdivisions: int = 4):
    """Dense points on a mesh surface (or along a closed contour) for distance queries.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array or None
        With triangles, each is covered by a regular barycentric grid of ``subdivisions``
        steps per edge; a 2D shape (no faces) is treated as a closed polyline and each segment
        is split into at least ``subdivisions`` steps of at most 1/:data:`CONTOUR_SAMPLES` of
        the outline's length (so the sampling does not depend on the polyline's own vertex
        density), except gaps (:func:`intrashape.geometry.curves.contour_gaps`), which keep
        only their start point; a point cloud is returned as is.
    subdivisions : int

    Returns
    -------
    (n_dense, dim) float array
    """
    points = np.asarray(points, dtype=float)
    s = subdivisions
    if faces is not None and len(faces):
        ij = np.array([(i, j) for i in range(s + 1) for j in range(s + 1 - i)], dtype=float) / s
        bary = np.column_stack([1 - ij.sum(axis=1), ij])
        tri = points[faces]
        return np.einsum("bk,fkd->fbd", bary, tri).reshape(-1, points.shape[1])
    if points.shape[1] == 2:
        nxt = np.roll(points, -1, axis=0)
        gap = contour_gaps(points)
        seg = np.linalg.norm(nxt - points, axis=1)
        # steps of at most 1/4000 of the real outline's length, so that two samplings of the
        # same polyline at different densities are the same curve to a distance query
        h = max(float(seg[~gap].sum()), 1e-300) / CONTOUR_SAMPLES
        steps = np.maximum(s, np.ceil(seg / h).astype(int))
        steps[gap] = 1
        owner = np.repeat(np.arange(len(points)), steps)
        t = (np.arange(len(owner)) - np.repeat(np.cumsum(steps) - steps, steps)) / steps[owner]
        return points[owner] + t[:, None] * (nxt[owner] - points[owner])
    return points


def cluster_vertices(points: np.ndarray, faces: np.ndarray, target: int) -> Surface:
    """Vertex clustering of a triangle mesh to about ``target`` vertices.

    The vertices are binned in a grid of cubic cells; the vertices of each occupied cell are
    merged at their mean (rim vertices only with rim vertices, so the boundary does not
    shrink); collapsed and repeated triangles are dropped. The cell edge starts at the side of
    a square of area ``mesh area / target`` (the area estimated on at most about 100,000
    triangles) and is corrected by the vertex counts of up to three more passes.

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array
    target : int

    Returns
    -------
    Surface
        Irregular, possibly non-manifold triangles: fit for nearest-point searches, not export.

    References
    ----------
    .. [1] J. Rossignac and P. Borrel, "Multi-resolution 3D approximations for rendering
       complex scenes", Modeling in Computer Graphics, 1993.
    """
    on_rim = rim_vertices(faces, len(points)).astype(np.int64)
    some = faces[:: max(1, len(faces) // 100_000)]
    area = mesh_area(points, some) * len(faces) / len(some)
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
    return Surface(merged[used], (np.cumsum(used) - 1)[new_faces])


def _pymeshlab_surface(mesh) -> Surface:
    return Surface(mesh.vertex_matrix().astype(float), mesh.face_matrix().astype(np.int64))


def decimate_quadric(points: np.ndarray, faces: np.ndarray, max_points: int) -> Surface:
    """Quadric edge collapse (pymeshlab) of a triangle mesh to about ``max_points`` vertices.

    Boundaries and topology are preserved; the cost grows with the size of the input, not of
    the output (measured in ``benchmarks/RESULTS_scale.md``).

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array
    max_points : int

    Returns
    -------
    Surface

    References
    ----------
    .. [1] M. Garland and P. Heckbert, "Surface simplification using quadric error metrics",
       SIGGRAPH 1997.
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
    return _pymeshlab_surface(ms.current_mesh())


def nonmanifold_edges(faces: np.ndarray) -> int:
    """Number of edges shared by more than two triangles (vertex clustering leaves them).

    Parameters
    ----------
    faces : (n_faces, 3) int array

    Returns
    -------
    int
    """
    faces = np.asarray(faces, dtype=np.int64)
    if not len(faces):
        return 0
    n = int(faces.max()) + 1
    edge = np.concatenate(
        [
            np.minimum(faces[:, i], faces[:, j]) * n + np.maximum(faces[:, i], faces[:, j])
            for i, j in ((0, 1), (1, 2), (2, 0))
        ]
    )
    _, count = np.unique(edge, return_counts=True)
    return int((count > 2).sum())


def _meshset(points, faces):
    # A fresh MeshSet for every filter: pymeshlab filters after deletions on a non-compact
    # mesh raise MissingCompactnessException; rebuilding from the matrices compacts it.
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=points, face_matrix=faces))
    return ms


def _matrices(ms):
    mesh = ms.current_mesh()
    return mesh.vertex_matrix().astype(float), mesh.face_matrix().astype(np.int64)


def _repair(points, faces):
    """Drop duplicate triangles and faces on edges of more than two, split pinched vertices.

    Removing the faces of non-manifold edges cuts small pieces off a vertex-clustered scan
    (tens of loose triangles); they are dropped (:func:`drop_debris`).
    """
    ms = _meshset(points, faces)
    ms.meshing_remove_duplicate_faces()
    ms.meshing_repair_non_manifold_edges(method=0)
    ms.meshing_repair_non_manifold_vertices()
    ms.meshing_remove_unreferenced_vertices()
    return drop_debris(*_matrices(ms))


def _manifold_input(points, faces, n_points):
    """A manifold stand-in for a vertex-clustered (non-manifold) mesh; clean meshes unchanged.

    Quadric decimation with topology preservation and isotropic remeshing stall on edges of
    more than two triangles (the count stays 3-15 times the target, or pymeshlab raises
    MissingCompactnessException), so such a mesh is repaired, decimated towards the target
    without topology preservation and repaired again.
    """
    if not nonmanifold_edges(faces):
        return points, faces
    points, faces = _repair(points, faces)
    if len(faces) > 2 * n_points:
        ms = _meshset(points, faces)
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=2 * n_points, preserveboundary=False, preservetopology=False
        )
        points, faces = _repair(*_matrices(ms))
    return points, faces


def _decimate_to(points, faces, n_points):
    """Quadric decimation (then repair) of a mesh with too many vertices to about ``n_points``."""
    best = (points, faces)
    target = 2 * n_points
    for _ in range(3):
        ms = _meshset(points, faces)
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(target), preserveboundary=False, preservetopology=False
        )
        v, f = _repair(*_matrices(ms))
        if abs(len(v) - n_points) < abs(len(best[0]) - n_points):
            best = (v, f)
        if abs(len(v) - n_points) <= REMESH_TOLERANCE * n_points:
            break
        target *= n_points / len(v)
    return best


#: Relative difference between the asked and the obtained number of template points beyond
#: which :func:`remesh_uniform` corrects the count (and, failing that, raises).
REMESH_TOLERANCE = 0.05

#: Connected pieces of fewer vertices are debris that :func:`remesh_uniform` removes.
DEBRIS_VERTICES = 10


def drop_debris(points: np.ndarray, faces: np.ndarray, *, smallest: int = DEBRIS_VERTICES):
    """Remove the connected pieces of a mesh that have fewer than ``smallest`` vertices.

    Decimating a repaired non-manifold mesh (a vertex-clustered scan) and remeshing it cut
    isolated triangles off thin parts. Such a piece carries no shape, and in the template it
    is a region without a rim: nothing measured around it to restore it from. A mesh whose
    pieces are all that small is returned unchanged.

    Parameters
    ----------
    points : (n, dim) float array
    faces : (n_faces, 3) int array
    smallest : int

    Returns
    -------
    points : (n_kept, dim) float array
    faces : (n_faces_kept, 3) int array, re-indexed
    """
    _, label = connected_components(mesh_graph(points, faces), directed=False)
    keep = np.bincount(label)[label] >= smallest
    if keep.all() or not keep.any():
        return points, faces
    return crop_mesh(points, faces, keep)


def remesh_uniform(points: np.ndarray, faces: np.ndarray, n_points: int) -> Surface:
    r"""Isotropic remeshing of a triangle mesh to about ``n_points`` evenly spread vertices.

    Uses pymeshlab's quadric decimation (when the input is finer than the target) and then
    its explicit isotropic remeshing with the target edge length that a mesh of
    equilateral triangles of the same area and ``n_points`` vertices would have,
    :math:`\ell = \sqrt{2 A / (\sqrt 3 n)}`, corrected twice by the count of the previous
    pass; the pass nearest the target wins. The result has ``n_points`` vertices to within a
    few percent (boundaries make the count inexact); every vertex lies on the input surface.

    A non-manifold input (edges of more than two triangles, as vertex clustering of a large
    scan leaves them) is first repaired and decimated without topology preservation. Should
    the remeshed count still differ from ``n_points`` by more than ``REMESH_TOLERANCE`` (5 %),
    e.g. on a very noisy surface where isotropic remeshing keeps splitting, the result is
    decimated by quadric edge collapse to the target. Pieces of fewer than
    ``DEBRIS_VERTICES`` vertices that the decimation or remeshing cut off are removed
    (:func:`drop_debris`).

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array
    n_points : int

    Returns
    -------
    Surface

    Raises
    ------
    ValueError
        If the count cannot be brought within 10 % of ``n_points`` (the message gives both).

    References
    ----------
    .. [1] M. Botsch and L. Kobbelt, "A remeshing approach to multiresolution modeling",
       SGP 2004.
    """
    import pymeshlab

    points, faces = _manifold_input(points, faces, n_points)
    edge = np.sqrt(2.0 * mesh_area(points, faces) / (np.sqrt(3.0) * n_points))
    best = None
    for _ in range(3):
        ms = _meshset(points, faces)
        if len(faces) > 2 * n_points:
            # Isotropic remeshing keeps boundary vertices at their input spacing; a quadric
            # decimation towards the target first coarsens the boundary too.
            ms.meshing_decimation_quadric_edge_collapse(
                targetfacenum=2 * n_points, preserveboundary=False, preservetopology=True
            )
            ms = _meshset(*_matrices(ms))
        ms.meshing_isotropic_explicit_remeshing(iterations=6, targetlen=pymeshlab.PureValue(edge))
        ms.meshing_remove_unreferenced_vertices()
        mesh = ms.current_mesh()
        count = mesh.vertex_number()
        if best is None or abs(count - n_points) < abs(len(best[0]) - n_points):
            best = _matrices(ms)
        edge *= np.sqrt(count / n_points)
    v, f = best
    if len(v) > (1 + REMESH_TOLERANCE) * n_points:
        v, f = _decimate_to(v, f, n_points)
    v, f = drop_debris(v, f)
    if abs(len(v) - n_points) > 2 * REMESH_TOLERANCE * n_points:
        raise ValueError(
            f"remeshing gave {len(v)} vertices for the {n_points} asked (input: {len(points)} "
            f"vertices after repair); "
            f"clean the mesh (e.g. in MeshLab) or choose another resolution"
        )
    return Surface(v, f)


def harmonic_extension(
    values: np.ndarray, known: np.ndarray, graph, fallback: np.ndarray | None = None
) -> np.ndarray:
    """Extend values from known nodes of a graph to the others by the graph-Laplace equation.

    Parameters
    ----------
    values : (n_nodes, d) float array
        Values on the known nodes (the others are ignored).
    known : (n_nodes,) bool array
    graph : (n_nodes, n_nodes) sparse matrix
        Symmetric adjacency (weights > 0 on edges).
    fallback : (n_nodes, d) float array, optional
        Values for the unknown nodes in a component without a known node (nothing to
        interpolate from there); 0 if not given.

    Returns
    -------
    (n_nodes, d) float array
        ``values`` on the known nodes; on each unknown node the weighted mean of its
        neighbours (the discrete harmonic interpolant). Unknown nodes in a component without a
        known node get ``fallback`` (0 by default).
    """
    values = np.asarray(values, dtype=float)
    known = np.asarray(known, dtype=bool)
    out = np.where(known[:, None], values, 0.0)
    unknown = np.flatnonzero(~known)
    if len(unknown) == 0:
        return out
    graph = sparse.csr_matrix(graph)
    # a component of unknown nodes that touches no known node has no boundary values
    loose = unanchored_nodes(graph, known)
    if fallback is not None:
        out[loose] = np.asarray(fallback, dtype=float)[loose]
    if not known.any():
        return out
    laplacian = (sparse.diags(np.asarray(graph.sum(axis=1)).ravel()) - graph).tocsr()
    l_uu = laplacian[unknown][:, unknown]
    l_uk = laplacian[unknown][:, np.flatnonzero(known)]
    rhs = -(l_uk @ values[known])
    sub = np.flatnonzero(~loose[unknown])
    if len(sub):
        solved = spsolve(l_uu[sub][:, sub].tocsc(), rhs[sub])
        out[unknown[sub]] = np.asarray(solved).reshape(len(sub), -1)
    return out


def unanchored_nodes(graph, known: np.ndarray) -> np.ndarray:
    """Unknown nodes whose connected piece of unknown nodes touches no known node.

    Parameters
    ----------
    graph : (n_nodes, n_nodes) sparse matrix
        Symmetric adjacency.
    known : (n_nodes,) bool array

    Returns
    -------
    (n_nodes,) bool array
        True on the unknown nodes that :func:`harmonic_extension` cannot reach (it gives them
        0); False elsewhere.
    """
    known = np.asarray(known, dtype=bool)
    graph = sparse.csr_matrix(graph)
    unknown = np.flatnonzero(~known)
    out = np.zeros(len(known), dtype=bool)
    if len(unknown) == 0:
        return out
    touches = np.asarray(abs(graph[unknown][:, np.flatnonzero(known)]).sum(axis=1)).ravel() > 0
    _, label = connected_components(graph[unknown][:, unknown], directed=False)
    out[unknown] = ~np.isin(label, np.unique(label[touches]))
    return out

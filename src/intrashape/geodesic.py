"""Geodesic distances on the template for the MLS weights of Eq. (9).

Sec. 3.2.2: "the geodesic distance between two points on its surface can be approximated with
the length of the shortest path from one to the other, which can be calculated by Dijkstra's
algorithm". On a triangle mesh we run ``scipy.sparse.csgraph.dijkstra`` on the edge graph with
Euclidean edge lengths. Shortest paths on the plain edge graph are zig-zags: on a regular
grid split by one diagonal they overestimate the geodesic by up to 41 % (95th percentile 41 %
on the cylinder of ``tests/test_geodesic.py``). ``rings=3`` (the default) adds chords to the
2- and 3-ring neighbours, which brings that to a median of 0.3 % and a 95th percentile of 5 %.
On an ordered closed contour (2D silhouettes) the geodesic is the arc length.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

__all__ = [
    "SurfaceDistance",
    "check_faces",
    "contour_arclength",
    "contour_distances",
    "geodesic_distances",
    "mesh_graph",
    "signed_area",
]


def _as_points(points: Any, name: str) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{name} must be a (n_points, 2 or 3) array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite coordinates")
    return arr


def check_faces(faces: Any, n_vertices: int, name: str = "faces") -> np.ndarray:
    """Validate a triangle array.

    Parameters
    ----------
    faces : (n_faces, 3) int array
        Vertex indices of the triangles.
    n_vertices : int
        Number of vertices the indices refer to.
    name : str
        Name used in error messages.

    Returns
    -------
    (n_faces, 3) int64 array
    """
    arr = np.asarray(faces)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise ValueError(f"{name} must be a non-empty (n_faces, 3) array, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError(f"{name} must hold integer vertex indices")
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() >= n_vertices:
        raise ValueError(
            f"{name} index out of range [0, {n_vertices}): min {arr.min()}, max {arr.max()}"
        )
    return arr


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
        Symmetric, entry (i, j) = |v_i - v_j| for connected pairs.
    """
    v = _as_points(vertices, "vertices")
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


def geodesic_distances(
    vertices: np.ndarray, faces: np.ndarray, sources: np.ndarray, *, rings: int = 3
) -> np.ndarray:
    """Approximate geodesic distances from source vertices to all vertices (Dijkstra).

    Parameters
    ----------
    vertices : (n_vertices, dim) float array
    faces : (n_faces, 3) int array
    sources : (n_sources,) int array
        Vertex indices.
    rings : int
        See :func:`mesh_graph`.

    Returns
    -------
    (n_sources, n_vertices) float64 array
        Shortest-path lengths; ``inf`` for vertices in another connected component.
    """
    v = _as_points(vertices, "vertices")
    src = np.atleast_1d(np.asarray(sources))
    if src.ndim != 1 or not np.issubdtype(src.dtype, np.integer):
        raise ValueError("sources must be a 1D array of integer vertex indices")
    if len(src) and (src.min() < 0 or src.max() >= len(v)):
        raise ValueError(f"sources index out of range [0, {len(v)})")
    graph = mesh_graph(v, faces, rings=rings)
    return dijkstra(graph, directed=False, indices=src)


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
    """
    c = _as_points(contour, "contour")
    if len(c) < 3:
        raise ValueError(f"contour needs at least 3 points, got {len(c)}")
    seg = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg[:-1])])
    return s, float(seg.sum())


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
    c = _as_points(contour, "contour")
    s, length = contour_arclength(c)
    sa = _project_to_contour(c, s, length, _as_points(a, "a"))
    sb = _project_to_contour(c, s, length, _as_points(b, "b"))
    diff = np.abs(sa[:, None] - sb[None, :])
    return np.minimum(diff, length - diff)


@dataclass(frozen=True, eq=False)
class SurfaceDistance:
    """Distances d(x, p_i) from any query point to K fixed control points (Eq. 9 weights).

    Build with :meth:`from_mesh`, :meth:`from_contour` or :meth:`euclidean`; call with query
    points (k, dim) to get (k, K) distances.

    Attributes
    ----------
    kind : str
        "geodesic", "arclength" or "euclidean".
    control : (K, dim) float64 array
        Control points p_i.
    vertices : (n_vertices, dim) float64 array or None
        Template vertices (geodesic) or contour (arclength).
    table : (n_vertices, K) float64 array or None
        Geodesic distance of every template vertex to every control point (geodesic kind).
    """

    kind: str
    control: np.ndarray
    vertices: np.ndarray | None = None
    table: np.ndarray | None = None

    @classmethod
    def from_mesh(
        cls, vertices: np.ndarray, faces: np.ndarray, control: np.ndarray, *, rings: int = 3
    ) -> SurfaceDistance:
        """Geodesic distances on a triangle mesh.

        Parameters
        ----------
        vertices : (n_vertices, dim) float array
        faces : (n_faces, 3) int array
        control : (K, dim) float array
            Control points; each is represented by its nearest vertex.
        rings : int
            See :func:`mesh_graph`.

        Returns
        -------
        SurfaceDistance
            For a query x: ``max(g(v(x), v(p_i)), |x - p_i|)``, with v(.) the nearest vertex
            and g the shortest-path distance; the Euclidean floor removes the quantisation
            to vertices near the control points (a geodesic is never shorter than the chord).
            Vertices unreachable from a control point (other component) get distance inf.
        """
        v = _as_points(vertices, "vertices")
        p = _as_points(control, "control")
        if p.shape[1] != v.shape[1]:
            raise ValueError("control points and vertices differ in dimension")
        tree = cKDTree(v)
        _, idx = tree.query(p)
        table = geodesic_distances(v, faces, idx, rings=rings).T.copy()
        return cls("geodesic", p, v, table)

    @classmethod
    def from_contour(cls, contour: np.ndarray, control: np.ndarray) -> SurfaceDistance:
        """Arc-length distances along an ordered closed contour.

        Parameters
        ----------
        contour : (n, dim) float array
        control : (K, dim) float array

        Returns
        -------
        SurfaceDistance
        """
        c = _as_points(contour, "contour")
        contour_arclength(c)
        return cls("arclength", _as_points(control, "control"), c, None)

    @classmethod
    def euclidean(cls, control: np.ndarray) -> SurfaceDistance:
        """Plain Euclidean distances to the control points.

        Parameters
        ----------
        control : (K, dim) float array

        Returns
        -------
        SurfaceDistance
        """
        return cls("euclidean", _as_points(control, "control"))

    def __call__(self, query: np.ndarray) -> np.ndarray:
        """Distances from query points to the control points.

        Parameters
        ----------
        query : (k, dim) float array

        Returns
        -------
        (k, K) float64 array
        """
        x = _as_points(query, "query")
        eucl = np.linalg.norm(x[:, None, :] - self.control[None, :, :], axis=2)
        if self.kind == "euclidean":
            return eucl
        if self.kind == "arclength":
            return np.maximum(contour_distances(self.vertices, x, self.control), eucl)
        _, idx = cKDTree(self.vertices).query(x)
        return np.maximum(self.table[idx], eucl)

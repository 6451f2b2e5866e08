"""Tests of intrashape.geometry: Dijkstra geodesics match analytic distances, mesh graphs."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from intrashape.geometry.curves import contour_arclength, contour_distances
from intrashape.geometry.geodesic import SurfaceDistance, geodesic_distances
from intrashape.geometry.meshes import mesh_graph
from intrashape.validate import check_faces


def cylinder(radius=1.0, height=3.0, n_theta=72, n_z=60):
    """Open cylinder triangulated by hand; returns vertices, faces, theta, z."""
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    z = np.linspace(0, height, n_z)
    tt, zz = np.meshgrid(theta, z, indexing="ij")
    tt, zz = tt.ravel(), zz.ravel()
    v = np.c_[radius * np.cos(tt), radius * np.sin(tt), zz]
    idx = np.arange(n_theta * n_z).reshape(n_theta, n_z)
    faces = []
    for i in range(n_theta):
        j = (i + 1) % n_theta
        for k in range(n_z - 1):
            a, b, c, d = idx[i, k], idx[j, k], idx[j, k + 1], idx[i, k + 1]
            faces += [[a, b, c], [a, c, d]]
    return v, np.array(faces), tt, zz


def analytic(theta, z, t0, z0, radius=1.0):
    dt = np.abs(theta - t0)
    dt = np.minimum(dt, 2 * np.pi - dt)
    return np.hypot(radius * dt, z - z0)  # helix length on the unrolled cylinder


@pytest.mark.parametrize(("rings", "bound"), [(3, 0.06), (2, 0.16)])
def test_cylinder_geodesics_match_helix_lengths(rings, bound):
    v, f, tt, zz = cylinder()
    src = 30  # theta = 0, z = 30 * dz (mid height)
    d = geodesic_distances(v, f, [src], rings=rings)[0]
    truth = analytic(tt, zz, tt[src], zz[src])
    far = truth > 0.5
    rel = np.abs(d[far] - truth[far]) / truth[far]
    assert np.all(d[far] >= truth[far] * 0.995)  # only chords of the curved surface are shorter
    assert np.percentile(rel, 95) < bound, np.percentile(rel, 95)
    if rings == 3:
        assert np.median(rel) < 0.01, np.median(rel)  # measured 0.3 %, 95th pct 4.8 %
    # around the cylinder: half the circumference, much longer than the chord (2)
    opposite = np.argmin(np.abs(tt - np.pi) + np.abs(zz - zz[src]))
    assert d[opposite] == pytest.approx(np.pi, rel=0.03)


def test_plain_edge_graph_shows_metrication_error():
    v, f, tt, zz = cylinder()
    d = geodesic_distances(v, f, [30], rings=1)[0]
    truth = analytic(tt, zz, tt[30], zz[30])
    far = truth > 0.5
    rel = (d[far] - truth[far]) / truth[far]
    assert np.percentile(rel, 95) > 0.3  # why rings=3 is the default


def test_mesh_graph_is_symmetric_with_edge_lengths():
    v, f, _, _ = cylinder(n_theta=12, n_z=4)
    g = mesh_graph(v, f)
    assert (abs(g - g.T)).max() == 0
    i, j = g.nonzero()
    np.testing.assert_allclose(g[i, j].A1, np.linalg.norm(v[i] - v[j], axis=1))


def test_surface_distance_on_mesh_uses_nearest_vertex_and_chord_floor():
    v, f, tt, zz = cylinder()
    control = v[[30, 30 + 60 * 18]]  # theta 0 and theta pi/2
    sd = SurfaceDistance.from_mesh(v, f, control)
    q = v[[30, 60 * 36 + 30]] * np.array([1.001, 1.001, 1.0])  # slightly off the surface
    d = sd(q)
    assert d.shape == (2, 2)
    assert d[0, 0] < 0.01
    assert d[1, 0] == pytest.approx(np.pi, rel=0.03)
    assert d[1, 1] == pytest.approx(np.pi / 2, rel=0.03)


def test_contour_arclength_on_circle():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    c = np.c_[np.cos(t), np.sin(t)]
    s, length = contour_arclength(c)
    assert length == pytest.approx(2 * np.pi, rel=1e-3)
    d = contour_distances(c, c[[0, 100]], c[[200, 50]])
    np.testing.assert_allclose(d, [[np.pi, np.pi / 4], [np.pi / 2, np.pi / 4]], rtol=2e-3)
    # arc length, not chord: the opposite point is pi away, not 2
    sd = SurfaceDistance.from_contour(c, c[[0]])
    assert sd(c[[200]])[0, 0] == pytest.approx(np.pi, rel=2e-3)


def test_bad_inputs():
    v, f, _, _ = cylinder(n_theta=8, n_z=3)
    with pytest.raises(ValueError, match="out of range"):
        check_faces(np.array([[0, 1, len(v)]]), len(v))
    with pytest.raises(ValueError, match=r"\(n_faces, 3\)"):
        check_faces(np.array([[0, 1]]), len(v))
    with pytest.raises(ValueError, match="integer"):
        check_faces(np.array([[0.5, 1, 2]]), len(v))
    with pytest.raises(ValueError, match="NaN"):
        geodesic_distances(np.full_like(v, np.nan), f, [0])
    with pytest.raises(ValueError, match="sources index"):
        geodesic_distances(v, f, [len(v)])
    with pytest.raises(ValueError, match="at least 3"):
        contour_arclength(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="rings"):
        mesh_graph(v, f, rings=0)


def test_cloud_projection_removes_the_noise_of_the_nearest_point(rng):
    from intrashape.geometry.clouds import project_to_cloud

    # a unit sphere sampled by 20,000 points with noise 0.5 % of its radius per axis
    cloud = rng.normal(size=(20000, 3))
    cloud /= np.linalg.norm(cloud, axis=1, keepdims=True)
    cloud += rng.normal(scale=0.005, size=cloud.shape)
    queries = rng.normal(size=(500, 3))
    queries /= np.linalg.norm(queries, axis=1, keepdims=True)
    queries *= 1.0 + rng.uniform(-0.01, 0.01, size=(500, 1))  # slightly off the surface
    foot, nearest = project_to_cloud(queries, cloud)
    off_foot = np.abs(np.linalg.norm(foot, axis=1) - 1.0)
    off_nearest = np.abs(np.linalg.norm(cloud[cKDTree(cloud).query(queries)[1]], axis=1) - 1.0)
    assert off_foot.mean() < 0.5 * off_nearest.mean()
    # the foot stays where the query is along the surface (no snapping to a sample point)
    radial = queries / np.linalg.norm(queries, axis=1, keepdims=True)
    tangential = foot - np.einsum("ij,ij->i", foot, radial)[:, None] * radial
    assert np.percentile(np.linalg.norm(tangential, axis=1), 95) < 0.01
    assert np.allclose(nearest, cKDTree(cloud).query(queries)[0])


def test_harmonic_extension_leaves_an_unreachable_piece_at_zero():
    from scipy import sparse

    from intrashape.geometry.meshes import harmonic_extension, unanchored_nodes

    # path 0-1-2 and a separate edge 3-4; only node 0 and node 2 are known
    rows, cols = [0, 1, 3], [1, 2, 4]
    graph = sparse.coo_matrix((np.ones(3), (rows, cols)), shape=(5, 5))
    graph = (graph + graph.T).tocsr()
    known = np.array([True, False, True, False, False])
    assert unanchored_nodes(graph, known).tolist() == [False, False, False, True, True]
    values = np.array([[0.0], [7.0], [4.0], [7.0], [7.0]])
    assert harmonic_extension(values, known, graph).ravel().tolist() == [0, 2, 4, 0, 0]


def test_symmetric_distance_of_one_outline_does_not_depend_on_its_vertex_density():
    """A 100-vertex outline and the same polyline with 1,100 vertices are the same curve: the
    distance is far below the coarse polyline's spacing (sampling by segment count alone
    left about 0.2 % of the radius here, the size of an intact contour's allowed error)."""
    from intrashape.evaluate import symmetric_distance
    from intrashape.geometry.curves import resample_contour

    t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    coarse = np.column_stack([2.0 * np.cos(t), np.sin(t)])
    fine = resample_contour(coarse, 1100)
    assert symmetric_distance(fine, None, coarse, None) < 1e-3  # was 3.5e-3
    # a real difference is still seen: the same outline 1 % larger
    assert symmetric_distance(1.01 * fine, None, coarse, None) > 5e-3

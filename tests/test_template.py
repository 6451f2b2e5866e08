import numpy as np
import pytest
from conftest import BUTTERFLIES, FACES

from intrashape.damage import damage_shape
from intrashape.geometry.curves import resample_contour
from intrashape.geometry.sampling import farthest_point_sample
from intrashape.io import read_shape
from intrashape.normalize import normalize_points
from intrashape.template import consensus_template, group_mean, roi_mask, sample_template


def test_consensus_template_is_never_the_damaged_densest_sample():
    # six real butterflies; the one that is the median-ranked consensus otherwise is cut by
    # 30 % and resampled to 5x the points of any other: neither damage nor density may win
    shapes = []
    for k in range(1, 7):
        pts = resample_contour(read_shape(BUTTERFLIES / f"butterfly-{k}.gif").points, 400)
        shapes.append(normalize_points(pts).points)
    clean = consensus_template([(p, None) for p in shapes], seed=0)
    assert np.isfinite(clean.score[clean.index])
    hit = clean.index
    bad = damage_shape(
        shapes[hit], fraction=0.3, mode="cut", ordered=True, rng=np.random.default_rng(3)
    )
    shapes[hit] = normalize_points(resample_contour(bad.points, 2000)).points
    choice = consensus_template([(p, None) for p in shapes], seed=0)
    assert choice.index != hit
    assert choice.score[hit] > choice.score[choice.index]
    # candidates restrict the choice; fewer than two shapes cannot be judged
    only = consensus_template([(p, None) for p in shapes], candidates=[hit, 5], seed=0)
    assert only.index in (hit, 5)
    with pytest.raises(ValueError, match="at least 2"):
        consensus_template([(shapes[0], None)])


def test_auto_resolution_is_not_capped_by_a_short_outline():
    from intrashape.artifacts import NormalizedShape
    from intrashape.stages.template import resolutions

    def shape(n, dim, kind):
        return NormalizedShape(
            points=np.random.default_rng(0).normal(size=(n, dim)),
            faces=None,
            to_normalized=np.eye(dim + 1),
            rms_radius=1.0,
            kind=kind,
            source="synthetic",
            image_shape=None,
        )

    wing = shape(100, 2, "contour")
    assert resolutions(wing, "auto", "auto") == (250, 1000)
    cloud = shape(3000, 3, "cloud")
    assert resolutions(cloud, "auto", "auto") == (750, 3000)  # a 3D scan caps it


def test_contour_resampling_is_uniform_in_arc_length():
    square = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float)
    pts = resample_contour(square, 12)
    steps = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    assert np.allclose(steps, 0.5)


def test_mesh_template_is_remeshed_near_the_asked_resolution():
    face = read_shape(FACES / "f18.ply")
    norm = normalize_points(face.points).points
    sampled = sample_template(norm, face.faces, 1500)
    assert abs(len(sampled.points) - 1500) < 0.06 * 1500
    assert sampled.faces.max() < len(sampled.points)
    # vertices lie on the input surface: within a small fraction of the RMS radius
    from intrashape.evaluate import distance_to_shape

    dist = distance_to_shape(sampled.points, norm, face.faces)
    assert np.percentile(dist, 95) < 0.01 and dist.max() < 0.03
    # roughly uniform spacing: nearest-neighbour distances vary little
    from scipy.spatial import cKDTree

    nn = cKDTree(sampled.points).query(sampled.points, k=2)[0][:, 1]
    q25, q50, q75 = np.percentile(nn, [25, 50, 75])
    assert q25 > 0.6 * q50 and q75 < 1.4 * q50


def test_roi_crop_box_and_sphere(rng):
    pts = rng.uniform(-1, 1, size=(500, 3))
    box = roi_mask(pts, {"box": {"min": [-1, -1, 0], "max": [1, 1, 1]}})
    assert np.array_equal(box, pts[:, 2] >= 0)
    ball = roi_mask(pts, {"sphere": {"center": [0, 0, 0], "radius": 0.5}})
    assert np.array_equal(ball, np.linalg.norm(pts, axis=1) <= 0.5)
    with pytest.raises(ValueError, match="3 coordinates"):
        roi_mask(pts, {"box": {"min": [0, 0], "max": [1, 1]}})


def test_farthest_point_sampling_spreads_points(rng):
    pts = np.vstack([rng.normal(size=(900, 2)) * 0.01, rng.uniform(-1, 1, size=(100, 2))])
    idx = farthest_point_sample(pts, 50, 0)
    assert len(set(idx)) == 50 and np.sum(idx < 900) <= 3  # not fooled by the dense blob


def test_large_scans_are_reduced_without_leaving_the_surface():
    import pymeshlab

    from intrashape.evaluate import distance_to_shape
    from intrashape.geometry.sampling import reduce_shape

    face = read_shape(FACES / "f18.ply")
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=face.points, face_matrix=face.faces))
    ms.meshing_surface_subdivision_midpoint(iterations=1)
    dense = ms.current_mesh()
    points, faces = dense.vertex_matrix(), dense.face_matrix()
    assert len(points) > 14000
    small = reduce_shape(points, faces, 5000)
    assert 4000 < len(small.points) <= 5600 and small.faces.max() < len(small.points)
    dist = distance_to_shape(small.points, face.points, face.faces)
    assert np.percentile(dist, 99) < 0.5  # mm, on a face of about 170 x 224 mm
    cloud = reduce_shape(points, None, 3000, seed=1)
    assert len(cloud.points) == 3000 and cloud.faces is None
    assert np.array_equal(cloud.points, reduce_shape(points, None, 3000, seed=1).points)
    same = reduce_shape(face.points, face.faces, 10000)
    assert same.points is face.points or np.array_equal(same.points, face.points)


def test_very_large_meshes_are_reduced_by_vertex_clustering_on_the_surface_and_rim():
    import trimesh

    from intrashape.evaluate import distance_to_shape
    from intrashape.geometry.sampling import reduce_shape

    face = read_shape(FACES / "f18.ply")
    points, faces = trimesh.remesh.subdivide(face.points, face.faces)
    points, faces = trimesh.remesh.subdivide(points, faces)
    assert len(faces) > 100_000  # past pymeshlab's size: the clustering path
    small = reduce_shape(points, faces, 8000)
    assert abs(len(small.points) - 8000) <= 0.02 * 8000
    assert small.faces.min() >= 0 and small.faces.max() < len(small.points)
    assert len(np.unique(np.sort(small.faces, axis=1), axis=0)) == len(small.faces)
    dist = distance_to_shape(small.points, face.points, face.faces)
    radius = np.sqrt(((face.points - face.points.mean(0)) ** 2).sum(1).mean())  # 81.5 mm
    # cluster means sit inside curved cells (measured p99 0.95 mm with 2.4 mm cells): far
    # below the matching threshold of 0.05 RMS radius (4 mm)
    assert np.percentile(dist, 99) < 0.015 * radius
    # the rim does not shrink: the original boundary stays covered by reduced vertices
    edges = np.sort(np.r_[face.faces[:, :2], face.faces[:, 1:], face.faces[:, ::2]], axis=1)
    key, count = np.unique(edges, axis=0, return_counts=True)
    rim = np.unique(key[count == 1])
    gap = distance_to_shape(face.points[rim], small.points, small.faces)
    assert np.max(gap) < 3.0  # mm; the cell edge here is about 2.3 mm


def test_long_2d_contours_are_resampled_evenly_keeping_a_gap():
    from intrashape.evaluate import contour_gaps
    from intrashape.geometry.sampling import reduce_shape

    contour = read_shape(BUTTERFLIES / "butterfly-2.gif").points  # 3,214 ordered points
    gapped = contour[300:]  # an outline with a lost arc
    reduced = reduce_shape(gapped, None, 800)
    assert reduced.faces is None and abs(len(reduced.points) - 800) <= 5
    steps = np.linalg.norm(np.diff(reduced.points, axis=0), axis=1)
    assert steps.max() < 1.5 * np.median(steps)  # even: no false gaps a random subset opens
    assert contour_gaps(reduced.points).sum() == 1  # the real gap stays empty
    assert np.allclose(reduced.points[0], gapped[0])


def test_group_mean_undoes_the_shrinking_of_parts_that_do_not_coincide(rng):
    # Two copies of an outline turned by +-30 degrees average to cos(30) times the outline:
    # the groupwise template must be the outline itself, not a shrunken one.
    reference = resample_contour(read_shape(BUTTERFLIES / "butterfly-1.gif").points, 200)
    reference = (reference - reference.mean(0)) / 50.0
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    turned = [reference @ np.array([[c, -s], [s, c]]).T, reference @ np.array([[c, s], [-s, c]]).T]
    mean = group_mean(np.stack(turned), reference)
    assert np.allclose(mean, reference, atol=1e-9)
    assert not np.allclose(np.mean(turned, axis=0), reference, atol=0.05)  # the plain mean shrinks
    # zero-mean noise averages out; the result keeps the reference's RMS radius
    noise = rng.normal(scale=0.05, size=reference.shape)
    noisy = np.stack([reference + noise, reference - noise, reference + 0.3 * noise])
    mean = group_mean(noisy, reference)
    radius = np.sqrt(((reference - reference.mean(0)) ** 2).sum(1).mean())
    assert np.isclose(np.sqrt(((mean - mean.mean(0)) ** 2).sum(1).mean()), radius)
    assert np.abs(mean - reference).max() < 0.03
    with pytest.raises(ValueError, match="non-finite"):
        group_mean(np.where(np.arange(200)[None, :, None] == 7, np.nan, noisy), reference)
    with pytest.raises(ValueError, match="at least one sample"):
        group_mean(noisy[:, :100], reference)

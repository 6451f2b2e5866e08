import numpy as np
import pytest

from intrashape.correspond import grow_null_region, match_points, substitute_null_points
from intrashape.damage import select_region
from intrashape.evaluate import densify_surface


def grid_surface(n=30):
    u, v = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    points = np.column_stack([u.ravel(), v.ravel(), 0.2 * np.sin(2 * u.ravel())])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    return points, faces


def test_planted_hole_found_as_null_points(rng):
    """Template points over a cut-away region have no partner within the threshold."""
    template, faces = grid_surface()
    hole = select_region(template, 0.15, rng)
    sample = template[~hole] + rng.normal(scale=0.002, size=((~hole).sum(), 3))
    corr = match_points(template, sample, max_distance=0.1)
    # Points deep in the hole are null, points away from it are observed; the rim is within
    # the threshold of the remaining points, so recall is measured on the hole's interior.
    dist_to_kept = np.min(np.linalg.norm(template[:, None] - template[~hole][None], axis=2), 1)
    interior = dist_to_kept > 0.12
    assert interior.sum() > 10
    assert not corr.observed[interior].any()
    assert corr.observed[~hole].all()
    assert corr.missing_fraction == pytest.approx(1 - corr.observed.mean())


def test_surface_matching_removes_vertex_spacing_from_distances():
    template, faces = grid_surface(60)
    coarse, coarse_faces = grid_surface(12)
    vertices_only = match_points(template, coarse, max_distance=0.04)
    surface = match_points(template, coarse, max_distance=0.04, sample_faces=coarse_faces)
    assert vertices_only.missing_fraction > 0.3
    assert surface.missing_fraction < 0.02
    assert surface.distance.mean() < vertices_only.distance.mean() / 3


def test_bbox_substitution_puts_null_points_on_the_box(rng):
    sample = rng.uniform(-1, 1, size=(400, 3))
    points = np.array([[0.0, 0.0, 3.0], [0.9, 0.1, 0.0], [0.2, 0.2, 0.2]])
    observed = np.array([False, False, True])
    out = substitute_null_points(points, observed, sample, "bbox")
    lo, hi = sample.min(0), sample.max(0)
    assert out[0, 2] == pytest.approx(hi[2]) and out[1, 0] == pytest.approx(hi[0])
    assert np.array_equal(out[2], points[2])
    assert np.array_equal(points[0], [0.0, 0.0, 3.0])  # input not modified
    hull = substitute_null_points(points, observed, sample, "hull")
    assert np.all(hull[:2] <= hi + 1e-9) and np.all(hull[:2] >= lo - 1e-9)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="max_distance"):
        match_points(np.zeros((3, 3)), np.ones((3, 3)), max_distance=0)
    with pytest.raises(ValueError, match="dimension mismatch"):
        match_points(np.zeros((3, 2)), np.ones((3, 3)), max_distance=1)
    with pytest.raises(ValueError, match="unknown substitution"):
        substitute_null_points(np.zeros((3, 3)), np.ones(3, bool), np.ones((3, 3)), "sphere")


def test_densify_surface_covers_triangles():
    points, faces = grid_surface(5)
    dense = densify_surface(points, faces, subdivisions=4)
    assert len(dense) == len(faces) * 15
    assert dense[:, 0].min() == pytest.approx(-1) and dense[:, 0].max() == pytest.approx(1)


def test_rim_band_next_to_a_hole_becomes_null(rng):
    template, _ = grid_surface()
    observed = np.ones(len(template), bool)
    observed[np.linalg.norm(template[:, :2], axis=1) < 0.3] = False
    grown = grow_null_region(template, observed, 0.1)
    ring = np.linalg.norm(template[:, :2], axis=1) >= 0.3
    ring &= np.linalg.norm(template[:, :2], axis=1) < 0.33
    assert not grown[ring].any()
    assert grown[np.linalg.norm(template[:, :2], axis=1) > 0.5].all()
    assert np.array_equal(grow_null_region(template, observed, 0.0), observed)


def test_symmetric_distance_penalises_a_hole(rng):
    from intrashape.evaluate import symmetric_distance

    points, faces = grid_surface(20)
    # exact to the triangles in single precision: 1e-7 of the extent
    assert symmetric_distance(points, faces, points, faces) == pytest.approx(0.0, abs=1e-6)
    hole = np.linalg.norm(points[:, :2], axis=1) < 0.5
    keep = ~hole
    index = np.full(len(points), -1)
    index[keep] = np.arange(keep.sum())
    cut_faces = index[faces[keep[faces].all(axis=1)]]
    holed = symmetric_distance(points[keep], cut_faces, points, faces)
    assert holed > 0.02
    shifted = symmetric_distance(points + [0, 0, 0.01], faces, points, faces)
    assert shifted == pytest.approx(0.01, rel=0.05)


def test_distance_to_a_mesh_is_exact_where_a_dense_sampling_overestimates():
    from intrashape.evaluate import QUERY_POINTS, ShapeDistance, surface_samples

    triangle = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) * 100 + 5000.0
    faces = np.array([[0, 1, 2]])
    above = triangle.mean(axis=0) + [0.0, 0.0, 0.5]  # over the centroid, between samples
    beside = triangle[1] + [3.0, 0.0, 4.0]  # nearest point: a corner, 5 away
    d = ShapeDistance(triangle, faces)(np.array([above, beside]))
    assert d == pytest.approx([0.5, 5.0], abs=1e-3)  # the old 4-step sampling: 11.8 for the first
    # a mesh finer than QUERY_POINTS allows is sampled by fewer steps, its vertices at least
    points, faces = grid_surface(400)
    samples = surface_samples(points, faces)
    assert len(points) <= len(samples) <= QUERY_POINTS

import numpy as np
import pytest
import scipy.sparse as sp

from intrashape.cluster import cluster_restorations, cluster_shapes, enlarge_clusters
from intrashape.geometry.meshes import harmonic_extension
from intrashape.matrix import point_mask, stack, unstack
from intrashape.merge import blend, group_confidence


def test_stack_unstack_round_trip(rng):
    pts = [rng.normal(size=(7, 3)) for _ in range(4)]
    obs = [rng.random(7) > 0.3 for _ in range(4)]
    mat = stack(pts, obs, ["a", "b", "c", "d"])
    assert mat.D.shape == (21, 4) and mat.n_points == 7
    assert np.array_equal(mat.D[:3, 1], pts[1][0])  # point-major: x1, y1, z1 of sample b
    assert np.array_equal(unstack(mat.D, 3)[2], pts[2])
    assert np.array_equal(point_mask(mat.observed, 3)[3], obs[3])
    sub = mat.subset(["d", "a"])
    assert np.array_equal(sub.D[:, 0], mat.D[:, 3])
    with pytest.raises(KeyError, match="'z'"):
        mat.column("z")


def test_stack_rejects_inconsistent_samples(rng):
    with pytest.raises(ValueError, match="sample 'b'"):
        stack([np.zeros((5, 3)), np.zeros((4, 3))], [np.ones(5, bool), np.ones(4, bool)], "ab")
    with pytest.raises(ValueError, match="unique"):
        stack([np.zeros((5, 3))] * 2, [np.ones(5, bool)] * 2, ["a", "a"])


def two_groups(rng, n=(5, 3)):
    a = rng.normal(size=(n[0], 30)) * 0.1
    b = rng.normal(size=(n[1], 30)) * 0.1 + 3.0
    return np.vstack([a, b])


def test_clustering_finds_planted_groups(rng):
    X = two_groups(rng)
    result = cluster_shapes(X, n_clusters=2)
    assert len(set(result.labels[:5])) == 1 and len(set(result.labels[5:])) == 1
    assert result.labels[0] != result.labels[5]
    assert result.linkage[-1, 2] > result.cut_height > result.linkage[-2, 2]
    by_height = cluster_shapes(X, height=result.cut_height)
    assert np.array_equal(by_height.labels, result.labels)


def test_small_cluster_is_enlarged_bottom_up(rng):
    X = two_groups(rng, (6, 2))
    result = cluster_shapes(X, n_clusters=2)
    groups = enlarge_clusters(result.linkage, result.labels, min_size=4)
    small = result.labels[6]
    assert set(groups[small]) >= {6, 7} and len(groups[small]) >= 4
    big = result.labels[0]
    assert np.array_equal(groups[big], np.arange(6))


def test_flagged_samples_join_nearest_cluster_but_stay_out_of_the_hierarchy(rng):
    X = two_groups(rng, (5, 4))
    flagged = np.zeros(len(X), bool)
    flagged[7] = True
    result = cluster_restorations(X, flagged, n_clusters=2, min_size=3)
    assert 7 not in result.members and len(result.clustering.labels) == 8
    assert result.labels[7] == result.labels[6]
    assert all(7 not in g for g in result.groups.values())


def test_group_confidence_flags_what_is_unusual_for_the_point_in_the_group(rng):
    # 200 points x 10 samples; point 0 varies a lot in every sample (individual shape),
    # sample 3 is corrupt at point 5 only, point 7 is missing in sample 2
    E = np.abs(rng.normal(scale=0.01, size=(200, 10)))
    E[0] = np.abs(rng.normal(scale=0.2, size=10))
    E[5, 3] = 0.5
    observed = np.ones((200, 10), bool)
    observed[7, 2] = False
    conf = group_confidence(E, observed)
    assert conf[5, 3] == 1 and conf[7, 2] == 1
    assert np.all(conf[0] < 1)  # large everywhere in the group: not corruption
    others = np.ones_like(conf, bool)
    others[[5, 7], [3, 2]] = False
    assert np.mean(conf[others] == 0) > 0.98
    with pytest.raises(ValueError, match="low < high"):
        group_confidence(E, observed, low=3, high=2)


def test_harmonic_extension_is_linear_on_a_path():
    # a path graph 0-1-2-3-4 with the ends known: the harmonic interpolant is linear
    graph = sp.diags([np.ones(4), np.ones(4)], [1, -1], shape=(5, 5))
    values = np.array([[0.0], [9], [9], [9], [4.0]])
    known = np.array([True, False, False, False, True])
    assert np.allclose(harmonic_extension(values, known, graph).ravel(), [0, 1, 2, 3, 4])


def test_blend_meets_the_measurement_without_a_seam():
    graph = sp.diags([np.ones(9), np.ones(9)], [1, -1], shape=(10, 10))
    measured = np.column_stack([np.arange(10.0), np.ones(10)])
    restored = measured + [0.0, 0.5]  # the group estimate is offset by the individual shape
    confidence = np.zeros(10)
    confidence[4:7] = 1.0
    merged = blend(measured, restored, confidence, graph)
    assert np.allclose(merged, measured)  # the offset is carried into the replaced points
    assert np.allclose(blend(measured, restored, confidence)[4:7], restored[4:7])

import numpy as np
import pytest

from intrashape.compare.distances import dendrogram_order, rms_distance_matrix


@pytest.fixture
def base():
    rng = np.random.default_rng(0)
    return rng.normal(size=(50, 3))


@pytest.mark.parametrize("method", ["gram", "direct"])
def test_translations_give_their_distances(base, method):
    t = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [3, 4, 0]], dtype=float)
    P = base[None] + t[:, None, :]
    D = rms_distance_matrix(P, method=method)
    expected = np.linalg.norm(t[:, None] - t[None], axis=2)
    np.testing.assert_allclose(D, expected, atol=1e-10)


@pytest.mark.parametrize("method", ["gram", "direct"])
def test_local_displacement_scales_with_sqrt_fraction(base, method):
    P = np.stack([base, base.copy()])
    P[1, :8, 0] += 0.5  # 8 of 50 points moved by 0.5
    D = rms_distance_matrix(P, method=method)
    assert D[0, 1] == pytest.approx(0.5 * np.sqrt(8 / 50), rel=1e-10)


@pytest.mark.parametrize("method", ["gram", "direct"])
def test_weights_remove_untrusted_points(base, method):
    P = np.stack([base, base.copy(), base.copy()])
    P[1, :8] += 10.0
    w = np.ones(50)
    w[:8] = 0.0
    D = rms_distance_matrix(P, weights=w, method=method)
    np.testing.assert_allclose(D, 0.0, atol=1e-9)
    # half weight on the moved points: weighted mean of the squared distances
    w[:8] = 0.5
    P2 = np.stack([base, base.copy()])
    P2[1, :8, 0] += 1.0
    D = rms_distance_matrix(P2, weights=w, method=method)
    expected = np.sqrt(8 * 0.25 * 1.0 / (8 * 0.25 + 42))
    assert D[0, 1] == pytest.approx(expected, rel=1e-10)


def test_per_sample_weights_and_no_overlap_gives_nan(base):
    P = np.stack([base, base + 1.0, base + 2.0])
    W = np.ones((3, 50))
    W[0, 25:] = 0
    W[1, :25] = 0
    D = rms_distance_matrix(P, weights=W)
    assert np.isnan(D[0, 1]) and np.isnan(D[1, 0])
    assert D[0, 2] == pytest.approx(2.0 * np.sqrt(3), rel=1e-10)
    Dd = rms_distance_matrix(P, weights=W, method="direct")
    np.testing.assert_allclose(Dd, D, equal_nan=True, rtol=1e-10)


def test_gram_and_direct_agree_on_random_shapes():
    rng = np.random.default_rng(1)
    P = rng.normal(size=(7, 40, 2)) + 100.0  # far from the origin: cancellation check
    W = rng.random((7, 40))
    for w in (None, W):
        np.testing.assert_allclose(
            rms_distance_matrix(P, w), rms_distance_matrix(P, w, method="direct"), rtol=1e-9
        )


def test_distance_matrix_validation(base):
    with pytest.raises(ValueError, match="n_samples, n_points, dim"):
        rms_distance_matrix(base)
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        rms_distance_matrix(np.stack([base, base]), weights=np.full(50, 2.0))
    with pytest.raises(ValueError, match="weights must be"):
        rms_distance_matrix(np.stack([base, base]), weights=np.ones(49))
    with pytest.raises(ValueError, match="method"):
        rms_distance_matrix(np.stack([base, base]), method="fast")


def test_dendrogram_order_groups_clusters(base):
    rng = np.random.default_rng(2)
    offs = np.r_[np.zeros(5), np.full(4, 5.0), np.full(3, 20.0)]
    perm = rng.permutation(12)
    P = base[None] + offs[perm][:, None, None] + 0.01 * rng.normal(size=(12, 50, 3))
    D = rms_distance_matrix(P)
    res = dendrogram_order(D)
    groups = offs[perm][res.order]
    # each group is contiguous in the leaf order
    assert np.sum(groups[1:] != groups[:-1]) == 2
    np.testing.assert_allclose(res.reordered, D[np.ix_(res.order, res.order)])
    with pytest.raises(ValueError, match="symmetric"):
        dendrogram_order(D + np.triu(np.ones_like(D), 1))


def test_common_frame_undoes_known_similarities():
    from conftest import random_rotation

    from intrashape.compare.distances import common_frame

    rng = np.random.default_rng(3)
    base = rng.normal(size=(50, 3))
    base -= base.mean(axis=0)
    base /= np.sqrt(np.mean(np.sum(base**2, axis=1)))
    bump = np.zeros_like(base)
    bump[:5, 0] = 0.1
    shapes = [base, base + bump]
    moved = np.stack(
        [3.0 * s @ random_rotation(rng).T + rng.normal(size=3) for s in shapes for _ in range(2)]
    )
    to_template = common_frame(moved, reference=base)
    np.testing.assert_allclose(to_template.P[0], base, atol=1e-10)
    np.testing.assert_allclose(to_template.scales, 1 / 3, rtol=1e-2)
    D = rms_distance_matrix(to_template.P)
    assert D[0, 1] == pytest.approx(0, abs=1e-8)  # a distance from squared norms: ~sqrt(eps)
    # 5 of 50 points moved by 0.1; the fit absorbs a little of it
    assert 0.85 * 0.1 * np.sqrt(5 / 50) < D[0, 2] <= 0.1 * np.sqrt(5 / 50)
    gpa = common_frame(moved)
    assert gpa.n_iter >= 1
    np.testing.assert_allclose(rms_distance_matrix(gpa.P)[0, 1], 0, atol=1e-8)
    with pytest.raises(ValueError, match="reference has shape"):
        common_frame(moved, reference=base[:10])


def test_common_frame_aligns_a_mirrored_copy():
    """A 2D outline matched across a reflection comes back mirrored: distance 0, not its mirror
    image's distance."""
    from intrashape.compare.distances import common_frame

    rng = np.random.default_rng(4)
    t = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    base = np.column_stack([np.cos(t) + 0.3 * np.cos(2 * t), np.sin(t) + 0.2 * np.sin(3 * t)])
    base -= base.mean(axis=0)
    base /= np.sqrt(np.mean(np.sum(base**2, axis=1)))
    mirrored = base * [-1.0, 1.0] * 2.0 + rng.normal(size=2)
    frame = common_frame(np.stack([base, mirrored]), reference=base)
    np.testing.assert_allclose(frame.P[1], base, atol=1e-10)
    assert rms_distance_matrix(frame.P)[0, 1] == pytest.approx(0, abs=1e-10)

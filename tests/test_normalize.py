import numpy as np
import pytest
from conftest import random_rotation

from intrashape.normalize import Similarity, normalize_points, rms_radius


def test_normalize_gives_unit_rms_and_zero_centroid(rng):
    points = rng.normal(size=(500, 3)) * [3.0, 1.0, 0.5] + [10.0, -4.0, 2.0]
    norm = normalize_points(points)
    assert np.allclose(norm.points.mean(axis=0), 0.0, atol=1e-12)
    assert rms_radius(norm.points) == pytest.approx(1.0)
    assert norm.rms_radius == pytest.approx(rms_radius(points))
    back = norm.transform.inverse().apply(norm.points)
    assert np.allclose(back, points)


def test_manual_scale_override(rng):
    points = rng.normal(size=(100, 2))
    norm = normalize_points(points, scale=2.0 * rms_radius(points))
    assert rms_radius(norm.points) == pytest.approx(0.5)


def test_similarity_compose_inverse_and_matrix_round_trip(rng):
    a = Similarity(random_rotation(rng), 1.7, rng.normal(size=3))
    b = Similarity(random_rotation(rng), 0.4, rng.normal(size=3))
    x = rng.normal(size=(20, 3))
    assert np.allclose(a.compose(b).apply(x), a.apply(b.apply(x)))
    assert np.allclose(a.inverse().apply(a.apply(x)), x)
    c = Similarity.from_matrix(a.as_matrix())
    assert np.allclose(c.rotation, a.rotation) and c.scale == pytest.approx(a.scale)


@pytest.mark.parametrize(
    "points, match",
    [
        (np.zeros((5, 3)), "scale must be positive"),
        (np.array([[0.0, np.nan, 1.0]] * 4), "NaN or infinite"),
        (np.zeros((0, 3)), "non-empty"),
    ],
)
def test_bad_points_raise(points, match):
    with pytest.raises(ValueError, match=match):
        normalize_points(points)

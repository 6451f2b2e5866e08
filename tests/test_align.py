import numpy as np
import pytest
from conftest import FACES, random_rotation

from intrashape.align import align_rigid, fit_similarity
from intrashape.io import read_shape
from intrashape.normalize import Similarity, normalize_points


@pytest.fixture(scope="module")
def face():
    return normalize_points(read_shape(FACES / "f18.ply").points).points


def rotation_angle(r):
    return np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))


def test_fit_similarity_recovers_known_transform(rng):
    truth = Similarity(random_rotation(rng), 1.3, rng.normal(size=3))
    x = rng.normal(size=(50, 3))
    est = fit_similarity(x, truth.apply(x), estimate_scale=True)
    assert np.allclose(est.rotation, truth.rotation) and est.scale == pytest.approx(1.3)
    assert np.allclose(est.translation, truth.translation)


def test_known_rigid_motion_recovered_from_arbitrary_pose(face, rng):
    """A face in an arbitrary orientation aligns back: multi-start ICP (Sec. 3.2.1)."""
    for _ in range(3):
        motion = Similarity(random_rotation(rng), 1.0, rng.normal(size=3) * 0.2)
        moved = motion.apply(face[rng.permutation(len(face))])
        result = align_rigid(moved, face, seed=0)
        assert result
        composed = result.transform.compose(motion)
        assert rotation_angle(composed.rotation) < 0.5
        assert np.linalg.norm(composed.translation) < 1e-2


def test_partial_sample_with_scale_bias_aligns(face, rng):
    """A sample missing 15% of its surface, renormalised, still aligns with scale estimation."""
    centre = face[rng.integers(len(face))]
    keep = np.linalg.norm(face - centre, axis=1) > np.quantile(
        np.linalg.norm(face - centre, axis=1), 0.15
    )
    part = normalize_points(face[keep])
    motion = Similarity(random_rotation(rng), 1.0, np.zeros(3))
    result = align_rigid(motion.apply(part.points), face, estimate_scale=True, seed=1)
    truth = part.transform.inverse()  # normalised part -> face frame
    recovered = result.transform.compose(motion)
    x = part.points
    assert np.abs(recovered.apply(x) - truth.apply(x)).max() < 0.02


def test_alignment_rejects_bad_input(face):
    with pytest.raises(ValueError, match="dimension mismatch"):
        align_rigid(face[:, :2], face)
    with pytest.raises(ValueError, match="NaN or infinite"):
        align_rigid(np.full((10, 3), np.nan), face)
    with pytest.raises(ValueError, match="trim"):
        align_rigid(face, face, trim=0)


def test_reflection_symmetry_plane_of_a_mirror_symmetric_shape(rng):
    from intrashape.align import reflection_symmetry

    half = rng.normal(size=(400, 3)) * [1.0, 0.6, 0.3]
    half[:, 0] = np.abs(half[:, 0]) + 0.05
    shape = np.vstack([half, half * [-1, 1, 1]])  # symmetric about x = 0
    motion = Similarity(random_rotation(rng), 1.0, np.array([0.3, -0.2, 0.5]))
    plane = reflection_symmetry(motion.apply(shape))
    truth_normal = motion.rotation @ np.array([1.0, 0.0, 0.0])
    assert abs(abs(plane.normal @ truth_normal) - 1) < 1e-3
    moved = motion.apply(shape)
    assert np.allclose(np.sort(plane.reflect(moved), 0), np.sort(moved, 0), atol=0.05)


def test_symmetry_assisted_alignment_of_a_face(face, rng):
    motion = Similarity(random_rotation(rng), 1.0, rng.normal(size=3) * 0.1)
    moved = motion.apply(face)
    result = align_rigid(moved, face, symmetry=True, seed=0)
    assert result and result.n_starts > 29
    composed = result.transform.compose(motion)
    assert rotation_angle(composed.rotation) < 0.5


def test_face_symmetry_plane_is_the_sagittal_plane(face):
    from intrashape.align import reflection_symmetry

    plane = reflection_symmetry(face)
    # The composites are in a frontal pose: x runs left-right, so the plane is x = const.
    assert abs(plane.normal[0]) > np.cos(np.radians(2))
    assert plane.rms < 0.05

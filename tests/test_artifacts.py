"""Tests of intrashape.artifacts: typed records round-trip, None stays None, stale files fail."""

import numpy as np
import pytest

from intrashape.artifacts import (
    SCHEMA_VERSION,
    ArtifactError,
    MatchRecord,
    NormalizedShape,
    TemplateRecord,
)
from intrashape.io import save_npz


def normalized(faces=None):
    return NormalizedShape(
        points=np.eye(4, 3),
        faces=faces,
        to_normalized=np.eye(4),
        rms_radius=2.5,
        kind="mesh" if faces is not None else "pointcloud",
        source="x.ply",
    )


def test_round_trip_keeps_values_dtypes_and_none(tmp_path):
    rec = normalized(np.array([[0, 1, 2], [1, 2, 3]]))
    rec.save(tmp_path / "n.npz")
    back = NormalizedShape.load(tmp_path / "n.npz")
    np.testing.assert_array_equal(back.points, rec.points)
    assert back.faces.dtype == np.int64 and back.rms_radius == 2.5 and back.kind == "mesh"
    assert back.image_shape is None  # absent, not an empty array
    stored = np.load(tmp_path / "n.npz", allow_pickle=False)
    assert "image_shape" not in stored.files and int(stored["schema_version"]) == SCHEMA_VERSION
    cloud = normalized()
    cloud.save(tmp_path / "c.npz")
    assert NormalizedShape.load(tmp_path / "c.npz").faces is None


def test_stale_or_foreign_files_are_refused_with_a_clear_message(tmp_path):
    old = tmp_path / "old.npz"
    save_npz(old, points=np.eye(3), faces=np.zeros((0, 3), dtype=np.int64))
    with pytest.raises(
        ArtifactError,
        match=r"older intrashape \(schema 1, expected \d+\); delete results/ or rerun with "
        "--forceall",
    ):
        NormalizedShape.load(old)
    normalized().save(tmp_path / "n.npz")
    with pytest.raises(ArtifactError, match="holds a NormalizedShape, not a TemplateRecord"):
        TemplateRecord.load(tmp_path / "n.npz")


def test_declared_dtypes_and_required_fields_are_enforced(tmp_path):
    with pytest.raises(ArtifactError, match="faces must be a 2-axis array"):
        normalized(np.array([0, 1, 2])).save(tmp_path / "bad.npz")
    rec = MatchRecord(
        deform_converged=True,
        deform_message="ok",
        low_points=np.zeros((3, 2)),
        low_observed=np.ones(3, bool),
        low_distance=np.zeros(3),
        high_points=None,
        high_observed=np.ones(3, bool),
        high_distance=np.zeros(3),
        to_template=np.eye(3),
    )
    with pytest.raises(ArtifactError, match="high_points is required"):
        rec.save(tmp_path / "m.npz")

"""Hardening (issue 13): bad inputs caught early and clearly, faults survived, nothing silent.

Each test is one case of the issue, on real files read by the real readers where a file is
involved; they run in a few seconds together.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import FACES
from intrashape.geometry.meshes import cluster_vertices, nonmanifold_edges, remesh_uniform
from intrashape.io import read_shape
from intrashape.rpca import masked_rpca


def planted(m=60, n=8, seed=0):
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(m, 2)) @ rng.normal(size=(2, n))
    mask = rng.random((m, n)) > 0.2
    return D, mask


# ---------------------------------------------------------------- 1. large scans as template


@pytest.fixture(scope="module")
def clustered_scan():
    """A noisy, vertex-clustered face: edges of more than two triangles, as a large scan gets."""
    import trimesh

    face = read_shape(FACES / "f26.ply")
    points, faces = trimesh.remesh.subdivide(face.points, face.faces)
    points = (points - points.mean(axis=0)) / np.sqrt(np.mean(np.sum(points**2, axis=1)))
    points = points + 0.01 * np.random.default_rng(0).normal(size=points.shape)
    reduced = cluster_vertices(points, np.asarray(faces), 5000)
    assert nonmanifold_edges(reduced.faces) > 100
    return reduced


@pytest.mark.parametrize("n_points", [400, 1000])
def test_remesh_of_a_clustered_scan_gives_the_configured_size(clustered_scan, n_points):
    out = remesh_uniform(clustered_scan.points, clustered_scan.faces, n_points)
    assert abs(len(out.points) - n_points) <= 0.05 * n_points
    assert nonmanifold_edges(out.faces) == 0


# ---------------------------------------------------------------- 5. masked_rpca


def test_rpca_column_without_observed_entries_is_an_error():
    D, mask = planted()
    mask[:, 3] = False
    with pytest.raises(ValueError, match=r"column\(s\) \[3\] of D have no observed entries"):
        masked_rpca(D, mask)


def test_rpca_honours_a_masked_arrays_mask():
    D, mask = planted()
    corrupted = D.copy()
    corrupted[~mask] = 1e6  # garbage where masked: must not matter
    res = masked_rpca(np.ma.MaskedArray(corrupted, mask=~mask))
    ref = masked_rpca(D, mask)
    assert res.converged
    np.testing.assert_allclose(res.A, ref.A, atol=1e-10)


@pytest.mark.parametrize("scale", [1e300, 1e-300, 3.0e-200, 7.0e150])
def test_rpca_extreme_scales_give_the_scaled_answer(scale):
    D, mask = planted()
    ref = masked_rpca(D, mask)
    res = masked_rpca(D * scale, mask)
    assert res.converged and res.iterations == ref.iterations
    np.testing.assert_allclose(res.A / scale, ref.A, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad", [{"c": "1"}, {"lam": "0.1"}, {"tol": "1e-7"}])
def test_rpca_refuses_strings_for_numbers(bad):
    D, mask = planted()
    with pytest.raises(TypeError, match="must be a real number, got '"):
        masked_rpca(D, mask, **bad)

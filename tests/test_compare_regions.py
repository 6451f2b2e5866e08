import numpy as np
import pytest

from intrashape.compare.planted import planted_bulge
from intrashape.compare.regions import (
    binarise,
    detect_regions,
    displacement_matrix,
    filter_displacements,
    match_regions,
    point_scores,
)
from intrashape.compare.spatial import contiguity, cycle_graph


@pytest.fixture(scope="module")
def circle():
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    return np.c_[np.cos(t), 0.6 * np.sin(t)]


@pytest.fixture(scope="module")
def bulge(circle):
    return planted_bulge(circle, n_samples=40, bulges=((10, 0.3, 0.04, 0.15),), seed=0)


def test_displacement_matrix_known_offsets(circle):
    off = np.zeros((4, 300, 2))
    off[1, :10, 0] = 0.4  # sample 1 moves 10 points by 0.4
    P = circle[None] + off
    D = displacement_matrix(P, reference="median")
    np.testing.assert_allclose(D[1, :10], 0.4)
    np.testing.assert_allclose(np.delete(D, 1, axis=0), 0.0, atol=1e-15)
    Dm = displacement_matrix(P)  # mean: the others are off by 0.1, sample 1 by 0.3
    np.testing.assert_allclose(Dm[1, :10], 0.3)
    np.testing.assert_allclose(Dm[0, :10], 0.1)
    with pytest.raises(ValueError, match="reference"):
        displacement_matrix(P, reference="mode")


def test_rpca_parts_add_up_and_none_is_identity(bulge):
    D = displacement_matrix(bulge.P)
    f = filter_displacements(D, part="A")
    np.testing.assert_allclose(f.A + f.E, D, atol=1e-5 * np.abs(D).max())
    assert f.rank < min(D.shape)
    assert filter_displacements(D, part="none").X is D or np.array_equal(
        filter_displacements(D, part="none").X, D
    )
    with pytest.raises(ValueError, match="part"):
        filter_displacements(D, part="B")


def test_filter_uses_the_package_rpca_with_samples_as_columns(bulge):
    from intrashape.rpca import masked_rpca

    D = displacement_matrix(bulge.P)
    f = filter_displacements(D, part="E", c=0.5)
    ref = masked_rpca(D.T, None, c=0.5)
    np.testing.assert_allclose(f.X, ref.E.T)
    assert f.rank == ref.rank


@pytest.mark.parametrize("method", ["otsu", "robust_z", "gmm"])
def test_binarise_separates_a_planted_block(method):
    rng = np.random.default_rng(0)
    X = rng.normal(0.02, 0.005, size=(40, 200)).clip(0)
    X[:8, 50:80] += 0.2
    B = binarise(X, method=method).B
    truth = np.zeros_like(B)
    truth[:8, 50:80] = True
    assert np.mean(B == truth) > 0.995
    with pytest.raises(ValueError, match="constant"):
        binarise(np.ones((3, 3)), method=method)


def test_point_scores_with_dont_care_zone():
    truth = np.zeros(10, bool)
    truth[3:6] = True
    ignore = np.zeros(10, bool)
    ignore[2:7] = True
    found = np.zeros(10, bool)
    found[2:6] = True  # one found point in the don't-care band
    assert point_scores(found, truth)["precision"] == pytest.approx(0.75)
    s = point_scores(found, truth, ignore=ignore)
    assert s["precision"] == 1.0 and s["recall"] == 1.0
    assert point_scores(np.zeros(10, bool), truth)["f1"] == 0.0


@pytest.mark.parametrize("spatial", [None, "potts"])
def test_planted_bulge_region_recovered(bulge, spatial):
    W = cycle_graph(300)
    res = detect_regions(
        bulge.P,
        reference="median",
        part="none",
        threshold="robust_z",
        graph=W if spatial else None,
        spatial=spatial,
    )
    sc = match_regions(res, bulge.region, bulge.members, ignore=bulge.support)
    pr = sc["per_region"][0]
    assert pr["points"]["recall"] >= 0.8 and pr["points"]["precision"] >= 0.9
    assert pr["samples"]["recall"] >= 0.9 and pr["samples"]["precision"] >= 0.9
    assert sc["union"]["precision"] >= 0.9
    pts, smp = res.tables(sample_ids=[f"s{i}" for i in range(40)])
    assert sorted(p for t, p in pts if t == 0) == sorted(res.regions[0].points.tolist())
    assert {s for t, s in smp if t == 0} == {f"s{i}" for i in res.regions[0].samples}


def test_two_planted_regions_with_spatial_constraint(circle):
    pb = planted_bulge(
        circle, n_samples=40, bulges=((10, 0.3, 0.04, 0.15), (8, 0.75, 0.03, 0.12)), seed=1
    )
    W = cycle_graph(300)
    res = detect_regions(
        pb.P,
        reference="median",
        part="none",
        threshold="robust_z",
        graph=W,
        spatial="potts+components",
        min_component_size=4,
    )
    sc = match_regions(res, pb.region, pb.members, ignore=pb.support)
    for pr in sc["per_region"]:
        assert pr["points"]["f1"] >= 0.8
        assert pr["samples"]["f1"] >= 0.8
    for r in res.regions:
        lab = np.zeros(300, int)
        lab[r.points] = 1
        assert contiguity(lab, W)["per_group"][1] == 1.0


def test_no_region_in_pure_noise(circle):
    pb = planted_bulge(circle, n_samples=30, bulges=((0, 0.3, 0.04, 0.0),), seed=2)
    res = detect_regions(pb.P, reference="median", part="none", threshold="robust_z")
    # a few samples may still share a chance deviation, but not over a large region
    assert sum(r.points.size for r in res.regions) < 15

"""Group ("tower") analysis (Sec. 4.2.2) on the planted towers of data/towers.

The towers are homologous meshes (vertex k is the same point on every face), so the truth of a
cut region is the face's own vertices, and the known answer of the clustering is each tower's
base face (``truth.tsv``).
"""

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT
from sklearn.metrics import adjusted_rand_score

from intrashape.groups import (
    cluster_groups,
    group_index,
    nearest_neighbour_outliers,
    representatives,
    restoration_pools,
    spread_test,
)
from intrashape.io import read_shape
from intrashape.restore import restore_group
from intrashape.sheet import SampleSheet, SheetError

TOWERS = ROOT / "data" / "towers"


@pytest.fixture(scope="module")
def towers():
    sheet = pd.read_csv(TOWERS / "samples.tsv", sep="\t")
    truth = pd.read_csv(TOWERS / "truth.tsv", sep="\t").set_index("group")
    points = np.array([read_shape(TOWERS / p).points for p in sheet["path"]])[:, ::2]
    return points, sheet["group"].tolist(), truth


def test_planted_groups_are_recovered(towers):
    points, groups, truth = towers
    names, _ = group_index(groups)
    found = cluster_groups(representatives(points, groups), n_clusters=3)
    inlier = ~found.outlier
    bases = truth.loc[names, "base"].to_numpy()
    assert adjusted_rand_score(bases[inlier], found.labels[inlier]) == 1.0
    assert set(found.labels[inlier]) == {1, 2, 3}
    # RMS distances in mm: towers of one base are closer than the bases are to each other
    assert found.cut_height > 0 and found.distances.max() < 10


def test_planted_outlier_group_is_flagged_and_no_other(towers):
    points, groups, truth = towers
    names, _ = group_index(groups)
    found = cluster_groups(representatives(points, groups), n_clusters=3)
    assert [n for n, o in zip(names, found.outlier, strict=True) if o] == ["T9"]
    assert truth.loc["T9", "outlier"]
    assert found.labels[names.index("T9")] == 0
    # the outlier's nearest tower is much farther than any other tower's nearest
    assert found.nearest[names.index("T9")] > 2 * np.delete(found.nearest, names.index("T9")).max()
    # without the planted outlier no tower is one
    keep = [i for i, g in enumerate(groups) if g != "T9"]
    rest = cluster_groups(representatives(points[keep], [groups[i] for i in keep]), n_clusters=3)
    assert not rest.outlier.any()


def test_nearest_neighbour_outliers_need_five_items_and_a_spread():
    points = np.array([0.0, 1.0, 10.0])  # 3 items: the MAD of (1, 1, 9) is 0
    D = np.abs(points[:, None] - points[None])
    out = nearest_neighbour_outliers(D)
    assert not out.outlier.any() and out.threshold == np.inf
    np.testing.assert_allclose(out.nearest, [1, 1, 9])
    points = np.array([0.0, 1.0, 2.2, 3.5, 4.6, 30.0])  # nearest: 1, 1, 1.2, 1.1, 1.1, 25.4
    D = np.abs(points[:, None] - points[None])
    assert nearest_neighbour_outliers(D).outlier.tolist() == [False] * 5 + [True]


def _damage(points, seed, share=0.15):
    """Cut a connected patch (nearest vertices of a random vertex) from one face per tower."""
    rng = np.random.default_rng(seed)
    n, M, _ = points.shape
    observed = np.ones((n, M), bool)
    damaged = list(range(0, n, 4))
    for i in damaged:
        d = np.linalg.norm(points[i] - points[i, rng.integers(M)], axis=1)
        observed[i, np.argsort(d)[: int(share * M)]] = False
    D = points.reshape(n, -1).T.copy()
    Omega = np.repeat(observed.T, 3, axis=0)
    return np.where(Omega, D, 0.0), Omega, observed, damaged


def _hole_error(A, points, observed, damaged):
    shapes = A.T.reshape(points.shape)
    return np.mean(
        [
            np.linalg.norm(shapes[i][~observed[i]] - points[i][~observed[i]], axis=1).mean()
            for i in damaged
        ]
    )


def test_within_group_restoration_beats_the_whole_set_when_rank_limited(towers):
    points, groups, _ = towers
    D, Omega, observed, damaged = _damage(points, seed=0)
    names, index = group_index(groups)
    whole = restore_group(D, Omega, c=1.0).A
    pools = restoration_pools(whole, groups, dim=3, min_pool=12)
    assert all(
        len(p) >= 12 and p[:4] == np.flatnonzero(index == names.index(g)).tolist()
        for g, p in pools.items()
    )
    within = np.empty_like(D)
    for g, pool in pools.items():
        own = np.flatnonzero(index == names.index(g))
        w = np.where(np.isin(pool, own), 4.0, 1.0)
        within[:, own] = restore_group(D[:, pool], Omega[:, pool], weights=w, c=1.0).A[:, :4]
    e_whole = _hole_error(whole, points, observed, damaged)
    e_within = _hole_error(within, points, observed, damaged)
    before = _hole_error(D, points, observed, damaged)  # the holes at 0: the input's error
    # measured: 0.430 mm from the whole set, 0.343 mm within groups (holes: 15 % of a face);
    # at c >= 2 both reach about 0.17 mm and within groups is no better (README, towers demo)
    assert e_within < 0.85 * e_whole < 0.01 * before
    assert e_within < 0.4  # mm


def test_unit_weights_change_nothing_and_bad_weights_are_refused(towers):
    points, groups, _ = towers
    D, Omega, *_ = _damage(points[:8], seed=1)
    plain = restore_group(D, Omega, c=1.0)
    weighted = restore_group(D, Omega, weights=np.ones(8), c=1.0)
    np.testing.assert_allclose(weighted.A, plain.A)
    heavier = restore_group(D, Omega, weights=np.r_[4.0, np.ones(7)], c=1.0)
    assert not np.allclose(heavier.A, plain.A)  # the weight is used
    with pytest.raises(ValueError, match="positive"):
        restore_group(D, Omega, weights=np.r_[0.0, np.ones(7)])


def test_pools_borrow_the_nearest_groups_and_skip_groups_of_one():
    rng = np.random.default_rng(3)
    base = rng.normal(size=(30, 3))
    offsets = {"a": 0.0, "b": 0.1, "c": 5.0, "solo": -9.0}
    groups = ["a"] * 3 + ["b"] * 3 + ["c"] * 3 + ["solo"]
    shapes = np.array([base + offsets[g] + 0.01 * rng.normal(size=base.shape) for g in groups])
    first = shapes.reshape(len(groups), -1).T
    pools = restoration_pools(first, groups, dim=3, min_pool=5)
    assert set(pools) == {"a", "b", "c"}  # a group of one keeps its shape
    assert pools["a"] == [0, 1, 2, 3, 4, 5]  # its own, then the nearest group b
    assert pools["c"][:3] == [6, 7, 8] and pools["c"][3:] == [3, 4, 5]  # b is nearer c than a
    with pytest.raises(ValueError, match="usable"):
        restoration_pools(first, groups, dim=3, min_pool=11)


def test_spread_test_finds_planted_groups_and_not_shuffled_ones(towers):
    points, groups, _ = towers
    flat = points.reshape(len(points), -1)
    dist = np.sqrt(((flat[:, None] - flat[None]) ** 2).sum(-1) / points.shape[1])
    planted = spread_test(dist, groups, n_permutations=499, seed=0)
    assert planted.within < 0.2 * planted.between and planted.p_value == 1 / 500
    assert planted.n_within == 9 * 6
    shuffled = np.random.default_rng(5).permutation(groups)
    null = spread_test(dist, shuffled, n_permutations=499, seed=0)
    assert null.p_value > 0.05 and 0.8 < null.ratio < 1.2
    again = spread_test(dist, shuffled, n_permutations=499, seed=0)
    assert again.p_value == null.p_value  # seeded


def test_sheet_groups_and_positions(tmp_path):
    (tmp_path / "a.ply").write_bytes((TOWERS / "T1N.ply").read_bytes())
    rows = "".join(
        f"s{k}\ta.ply\t{g}\t{x}\t1\n"
        for k, (g, x) in enumerate([("A", 0), ("A", 0), ("B", 2), ("", 3)])
    )
    (tmp_path / "s.tsv").write_text("sample\tpath\tgroup\tx\ty\n" + rows)
    sheet = SampleSheet.from_tsv(tmp_path / "s.tsv", schema=ROOT / "schemas/samples.schema.yaml")
    assert sheet.has_groups
    assert sheet.groups() == {"s0": "A", "s1": "A", "s2": "B", "s3": "s3"}
    assert sheet.group_positions() == {"A": (0.0, 1.0), "B": (2.0, 1.0), "s3": (3.0, 1.0)}
    (tmp_path / "s.tsv").write_text(
        "sample\tpath\tgroup\tx\ty\n" + rows.replace("s1\ta.ply\tA\t0", "s1\ta.ply\tA\t7")
    )
    sheet = SampleSheet.from_tsv(tmp_path / "s.tsv", schema=ROOT / "schemas/samples.schema.yaml")
    with pytest.raises(SheetError, match="group A"):
        sheet.group_positions()

import numpy as np
import pytest
import scipy.sparse as sp
from sklearn.metrics import adjusted_rand_score as ari

from intrashape.compare.coclustering import CrossAssociations, block_code_cost, log_star, total_cost
from intrashape.compare.planted import planted_blocks
from intrashape.compare.spatial import contiguity, cycle_graph

# 3 x 4 blocks; every pair of row (column) groups differs by >= 0.4 in some block
DENS = np.array([[0.9, 0.1, 0.5, 0.1], [0.1, 0.9, 0.1, 0.5], [0.5, 0.1, 0.9, 0.9]])
ROWS, COLS = [30, 50, 40], [60, 40, 80, 70]


def test_code_length_known_values():
    assert block_code_cost(0, 10) == 0.0
    assert block_code_cost(10, 10) == 0.0
    assert block_code_cost(5, 10) == pytest.approx(10.0)  # 10 cells at 1 bit
    assert block_code_cost(1, 4) == pytest.approx(np.log2(4) + 3 * np.log2(4 / 3))
    assert log_star(1) == pytest.approx(np.log2(2.865064))
    assert log_star(16) == pytest.approx(np.log2(2.865064) + 4 + 2 + 1)


def test_total_cost_single_block_is_entropy_plus_model():
    B = np.zeros((4, 4), dtype=bool)
    B[0, :2] = True  # 2 ones in 16 cells
    c = total_cost(B, np.zeros(4, int), np.zeros(4, int), membership_cost=False)
    assert c.code == pytest.approx(block_code_cost(2, 16))
    # log* 1 twice; no group-size bits for one group; ceil(log2 17) = 5 bits for the count
    assert c.description == pytest.approx(2 * log_star(1) + 5)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("noise", [0.0, 0.03])
def test_planted_blocks_recovered_exactly(seed, noise):
    pb = planted_blocks(ROWS, COLS, DENS, noise=noise, seed=seed)
    est = CrossAssociations(random_state=0).fit(pb.B)
    assert (est.n_row_clusters_, est.n_column_clusters_) == (3, 4)
    assert ari(pb.row_labels, est.row_labels_) == 1.0
    assert ari(pb.column_labels, est.column_labels_) == 1.0


def test_cost_history_non_increasing_and_consistent():
    pb = planted_blocks(ROWS, COLS, DENS, noise=0.1, seed=3)
    for kw in ({}, {"split": "max", "merge": False, "membership_cost": False}):
        est = CrossAssociations(random_state=0, **kw).fit(pb.B)
        h = est.cost_history_
        assert h.size == est.n_clusters_history_.shape[0] >= 2
        assert np.all(np.diff(h) < 0)
        recomputed = total_cost(
            pb.B, est.row_labels_, est.column_labels_, membership_cost=est.membership_cost
        )
        assert h[-1] == pytest.approx(recomputed.total)
        assert est.cost_.total == pytest.approx(recomputed.total)
        assert est.n_clusters_history_[0].tolist() == [1, 1]


def test_default_search_reaches_the_planted_optimum():
    # the published search (split="max", no merge, KDD cost) stops at a worse cost here
    pb = planted_blocks(ROWS, COLS, DENS, noise=0.1, seed=4)
    truth = total_cost(pb.B, pb.row_labels, pb.column_labels, membership_cost=True).total
    est = CrossAssociations(random_state=0).fit(pb.B)
    assert est.cost_.total <= truth + 1e-6


def test_degrades_gracefully_with_noise():
    aris = []
    for noise in (0.0, 0.1, 0.2, 0.35):
        pb = planted_blocks(ROWS, COLS, DENS, noise=noise, seed=5)
        est = CrossAssociations(random_state=0).fit(pb.B)
        aris.append(
            min(ari(pb.row_labels, est.row_labels_), ari(pb.column_labels, est.column_labels_))
        )
    assert aris[0] == 1.0 and aris[1] > 0.9
    assert aris[3] < aris[1]


def test_homogeneous_matrix_stays_one_block():
    rng = np.random.default_rng(0)
    B = rng.random((60, 80)) < 0.3
    est = CrossAssociations(random_state=0).fit(B)
    assert (est.n_row_clusters_, est.n_column_clusters_) == (1, 1)


def test_sparse_input_and_labels_are_permutation_equivariant():
    pb = planted_blocks(ROWS, COLS, DENS, noise=0.02, seed=6)
    a = CrossAssociations(random_state=0).fit(pb.B)
    b = CrossAssociations(random_state=0).fit(sp.csr_matrix(pb.B))
    assert ari(a.row_labels_, b.row_labels_) == 1.0
    assert ari(a.column_labels_, b.column_labels_) == 1.0
    Bp, ro, co = a.reordered(pb.B)
    assert np.all(np.diff(a.row_labels_[ro]) >= 0) and np.all(np.diff(a.column_labels_[co]) >= 0)
    np.testing.assert_allclose(
        a.block_density_[a.row_labels_][:, a.column_labels_].mean(), pb.B.mean(), rtol=1e-12
    )


def test_input_validation():
    with pytest.raises(ValueError, match="binary"):
        CrossAssociations().fit(np.array([[0, 2], [1, 0]]))
    with pytest.raises(ValueError, match="2-D"):
        CrossAssociations().fit(np.zeros(5))
    with pytest.raises(ValueError, match="at least 2 rows"):
        CrossAssociations().fit(np.zeros((1, 5)))
    with pytest.raises(ValueError, match="needs a column graph"):
        CrossAssociations(spatial="potts").fit(np.eye(4))
    with pytest.raises(ValueError, match="shape"):
        CrossAssociations(spatial="potts").fit(np.eye(4), graph=cycle_graph(5))
    with pytest.raises(ValueError, match="spatial must be"):
        CrossAssociations(spatial="grid").fit(np.eye(4))
    with pytest.raises(ValueError, match="split must be"):
        CrossAssociations(split="all").fit(np.eye(4))


def _arc_blocks(noise, seed):
    """Columns are points on a ring; the column groups are 3 arcs of 100 points."""
    n = 300
    dens = np.array([[0.8, 0.2, 0.5], [0.2, 0.7, 0.8]])
    rng = np.random.default_rng(seed)
    c = np.repeat(np.arange(3), n // 3)
    r = np.repeat([0, 1], 20)
    B = rng.random((r.size, n)) < dens[np.ix_(r, c)]
    B ^= rng.random(B.shape) < noise
    return B, r, c, cycle_graph(n)


@pytest.mark.parametrize("seed", [0, 2])
def test_potts_prior_improves_contiguity_and_recovery(seed):
    B, r, c, W = _arc_blocks(0.15, seed=seed)
    plain = CrossAssociations(random_state=0).fit(B)
    potts = CrossAssociations(spatial="potts", random_state=0).fit(B, graph=W)
    c_plain = contiguity(plain.column_labels_, W)["weighted"]
    c_potts = contiguity(potts.column_labels_, W)["weighted"]
    assert c_potts > c_plain
    # the prior pays for boundaries instead of memberships: the weak third arc is found
    assert potts.n_column_clusters_ == 3 and plain.n_column_clusters_ == 2
    assert ari(c, potts.column_labels_) > ari(c, plain.column_labels_) + 0.2
    assert np.all(np.diff(potts.cost_history_) < 0)
    assert potts.cost_.spatial > 0
    assert potts.mdl_cost_ == pytest.approx(
        total_cost(B, potts.row_labels_, potts.column_labels_, membership_cost=True).total
    )


@pytest.mark.parametrize("spatial", ["components", "potts+components"])
def test_component_split_gives_connected_groups(spatial):
    B, r, c, W = _arc_blocks(0.15, seed=1)
    est = CrossAssociations(spatial=spatial, min_component_size=5, random_state=0)
    est.fit(B, graph=W)
    assert contiguity(est.column_labels_, W)["minimum"] == 1.0
    assert np.bincount(est.column_labels_).min() >= 5


@pytest.mark.parametrize("seed", [0, 1])
def test_block_diagonal_planted_blocks_match_spectral_coclustering_given_true_k(seed):
    # SpectralCoclustering (Dhillon 2001) needs k and a block-diagonal structure; on one it is
    # exact. Cross-associations finds the same blocks without being told k.
    from sklearn.cluster import SpectralCoclustering

    dens = np.full((3, 3), 0.05) + np.eye(3) * 0.85
    pb = planted_blocks([30, 40, 50], [60, 80, 100], dens, noise=0.02, seed=seed)
    ca = CrossAssociations(random_state=0).fit(pb.B)
    sc = SpectralCoclustering(n_clusters=3, random_state=0).fit(pb.B.astype(float))
    for est in (ca, sc):
        assert ari(pb.row_labels, est.row_labels_) == 1.0
        assert ari(pb.column_labels, est.column_labels_) == 1.0
    assert (ca.n_row_clusters_, ca.n_column_clusters_) == (3, 3)


def test_checkerboard_blocks_beat_spectral_coclustering_given_true_k():
    # A block structure that is not block-diagonal (DENS, 3 row x 4 column groups):
    # SpectralCoclustering has one k for both axes; given the true row k = 3 it merges
    # column groups. Cross-associations recovers both exactly without being told k.
    from sklearn.cluster import SpectralCoclustering

    pb = planted_blocks(ROWS, COLS, DENS, noise=0.03, seed=0)
    ca = CrossAssociations(random_state=0).fit(pb.B)
    sc = SpectralCoclustering(n_clusters=3, random_state=0).fit(pb.B.astype(float))
    assert ari(pb.row_labels, ca.row_labels_) == 1.0 == ari(pb.column_labels, ca.column_labels_)
    assert ari(pb.column_labels, sc.column_labels_) < 0.9

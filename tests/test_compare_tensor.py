import numpy as np
import pytest
import tensorly as tl
from tensorly.decomposition import tucker

from intrashape.compare.planted import planted_low_rank_shapes
from intrashape.compare.tensor import (
    cp_embedding,
    deformation_tensor,
    hooi,
    hosvd,
    mode_grams,
    pca_embedding,
    tucker_embedding,
    tucker_to_tensor,
)


@pytest.fixture
def shapes():
    return np.random.default_rng(0).normal(size=(9, 6, 2))


def test_tensor_is_the_pairwise_displacement_field(shapes):
    T = deformation_tensor(shapes)
    assert T.shape == (9, 9, 12)
    np.testing.assert_allclose(T[2, 5], (shapes[5] - shapes[2]).ravel())
    np.testing.assert_allclose(T, -T.transpose(1, 0, 2))


def test_factored_grams_match_dense_unfoldings(shapes):
    T = deformation_tensor(shapes)
    G1, G2 = mode_grams(shapes)
    U1, U2 = tl.unfold(T, 0), tl.unfold(T, 1)
    np.testing.assert_allclose(G1, U1 @ U1.T, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(G2, U2 @ U2.T, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("ranks", [(3, 3, 2), (5, 3, 4), (9, 9, 8)])
def test_hosvd_matches_dense_hosvd(shapes, ranks):
    T = deformation_tensor(shapes)
    res = hosvd(shapes, ranks)
    for mode in range(3):
        U = np.linalg.svd(tl.unfold(T, mode), full_matrices=False)[0][:, : ranks[mode]]
        F = res.factors[mode]
        np.testing.assert_allclose(F.T @ F, np.eye(ranks[mode]), atol=1e-10)
        np.testing.assert_allclose(U @ U.T, F @ F.T, atol=1e-8)  # same subspaces
    dense_err = np.linalg.norm(T - tucker_to_tensor(res)) / np.linalg.norm(T)
    assert res.rel_error == pytest.approx(dense_err, abs=1e-10)


def test_full_multilinear_rank_is_exact(shapes):
    # rank Xc = N - 1 = 8 here, so T has multilinear rank (9, 9, 8)
    res = hosvd(shapes, (9, 9, 8))
    T = deformation_tensor(shapes)
    np.testing.assert_allclose(tucker_to_tensor(res), T, atol=1e-10)
    assert res.rel_error < 1e-7


def test_hooi_matches_tensorly_and_does_not_beat_hosvd(shapes):
    T = deformation_tensor(shapes)
    for ranks in [(3, 3, 2), (4, 2, 3)]:
        ours = hooi(shapes, ranks)
        tk = tucker(tl.tensor(T), rank=list(ranks), init="svd", n_iter_max=200, tol=1e-12)
        e_tl = np.linalg.norm(T - tl.tucker_to_tensor(tk)) / np.linalg.norm(T)
        assert ours.rel_error == pytest.approx(e_tl, abs=1e-8)
        assert ours.rel_error <= hosvd(shapes, ranks).rel_error + 1e-10


def test_planted_low_rank_tensor_recovered():
    P, Z, modes = planted_low_rank_shapes(20, 30, 3, rank=3, seed=1)
    res = hosvd(P, (4, 4, 3))
    assert res.rel_error < 1e-10
    # mode-3 factors span the planted modes; modes 1-2 span the constant and the scores
    U3 = res.factors[2]
    np.testing.assert_allclose(U3 @ U3.T @ modes.T, modes.T, atol=1e-10)
    basis = np.hstack([np.ones((20, 1)), Z])
    U1 = res.factors[0]
    np.testing.assert_allclose(U1 @ U1.T @ basis, basis, atol=1e-8)
    # the core has the predicted sparse structure: +-sqrt(N) s_k at (0, k, k) and (k, 0, k)
    s = np.linalg.svd(Z, compute_uv=False)
    G = res.core
    for k in range(3):
        assert abs(G[0, k + 1, k]) == pytest.approx(np.sqrt(20) * s[k], rel=1e-8)
        assert G[k + 1, 0, k] == pytest.approx(-G[0, k + 1, k], rel=1e-8)
    mask = np.zeros(G.shape, dtype=bool)
    for k in range(3):
        mask[0, k + 1, k] = mask[k + 1, 0, k] = True
    assert np.abs(G[~mask]).max() < 1e-8 * np.abs(G).max()
    # one more rank is noise-free zero: the tensor has multilinear rank (4, 4, 3)
    assert hosvd(P, (5, 5, 4)).mode_singular_values[2][3] < 1e-8


def test_cp_rank_2r_recovers_planted_tensor():
    P, _, _ = planted_low_rank_shapes(15, 20, 2, rank=2, seed=3)
    _, err = cp_embedding(P, 4, compress=2)
    assert err < 1e-5
    # the CP on the compressed core is a CP of the dense tensor
    _, err_full = cp_embedding(P, 4)
    assert err_full < 1e-5


def test_tucker_embedding_is_scaled_pca(shapes):
    q = 4
    E = tucker_embedding(shapes, q)
    S = pca_embedding(shapes, q)
    N = shapes.shape[0]
    np.testing.assert_allclose(E[:, 0], E[0, 0])  # constant column
    np.testing.assert_allclose(np.abs(E[:, 1:]), np.sqrt(N) * np.abs(S), rtol=1e-8, atol=1e-10)
    W = tucker_embedding(shapes, q, scaled=False)
    np.testing.assert_allclose(W.T @ W, np.eye(q + 1), atol=1e-10)
    H = tucker_embedding(shapes, q, method="hooi")
    np.testing.assert_allclose(np.abs(H[:, 1:]), np.abs(E[:, 1:]), rtol=1e-6, atol=1e-8)


def test_rank_validation(shapes):
    with pytest.raises(ValueError, match="exceed"):
        hosvd(shapes, (10, 3, 3))
    with pytest.raises(ValueError, match="positive"):
        hosvd(shapes, (0, 3, 3))
    with pytest.raises(ValueError, match="n_samples, n_points, dim"):
        hosvd(shapes[0], (2, 2, 2))

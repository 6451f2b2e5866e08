"""Similarity tensor of pairwise deformation fields and its decompositions (Lu et al., Sec. 5).

The paper forms a "similarity tensor to record shape differences" from "the deformation field
from pairwise shape comparison" and reads a low-dimensional representation of the shapes off
its tensor decomposition (Secs. 1.4, 5, 6). With dense correspondences (point k of every
sample is template point k) the field taking sample i to sample j is the difference of the
two point sets, so no registration per pair is needed:

    T[i, j, :] = vec(P_j) - vec(P_i),    T in R^{N x N x L},  L = M * dim.

Structure (derived in the Notes of :func:`hosvd`): with ``X`` the N x L stacked shapes and
``Xc = X - 1 mean^T`` centred, ``T = 1 o Xc - Xc o 1`` (outer products over the first two
modes), and with the thin SVD ``Xc = U S V^T`` (the PCA of the shapes)

    T = sum_k sqrt(N) s_k (e o u_k - u_k o e) o v_k,    e = 1 / sqrt(N).

Hence the mode-1 and mode-2 Gram matrices are ``N K + tr(K) 1 1^T`` (``K = Xc Xc^T``), the
mode-3 Gram matrix is ``2 N Xc^T Xc``, the HOSVD factors are ``[e, u_1, u_2, ...]`` (modes 1
and 2) and ``[v_1, v_2, ...]`` (mode 3), the multilinear rank is ``(r + 1, r + 1, r)`` and the
CP rank at most ``2 r`` (``r = rank Xc``). Everything is computed from ``Xc``: O(N^2 L) time
and O(N L) memory, never the N^2 L entries of T.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from intrashape.validate import check_stack

__all__ = [
    "TuckerResult",
    "cp_embedding",
    "deformation_tensor",
    "hooi",
    "hosvd",
    "mode_grams",
    "pca_embedding",
    "stack_shapes",
    "tucker_embedding",
    "tucker_to_tensor",
]


def stack_shapes(P) -> np.ndarray:
    """Stack shapes in template order as rows: ``X[i] = vec(P_i)`` (Eqs. 12-13, transposed).

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array

    Returns
    -------
    (n_samples, n_points * dim) float array

    Raises
    ------
    ValueError
        If P is not 3-D with at least 2 samples, or not finite.
    """
    P = check_stack(P, "P", min_items=2)
    return P.reshape(P.shape[0], -1)


def deformation_tensor(P) -> np.ndarray:
    """The dense similarity tensor ``T[i, j] = vec(P_j) - vec(P_i)`` (small cases only).

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array

    Returns
    -------
    (n_samples, n_samples, n_points * dim) float array
        N^2 L entries: 6.2 GB for N = 161, L = 30,000. Use the factored functions instead.
    """
    X = stack_shapes(P)
    return X[None, :, :] - X[:, None, :]


def mode_grams(P):
    """Gram matrices of the mode-1 and mode-2 unfoldings of T, from the shapes alone.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array

    Returns
    -------
    G1, G2 : (n_samples, n_samples) float arrays
        ``T_(1) T_(1)^T`` and ``T_(2) T_(2)^T``; both equal ``N K + tr(K) 1 1^T`` with
        ``K = Xc Xc^T``.

    Notes
    -----
    ``G1[i, i'] = sum_j <x_j - x_i, x_j - x_i'> = sum_j (K_jj - K_ji' - K_ij + K_ii')`` in
    centred coordinates, and ``K 1 = 0``, so ``G1 = tr(K) 1 1^T + N K``; ``G2`` likewise.
    Cost O(N^2 L) time, O(N L + N^2) memory.
    """
    X = stack_shapes(P)
    Xc = X - X.mean(axis=0)
    K = Xc @ Xc.T
    N = X.shape[0]
    G = N * K + np.trace(K)
    return G, G.copy()


@dataclass(frozen=True)
class TuckerResult:
    """A Tucker decomposition ``T ~ core x_1 U1 x_2 U2 x_3 U3``.

    Attributes
    ----------
    core : (R1, R2, R3) float array
    factors : list of 3 arrays
        (N, R1), (N, R2), (L, R3), orthonormal columns.
    mode_singular_values : list of 3 arrays
        Singular values of each unfolding of T that the factors belong to (HOSVD), or of the
        projected unfoldings at the last HOOI sweep.
    rel_error : float
        ``||T - T_hat||_F / ||T||_F``, computed in factored form.
    n_iter : int
        HOOI sweeps (0 for the HOSVD).
    """

    core: np.ndarray
    factors: list
    mode_singular_values: list
    rel_error: float
    n_iter: int = 0


def _centred(P):
    X = stack_shapes(P)
    return X - X.mean(axis=0)


def _norm_T_sq(Xc) -> float:
    # ||T||_F^2 = sum_ij ||x_j - x_i||^2 = 2 N ||Xc||_F^2
    return 2.0 * Xc.shape[0] * float(np.sum(Xc**2))


def _core(Xc, U1, U2, U3) -> np.ndarray:
    """``T x_1 U1^T x_2 U2^T x_3 U3^T`` without forming T (O(N L R3) time)."""
    Y = Xc @ U3  # (N, R3)
    s1 = U1.sum(axis=0)  # U1^T 1
    s2 = U2.sum(axis=0)
    return np.einsum("a,br->abr", s1, U2.T @ Y) - np.einsum("b,ar->abr", s2, U1.T @ Y)


def _check_ranks(ranks, N, L):
    R = tuple(int(r) for r in ranks)
    if len(R) != 3 or min(R) < 1:
        raise ValueError(f"ranks must be 3 positive integers, got {ranks!r}")
    if R[0] > N or R[1] > N or R[2] > min(L, N):
        raise ValueError(f"ranks {R} exceed the tensor's sizes (N={N}, N, min(L, N)={min(L, N)})")
    return R


def hosvd(P, ranks) -> TuckerResult:
    """Truncated higher-order SVD of the similarity tensor, in factored form.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
    ranks : (R1, R2, R3) ints
        ``R1, R2 <= N``; ``R3 <= min(N, L)`` (T has no more than N - 1 mode-3 directions).

    Returns
    -------
    TuckerResult

    Raises
    ------
    ValueError
        If the ranks are not positive or exceed the sizes.

    Notes
    -----
    HOSVD (De Lathauwer et al. 2000): ``U_n`` = leading left singular vectors of the mode-n
    unfolding ``T_(n)``. For ``T = 1 o Xc - Xc o 1`` with ``Xc = U S V^T``:

    - modes 1, 2: ``T_(n) T_(n)^T = N K + tr(K) 1 1^T`` with ``K = U S^2 U^T`` and
      ``K 1 = 0``; eigenvectors ``e = 1/sqrt(N)`` (eigenvalue ``N tr K``, the largest) and
      ``u_k`` (eigenvalues ``N s_k^2``);
    - mode 3: ``T_(3) T_(3)^T = sum_ij (x_j - x_i)(x_j - x_i)^T = 2 N Xc^T Xc``;
      eigenvectors ``v_k`` (eigenvalues ``2 N s_k^2``).

    So the factors come from one thin SVD of the N x L matrix Xc (the PCA of the shapes):
    O(N^2 L) time, O(N L) memory. The core is ``G[0, k, k] = sqrt(N) s_k``,
    ``G[k, 0, k] = -sqrt(N) s_k`` (k >= 1 in factor order), zero elsewhere, up to signs.

    References
    ----------
    .. [1] L. De Lathauwer, B. De Moor, J. Vandewalle, "A multilinear singular value
       decomposition", SIAM J. Matrix Anal. Appl. 21(4), 2000.
    .. [2] Z. Lu et al., Secs. 1.4, 5, 6 (similarity tensor of deformation fields).
    """
    Xc = _centred(P)
    N, L = Xc.shape
    R1, R2, R3 = _check_ranks(ranks, N, L)
    U, s, Vt = np.linalg.svd(Xc, full_matrices=False)
    r = int(np.sum(s > s[0] * max(N, L) * np.finfo(float).eps)) if s.size and s[0] > 0 else 0
    e = np.full((N, 1), 1.0 / np.sqrt(N))
    # U's columns are orthogonal to e (Xc^T 1 = 0) for k < r; beyond r, complete the basis.
    basis = np.hstack([e, U[:, :r]])
    if basis.shape[1] < N:
        Q, _ = np.linalg.qr(np.hstack([basis, np.eye(N)]))
        basis = np.hstack([basis, Q[:, basis.shape[1] : N]])
    sv12 = np.concatenate([[np.sqrt(N * np.sum(s**2))], np.sqrt(N) * s[:r], np.zeros(N - 1 - r)])
    U1 = basis[:, :R1]
    U2 = basis[:, :R2]
    U3 = Vt[:R3].T
    sv3 = np.sqrt(2 * N) * s[:R3]
    core = _core(Xc, U1, U2, U3)
    err = _rel_error(Xc, core)
    return TuckerResult(core, [U1, U2, U3], [sv12[:R1], sv12[:R2], sv3], err, 0)


def _rel_error(Xc, core) -> float:
    # For orthonormal factors: ||T - T_hat||^2 = ||T||^2 - ||core||^2.
    nt = _norm_T_sq(Xc)
    if nt == 0:
        return 0.0
    return float(np.sqrt(max(nt - np.sum(core**2), 0.0) / nt))


def _leading_left(Z, R):
    """Leading R left singular vectors and values of Z (rows << columns or not)."""
    U, s, _ = np.linalg.svd(Z, full_matrices=False)
    return U[:, :R], s[:R]


def hooi(P, ranks, *, n_iter=50, tol=1e-10) -> TuckerResult:
    """Higher-order orthogonal iteration (best rank-(R1, R2, R3) Tucker) in factored form.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
    ranks : (R1, R2, R3) ints
    n_iter : int
    tol : float
        Stop when the core norm grows by less than ``tol`` (relative).

    Returns
    -------
    TuckerResult

    Notes
    -----
    Starts from :func:`hosvd`. With ``Y = Xc U3``, ``s_n = U_n^T 1``, the projected unfoldings
    are (each O(N L R) to form, never N^2 L):

    - mode 1: ``Z1[i, (b, r)] = (U2^T Y)[b, r] - s2[b] Y[i, r]``;
    - mode 2: ``Z2[j, (a, r)] = s1[a] Y[j, r] - (U1^T Y)[a, r]``;
    - mode 3: rows ``s1[a] (U2^T Xc)[b] - s2[b] (U1^T Xc)[a]``, all in the span of the
      rows of ``U1^T Xc`` and ``U2^T Xc``, so the leading right singular vectors come from a
      (R1 + R2)-dimensional problem.

    References
    ----------
    .. [1] L. De Lathauwer, B. De Moor, J. Vandewalle, "On the best rank-1 and
       rank-(R1, R2, ..., RN) approximation of higher-order tensors", SIAM J. Matrix Anal.
       Appl. 21(4), 2000.
    """
    Xc = _centred(P)
    N, L = Xc.shape
    R1, R2, R3 = _check_ranks(ranks, N, L)
    start = hosvd(P, ranks)
    U1, U2, U3 = start.factors
    ones = np.ones(N)
    last = np.sum(start.core**2)
    svs = start.mode_singular_values
    it = 0
    while it < n_iter:
        it += 1
        Y = Xc @ U3
        s2 = U2.T @ ones
        Z1 = (U2.T @ Y)[None, :, :] - s2[None, :, None] * Y[:, None, :]
        U1, sv1 = _leading_left(Z1.reshape(N, -1), R1)
        s1 = U1.T @ ones
        Z2 = s1[None, :, None] * Y[:, None, :] - (U1.T @ Y)[None, :, :]
        U2, sv2 = _leading_left(Z2.reshape(N, -1), R2)
        s2 = U2.T @ ones
        # mode 3: Z3 = C @ [U2^T Xc ; U1^T Xc] with C = [s1 (x) I_R2 , -(I_R1 (x) s2)]
        Bm = np.vstack([U2.T @ Xc, U1.T @ Xc])  # (R2 + R1, L)
        C = np.hstack([np.kron(s1[:, None], np.eye(R2)), -np.kron(np.eye(R1), s2[:, None])])
        Qb, Rb = np.linalg.qr(Bm.T)  # Bm^T = Qb Rb, Qb (L, R1 + R2)
        _, sv3, Vt = np.linalg.svd(C @ Rb.T, full_matrices=False)
        U3 = Qb @ Vt[:R3].T
        sv3 = sv3[:R3]
        core = _core(Xc, U1, U2, U3)
        cur = np.sum(core**2)
        svs = [sv1, sv2, sv3]
        if cur - last <= tol * max(cur, 1e-300):
            break
        last = cur
    core = _core(Xc, U1, U2, U3)
    return TuckerResult(core, [U1, U2, U3], svs, _rel_error(Xc, core), it)


def tucker_to_tensor(result: TuckerResult) -> np.ndarray:
    """Dense reconstruction ``core x_1 U1 x_2 U2 x_3 U3`` (small cases only)."""
    U1, U2, U3 = result.factors
    return np.einsum("abr,ia,jb,lr->ijl", result.core, U1, U2, U3, optimize=True)


def pca_embedding(P, n_components) -> np.ndarray:
    """PCA scores of the stacked shapes, ``U_k s_k`` of ``Xc = U S V^T``.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
    n_components : int

    Returns
    -------
    (n_samples, n_components) float array
    """
    Xc = _centred(P)
    U, s, _ = np.linalg.svd(Xc, full_matrices=False)
    return U[:, :n_components] * s[:n_components]


def tucker_embedding(P, n_components, *, method="hosvd", scaled=True) -> np.ndarray:
    """Per-sample embedding from the Tucker decomposition of the similarity tensor.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
    n_components : int
        q; the decomposition has ranks ``(q + 1, q + 1, q)`` (the extra mode-1 direction
        is the constant vector e, which carries no sample information).
    method : {"hosvd", "hooi"}
    scaled : bool
        Multiply the mode-1 factor columns by the singular values of the unfolding (True) or
        keep them orthonormal ("whitened", False).

    Returns
    -------
    (n_samples, q + 1) float array
        Rows of ``U1`` (times the singular values if ``scaled``). The constant column adds
        nothing to distances between samples.

    Notes
    -----
    By the structure in :func:`hosvd`, the scaled embedding is ``[sqrt(N tr K) e,
    sqrt(N) U_q S_q]``: the PCA scores times ``sqrt(N)`` plus a constant column. Distances,
    k-means and nearest neighbours are those of PCA; unscaled, those of whitened PCA.
    """
    q = int(n_components)
    fn = {"hosvd": hosvd, "hooi": hooi}.get(method)
    if fn is None:
        raise ValueError(f"method must be 'hosvd' or 'hooi', got {method!r}")
    res = fn(P, (q + 1, q + 1, q))
    U1 = res.factors[0]
    return U1 * res.mode_singular_values[0][None, :] if scaled else U1


def cp_embedding(P, rank, *, compress=None, n_iter_max=5000, tol=1e-12, random_state=0):
    """Per-sample embedding from a CP (PARAFAC) decomposition of the similarity tensor.

    The CP is fitted by tensorly's ALS on the HOSVD core of T (CANDELINC: T lies exactly in
    the span of its HOSVD factors, so the CP of the compressed core, mapped back by the
    factors, is a CP of T with the same fit when nothing is truncated).

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
    rank : int
        Number of CP components R.
    compress : int or None
        q: compress T to ranks ``(q + 1, q + 1, q)`` first (None: ``min(N - 1, L)``, exact).
    n_iter_max, tol, random_state
        Passed to ``tensorly.decomposition.parafac``.

    Returns
    -------
    embedding : (n_samples, 2 R) float array
        ``[A diag(w), B diag(w)]``: the mode-1 and mode-2 factors (unit columns) times the
        component weights w.
    rel_error : float
        ``||T - T_cp||_F / ||T||_F`` (in the compressed space; exact when not truncated).

    References
    ----------
    .. [1] J. D. Carroll, S. Pruzansky, J. B. Kruskal, "CANDELINC", Psychometrika 45, 1980.
    .. [2] T. G. Kolda, B. W. Bader, "Tensor decompositions and applications", SIAM Rev.
       51(3), 2009.
    """
    import tensorly as tl
    from tensorly.decomposition import parafac

    Xc = _centred(P)
    N, L = Xc.shape
    q = min(N - 1, L) if compress is None else int(compress)
    tk = hosvd(P, (q + 1, q + 1, q))
    with warnings.catch_warnings():
        # tensorly warns when the SVD init asks for more vectors than a mode has
        warnings.filterwarnings("ignore", message="Trying to compute SVD", category=UserWarning)
        cp = parafac(
            tl.tensor(tk.core),
            int(rank),
            n_iter_max=n_iter_max,
            tol=tol,
            init="svd",
            normalize_factors=True,
            random_state=random_state,
        )
    w, (a, b, _c) = cp.weights, cp.factors
    A = tk.factors[0] @ a
    B = tk.factors[1] @ b
    full = tl.cp_to_tensor(cp)
    nt = np.sqrt(_norm_T_sq(Xc))
    # residual inside the subspace, plus what the compression dropped
    err2 = np.sum((tk.core - full) ** 2) + (tk.rel_error * nt) ** 2
    return np.hstack([A * w, B * w]), float(np.sqrt(err2) / nt) if nt else 0.0

"""Masked and plain Robust PCA by the inexact augmented Lagrange multiplier method.

Implements Eq. (7) (plain Robust PCA) and Eq. (15) (Robust PCA with missing data, solved by
Algorithm 2) of Lu et al., plus :func:`complete_from_low_rank`, which restores samples kept out
of a group from the group's low-rank column space.

The solver never computes a full SVD of the tall data matrix. For an ``m x n`` matrix with
``m >= n`` (wide inputs are transposed) each iteration costs one ``n x n`` Gram matrix
(a rank-k update, ``m n^2`` flops), one small symmetric eigendecomposition and a rank-r
product, and all element-wise steps are fused into two cache-sized passes over row blocks
with preallocated buffers. The solver runs on one BLAS thread (see ``masked_rpca``, Notes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.linalg import blas
from threadpoolctl import threadpool_limits

from intrashape.validate import check_positive

__all__ = ["RPCAResult", "complete_from_low_rank", "masked_rpca"]

_RHO = 1.5
_MU_FACTOR = 1.25
_MU_BAR_FACTOR = 1e7
_BLOCK_BYTES = 1 << 21  # about 2 MiB of working rows per pass


@dataclass(frozen=True)
class RPCAResult:
    """Result of :func:`masked_rpca`.

    Attributes
    ----------
    A : (m, n) float array
        Low-rank part (the restored shapes, one per column).
    E : (m, n) float array
        Error part. On the missing entries (complement of Omega) it holds ``D - A`` computed
        with the missing entries of D taken as 0, i.e. ``-A`` there.
    iterations : int
        Number of ALM iterations run.
    converged : bool
        True when ``||P_Omega(D - A - E)||_F / ||P_Omega(D)||_F < tol`` was reached.
    residuals : (iterations,) float array
        History of the relative residual ``||D - A - E||_F / ||P_Omega(D)||_F``.
    rank : int
        Rank of the final A (number of singular values kept by the last thresholding).
    lam : float
        The weight lambda that was used.
    message : str
        Short description of the outcome.
    """

    A: np.ndarray
    E: np.ndarray
    iterations: int
    converged: bool
    residuals: np.ndarray
    rank: int
    lam: float
    message: str = ""

    def __bool__(self) -> bool:
        return bool(self.converged)


def _validate_matrix(D, mask):
    if isinstance(D, np.ma.MaskedArray):
        # a masked entry is a missing one: combine numpy.ma's mask with Omega
        observed = ~np.ma.getmaskarray(D)
        mask = observed if mask is None else np.asarray(mask) & observed
        D = np.ma.getdata(D)
    D = np.asarray(D)
    if D.ndim != 2:
        raise ValueError(f"D must be a 2-D array, got {D.ndim} dimension(s)")
    if not (np.issubdtype(D.dtype, np.floating) or np.issubdtype(D.dtype, np.integer)):
        raise ValueError(f"D must be a real numeric array, got dtype {D.dtype}")
    if D.shape[1] < 2:
        raise ValueError(f"D must have at least 2 columns (samples), got shape {D.shape}")
    if D.shape[0] < 2:
        raise ValueError(f"D must have at least 2 rows, got shape {D.shape}")
    if mask is not None:
        mask = np.asarray(mask)
        if mask.dtype != np.bool_:
            raise ValueError(f"mask must be a boolean array (True = observed), got {mask.dtype}")
        if mask.shape != D.shape:
            raise ValueError(f"mask shape {mask.shape} does not match D shape {D.shape}")
        if not mask.any():
            raise ValueError("mask has no observed entries")
        empty = np.flatnonzero(~mask.any(axis=0))
        if empty.size:
            raise ValueError(
                f"column(s) {empty.tolist()} of D have no observed entries: nothing of them "
                f"is measured, so masked RPCA cannot restore them; leave them out and complete "
                f"them from the group's low-rank part (complete_from_low_rank), if at all"
            )
        if mask.all():
            mask = None
    return D, mask


def _spectral_norm(X):
    """Largest singular value of a tall (m, n) array via its small Gram matrix."""
    g = _gram(X, np.zeros((X.shape[1], X.shape[1]), order="F"), _gram_rows(X))
    top = scipy.linalg.eigh(
        g, lower=False, eigvals_only=True, subset_by_index=[g.shape[0] - 1] * 2, check_finite=False
    )
    return float(np.sqrt(max(top[-1], 0.0)))


def _gram_rows(X):
    return int(max(4096, (16 << 20) // max(1, X.shape[1] * 8)))


def _block_rows(X):
    # Blocks of about _BLOCK_BYTES, and at most 1/8 of the rows (scratch stays small).
    rows = _BLOCK_BYTES // max(1, X.shape[1] * X.itemsize)
    return int(max(64, min(rows, -(-X.shape[0] // 8))))


def _gram(X, G, rows):
    """Upper triangle of ``X.T @ X`` (float64, Fortran order, one ``syrk``).

    X is C-contiguous (m, n), i.e. Fortran (n, m), so ``syrk(trans=0)`` on ``X.T`` needs no
    copy. float32 input is upcast in blocks of ``rows`` rows (a few MiB) and accumulated.
    """
    if X.dtype == np.float64:
        return blas.dsyrk(1.0, X.T, beta=0.0, c=G, trans=0, lower=0, overwrite_c=1)
    G[...] = 0.0
    for s in range(0, X.shape[0], rows):
        blk = X[s : s + rows].astype(np.float64)
        blas.dsyrk(1.0, blk.T, beta=1.0, c=G, trans=0, lower=0, overwrite_c=1)
    return G


def _inexact_alm(Dw, notmask, lam, tol, max_iter):
    """Iterations of Algorithm 2 on the scaled working matrix (see :func:`masked_rpca`).

    Parameters
    ----------
    Dw : (m, n) float64 or float32 array, C order, m >= n
        Working copy of D, 0 off Omega, largest entry in [1, 2); not modified.
    notmask : (m, n) bool array or None
        Complement of Omega (True where missing); None when everything is observed.
    lam, tol : float
        Weight of the l1 term and relative residual to stop at.
    max_iter : int
        Maximum number of iterations.

    Returns
    -------
    A, E : (m, n) arrays in Dw's dtype
        Low-rank and error parts of Dw.
    it : int
        Iterations run.
    converged : bool
        Whether the residual fell below tol.
    residuals : list of float
        Relative residual after each iteration.
    rank : int
        Rank of the last A.
    fallbacks : int
        Iterations that used the thin SVD of R instead of the Gram matrix.
    """
    wd = Dw.dtype
    m, n = Dw.shape
    normF = float(np.linalg.norm(Dw.ravel()))
    norm2 = _spectral_norm(Dw)
    norminf = float(max(Dw.max(), -Dw.min()))
    J = max(norm2, norminf / lam)
    mu = _MU_FACTOR / norm2
    mu_bar = mu * _MU_BAR_FACTOR

    Y = Dw / wd.type(J)  # Y0 = P_Omega(D) / J(D)
    E = np.zeros_like(Dw)
    A = np.empty_like(Dw)
    rows = _block_rows(Dw)
    grows = _gram_rows(Dw)
    tmp = np.empty((min(rows, m), n), dtype=wd)
    G = np.zeros((n, n), order="F")
    eps64 = np.finfo(np.float64).eps

    residuals = []
    rank = 0
    converged = False
    fallbacks = 0
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (it is reported)
        inv_mu = 1.0 / mu
        # Pass 1: X = D - E + Y/mu into A, and the Gram matrix of X.
        for s in range(0, m, rows):
            a, d, e, y = A[s : s + rows], Dw[s : s + rows], E[s : s + rows], Y[s : s + rows]
            np.multiply(y, inv_mu, out=a)
            a += d
            a -= e
        G = _gram(A, G, grows)
        t = inv_mu
        w, V = scipy.linalg.eigh(
            G,
            lower=False,
            overwrite_a=True,
            check_finite=False,
            subset_by_value=(t * t, np.inf),
            driver="evr",
        )
        sv = np.sqrt(np.maximum(w, 0.0))
        keep = sv > t
        sv, V = sv[keep], V[:, keep]
        if sv.size and eps64 * sv[-1] * mu / 2.0 > tol / 10.0:
            # Gram accuracy bound violated: thin SVD of the R factor of X instead.
            fallbacks += 1
            R = np.linalg.qr(A, mode="r")  # (n, n); one Fortran copy of X inside LAPACK
            _, sR, VtR = np.linalg.svd(R)
            keep = sR > t
            sv, V = sR[keep], VtR[keep].T
        rank = int(sv.size)
        # A = X V_r diag(1 - t/s) V_r^T, as a rank-r product or as X @ M.
        low = 2 * rank < n
        if rank:
            scale = 1.0 - t / sv
            VL = np.ascontiguousarray(V.astype(wd, copy=False))
            VR = np.ascontiguousarray((V * scale).T.astype(wd, copy=False))
            if not low:
                M = (VL @ VR).astype(wd, copy=False)
            small = np.empty((min(rows, m), rank), dtype=wd)
        thr = lam * inv_mu
        res2 = 0.0
        # Pass 2: A, T = D - A + Y/mu, E-step (Eq. 17), Y-step and residual, per block.
        for s in range(0, m, rows):
            a, d, e, y = A[s : s + rows], Dw[s : s + rows], E[s : s + rows], Y[s : s + rows]
            b = tmp[: a.shape[0]]
            if rank == 0:
                a[...] = 0.0
            elif low:
                sm = small[: a.shape[0]]
                np.matmul(a, VL, out=sm)
                np.matmul(sm, VR, out=a)
            else:
                np.matmul(a, M, out=b)
                a[...] = b
            np.subtract(d, a, out=e)
            np.multiply(y, inv_mu, out=b)
            e += b  # e = T = D - A + Y/mu
            np.clip(e, -thr, thr, out=b)  # b = C = T - S_thr[T] on Omega
            if notmask is not None:
                np.copyto(b, 0, where=notmask[s : s + rows])  # E free off Omega: C = 0
            np.multiply(y, -inv_mu, out=y)
            y += b  # y = C - Y/mu = D - A - E_new
            r = y.ravel()
            res2 += float(np.dot(r, r))
            np.multiply(b, mu, out=y)  # Y_new = Y + mu (D - A - E) = mu C
            e -= b  # E_new = T - C
        rel = np.sqrt(res2) / normF
        residuals.append(rel)
        mu = min(mu * _RHO, mu_bar)
        if rel < tol:
            converged = True
            break
    return A, E, it, converged, residuals, rank, fallbacks


def masked_rpca(
    D,
    mask=None,
    *,
    c=1.0,
    lam=None,
    tol=1e-7,
    max_iter=1000,
    dtype=None,
):
    """Robust PCA ``D = A + E`` with optional missing entries (Eqs. 7 and 15, Algorithm 2).

    Parameters
    ----------
    D : (m, n) float array
        Data matrix, one sample per column (Eqs. 12-13). Must be finite on Omega; entries off
        Omega may hold anything, including NaN (they are replaced by 0 internally and never
        influence the result). A :class:`numpy.ma.MaskedArray`'s masked entries are missing
        (combined with ``mask``). Any scale works: D is scaled by a power of two internally.
    mask : (m, n) bool array or None
        Omega: True where the entry is observed. None means everything is observed and the
        plain problem Eq. (7) is solved.
    c : float
        Scale of the default weight ``lam = c / sqrt(max(m, n))``. Larger c keeps more
        individual detail in A (Sec. 3.4.2).
    lam : float or None
        Weight of the l1 term; overrides ``c`` when given.
    tol : float
        Stop when ``||P_Omega(D - A - E)||_F / ||P_Omega(D)||_F < tol``.
    max_iter : int
        Maximum number of ALM iterations.
    dtype : {None, numpy.float64, numpy.float32}
        Working precision. None means float64. float32 halves the memory; see Notes.

    Returns
    -------
    RPCAResult
        ``A`` and ``E`` of shape (m, n) in the working dtype, ``iterations``, ``converged``,
        ``residuals``, ``rank``, ``lam``, ``message``; ``bool(result)`` is ``converged``.

    Raises
    ------
    ValueError
        If D is not 2-D, has fewer than 2 columns or rows, is not finite on Omega or is zero
        there; if the mask is not boolean, has the wrong shape, observes nothing or observes
        nothing of some column (a sample with no measured entry cannot be restored); if c,
        lam, tol or max_iter are not positive; if dtype is not float32/float64.
    TypeError
        If c, lam or tol is not a real number (e.g. the string ``"1"``).

    Notes
    -----
    Solves ``min ||A||_* + lam ||P_Omega(E)||_1  s.t.  A + E = D`` (Eq. 15; Eq. 7 when
    ``mask`` is None) by the inexact ALM of Lin, Chen and Ma (2009), i.e. Algorithm 2:
    ``A = U S_{1/mu}[S] V^T`` with ``(U, S, V) = svd(D - E + Y/mu)``; E is soft-thresholded
    (Eq. 17) with ``lam/mu`` on Omega and free on its complement (``E = D - A + Y/mu``
    there); ``Y += mu (D - A - E)``; ``mu <- min(rho mu, mu_bar)``. Initialisation:
    ``Y0 = D / J(D)``, ``J(D) = max(||D||_2, ||D||_inf / lam)``, ``E0 = 0``,
    ``mu0 = 1.25 / ||D||_2``, ``rho = 1.5``, ``mu_bar = 1e7 mu0``. With a mask, every norm
    (``||D||_2``, ``||D||_inf``, ``||D||_F``) is taken of ``P_Omega(D)`` (Eq. 14), the entries
    off Omega being set to 0; since ``Y0`` is then 0 off Omega and the free E-step keeps the
    constraint exactly there, Y stays 0 off Omega and the values of D there cancel out.

    **Default lambda.** ``lam = c / sqrt(max(m, n))``. The paper writes ``c / sqrt(m)`` with
    "m the length of the input vectors" (Sec. 3.4.2), i.e. the number of rows, 3 x points.
    Candes et al.'s recovery theory uses ``1 / sqrt(max(m, n))``; for shape matrices
    ``m = 3 * points >> n`` so both are the same number, and the ``max`` keeps the theory's
    choice for wide inputs (and makes lam invariant under transposition).

    **Speed.** For ``m >= n`` the singular value thresholding uses the eigendecomposition of
    the ``n x n`` Gram matrix ``G = X^T X`` (computed in float64 by ``syrk`` over row
    blocks): with ``G = V diag(s^2) V^T``, ``A = X V_r diag(1 - t / s_r) V_r^T`` for the
    ``r`` singular values ``s > t = 1/mu``. Only eigenpairs above ``t^2`` are computed. Wide
    inputs are transposed (the problem is symmetric under transposition).

    **Why the Gram matrix is safe here.** Its eigenvalues carry an absolute error of about
    ``eps ||X||_2^2``, which makes singular values below ``sqrt(eps) ||X||_2`` meaningless.
    But every singular value below ``t = 1/mu`` is discarded, and ``t`` never falls below
    ``1 / mu_bar = ||D||_2 / 1.25e7 ~ 8e-8 ||D||_2``, above the float64 noise floor
    ``1.5e-8 ||X||_2``. For a kept value ``s > t`` the error of ``s`` and of its component of
    A is about ``eps ||X||_2^2 / (2 t)``, i.e. a relative error of A of at most
    ``eps ||X||_2 mu / 2`` (about 1e-9 at the cap, far below ``tol = 1e-7``). The solver
    checks this bound each iteration and, should it exceed ``tol / 10`` (only possible for
    very small tol), falls back to the thin SVD of the triangular factor R of a QR
    decomposition of X (``R`` only, so no m x n orthogonal factor is formed).

    **Threads.** Every BLAS call of the solver runs on one thread (``threadpoolctl``; the
    caller's setting is restored on return). With OpenBLAS's default of one thread per core
    the solver was about 2x slower on two nearly idle cores, and 7x at load 6-10, than on one
    thread, for the same BLAS work: the per-block products and the residual's ``dot`` are too
    small to split, the n x n ``eigh`` too, and the threaded ``syrk`` waits on its partner
    thread whenever that one is descheduled (numpy and scipy each load their own OpenBLAS,
    so two pools of workers compete for the cores). Measurements in
    ``benchmarks/RESULTS_rpca.md``. The results are the same bit for bit.

    **Memory.** Four m x n arrays in the working dtype (working copy of D, A, E, Y), the
    complement of the mask (bool) and block-sized scratch (the measured peak is in
    ``benchmarks/RESULTS_rpca.md``).

    **float32.** Storage and element-wise steps in float32 (the Gram matrix and its
    eigendecomposition stay in float64). A float32 residual cannot go far below about
    ``1e-7``; use ``tol >= 1e-6`` (the default 1e-7 may end with ``converged=False`` at
    ``max_iter``). The measured difference to float64 is in benchmarks/RESULTS_rpca.md.

    References
    ----------
    .. [1] Z. Lin, M. Chen and Y. Ma, "The augmented Lagrange multiplier method for exact
       recovery of corrupted low-rank matrices", UIUC Technical Report UILU-ENG-09-2215, 2009.
    .. [2] E. J. Candes, X. Li, Y. Ma and J. Wright, "Robust principal component analysis?",
       Journal of the ACM 58(3), 2011.
    .. [3] Lu et al., Eqs. (7), (15) and Algorithm 2.
    """
    D, mask = _validate_matrix(D, mask)
    if dtype is None:
        wd = np.dtype(np.float64)
    else:
        wd = np.dtype(dtype)
        if wd not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"dtype must be numpy.float64 or numpy.float32, got {wd}")
    c = check_positive(c, "c")
    if lam is not None:
        lam = check_positive(lam, "lam")
    tol = check_positive(tol, "tol")
    if isinstance(max_iter, bool) or int(max_iter) != max_iter or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    max_iter = int(max_iter)

    m0, n0 = D.shape
    if lam is None:
        lam = float(c) / np.sqrt(max(m0, n0))
    lam = float(lam)

    transposed = m0 < n0
    Dv = D.T if transposed else D
    if mask is not None:
        maskv = np.ascontiguousarray(mask.T if transposed else mask)
        finite = np.isfinite(Dv, where=maskv, out=np.ones(Dv.shape, dtype=bool))
        if not finite.all():
            i, j = np.argwhere(~finite)[0]
            if transposed:
                i, j = j, i
            raise ValueError(f"D must be finite on the observed entries (mask); D[{i}, {j}] is not")
        del finite
        Dw = np.array(Dv, dtype=wd, order="C", copy=True)
        notmask = ~maskv
        np.copyto(Dw, 0, where=notmask)
    else:
        maskv = notmask = None
        if not np.isfinite(Dv).all():
            i, j = np.argwhere(~np.isfinite(D))[0]
            raise ValueError(f"D must be finite on the observed entries (mask); D[{i}, {j}] is not")
        Dw = np.array(Dv, dtype=wd, order="C", copy=True)

    # The problem is homogeneous (D -> s D gives A -> s A, E -> s E), so D is scaled by a
    # power of two (exact in floating point) to a largest entry in [1, 2): entries near 1e300
    # would overflow the Gram matrix and entries near 1e-300 underflow the norms.
    peak = float(np.max(np.abs(Dw))) if Dw.size else 0.0
    if peak == 0.0:
        raise ValueError("D is zero on the observed entries; nothing to decompose")
    if not np.isfinite(peak):
        raise ValueError(f"D has entries too large for {wd} ({peak:g}); use float64")
    exponent = int(np.frexp(peak)[1]) - 1
    if exponent:
        np.ldexp(Dw, -exponent, out=Dw)
    # One BLAS thread: faster than several here (Notes, "Threads").
    with threadpool_limits(limits=1, user_api="blas"):
        A, E, it, converged, residuals, rank, fallbacks = _inexact_alm(
            Dw, notmask, lam, tol, max_iter
        )

    if converged:
        message = f"converged in {it} iterations (relative residual {residuals[-1]:.2e})"
    else:
        message = (
            f"not converged after {it} iterations "
            f"(relative residual {residuals[-1]:.2e} >= tol {tol:.1e})"
        )
    if fallbacks:
        message += f"; {fallbacks} thin-SVD fallback step(s)"
    del Dw
    if exponent:
        A, E = np.ldexp(A, exponent, out=A), np.ldexp(E, exponent, out=E)
    if transposed:
        A, E = A.T, E.T
    return RPCAResult(
        A=A,
        E=E,
        iterations=it,
        converged=converged,
        residuals=np.asarray(residuals),
        rank=rank,
        lam=lam,
        message=message,
    )


def complete_from_low_rank(
    A_group,
    d,
    observed,
    *,
    rank=None,
    tol=None,
    huber=1.345,
    irls_iter=20,
):
    """Restore sample column(s) kept out of a group from the group's low-rank column space.

    Parameters
    ----------
    A_group : (m, n) float array
        Low-rank part of the group (``RPCAResult.A``), one sample per column.
    d : (m,) or (m, k) float array
        Sample column(s) to restore; entries where ``observed`` is False may be NaN.
    observed : (m,) or (m, k) bool array
        True where d is observed (Omega of the samples), same shape as d.
    rank : int or None
        Dimension of the subspace. None: numerical rank of A_group (singular values above
        ``tol * s_max``).
    tol : float or None
        Relative singular value threshold for the numerical rank; None means
        ``max(m, n) * eps`` (as numpy.linalg.matrix_rank).
    huber : float
        Huber constant in units of the robust residual scale (1.4826 * MAD).
    irls_iter : int
        Maximum number of iteratively reweighted least-squares iterations.

    Returns
    -------
    (m,) or (m, k) float array
        ``U_r @ coef`` for every row: the restored column(s), same shape as d.

    Raises
    ------
    ValueError
        On shape or dtype mismatch, non-finite observed values, a rank outside
        ``1..min(m, n)``, or a column with fewer observed entries than the rank.

    Notes
    -----
    A sample whose matching left too much of the template missing (Sec. 3.3.2) is not put
    into the group's matrix recovery; it is restored afterwards from the group, Eq. (11):
    ``s ~ sum_i alpha_i s_i``. The left singular vectors ``U_r`` of ``A_group`` span the
    group's shapes; coefficients are fitted on the observed rows only, by least squares
    refined with Huber-weighted IRLS, so a few gross errors on observed entries do not pull
    the fit. The sample does not influence the group's statistics.
    """
    A_group = np.asarray(A_group, dtype=np.float64)
    if A_group.ndim != 2:
        raise ValueError(f"A_group must be a 2-D array, got {A_group.ndim} dimension(s)")
    if not np.isfinite(A_group).all():
        raise ValueError("A_group must be finite")
    d = np.asarray(d, dtype=np.float64)
    observed = np.asarray(observed)
    if d.ndim not in (1, 2):
        raise ValueError(f"d must be (m,) or (m, k), got {d.ndim} dimension(s)")
    if d.shape[0] != A_group.shape[0]:
        raise ValueError(f"d has {d.shape[0]} rows but A_group has {A_group.shape[0]}")
    if observed.dtype != np.bool_:
        raise ValueError(f"observed must be a boolean array, got {observed.dtype}")
    if observed.shape != d.shape:
        raise ValueError(f"observed shape {observed.shape} does not match d shape {d.shape}")
    if not np.isfinite(d[observed]).all():
        raise ValueError("d must be finite on the observed entries")
    if huber <= 0:
        raise ValueError(f"huber must be positive, got {huber!r}")
    single = d.ndim == 1
    d2 = d[:, None] if single else d
    obs2 = observed[:, None] if single else observed

    U, s, _ = np.linalg.svd(A_group, full_matrices=False)
    m, n = A_group.shape
    if rank is None:
        rtol = max(m, n) * np.finfo(np.float64).eps if tol is None else float(tol)
        rank = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
        if rank == 0:
            raise ValueError("A_group has numerical rank 0; nothing to project on")
    if int(rank) != rank or not 1 <= rank <= min(m, n):
        raise ValueError(f"rank must be an integer in 1..{min(m, n)}, got {rank!r}")
    Ur = U[:, : int(rank)]

    out = np.empty_like(d2)
    for j in range(d2.shape[1]):
        o = obs2[:, j]
        if o.sum() < rank:
            raise ValueError(
                f"column {j} of d has {int(o.sum())} observed entries, fewer than rank {rank}"
            )
        B, y = Ur[o], d2[o, j]
        coef = np.linalg.lstsq(B, y, rcond=None)[0]
        floor = np.sqrt(np.finfo(np.float64).eps) * (np.sqrt(np.mean(y * y)) + 1e-300)
        for _ in range(int(irls_iter)):
            r = y - B @ coef
            sigma = max(1.4826 * np.median(np.abs(r - np.median(r))), floor)
            ar = np.abs(r)
            wgt = np.minimum(1.0, huber * sigma / np.maximum(ar, 1e-300))
            sw = np.sqrt(wgt)
            new = np.linalg.lstsq(B * sw[:, None], y * sw, rcond=None)[0]
            done = np.linalg.norm(new - coef) <= 1e-10 * (np.linalg.norm(coef) + 1e-300)
            coef = new
            if done:
                break
        out[:, j] = Ur @ coef
    return out[:, 0] if single else out

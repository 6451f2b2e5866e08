"""Non-rigid coherent point drift (Myronenko and Song, PAMI 2010), the ``"cpd"`` model.

A Gaussian mixture centred on the template points, displaced by a smooth Gaussian-kernel
field, fitted by EM to the sample; a uniform outlier component of weight ``w`` absorbs noise
and unmatched regions. The deformation ``F_{S_T -> S_i}`` of Alg. 1 (Sec. 3.2.2) and the
non-rigid registration used for comparison (Sec. 5.1).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, sparse
from scipy.spatial import cKDTree

from intrashape.deform.base import (
    CHUNK,
    Deformation,
    DeformationModel,
    check_pair,
    identity,
    register,
    threadpool_limits,
)
from intrashape.geometry.sampling import subsample as subsample_indices
from intrashape.validate import check_positive

__all__ = ["CPD", "fit_cpd", "gaussian_kernel", "sqdist"]

#: Bytes allowed for one (M, N) float64 matrix of the CPD E-step (P and its temporaries).
CPD_MEMORY_LIMIT = 300 * 1024**2
#: Pairs farther apart than this many standard deviations ``sqrt(sigma2)`` are left out of the
#: E-step: their Gaussian weight is below ``exp(-CUTOFF_SIGMAS^2 / 2)`` (1.5e-8) of a
#: coincident pair's.
CUTOFF_SIGMAS = 6.0
#: The E-step is computed on the pairs within the cutoff (a sparse P) once they are expected
#: to be at most this fraction of all M x N pairs; before that, dense.
SPARSE_FRACTION = 0.1


def sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances, (len(a), len(b)), clipped at 0."""
    d2 = a @ b.T
    d2 *= -2.0
    d2 += np.einsum("ij,ij->i", a, a)[:, None]
    d2 += np.einsum("ij,ij->i", b, b)[None, :]
    np.maximum(d2, 0.0, out=d2)
    return d2


def gaussian_kernel(a: np.ndarray, b: np.ndarray, beta: float) -> np.ndarray:
    """Gaussian kernel ``exp(-|a_i - b_j|^2 / (2 beta^2))``, (len(a), len(b))."""
    g = sqdist(a, b)
    g *= -1.0 / (2.0 * beta * beta)
    np.exp(g, out=g)
    return g


class _CPDField:
    """T(y) = y + G(y, Y_fit) W with a Gaussian kernel of width beta (picklable)."""

    def __init__(self, basis: np.ndarray, weights: np.ndarray, beta: float):
        self.basis = basis
        self.weights = weights
        self.beta = beta

    def __call__(self, points: np.ndarray) -> np.ndarray:
        with threadpool_limits(limits=1, user_api="blas"):
            return self._apply(points)

    def _apply(self, points: np.ndarray) -> np.ndarray:
        out = points.copy()
        for start in range(0, len(points), CHUNK):
            block = points[start : start + CHUNK]
            out[start : start + CHUNK] += (
                gaussian_kernel(block, self.basis, self.beta) @ self.weights
            )
        return out


def _top_eigenpairs(
    g: np.ndarray, rank: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Top eigenpairs of a symmetric PSD matrix by randomized subspace iteration."""
    m = len(g)
    k = min(m, rank + 10)
    qmat, _ = np.linalg.qr(g @ rng.standard_normal((m, k)))
    for _ in range(3):
        qmat, _ = np.linalg.qr(g @ qmat)
    evals, evecs = np.linalg.eigh(qmat.T @ g @ qmat)
    order = np.argsort(evals)[::-1][:rank]
    evals, evecs = evals[order], evecs[:, order]
    keep = evals > max(evals[0], 1e-300) * 1e-13
    return qmat @ evecs[:, keep], evals[keep]


def fit_cpd(
    source: np.ndarray,
    target: np.ndarray,
    *,
    beta: float = 2.0,
    lam: float = 2.0,
    w: float = 0.1,
    max_iter: int = 100,
    tol: float = 1e-5,
    max_points: int = 2000,
    rank: int | None = 200,
    subsample: str = "fps",
    sigma2: float | None = None,
    seed: int = 0,
) -> Deformation:
    """Fit a non-rigid coherent point drift deformation template -> sample.

    Parameters
    ----------
    source : (M, dim) float array
        Template points (the moving GMM centroids), normalised and rigidly pre-aligned.
    target : (N, dim) float array
        Sample points (the data), same frame and dimension; may be incomplete and noisy.
    beta : float
        Width of the Gaussian kernel ``exp(-|y - y'|^2 / (2 beta^2))`` of the displacement
        field, in the units of the points (unit RMS radius after Eq. 8). Larger is smoother.
    lam : float
        Weight of the motion-coherence regulariser ``lam / 2 * tr(W^T G W)``.
    w : float
        Weight of the uniform outlier component, ``0 <= w < 1``.
    max_iter : int
        Maximum number of EM iterations.
    tol : float
        Convergence threshold on the relative change of the negative log-likelihood.
    max_points : int
        Both point sets are subsampled (seeded, see ``subsample``) to at most this many points
        for the fit. The kernel G is (M_fit, M_fit) float64 and, while the GMM is wide, the
        E-step matrix P (M_fit, N_fit) too: ``max_points=4000`` needs about 128 MB per copy.
        Once the pairs within ``CUTOFF_SIGMAS`` standard deviations are at most
        ``SPARSE_FRACTION`` of all, the E-step runs on those pairs only (a KD-tree query):
        same posteriors to within 1.5e-8 of the largest weight, a fraction of the work.
    subsample : {"fps", "random"}
        How the fit subsets are drawn: farthest-point sampling from a seeded start (default;
        near-uniform density on the surface) or uniform random choice. CPD matches point
        *densities*; a template whose vertices are dense in detailed regions (decimated meshes)
        slides tangentially towards a uniformly sampled target, which fps avoids.
    rank : int or None
        Rank of the low-rank approximation ``G ~ Q diag(lambda) Q^T`` of the (M_fit, M_fit)
        kernel matrix (top eigenpairs by seeded randomized subspace iteration), which turns the
        M-step into an O(M rank^2) Woodbury solve (Myronenko and Song, Sec. 6). The Gaussian
        kernel's spectrum decays fast (on a unit-RMS face with beta = 2, 51 of 2000 eigenvalues
        exceed 1e-9 of the largest), so 200 is exact to round-off for beta >= 1. None, or
        ``rank >= M_fit - 10``, solves the full M x M system each iteration.
    sigma2 : float or None
        Initial GMM variance; None uses the standard ``sum_mn |x_n - y_m|^2 / (dim M N)``.
        A small value (e.g. 0.01 for unit-RMS shapes) trusts the rigid pre-alignment and skips
        the coarse phase in which CPD distorts already-aligned open surfaces.
    seed : int
        Seed of the subsampling and of the randomized eigen-decomposition.

    Returns
    -------
    Deformation
        ``method="cpd"``; callable as ``T(y) = y + G(y, Y_fit) W`` on any (k, dim) points, where
        ``Y_fit`` (M_fit, dim) are the subsampled template points and ``W`` (M_fit, dim) the fitted
        coefficients. ``details`` holds ``sigma2``, ``n_fit_source``, ``n_fit_target``.

    Notes
    -----
    Standard EM of Myronenko and Song (2010), Fig. 4 of their paper: ``sigma2`` is initialised to
    ``sum_mn |x_n - y_m|^2 / (dim M N)``; the E-step posterior is
    ``P_mn = exp(-|x_n - T(y_m)|^2 / 2 sigma2) / (sum_k exp(...) + c)`` with
    ``c = (2 pi sigma2)^(dim/2) w / (1 - w) M / N`` (pairs farther apart than
    ``CUTOFF_SIGMAS * sqrt(sigma2)`` contribute nothing once the E-step is sparse); the
    M-step solves ``(diag(P 1) G + lam sigma2 I) W = P X - diag(P 1) Y`` and updates ``sigma2``.
    This is the deformation ``F_{S_T -> S_i}`` of Alg. 1 (Sec. 3.2.2) and the non-rigid
    registration used for comparison (Sec. 5.1).

    BLAS is limited to one thread during the fit (threadpoolctl): the EM loop is many
    medium-size products and solves, which a threaded BLAS slows down on a shared machine
    (measured in ``benchmarks/README.md``).

    References
    ----------
    .. [1] A. Myronenko and X. Song, "Point set registration: coherent point drift", IEEE
       PAMI 32(12), 2010.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _fit_cpd(
            source, target, beta, lam, w, max_iter, tol, max_points, rank, subsample, sigma2, seed
        )


def _fit_cpd(
    source, target, beta, lam, w, max_iter, tol, max_points, rank, subsample, sigma2_init, seed
) -> Deformation:
    src, tgt = check_pair(source, target)
    beta = check_positive(beta, "beta")
    lam = check_positive(lam, "lam")
    tol = check_positive(tol, "tol")
    w = float(w)
    if not (0.0 <= w < 1.0):
        raise ValueError(f"w (outlier weight) must satisfy 0 <= w < 1, got {w}")
    if int(max_iter) < 1:
        raise ValueError(f"max_iter must be >= 1, got {max_iter}")
    max_points = int(max_points)
    if max_points < 1:
        raise ValueError(f"max_points must be >= 1, got {max_points}")
    if subsample not in ("fps", "random"):
        raise ValueError(f"subsample must be 'fps' or 'random', got {subsample!r}")
    rng = np.random.default_rng(seed)
    y = src[subsample_indices(src, max_points, rng, subsample)]
    x = tgt[subsample_indices(tgt, max_points, rng, subsample)]
    m, dim = y.shape
    n = len(x)
    if 8 * m * n * 2 > CPD_MEMORY_LIMIT:
        raise ValueError(
            f"max_points={max_points} makes the CPD matrix P {m} x {n} exceed "
            f"{CPD_MEMORY_LIMIT // 1024**2} MB; lower max_points"
        )

    g = gaussian_kernel(y, y, beta)
    if rank is not None and int(rank) < 1:
        raise ValueError(f"rank must be >= 1 or None, got {rank}")
    low_rank = rank is not None and int(rank) < m - 10
    if low_rank:
        qmat, evals = _top_eigenpairs(g, int(rank), rng)
        del g
    wcoef = np.zeros((m, dim))
    ty = y.copy()
    xx = np.einsum("ij,ij->i", x, x)
    x_tree = cKDTree(x)
    sigma2 = float((n * np.sum(y * y) + m * np.sum(xx) - 2.0 * x.sum(0) @ y.sum(0)) / (dim * m * n))
    if sigma2_init is not None:
        sigma2 = check_positive(sigma2_init, "sigma2")
    if not sigma2 > 0:
        return Deformation("cpd", False, 0, "degenerate input: all points coincide", dim, identity)
    sigma2_floor = 1e-10
    nll_old = np.inf
    converged = False
    message = f"not converged after {max_iter} EM iterations"
    iteration = 0
    for iteration in range(1, int(max_iter) + 1):
        c = (2.0 * np.pi * sigma2) ** (dim / 2.0) * w / (1.0 - w) * m / n
        radius = CUTOFF_SIGMAS * np.sqrt(sigma2)
        probe = ty[:: max(1, m // 64)]
        near = x_tree.query_ball_point(probe, radius, return_length=True)
        if near.mean() <= SPARSE_FRACTION * n:
            p1, pt1, px, den = _sparse_e_step(ty, x, x_tree, radius, sigma2, c)
        else:
            p1, pt1, px, den = _dense_e_step(ty, x, sigma2, c)
        n_p = float(p1.sum())
        if not n_p > 1e-12:
            message = f"EM collapsed at iteration {iteration}: no target point is explained"
            break
        if low_rank:
            qw = qmat.T @ wcoef
            reg = float(np.sum(evals[:, None] * qw * qw))
        else:
            reg = float(np.sum(wcoef * (g @ wcoef)))
        nll = -float(np.sum(np.log(den))) + dim * n / 2.0 * np.log(sigma2) + lam / 2.0 * reg
        # M-step: (diag(P1) G + lam sigma2 I) W = PX - diag(P1) Y.
        rhs = px - p1[:, None] * y
        s2l = lam * sigma2
        try:
            if low_rank:
                u = p1[:, None] * qmat
                inner = qmat.T @ u
                inner[np.diag_indices_from(inner)] += s2l / evals
                wnew = (rhs - u @ linalg.solve(inner, qmat.T @ rhs, check_finite=False)) / s2l
            else:
                a = g * p1[:, None]
                a[np.diag_indices_from(a)] += s2l
                wnew = linalg.solve(a, rhs, check_finite=False)
        except linalg.LinAlgError as exc:  # pragma: no cover - guarded by lam * sigma2 > 0
            message = f"M-step solve failed at iteration {iteration}: {exc}"
            break
        if not np.all(np.isfinite(wnew)):
            message = f"non-finite coefficients at iteration {iteration}"
            break
        wcoef = wnew
        if low_rank:
            ty = y + qmat @ (evals[:, None] * (qmat.T @ wcoef))
        else:
            ty = y + g @ wcoef
        sigma2 = float(
            (pt1 @ xx - 2.0 * np.sum(px * ty) + p1 @ np.einsum("ij,ij->i", ty, ty)) / (n_p * dim)
        )
        if not np.isfinite(sigma2):
            message = f"non-finite sigma2 at iteration {iteration}"
            break
        change = abs(nll_old - nll) / max(abs(nll), 1e-12)
        nll_old = nll
        if sigma2 <= sigma2_floor:
            sigma2 = sigma2_floor
            converged = True
            message = f"converged: sigma2 reached {sigma2_floor:g} at iteration {iteration}"
            break
        if change < tol:
            converged = True
            message = f"converged: relative NLL change {change:.2e} < tol at iteration {iteration}"
            break
    if low_rank:
        # Nystrom-consistent coefficients: G_full(Y, Y) Q Q^T W = Q diag(lambda) Q^T W.
        wcoef = qmat @ (qmat.T @ wcoef)
    apply = _CPDField(y, wcoef, beta) if np.all(np.isfinite(wcoef)) else identity
    return Deformation(
        "cpd",
        converged,
        iteration,
        message,
        dim,
        apply,
        {
            "sigma2": sigma2,
            "n_fit_source": m,
            "n_fit_target": n,
            "rank": int(len(evals)) if low_rank else m,
        },
    )


def _dense_e_step(ty, x, sigma2, c):
    """E-step on all pairs: ``P 1``, ``P^T 1``, ``P X`` and the denominators (n,)."""
    p = sqdist(ty, x)  # (m, n), computed in place to keep one buffer
    p *= -1.0 / (2.0 * sigma2)
    np.exp(p, out=p)
    den = np.maximum(p.sum(axis=0) + c, np.finfo(float).tiny)
    p /= den[None, :]
    return p.sum(axis=1), p.sum(axis=0), p @ x, den


def _sparse_e_step(ty, x, x_tree, radius, sigma2, c):
    """E-step on the pairs closer than ``radius`` (the others' weights are below round-off)."""
    m, n = len(ty), len(x)
    pairs = cKDTree(ty).sparse_distance_matrix(x_tree, radius, output_type="ndarray")
    i, j = pairs["i"], pairs["j"]
    val = np.exp(pairs["v"] ** 2 * (-1.0 / (2.0 * sigma2)))
    den = np.maximum(np.bincount(j, val, minlength=n) + c, np.finfo(float).tiny)
    val /= den[j]
    p = sparse.csr_matrix((val, (i, j)), shape=(m, n))
    return np.bincount(i, val, minlength=m), np.bincount(j, val, minlength=n), p @ x, den


@register
class CPD(DeformationModel):
    """Coherent point drift; parameters as :func:`fit_cpd`."""

    name = "cpd"

    def fit(self, source, target, *, source_faces=None, landmarks=None, seed=0) -> Deformation:
        """Fit :func:`fit_cpd` with the stored parameters."""
        return fit_cpd(source, target, seed=seed, **self.params)

"""Non-rigid deformation of the template towards a sample (Alg. 1, Eq. 9, Sec. 5.1).

Three deformation models are offered, all fitted template -> sample on shapes that are already
normalised (centred, unit RMS radius, Eq. 8) and rigidly pre-aligned (Sec. 3.2.1):

``"cpd"``
    Non-rigid coherent point drift (Myronenko and Song, PAMI 2010): a Gaussian mixture centred
    on the template points, displaced by a smooth Gaussian-kernel field, fitted by EM to the
    sample; a uniform outlier component of weight ``w`` absorbs noise and unmatched regions.
``"mls"``
    Affine moving least squares on control points (Eq. 9; Schaefer et al. 2006, Cuno et al.
    2007 in 3D), with inverse-distance weights ``1 / d(x, p_i)^(2 alpha)`` where ``d`` is the
    geodesic distance on the template (``intrashape.geodesic``).
``"contour"``
    Ordered 2D contours only: order-preserving contour matching guiding the same MLS map with
    arc-length weights (``intrashape.contour``, Sec. 5.1).
``"none"``
    The identity (rigid alignment only), the baseline.

Every fit returns a :class:`Deformation`: a callable that maps ANY points near the template
(not only the subsample it was fitted on) to their deformed positions. The correspondences of
Alg. 1 are then nearest neighbours of the deformed template points on the sample
(``intrashape.correspond.match_points``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import linalg
from scipy.spatial import cKDTree

from intrashape import geodesic
from intrashape.template import farthest_point_sample

try:  # a scikit-learn dependency; limits BLAS threads during the many small solves
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover
    from contextlib import nullcontext

    def threadpool_limits(*args, **kwargs):  # noqa: D103
        return nullcontext()


__all__ = [
    "Deformation",
    "fit_cpd",
    "fit_deformation",
    "fit_mls",
    "mls_affine",
    "METHODS",
]

METHODS = ("none", "cpd", "mls", "contour")

#: Bytes allowed for one (M, N) float64 matrix of the CPD E-step (P and its temporaries).
_CPD_MEMORY_LIMIT = 300 * 1024**2
_CHUNK = 4096


@dataclass(frozen=True, eq=False)
class Deformation:
    """A fitted template -> sample deformation, callable on any points near the template.

    Attributes
    ----------
    method : str
        ``"none"``, ``"cpd"`` or ``"mls"``.
    converged : bool
        Whether the fit met its convergence criterion; ``bool(deformation)`` returns it.
    iterations : int
        Iterations used (EM iterations for CPD; 0 for closed-form fits).
    message : str
        Human-readable outcome, e.g. why a fit did not converge.
    dim : int
        Dimension (2 or 3) of the points the deformation accepts.
    details : dict
        Method-specific diagnostics (CPD: ``sigma2``, ``n_fit_source``, ``n_fit_target``;
        MLS: ``control_source`` (K, dim), ``control_target`` (K, dim), ``alpha``, ``distance``).

    Notes
    -----
    A deformation that did not converge is still callable (it applies the last iterate) so
    that a caller may inspect it; a numerical failure applies the identity. Check ``bool()``.
    """

    method: str
    converged: bool
    iterations: int
    message: str
    dim: int
    _apply: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    details: dict[str, Any] = field(default_factory=dict, repr=False)

    def __bool__(self) -> bool:
        return bool(self.converged)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Deform points.

        Parameters
        ----------
        points : (k, dim) float array
            Points near the template, in the template's (normalised) frame.

        Returns
        -------
        (k, dim) float64 array
            Deformed positions, in the sample's frame.
        """
        pts = _as_points(points, "points", dim=self.dim)
        if len(pts) == 0:
            return pts.copy()
        return self._apply(pts)


# ----------------------------------------------------------------------------- validation


def _as_points(
    points: Any, name: str, *, dim: int | None = None, min_points: int = 0
) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a (n_points, dim) array, got shape {arr.shape}")
    if arr.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have dim 2 or 3 columns, got {arr.shape[1]}")
    if dim is not None and arr.shape[1] != dim:
        raise ValueError(f"{name} has dim {arr.shape[1]}, expected {dim}")
    if len(arr) < min_points:
        raise ValueError(f"{name} needs at least {min_points} points, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite coordinates")
    return arr


def _check_pair(source: Any, target: Any) -> tuple[np.ndarray, np.ndarray]:
    src = _as_points(source, "source", min_points=1)
    tgt = _as_points(target, "target", dim=src.shape[1], min_points=1)
    return src, tgt


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return value


def _subsample(
    points: np.ndarray, max_points: int, rng: np.random.Generator, how: str = "fps"
) -> np.ndarray:
    n = len(points)
    if n <= max_points:
        return np.arange(n)
    if how == "fps":
        return np.sort(farthest_point_sample(points, max_points, rng))
    return np.sort(rng.choice(n, size=max_points, replace=False))


def _sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances, (len(a), len(b)), clipped at 0."""
    d2 = a @ b.T
    d2 *= -2.0
    d2 += np.einsum("ij,ij->i", a, a)[:, None]
    d2 += np.einsum("ij,ij->i", b, b)[None, :]
    np.maximum(d2, 0.0, out=d2)
    return d2


def _gaussian_kernel(a: np.ndarray, b: np.ndarray, beta: float) -> np.ndarray:
    g = _sqdist(a, b)
    g *= -1.0 / (2.0 * beta * beta)
    np.exp(g, out=g)
    return g


def _identity(points: np.ndarray) -> np.ndarray:
    return points.copy()


# ----------------------------------------------------------------------------- CPD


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
        for start in range(0, len(points), _CHUNK):
            block = points[start : start + _CHUNK]
            out[start : start + _CHUNK] += (
                _gaussian_kernel(block, self.basis, self.beta) @ self.weights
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
        for the fit; the E-step matrix P is (M_fit, N_fit) float64, so
        ``max_points=2000`` needs about 32 MB per copy.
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
    ``c = (2 pi sigma2)^(dim/2) w / (1 - w) M / N``; the M-step solves
    ``(diag(P 1) G + lam sigma2 I) W = P X - diag(P 1) Y`` and updates ``sigma2``.
    This is the deformation ``F_{S_T -> S_i}`` of Alg. 1 (Sec. 3.2.2) and the non-rigid
    registration used for comparison (Sec. 5.1).

    BLAS is limited to one thread during the fit (threadpoolctl): the EM loop is many
    medium-size products and solves, and on a shared 4-core machine a threaded BLAS made the
    fit 14x slower (26 s vs 1.9 s for 20 iterations at 2000 points).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _fit_cpd(
            source, target, beta, lam, w, max_iter, tol, max_points, rank, subsample, sigma2, seed
        )


def _fit_cpd(
    source, target, beta, lam, w, max_iter, tol, max_points, rank, subsample, sigma2_init, seed
) -> Deformation:
    src, tgt = _check_pair(source, target)
    beta = _positive(beta, "beta")
    lam = _positive(lam, "lam")
    tol = _positive(tol, "tol")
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
    y = src[_subsample(src, max_points, rng, subsample)]
    x = tgt[_subsample(tgt, max_points, rng, subsample)]
    m, dim = y.shape
    n = len(x)
    if 8 * m * n * 2 > _CPD_MEMORY_LIMIT:
        raise ValueError(
            f"max_points={max_points} makes the CPD matrix P {m} x {n} exceed "
            f"{_CPD_MEMORY_LIMIT // 1024**2} MB; lower max_points"
        )

    g = _gaussian_kernel(y, y, beta)
    if rank is not None and int(rank) < 1:
        raise ValueError(f"rank must be >= 1 or None, got {rank}")
    low_rank = rank is not None and int(rank) < m - 10
    if low_rank:
        qmat, evals = _top_eigenpairs(g, int(rank), rng)
        del g
    wcoef = np.zeros((m, dim))
    ty = y.copy()
    xx = np.einsum("ij,ij->i", x, x)
    sigma2 = float((n * np.sum(y * y) + m * np.sum(xx) - 2.0 * x.sum(0) @ y.sum(0)) / (dim * m * n))
    if sigma2_init is not None:
        sigma2 = _positive(sigma2_init, "sigma2")
    if not sigma2 > 0:
        return Deformation("cpd", False, 0, "degenerate input: all points coincide", dim, _identity)
    sigma2_floor = 1e-10
    nll_old = np.inf
    converged = False
    message = f"not converged after {max_iter} EM iterations"
    iteration = 0
    for iteration in range(1, int(max_iter) + 1):
        # E-step: P (m, n), computed in place to keep one (m, n) buffer.
        p = _sqdist(ty, x)
        p *= -1.0 / (2.0 * sigma2)
        np.exp(p, out=p)
        c = (2.0 * np.pi * sigma2) ** (dim / 2.0) * w / (1.0 - w) * m / n
        den = p.sum(axis=0) + c
        den = np.maximum(den, np.finfo(float).tiny)
        p /= den[None, :]
        p1 = p.sum(axis=1)
        pt1 = p.sum(axis=0)
        px = p @ x
        del p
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
    apply = _CPDField(y, wcoef, beta) if np.all(np.isfinite(wcoef)) else _identity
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


# ----------------------------------------------------------------------------- MLS (Eq. 9)


def mls_affine(
    points: np.ndarray,
    control_source: np.ndarray,
    control_target: np.ndarray,
    distances: np.ndarray,
    *,
    alpha: float = 1.0,
    regularization: float = 1e-3,
) -> np.ndarray:
    """Evaluate the affine moving-least-squares deformation of Eq. (9) at given points.

    Parameters
    ----------
    points : (k, dim) float array
        Points x to deform.
    control_source : (K, dim) float array
        Control points p_i on the template.
    control_target : (K, dim) float array
        Their deformed positions q_i on the sample.
    distances : (k, K) float array
        d(x, p_i) for every point and control point (geodesic or Euclidean), >= 0.
    alpha : float
        Exponent of the weights ``1 / d^(2 alpha)``.
    regularization : float
        Tikhonov weight mu pulling the linear part towards the identity in directions the
        weighted control points do not span: ``M = (A + mu' I)^-1 (B + mu' I)`` with
        ``mu' = regularization * trace(A) / dim``; 0 gives plain Eq. (9).

    Returns
    -------
    (k, dim) float64 array
        F_x(x) for each point.

    Notes
    -----
    For each x, Eq. (9) with an affine ``F_x(v) = v M + T`` (row vectors) has the closed form
    of Schaefer et al. (2006): with ``w_i = d(x, p_i)^(-2 alpha)``, weighted centroids
    ``p*``, ``q*`` and ``p^_i = p_i - p*``, ``q^_i = q_i - q*``,
    ``M = (sum_i w_i p^_i^T p^_i)^-1 sum_i w_i p^_i^T q^_i`` and ``F_x(x) = (x - p*) M + q*``.
    The squared residual is minimised (as in Schaefer et al.; Eq. (9) prints the norm
    without the square). Weights are normalised per point by the smallest distance, so a
    point on a control point (d = 0) is mapped to its q_i.
    """
    x = np.asarray(points, dtype=np.float64)
    p = np.asarray(control_source, dtype=np.float64)
    q = np.asarray(control_target, dtype=np.float64)
    dist = np.asarray(distances, dtype=np.float64)
    k, dim = x.shape
    out = np.empty_like(x)
    pp = np.einsum("ia,ib->iab", p, p).reshape(len(p), dim * dim)
    pq = np.einsum("ia,ib->iab", p, q).reshape(len(p), dim * dim)
    eye = np.eye(dim)
    for start in range(0, k, _CHUNK):
        sl = slice(start, start + _CHUNK)
        d = dist[sl]
        dmin = d.min(axis=1, keepdims=True)
        tiny = 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(d <= tiny, 1.0, np.maximum(dmin, tiny) / np.maximum(d, tiny))
        # exact hits: only the coinciding control points get weight 1, the rest their ratio.
        hit = dmin[:, 0] <= tiny
        if np.any(hit):
            ratio[hit] = np.where(d[hit] <= tiny, 1.0, tiny / np.maximum(d[hit], tiny))
        wts = ratio ** (2.0 * alpha)
        wts /= wts.sum(axis=1, keepdims=True)
        pstar = wts @ p
        qstar = wts @ q
        a = (wts @ pp).reshape(-1, dim, dim) - np.einsum("ka,kb->kab", pstar, pstar)
        b = (wts @ pq).reshape(-1, dim, dim) - np.einsum("ka,kb->kab", pstar, qstar)
        mu = regularization * np.trace(a, axis1=1, axis2=2) / dim
        mu = np.maximum(mu, 1e-15)[:, None, None]
        mat = np.linalg.solve(a + mu * eye, b + mu * eye)
        out[sl] = np.einsum("ka,kab->kb", x[sl] - pstar, mat) + qstar
    return out


class MLSField:
    """Picklable MLS deformation: distance field + control points."""

    def __init__(self, field_, p, q, alpha, regularization):
        self.field = field_
        self.p = p
        self.q = q
        self.alpha = alpha
        self.regularization = regularization

    def __call__(self, points: np.ndarray) -> np.ndarray:
        with threadpool_limits(limits=1, user_api="blas"):
            return self._apply(points)

    def _apply(self, points: np.ndarray) -> np.ndarray:
        out = np.empty_like(points)
        for start in range(0, len(points), _CHUNK):
            block = points[start : start + _CHUNK]
            out[start : start + _CHUNK] = mls_affine(
                block,
                self.p,
                self.q,
                self.field(block),
                alpha=self.alpha,
                regularization=self.regularization,
            )
        return out


def fit_mls(
    source: np.ndarray,
    target: np.ndarray,
    *,
    source_faces: np.ndarray | None = None,
    landmarks: tuple[np.ndarray, np.ndarray] | None = None,
    alpha: float = 1.0,
    distance: str = "auto",
    n_control: int | None = None,
    init: str = "cpd",
    snap: bool = True,
    reject: float = 3.0,
    regularization: float = 1e-3,
    refine_iter: int = 5,
    patch_radius: float = 2.0,
    rings: int = 3,
    cpd_params: dict[str, Any] | None = None,
    seed: int = 0,
) -> Deformation:
    """Fit the affine MLS deformation of Eq. (9) template -> sample.

    Parameters
    ----------
    source : (M, dim) float array
        Template points (mesh vertices, contour points or a point cloud), normalised and
        rigidly pre-aligned.
    target : (N, dim) float array
        Sample points in the same frame.
    source_faces : (n_faces, 3) int array or None
        Template triangles; enables geodesic distances (Dijkstra on the edge graph).
    landmarks : tuple of two (K, dim) float arrays or None
        ``(p, q)``: control points on the template and their positions on the sample (the
        paper's manual picks). When None they are chosen automatically (see Notes).
    alpha : float
        Weight exponent of Eq. (9).
    distance : {"auto", "geodesic", "arclength", "euclidean"}
        d(x, p_i). "auto" is "geodesic" with faces, else "euclidean". "arclength" treats the
        source as an ordered closed 2D/3D contour (geodesic along the curve).
    n_control : int or None
        Number of automatic control points (farthest-point samples of the template);
        default 150 in 3D, 48 in 2D.
    init : {"cpd", "nearest"}
        Automatic q_i: positions of p_i under a CPD fit (default), or nearest target points
        of p_i after the rigid alignment only.
    snap : bool
        Move each automatic q_i onto its nearest target point.
    reject : float
        Automatic control points whose snapping distance exceeds ``reject`` times the median
        snapping distance are dropped (they lie over a missing region); 0 disables.
    regularization : float
        See :func:`mls_affine`.
    refine_iter : int
        Automatic mode only: iterations of the local rigid refinement of the q_i (each patch
        of the deformed template around p_i is rigidly fitted to its nearest target points and
        moves q_i); 0 disables.
    patch_radius : float
        Radius of those patches, in units of the median control-point spacing.
    rings : int
        Graph neighbourhood for geodesic distances (see ``geodesic.mesh_graph``).
    cpd_params : dict or None
        Keyword arguments for :func:`fit_cpd` when ``init="cpd"``; ``sigma2`` defaults to 0.01
        here (the shapes are rigidly pre-aligned; on the face benchmark the standard
        initialisation left the CPD correspondence error at 0.045 vs 0.020, f18 vs itself).
    seed : int
        Seed of the farthest-point start and of the CPD subsampling.

    Returns
    -------
    Deformation
        ``method="mls"``; callable on any (k, dim) points: each query point's distances to the
        control points are the geodesic distances from its nearest template vertex, floored by
        the Euclidean distance (a geodesic is never shorter than the chord).

    Notes
    -----
    Eq. (9) needs sparse correspondences p_i -> q_i; the paper picks them by hand. Automatic
    mode: ``n_control`` farthest-point samples p_i on the template; q_i = T_cpd(p_i) from a CPD
    fit (``init="cpd"``) or the nearest target point (``init="nearest"``); optionally snapped to
    the nearest target point, with a robust rejection of control points that have no target
    nearby (the missing region); then ``refine_iter`` rounds of local rigid patch fits (see
    ``refine_iter``). Alg. 1 then deforms the template with this MLS map.
    """
    src, tgt = _check_pair(source, target)
    dim = src.shape[1]
    alpha = _positive(alpha, "alpha")
    if regularization < 0 or not np.isfinite(regularization):
        raise ValueError(f"regularization must be >= 0, got {regularization}")
    if distance not in ("auto", "geodesic", "arclength", "euclidean"):
        raise ValueError(
            f"distance must be 'auto', 'geodesic', 'arclength' or 'euclidean', got {distance!r}"
        )
    if distance == "auto":
        distance = "geodesic" if source_faces is not None else "euclidean"
    if distance == "geodesic" and source_faces is None:
        raise ValueError("distance='geodesic' needs source_faces (use 'arclength' for contours)")
    rng = np.random.default_rng(seed)
    details: dict[str, Any] = {"alpha": alpha, "distance": distance}
    msg_parts = []
    converged = True

    if landmarks is not None:
        if not (isinstance(landmarks, (tuple, list)) and len(landmarks) == 2):
            raise ValueError("landmarks must be a pair (p, q) of (K, dim) arrays")
        p = _as_points(landmarks[0], "landmarks[0] (p)", dim=dim, min_points=dim + 1)
        q = _as_points(landmarks[1], "landmarks[1] (q)", dim=dim, min_points=dim + 1)
        if p.shape != q.shape:
            raise ValueError(f"landmarks p and q differ in shape: {p.shape} vs {q.shape}")
        msg_parts.append(f"{len(p)} given landmarks")
    else:
        if init not in ("cpd", "nearest"):
            raise ValueError(f"init must be 'cpd' or 'nearest', got {init!r}")
        k = n_control if n_control is not None else (150 if dim == 3 else 48)
        if int(k) < dim + 1:
            raise ValueError(f"n_control must be >= {dim + 1}, got {k}")
        p = src[farthest_point_sample(src, int(k), rng)]
        if init == "cpd":
            cpd = fit_cpd(src, tgt, seed=seed, **({"sigma2": 0.01} | (cpd_params or {})))
            q = cpd(p)
            converged = cpd.converged
            msg_parts.append(f"q from CPD ({cpd.message})")
            details["cpd"] = cpd
        else:
            q = p.copy()
            msg_parts.append("q from nearest neighbours")
        if snap or init == "nearest":
            dsnap, idx = cKDTree(tgt).query(q)
            q = tgt[idx]
            if reject and reject > 0 and len(p) > dim + 1:
                med = float(np.median(dsnap))
                keep = dsnap <= reject * max(med, 1e-12)
                if keep.sum() >= dim + 1:
                    p, q = p[keep], q[keep]
                    msg_parts.append(f"{int((~keep).sum())} control points rejected")
        msg_parts.append(f"{len(p)} automatic control points")

    if distance == "geodesic":
        field_ = geodesic.SurfaceDistance.from_mesh(src, source_faces, p, rings=rings)
    elif distance == "arclength":
        field_ = geodesic.SurfaceDistance.from_contour(src, p)
    else:
        field_ = geodesic.SurfaceDistance.euclidean(p)
    iterations = 0
    if landmarks is None and int(refine_iter) > 0:
        with threadpool_limits(limits=1, user_api="blas"):
            q, iterations = refine_local_rigid(
                src,
                tgt,
                p,
                q,
                field_,
                alpha,
                float(regularization),
                int(refine_iter),
                _positive(patch_radius, "patch_radius"),
            )
        msg_parts.append(f"{iterations} local rigid refinement iterations")
    details.update({"control_source": p, "control_target": q})
    apply = MLSField(field_, p, q, alpha, float(regularization))
    message = "MLS (Eq. 9): " + "; ".join(msg_parts)
    return Deformation("mls", converged, iterations, message, dim, apply, details)


def _kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation r and translation t minimising |a r^T + t - b| (row vectors)."""
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(u @ vt))
    corr = np.eye(a.shape[1])
    corr[-1, -1] = d
    r = (u @ corr @ vt).T
    return r, cb - ca @ r.T


def refine_local_rigid(src, tgt, p, q, field_, alpha, regularization, n_iter, radius):
    """Move each q_i by the rigid motion that best aligns its deformed template patch.

    The template vertices within a patch radius (``radius`` x the median control-point spacing,
    in the MLS distance) of p_i are deformed with the current MLS map, paired with their nearest
    target points (pairs farther than 3 x the median pair distance are rejected: holes, noise),
    and a rigid Kabsch fit of the patch moves q_i. Local rigid transformations guiding the
    deformation, as in the registration of Sec. 5.1.
    """
    dist = field_(src)  # (n, K)
    spacing = np.median(cKDTree(p).query(p, k=2)[0][:, 1])
    members = [np.flatnonzero(dist[:, i] <= radius * spacing) for i in range(len(p))]
    tree = cKDTree(tgt)
    it = 0
    for _ in range(n_iter):
        it += 1
        deformed = mls_affine(src, p, q, dist, alpha=alpha, regularization=regularization)
        dnn, nn = tree.query(deformed)
        good = dnn <= 3.0 * max(float(np.median(dnn)), 1e-12)
        qnew = q.copy()
        for i, idx in enumerate(members):
            idx = idx[good[idx]]
            if len(idx) < 10:
                continue
            r, t = _kabsch(deformed[idx], tgt[nn[idx]])
            qnew[i] = q[i] @ r.T + t
        step = float(np.abs(qnew - q).max())
        q = qnew
        if step < 1e-4:
            break
    return q, it


# ----------------------------------------------------------------------------- dispatch


def fit_deformation(
    method: str,
    source: np.ndarray,
    target: np.ndarray,
    *,
    source_faces: np.ndarray | None = None,
    landmarks: tuple[np.ndarray, np.ndarray] | None = None,
    seed: int = 0,
    **params: Any,
) -> Deformation:
    """Fit the template -> sample deformation F of Alg. 1 with the chosen method.

    Parameters
    ----------
    method : {"none", "cpd", "mls", "contour"}
        "none": identity (rigid alignment only); "cpd": :func:`fit_cpd`;
        "mls": :func:`fit_mls` (Eq. 9); "contour" (ordered 2D contours only):
        :func:`intrashape.contour.fit_contour` (Sec. 5.1).
    source : (M, dim) float array
        Template points, normalised and rigidly pre-aligned (dim 2 or 3).
    target : (N, dim) float array
        Sample points in the same frame.
    source_faces : (n_faces, 3) int array or None
        Template triangles (used by "mls" for geodesic distances; ignored by the others).
    landmarks : tuple of two (K, dim) float arrays or None
        Control point pairs (p on the template, q on the sample) for "mls".
    seed : int
        Seed for every random choice of the fit.
    **params
        Method parameters, passed to :func:`fit_cpd`, :func:`fit_mls` or
        :func:`intrashape.contour.fit_contour`.

    Returns
    -------
    Deformation
        Callable on any (k, dim) points near the template.

    Raises
    ------
    ValueError
        Unknown method, bad shapes, non-finite values, dimension mismatch, bad faces.
    """
    if method not in METHODS:
        raise ValueError(f"unknown deformation method {method!r}; valid: {', '.join(METHODS)}")
    src, tgt = _check_pair(source, target)
    if source_faces is not None:
        geodesic.check_faces(source_faces, len(src), "source_faces")
    if method == "none":
        if params:
            raise ValueError(f"method 'none' takes no parameters, got {sorted(params)}")
        return Deformation(
            "none", True, 0, "identity (rigid alignment only)", src.shape[1], _identity
        )
    if method == "cpd":
        if landmarks is not None:
            raise ValueError("method 'cpd' does not use landmarks")
        return fit_cpd(src, tgt, seed=seed, **params)
    if method == "contour":
        if landmarks is not None:
            raise ValueError("method 'contour' does not use landmarks")
        if src.shape[1] != 2:
            raise ValueError(
                "method 'contour' registers ordered 2D contours; use 'mls' or 'cpd' for 3D"
            )
        from intrashape.contour import fit_contour  # contour builds on this module

        return fit_contour(src, tgt, seed=seed, **params)
    return fit_mls(src, tgt, source_faces=source_faces, landmarks=landmarks, seed=seed, **params)

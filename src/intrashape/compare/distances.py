"""Distance matrix of restored shapes in template order and its dendrogram order (Fig. 18).

Lu et al. (Sec. 5) start the comparison with "a proper metric d : S x S -> R" collected into a
distance matrix (Fig. 18). After restoration every sample is an (M, dim) array in the common
template order and frame, so the natural metric is the root-mean-square distance between
corresponding points, no matching needed:

    d(i, j) = sqrt( sum_k w_ik w_jk ||P_i[k] - P_j[k]||^2 / sum_k w_ik w_jk ),

with optional per-point trust weights ``w`` in [0, 1] (1 everywhere gives the plain RMS).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import leaves_list, linkage
from scipy.spatial.distance import squareform

from intrashape.geometry.transforms import fit_similarity
from intrashape.validate import check_choice, check_positive, check_stack

__all__ = [
    "CommonFrame",
    "DendrogramOrder",
    "common_frame",
    "dendrogram_order",
    "rms_distance_matrix",
]


def _check(P, weights):
    P = check_stack(P, "P", min_items=2)
    if weights is None:
        return P, None
    W = np.asarray(weights, dtype=float)
    if W.shape == (P.shape[1],):
        W = np.broadcast_to(W, P.shape[:2])
    if W.shape != P.shape[:2]:
        raise ValueError(
            f"weights must be (n_points,) or (n_samples, n_points) = {P.shape[:2]}, got {W.shape}"
        )
    if not np.all(np.isfinite(W)) or W.min() < 0 or W.max() > 1:
        raise ValueError("weights must lie in [0, 1]")
    return P, np.ascontiguousarray(W)


def rms_distance_matrix(P, weights=None, *, method="gram") -> np.ndarray:
    """Pairwise RMS point distances of shapes in template order (Fig. 18).

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
        Samples in the common template order and aligned frame.
    weights : (n_points,) or (n_samples, n_points) float array in [0, 1], optional
        Trust of each point (e.g. 1 - restoration confidence where the measurement is kept);
        a pair of points counts with weight ``w_ik w_jk``.
    method : {"gram", "direct"}
        ``"gram"``: matrix products (O(N^2 M dim) time, O(N M) memory), after subtracting the
        mean shape to limit cancellation; ``"direct"``: one row at a time, exact to rounding
        of the differences, a few times slower.

    Returns
    -------
    (n_samples, n_samples) float array
        Symmetric, zero diagonal, in the units of P. A pair with no common weight gets NaN.

    Raises
    ------
    ValueError
        If P is not (N, M, 2|3) with N >= 2, not finite, or the weights are malformed or
        outside [0, 1]; if ``method`` is unknown.

    Notes
    -----
    Gram form: with ``S_ik = ||P_ik||^2``, the numerator is
    ``(W o S) W^T + W (W o S)^T - 2 sum_d (W o P_d)(W o P_d)^T`` and the denominator
    ``W W^T``.
    """
    P, W = _check(P, weights)
    N, M, dim = P.shape
    if method == "direct":
        out = np.zeros((N, N))
        for i in range(N):
            d2 = np.sum((P - P[i]) ** 2, axis=2)  # (N, M)
            if W is None:
                out[i] = np.sqrt(d2.mean(axis=1))
            else:
                w = W * W[i]
                den = w.sum(axis=1)
                with np.errstate(invalid="ignore", divide="ignore"):
                    out[i] = np.sqrt(np.where(den > 0, (w * d2).sum(axis=1) / den, np.nan))
        return 0.5 * (out + out.T)
    check_choice(method, "method", ("gram", "direct"))
    Q = P - P.mean(axis=0)
    if W is None:
        X = Q.reshape(N, -1)
        sq = np.sum(X**2, axis=1)
        d2 = (sq[:, None] + sq[None, :] - 2 * X @ X.T) / M
    else:
        S = np.sum(Q**2, axis=2)
        WS = W * S
        num = WS @ W.T + W @ WS.T
        for d in range(dim):
            WP = W * Q[:, :, d]
            num -= 2 * WP @ WP.T
        den = W @ W.T
        with np.errstate(invalid="ignore", divide="ignore"):
            d2 = np.where(den > 0, num / den, np.nan)
    d2 = np.maximum(0.5 * (d2 + d2.T), 0.0)
    np.fill_diagonal(d2, 0.0)
    return np.sqrt(d2)


@dataclass(frozen=True)
class DendrogramOrder:
    """Leaf order of a hierarchical clustering of a distance matrix.

    Attributes
    ----------
    order : (n,) int array
        Sample indices in dendrogram leaf order (optimal leaf ordering).
    linkage : (n - 1, 4) float array
        scipy linkage matrix.
    reordered : (n, n) float array
        ``D[order][:, order]``.
    """

    order: np.ndarray
    linkage: np.ndarray
    reordered: np.ndarray


def dendrogram_order(D, *, method="average") -> DendrogramOrder:
    """Order a distance matrix by the leaves of its dendrogram (as drawn in Fig. 18).

    Parameters
    ----------
    D : (n, n) float array
        Symmetric, zero diagonal, finite.
    method : str
        scipy linkage method (``"average"``, ``"complete"``, ``"single"``, ``"ward"``...).

    Returns
    -------
    DendrogramOrder

    Raises
    ------
    ValueError
        If D is not a finite symmetric square matrix with zero diagonal, or has fewer than
        2 rows.
    """
    D = np.asarray(D, dtype=float)
    if D.ndim != 2 or D.shape[0] != D.shape[1] or D.shape[0] < 2:
        raise ValueError(f"D must be a square (n, n) matrix with n >= 2, got shape {D.shape}")
    if not np.all(np.isfinite(D)):
        raise ValueError("D must be finite (no NaN: every pair needs common weight)")
    if not np.allclose(D, D.T, atol=1e-12 * max(1.0, np.abs(D).max())):
        raise ValueError("D must be symmetric")
    if np.any(np.diag(D) != 0):
        raise ValueError("D must have a zero diagonal")
    Z = linkage(squareform(D, checks=False), method=method, optimal_ordering=True)
    order = leaves_list(Z)
    return DendrogramOrder(order, Z, D[np.ix_(order, order)])


@dataclass(frozen=True)
class CommonFrame:
    """Shapes in template order brought into one frame by similarity transforms.

    Attributes
    ----------
    P : (n_samples, n_points, dim) float array
        The aligned shapes.
    reference : (n_points, dim) float array
        What they were aligned to (the template, or the Procrustes mean).
    scales : (n_samples,) float array
        Scale of each sample's transform (input units -> reference units).
    n_iter : int
        Generalised Procrustes iterations (0 when aligned to a given reference).
    """

    P: np.ndarray
    reference: np.ndarray
    scales: np.ndarray
    n_iter: int


def common_frame(P, reference=None, *, scale=True, n_iter=20, tol=1e-10) -> CommonFrame:
    """Align shapes in template order by similarities: to a reference, or to their mean.

    Restored shapes come back in each sample's own input coordinates (Sec. 4.1.2); comparing
    them needs one frame. Point k of each shape is point k of the template, so the best
    similarity is the closed-form Procrustes fit of the paired points
    (:func:`~intrashape.geometry.transforms.fit_similarity`), no matching; a reflection is
    allowed where it fits better (a butterfly photographed facing the other way is matched
    to the template across a mirror, and its restoration comes back mirrored).

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
        Shapes in template order.
    reference : (n_points, dim) float array or None
        Align every shape to it (e.g. the normalised template: distances then come out in
        template RMS radii, Eq. 8). None: generalised Procrustes analysis, the reference being
        the mean of the aligned shapes scaled to unit RMS radius.
    scale : bool
        Fit an isotropic scale too (the shapes' sizes are not compared, as after Eq. 8).
    n_iter : int
        Maximum generalised Procrustes iterations.
    tol : float
        Stop when the mean moves by less than ``tol`` (RMS).

    Returns
    -------
    CommonFrame

    Raises
    ------
    ValueError
        If P is not a finite (N, M, 2|3) stack with N >= 2, or the reference has another
        shape than one of its samples.

    References
    ----------
    .. [1] J. C. Gower, "Generalized Procrustes analysis", Psychometrika 40, 1975.
    """
    P = check_stack(P, "P", min_items=2)
    check_positive(tol, "tol")

    def align(ref):
        out, scales = np.empty_like(P), np.empty(len(P))
        for i, shape in enumerate(P):
            # the points are paired, so a mirror fit wins only for a mirrored shape (a 2D
            # outline matched across a reflection comes back mirrored in its input frame)
            sim = fit_similarity(shape, ref, estimate_scale=scale, reflection=None)
            out[i], scales[i] = sim.apply(shape), sim.scale
        return out, scales

    if reference is not None:
        ref = check_stack(np.asarray(reference)[None], "reference")[0]
        if ref.shape != P.shape[1:]:
            raise ValueError(f"reference has shape {ref.shape}, expected {P.shape[1:]}")
        out, scales = align(ref)
        return CommonFrame(out, ref, scales, 0)
    ref = P[0] - P[0].mean(axis=0)
    ref = ref / np.sqrt(np.mean(np.sum(ref**2, axis=1)))
    it = 0
    while it < int(n_iter):
        it += 1
        out, scales = align(ref)
        new = out.mean(axis=0)
        new = new - new.mean(axis=0)
        new = new / np.sqrt(np.mean(np.sum(new**2, axis=1)))
        moved = np.sqrt(np.mean(np.sum((new - ref) ** 2, axis=1)))
        ref = new
        if moved < tol:
            break
    out, scales = align(ref)
    return CommonFrame(out, ref, scales, it)

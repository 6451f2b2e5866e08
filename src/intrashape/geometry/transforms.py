"""Similarity transforms and the one least-squares similarity (Procrustes) fit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Similarity", "fit_similarity"]


@dataclass(frozen=True)
class Similarity:
    """A similarity transform ``x -> scale * x @ rotation.T + translation``.

    Parameters
    ----------
    rotation : (dim, dim) float array
        Orthogonal matrix: determinant +1 (a proper rotation) or -1 (a rotation with a
        reflection, e.g. a 2D outline matched to its mirror image).
    scale : float
        Positive isotropic scale factor.
    translation : (dim,) float array
        Translation applied after rotation and scaling.
    """

    rotation: np.ndarray
    scale: float
    translation: np.ndarray

    @classmethod
    def identity(cls, dim: int) -> Similarity:
        """Return the identity transform in ``dim`` dimensions."""
        return cls(np.eye(dim), 1.0, np.zeros(dim))

    @property
    def dim(self) -> int:
        """Number of spatial dimensions."""
        return self.rotation.shape[0]

    @property
    def reflection(self) -> bool:
        """True if the transform mirrors (the rotation's determinant is -1)."""
        return bool(np.linalg.det(self.rotation) < 0)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform ``points`` of shape (n_points, dim); returns a new array."""
        points = np.asarray(points, dtype=float)
        return self.scale * points @ self.rotation.T + self.translation

    def inverse(self) -> Similarity:
        """Return the inverse transform."""
        rot_t = self.rotation.T
        return Similarity(rot_t, 1.0 / self.scale, -(self.translation @ self.rotation) / self.scale)

    def compose(self, other: Similarity) -> Similarity:
        """Return the transform applying ``other`` first, then ``self``."""
        return Similarity(
            self.rotation @ other.rotation,
            self.scale * other.scale,
            self.scale * other.translation @ self.rotation.T + self.translation,
        )

    def as_matrix(self) -> np.ndarray:
        """Return the (dim + 1, dim + 1) homogeneous matrix."""
        dim = self.dim
        matrix = np.eye(dim + 1)
        matrix[:dim, :dim] = self.scale * self.rotation
        matrix[:dim, dim] = self.translation
        return matrix

    @classmethod
    def from_matrix(cls, matrix: np.ndarray) -> Similarity:
        """Inverse of :meth:`as_matrix`; raises ValueError if not a similarity."""
        matrix = np.asarray(matrix, dtype=float)
        dim = matrix.shape[0] - 1
        linear = matrix[:dim, :dim]
        scale = float(abs(np.linalg.det(linear)) ** (1.0 / dim))
        if not scale > 0:
            raise ValueError("matrix is not a similarity (singular linear part)")
        rotation = linear / scale
        if not np.allclose(rotation @ rotation.T, np.eye(dim), atol=1e-6):
            raise ValueError("matrix is not a similarity: its linear part is not a scaled rotation")
        return cls(rotation, scale, matrix[:dim, dim].copy())


def fit_similarity(
    source: np.ndarray,
    target: np.ndarray,
    *,
    estimate_scale: bool = False,
    weights: np.ndarray | None = None,
    reflection: bool | None = False,
) -> Similarity:
    r"""Least-squares similarity (or rigid) transform mapping ``source`` onto ``target``.

    The one Procrustes fit of the package: rigid ICP (Sec. 3.2.1) and the local rigid patch
    fits of the MLS refinement both use it.

    Parameters
    ----------
    source, target : (n_points, dim) float arrays
        Paired points (row k of ``source`` goes to row k of ``target``). Not validated: this
        runs in ICP's inner loop; callers validate once up front.
    estimate_scale : bool
        Fit an isotropic scale too; otherwise the scale is 1.
    weights : (n_points,) float array, optional
        Non-negative weights of the pairs (default equal).
    reflection : bool or None
        False (default): proper rotations only; True: rotations with a reflection only; None:
        whichever fits better.

    Returns
    -------
    Similarity
        Minimises :math:`\sum_k w_k \|s R x_k + t - y_k\|^2` over orthogonal R of the asked
        determinant, ``s = 1`` unless ``estimate_scale``.

    Notes
    -----
    Umeyama's closed form: with weighted centred points and the cross-covariance
    :math:`\Sigma = \sum_k w_k \tilde y_k \tilde x_k^T = U S V^T` (weights summing to 1),
    :math:`R = U D V^T` with :math:`D = \mathrm{diag}(1, \dots, 1, \pm\det(U)\det(V))`,
    :math:`s = \mathrm{tr}(S D) / \sigma_x^2` and :math:`t = \bar y - s R \bar x`. Without
    scale this is the Kabsch solution.

    References
    ----------
    .. [1] S. Umeyama, "Least-squares estimation of transformation parameters between two
       point patterns", IEEE PAMI 13(4), 1991.
    .. [2] W. Kabsch, "A solution for the best rotation to relate two sets of vectors",
       Acta Cryst. A32, 1976.
    """
    if weights is None:
        mu_s = source.mean(axis=0)
        mu_t = target.mean(axis=0)
        src = source - mu_s
        tgt = target - mu_t
        cov = tgt.T @ src / len(source)
    else:
        w = np.asarray(weights, dtype=float) / max(float(np.sum(weights)), 1e-300)
        mu_s = w @ source
        mu_t = w @ target
        src = source - mu_s
        tgt = target - mu_t
        cov = (tgt * w[:, None]).T @ src
    u, sing, vt = np.linalg.svd(cov)
    signs = np.ones(len(sing))
    natural = np.linalg.det(u) * np.linalg.det(vt)
    if reflection is not None and (natural < 0) != bool(reflection):
        signs[-1] = -1.0
    rotation = (u * signs) @ vt
    scale = 1.0
    if estimate_scale:
        var_s = np.mean(np.sum(src**2, axis=1)) if weights is None else w @ np.sum(src**2, 1)
        scale = float(np.sum(sing * signs) / var_s) if var_s > 0 else 1.0
    translation = mu_t - scale * mu_s @ rotation.T
    return Similarity(rotation, scale, translation)

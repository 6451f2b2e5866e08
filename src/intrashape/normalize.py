"""Centring, RMS scaling (Eq. 8) and similarity transforms with their inverses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Similarity:
    """A similarity transform ``x -> scale * x @ rotation.T + translation``.

    Parameters
    ----------
    rotation : (dim, dim) float array
        Orthogonal matrix with determinant +1 (a proper rotation).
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
        scale = (
            float(np.cbrt(np.linalg.det(linear)))
            if dim == 3
            else float(np.sqrt(abs(np.linalg.det(linear))))
        )
        if not scale > 0:
            raise ValueError("matrix is not a proper similarity (non-positive determinant)")
        rotation = linear / scale
        if not np.allclose(rotation @ rotation.T, np.eye(dim), atol=1e-6):
            raise ValueError("matrix is not a similarity: its linear part is not a scaled rotation")
        return cls(rotation, scale, matrix[:dim, dim].copy())


@dataclass(frozen=True)
class Normalization:
    """Result of :func:`normalize_points`.

    Attributes
    ----------
    points : (n_points, dim) float array
        Centred points with unit RMS distance to the centroid (or the given scale).
    transform : Similarity
        Maps input coordinates to normalised coordinates; ``transform.inverse()`` maps back.
    rms_radius : float
        RMS distance of the input points to their centroid, Eq. (8), in input units.
    """

    points: np.ndarray
    transform: Similarity
    rms_radius: float


def rms_radius(points: np.ndarray) -> float:
    """Root mean square distance of ``points`` to their centroid, Eq. (8).

    Parameters
    ----------
    points : (n_points, dim) float array

    Returns
    -------
    float
    """
    points = np.asarray(points, dtype=float)
    centred = points - points.mean(axis=0)
    return float(np.sqrt(np.mean(np.sum(centred**2, axis=1))))


def normalize_points(points: np.ndarray, *, scale: float | None = None) -> Normalization:
    r"""Centre ``points`` and scale them to unit RMS radius (Eq. 8).

    Parameters
    ----------
    points : (n_points, dim) float array
        Finite coordinates in input units.
    scale : float, optional
        Override the RMS radius with this factor (the paper's "manual correction" for samples
        with large missing parts, whose RMS radius under-estimates the true size).

    Returns
    -------
    Normalization

    Raises
    ------
    ValueError
        If the points are not a finite 2-D array, or their RMS radius is zero, or ``scale`` is
        not positive.

    Notes
    -----
    Eq. (8): :math:`s = \sqrt{\sum_i \|x_i - \bar x\|^2 / K}`; normalised points are
    :math:`(x_i - \bar x) / s`.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[0] == 0:
        raise ValueError(f"points must be a non-empty (n_points, dim) array, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("points contain NaN or infinite coordinates")
    radius = rms_radius(points)
    if scale is None:
        scale = radius
    if not scale > 0:
        raise ValueError(f"scale must be positive, got {scale} (are all points identical?)")
    dim = points.shape[1]
    centroid = points.mean(axis=0)
    transform = Similarity(np.eye(dim), 1.0 / scale, -centroid / scale)
    return Normalization(transform.apply(points), transform, radius)

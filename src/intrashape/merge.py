"""Confidence of restored points and confidence-weighted merging (Sec. 4.1.2)."""

from __future__ import annotations

import numpy as np


def point_confidence(
    E: np.ndarray, observed: np.ndarray, *, noise: float | None = None
) -> np.ndarray:
    """Per-point confidence in the restored position rather than the measured one.

    Sec. 4.1.2: points corresponding to missing data trust the restoration (confidence 1); an
    observed point with a large error ``e_ij`` is probably corrupted and trusts the restoration
    too; an observed point with a small error trusts the measurement.

    Parameters
    ----------
    E : (n_points, dim) float array
        The sample's error column of Eq. (15), reshaped per point.
    observed : (n_points,) bool array
        Omega, per point.
    noise : float, optional
        Error norm at which confidence reaches ``1 - 1/e``; by default three times the median
        error norm of the observed points (the median is a robust estimate of the matching
        noise; a point needs an error well above it to be taken as corrupted).

    Returns
    -------
    (n_points,) float array in [0, 1]

    Notes
    -----
    ``c = 1 - exp(-(|e| / noise)^2)`` on Omega and ``c = 1`` on its complement.
    """
    E = np.asarray(E, dtype=float)
    observed = np.asarray(observed, dtype=bool)
    if E.ndim != 2 or observed.shape != (E.shape[0],):
        raise ValueError(
            f"E must be (n_points, dim) and observed (n_points,), got {E.shape}, {observed.shape}"
        )
    norm = np.linalg.norm(E, axis=1)
    if noise is None:
        noise = 3.0 * float(np.median(norm[observed])) if observed.any() else 1.0
    noise = max(noise, 1e-12)
    confidence = 1.0 - np.exp(-((norm / noise) ** 2))
    confidence[~observed] = 1.0
    return confidence


def merge_points(restored: np.ndarray, measured: np.ndarray, confidence: np.ndarray) -> np.ndarray:
    """Blend restored and measured points by confidence (Sec. 4.1.2).

    Parameters
    ----------
    restored, measured : (n_points, dim) float arrays
    confidence : (n_points,) float array in [0, 1]

    Returns
    -------
    (n_points, dim) float array: ``c * restored + (1 - c) * measured``.
    """
    confidence = np.clip(np.asarray(confidence, dtype=float), 0.0, 1.0)[:, None]
    return confidence * restored + (1.0 - confidence) * measured

"""Restoration of a group and of its members (Secs. 3.3, 4.1).

The samples of a group are restored together by masked Robust PCA (Eq. 15). Samples flagged as
unreliable (their matching left too much of the template missing) are kept out of the group's
own low-rank estimate, so that they cannot poison the others, and are restored from it
afterwards by :func:`intrashape.rpca.complete_from_low_rank`.

References
----------
.. [1] Lu et al., Secs. 3.3 and 4.1, Eqs. (11) and (15).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intrashape.matrix import point_mask, unstack
from intrashape.merge import merge_points, point_confidence
from intrashape.normalize import Similarity
from intrashape.rpca import complete_from_low_rank, masked_rpca

MIN_GROUP = 4


@dataclass(frozen=True)
class GroupRestoration:
    """Result of :func:`restore_group`.

    Attributes
    ----------
    A : (m, n_samples) float array
        Restored shape vectors, every column of the input (flagged ones included).
    E : (m, n_samples) float array
        ``D - A``: sparse errors on observed entries, the fill on missing ones.
    iterations : int
    converged : bool
    rank : int
        Rank of the low-rank estimate of the unflagged samples.
    """

    A: np.ndarray
    E: np.ndarray
    iterations: int
    converged: bool
    rank: int


def restore_group(
    D: np.ndarray,
    observed: np.ndarray,
    flagged: np.ndarray | None = None,
    *,
    c: float = 1.0,
    tol: float = 1e-7,
    max_iter: int = 1000,
    sample_ids=None,
) -> GroupRestoration:
    """Restore every column of ``D`` by masked RPCA of its unflagged columns (Eq. 15).

    Parameters
    ----------
    D : (m, n_samples) float array
        Data matrix (Eq. 13), null points substituted.
    observed : (m, n_samples) bool array
        Omega.
    flagged : (n_samples,) bool array, optional
        Columns kept out of the low-rank estimate and completed from it afterwards.
    c : float
        lambda = c / sqrt(max(m, n)) (:func:`intrashape.rpca.masked_rpca`).
    tol, max_iter
        Stopping rule of the inexact ALM.
    sample_ids : sequence of str, optional
        Names for error messages.

    Returns
    -------
    GroupRestoration

    Raises
    ------
    ValueError
        If fewer than 4 unflagged samples are left: the method needs a group.
    """
    n = D.shape[1]
    flagged = np.zeros(n, dtype=bool) if flagged is None else np.asarray(flagged, dtype=bool)
    good = ~flagged
    if good.sum() < MIN_GROUP:
        names = [str(s) for s in sample_ids] if sample_ids is not None else list(range(n))
        bad = [names[k] for k in np.flatnonzero(flagged)]
        raise ValueError(
            f"only {int(good.sum())} usable sample(s) in a group of {n} (flagged: {bad}); "
            f"restoration from the group's low-rank structure needs at least {MIN_GROUP}"
        )
    result = masked_rpca(D[:, good], observed[:, good], c=c, tol=tol, max_iter=max_iter)
    A = np.empty_like(D, dtype=float)
    A[:, good] = result.A
    if flagged.any():
        A[:, flagged] = complete_from_low_rank(result.A, D[:, flagged], observed[:, flagged])
    return GroupRestoration(A, D - A, result.iterations, result.converged, result.rank)


def relative_residual(E: np.ndarray, observed: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Per-column ``||P_Omega(E)||_F / ||P_Omega(D)||_F``: how much of the input was corrected.

    Parameters
    ----------
    E, D : (m, n) float arrays
    observed : (m, n) bool array

    Returns
    -------
    (n,) float array
    """
    num = np.sqrt(np.sum(np.where(observed, E, 0.0) ** 2, axis=0))
    den = np.sqrt(np.sum(np.where(observed, D, 0.0) ** 2, axis=0))
    return num / np.maximum(den, 1e-300)


@dataclass(frozen=True)
class SampleRestoration:
    """One sample's restoration in its own input coordinates (for export).

    Attributes
    ----------
    points : (n_points, dim) float array
        The exported shape: the merge of measured and restored points by confidence, or the
        restoration alone.
    restored : (n_points, dim) float array
        The column of A.
    measured : (n_points, dim) float array
        The column of D (null points substituted).
    observed : (n_points,) bool array
    confidence : (n_points,) float array in [0, 1]
        Weight of the restored point in the merge (Sec. 4.1.2).
    """

    points: np.ndarray
    restored: np.ndarray
    measured: np.ndarray
    observed: np.ndarray
    confidence: np.ndarray


def sample_restoration(
    a: np.ndarray,
    d: np.ndarray,
    observed: np.ndarray,
    dim: int,
    to_input: Similarity,
    *,
    merge: bool = True,
) -> SampleRestoration:
    """Turn a sample's columns of A and D into points in its input coordinates.

    Parameters
    ----------
    a, d : (m,) float arrays
        The sample's restored and observed columns, in the template frame.
    observed : (m,) bool array
        The sample's column of Omega.
    dim : int
    to_input : Similarity
        Template frame -> the sample's input coordinates (alignment and normalisation undone).
    merge : bool
        Blend measured and restored points by confidence (Sec. 4.1.2).

    Returns
    -------
    SampleRestoration
    """
    restored = unstack(a, dim)
    measured = unstack(d, dim)
    obs = point_mask(observed, dim)
    confidence = point_confidence(measured - restored, obs)
    points = merge_points(restored, measured, confidence) if merge else restored
    return SampleRestoration(
        to_input.apply(points),
        to_input.apply(restored),
        to_input.apply(measured),
        obs,
        confidence,
    )

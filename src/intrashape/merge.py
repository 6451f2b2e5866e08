"""Confidence of restored points and the seamless merge of restoration and measurement (Sec. 4.1.2).

Sec. 4.1.2: ``E`` of Eq. (15) says how far an observed entry is from the group's low-rank
estimate and Omega's complement which entries are missing; points with higher confidence in
the restoration should dominate the merge. Two things decide how well that works on a group
nobody tuned for:

* **what counts as a large error.** A sample's error norm mixes its individual shape, which
  the low-rank part of a small group cannot hold, with corruption. Measured against the
  sample's own distribution of errors, every region where this sample is simply unusual looks
  corrupt; measured against the **group's** errors at the same template point
  (:func:`group_confidence`), only what is unusual for that point in this group does.
* **how the restored part meets the kept measurement.** Where the restoration replaces the
  measurement (a hole, a corruption), its values generally do not meet the measured
  neighbours: the low-rank estimate is off by the sample's individual shape there.
  :func:`blend` adds the harmonic extension of the measured-minus-restored offset from the
  kept points into the replaced region (the graph-Laplace equation on the template's
  neighbour graph), so the fill continues the measurement without a seam.
"""

from __future__ import annotations

import numpy as np

from intrashape.geometry.meshes import harmonic_extension
from intrashape.validate import check_points

__all__ = ["blend", "group_confidence"]


def group_confidence(
    error_norms: np.ndarray,
    observed: np.ndarray,
    *,
    low: float = 3.0,
    high: float = 6.0,
    min_samples: int = 5,
) -> np.ndarray:
    """Per-point confidence in the restored rather than the measured position, from the group.

    Parameters
    ----------
    error_norms : (n_points, n_samples) float array
        ``|e|`` of every template point and sample: the norm of the point's rows of E (Eq. 15).
    observed : (n_points, n_samples) bool array
        Omega per point.
    low, high : float
        In robust standard deviations of the group's errors at the same point: below ``low``
        the measurement is kept (confidence 0), above ``high`` the restoration is used
        (confidence 1), linear in between.
    min_samples : int
        A point observed in fewer samples takes the group-wide median and spread.

    Returns
    -------
    (n_points, n_samples) float array in [0, 1]
        1 on Omega's complement (nothing was measured there).

    Raises
    ------
    ValueError
        On mismatched shapes or ``not 0 <= low < high``.

    Notes
    -----
    With ``m_k`` and ``s_k`` the median and 1.4826 x the median absolute deviation of the
    errors of the samples observed at point k, ``z = (|e| - m_k) / max(s_k, s_0)`` where the
    floor ``s_0`` is the median of the ``s_k`` (a point where the group agrees closely would
    otherwise flag tiny differences), and ``c = clip((z - low) / (high - low), 0, 1)``.
    """
    e = np.asarray(error_norms, dtype=float)
    obs = np.asarray(observed, dtype=bool)
    if e.ndim != 2 or obs.shape != e.shape:
        raise ValueError(
            f"error_norms and observed must be (n_points, n_samples) alike, got {e.shape}, "
            f"{obs.shape}"
        )
    if not 0 <= low < high:
        raise ValueError(f"need 0 <= low < high, got {low}, {high}")
    values = np.where(obs, e, np.nan)
    enough = obs.sum(axis=1) >= min_samples
    confidence = np.ones_like(e)
    if not obs.any():
        return confidence
    with np.errstate(all="ignore"):
        median = np.nanmedian(values, axis=1)
        spread = 1.4826 * np.nanmedian(np.abs(values - median[:, None]), axis=1)
    if enough.any():
        floor = float(np.median(spread[enough]))
        median = np.where(enough, median, float(np.median(median[enough])))
    else:
        floor = float(1.4826 * np.nanmedian(np.abs(values - np.nanmedian(values))))
        median = np.full(len(e), float(np.nanmedian(values)))
    floor = max(floor, 1e-12 * max(float(np.nanmax(np.abs(values))), 1.0))
    scale = np.where(enough, np.maximum(np.nan_to_num(spread, nan=floor), floor), floor)
    z = (e - median[:, None]) / scale[:, None]
    confidence = np.clip((z - low) / (high - low), 0.0, 1.0)
    confidence[~obs] = 1.0
    return confidence


def blend(measured: np.ndarray, restored: np.ndarray, confidence: np.ndarray, graph=None):
    """Confidence-weighted merge, the restored part shifted to meet the kept measurement.

    Parameters
    ----------
    measured, restored : (n_points, dim) float arrays
        The sample's column of D (null points substituted) and of A, per point.
    confidence : (n_points,) float array in [0, 1]
        Weight of the restoration (:func:`group_confidence`).
    graph : (n_points, n_points) sparse matrix or None
        Neighbours of the template points
        (:func:`intrashape.geometry.meshes.neighbour_graph`); None merges without the offset.

    Returns
    -------
    (n_points, dim) float array
        ``c (restored + offset) + (1 - c) measured``, where ``offset`` is the harmonic
        extension (:func:`intrashape.geometry.meshes.harmonic_extension`) of
        ``measured - restored`` from the points kept as measured (``c == 0``).
    """
    measured = check_points(measured, "measured")
    restored = check_points(restored, "restored", dim=measured.shape[1])
    c = np.clip(np.asarray(confidence, dtype=float), 0.0, 1.0)
    if c.shape != (len(measured),) or restored.shape != measured.shape:
        raise ValueError(
            f"measured {measured.shape}, restored {restored.shape} and confidence {c.shape} "
            f"must describe the same points"
        )
    offset = 0.0
    if graph is not None:
        offset = harmonic_extension(measured - restored, c <= 0.0, graph)
    return c[:, None] * (restored + offset) + (1.0 - c[:, None]) * measured

"""Stage export (Sec. 4.1.2): a sample's restoration in its own input coordinates."""

from __future__ import annotations

import logging

import numpy as np

from intrashape.artifacts import (
    MatchRecord,
    NormalizedShape,
    RefinementRecord,
    RestoredRecord,
    TemplateRecord,
)
from intrashape.geometry.curves import insert_measured_arcs
from intrashape.io import read_shape
from intrashape.io.writers import raster_frame
from intrashape.repair import FILLS
from intrashape.restore import sample_restoration

__all__ = ["export", "image_size"]

LOG = logging.getLogger("intrashape")


def export(
    refined: RefinementRecord,
    matched: MatchRecord,
    normalized: NormalizedShape,
    template: TemplateRecord,
    *,
    sample: str,
    merge: bool,
    log=LOG,
) -> RestoredRecord:
    """One sample's restoration in its own input coordinates (Sec. 4.1.2).

    Parameters
    ----------
    refined : RefinementRecord
        Of the sample's cluster.
    matched, normalized
        The sample's records.
    template : TemplateRecord
    sample : str
    merge : bool
        ``restore.merge``: export the repaired shape (measurement kept where it fits the group,
        damaged regions repaired); else the low-rank estimate A alone.
    log : logging.Logger

    Returns
    -------
    RestoredRecord
        In 2D, ``outline`` follows the measured outline between consecutive kept
        measurements, so that the shape files keep every measured detail.
    """
    col = refined.sample_ids.tolist().index(sample)
    dim = matched.high_points.shape[1]
    to_input = normalized.transform.inverse().compose(matched.transform.inverse())
    observed = np.repeat(matched.high_observed, dim)
    out = sample_restoration(
        refined.A[:, col],
        matched.high_points.reshape(-1),
        observed,
        refined.repaired[:, col] if merge else refined.A[:, col],
        refined.confidence[:, col],
        dim,
        to_input,
    )
    reliable = bool(refined.reliable[col])
    method = np.asarray(refined.method[:, col], dtype=np.int64)
    outline = None
    if dim == 2:
        # kept measurements are joined along the measured outline, not by chords
        measured = normalized.transform.inverse().apply(normalized.points)
        # and a gap only interpolated smoothly is closed by its own chord, as measured
        kept = out.observed & (method == 0)
        bridged = _gap_runs(method == 1 + FILLS.index("smooth"), out.observed)
        outline = insert_measured_arcs(out.points, kept, measured, bridged=bridged)
    log.info(
        "sample %s: %d points, %.1f%% missing, %.1f%% repaired%s",
        sample,
        len(out.points),
        100 * (1 - out.observed.mean()),
        100 * np.mean(refined.method[:, col] > 0),
        "" if reliable else "; NOT reliably restored (see results/summary.tsv)",
    )
    return RestoredRecord(
        points=out.points,
        restored=out.restored,
        measured=out.measured,
        observed=out.observed,
        confidence=out.confidence,
        method=method,
        reliable=reliable,
        predicted_error=float(refined.predicted_error[col]),
        outline=outline,
    )


def _gap_runs(smooth: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Cyclic runs of smoothly filled rows that hold a missing row (a gap and its rim band)."""
    out = np.zeros(len(smooth), bool)
    if smooth.all() or not smooth.any():
        return smooth & ~observed.all()
    start = int(np.flatnonzero(~smooth)[0])
    order = np.roll(np.arange(len(smooth)), -start)
    run = np.cumsum(~smooth[order])  # rows of one run share a label
    for label in np.unique(run[smooth[order]]):
        rows = order[(run == label) & smooth[order]]
        if not observed[rows].all():
            out[rows] = True
    return out


def image_size(normalized: NormalizedShape, original, points: np.ndarray):
    """``(height, width)`` and origin of a restored silhouette: the input's, else the original's.

    A damaged copy may be a contour file without an image size: then the original image's
    size is used, and for a contour original the frame that holds the points, negative
    coordinates included (:func:`intrashape.io.writers.raster_frame`).
    """
    if normalized.image_shape is not None:
        return tuple(int(v) for v in normalized.image_shape), (0.0, 0.0)
    size = read_shape(original).image_shape
    if size is None:
        return raster_frame(points)
    return size, (0.0, 0.0)

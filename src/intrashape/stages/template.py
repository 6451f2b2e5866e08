"""Stages choose_template and template (Sec. 3.2.1): which sample, and its two samplings."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from intrashape.artifacts import NormalizedShape, RoughRecord, TemplateRecord
from intrashape.matrix import unstack
from intrashape.template import consensus_template, group_mean, sample_template

__all__ = ["auto_resolutions", "choose_template", "mean_template", "resolutions", "template"]

LOG = logging.getLogger("intrashape")

#: ``resolution: auto``: high-resolution points for 2D outlines and 3D surfaces (the paper
#: samples 10,000 points of its 3D scans; an outline of a few hundred to a few thousand pixels
#: is represented within a fraction of a pixel by 1,000) and the low resolution as a share.
AUTO_HIGH = {2: 1000, 3: 10000}
AUTO_LOW_SHARE = 0.25


def choose_template(
    normalized: list[NormalizedShape],
    sample_ids: list[str],
    *,
    template: str,
    seed: int,
    log=LOG,
) -> pd.DataFrame:
    """The template sample: ``template`` if one is configured, else the group's consensus.

    Parameters
    ----------
    normalized : list of NormalizedShape
        Every sample, in ``sample_ids`` order.
    sample_ids : list of str
    template : str
        ``template`` of the config: a sample id, or ``auto`` for
        :func:`intrashape.template.consensus_template` (in a group that holds meshes only
        meshes may be chosen: restored meshes take the template's triangles).
    seed : int
    log : logging.Logger

    Returns
    -------
    pandas.DataFrame
        Columns ``sample``, ``score`` (consensus score in RMS radii, empty where not scored),
        ``coarse_score``, ``chosen``; one row per sample, in sheet order.
    """
    n = len(sample_ids)
    score, coarse = np.full(n, np.nan), np.full(n, np.nan)
    if template == "auto":
        meshes = [k for k, s in enumerate(normalized) if s.faces is not None]
        choice = consensus_template(
            [(s.points, s.faces) for s in normalized], candidates=meshes or None, seed=seed
        )
        chosen, score, coarse = sample_ids[choice.index], choice.score, choice.coarse_score
        log.info(
            "template: %s by group consensus (score %.4g RMS radii; next: %s)",
            chosen,
            score[choice.index],
            ", ".join(
                f"{sample_ids[k]} {score[k]:.4g}"
                for k in np.argsort(score)[1:4]
                if np.isfinite(score[k])
            ),
        )
    else:
        chosen = template
        log.info("template: %s (configured)", chosen)
    return pd.DataFrame(
        {
            "sample": sample_ids,
            "score": score,
            "coarse_score": coarse,
            "chosen": [s == chosen for s in sample_ids],
        }
    )


def resolutions(normalized: NormalizedShape, low: int | str, high: int | str) -> tuple[int, int]:
    """``resolution.low`` and ``resolution.high`` with ``auto`` resolved for this template.

    ``auto`` high: ``AUTO_HIGH`` points (1,000 for 2D outlines, 10,000 for 3D surfaces); a 3D
    template caps it at its own number of points (more points than the scan has add no
    measurement), an outline does not (it is resampled along its arc length, and a sparse
    outline such as a wing's landmarks would otherwise leave a coarse polygon); ``auto`` low: a
    quarter of the high resolution, at least 100.
    """
    return auto_resolutions(normalized.points.shape[1], low, high, count=len(normalized.points))


def auto_resolutions(
    dim: int, low: int | str, high: int | str, *, count: int | None = None
) -> tuple[int, int]:
    """The rule of :func:`resolutions` for a ``dim``-D template of ``count`` points.

    ``count=None`` gives the upper bound over templates (no 3D cap): what a job's resources
    must allow for before the template is chosen (``rules/common.smk``).
    """
    if high == "auto":
        cap = AUTO_HIGH[dim] if count is None or dim != 3 else min(AUTO_HIGH[dim], count)
        high = max(cap, 10)
    if low == "auto":
        low = max(min(int(AUTO_LOW_SHARE * high), high), min(100, high))
    return int(low), int(high)


def template(
    normalized: NormalizedShape,
    *,
    sample: str,
    low: int | str,
    high: int | str,
    roi: dict | None,
    seed: int,
    log=LOG,
) -> TemplateRecord:
    """Crop the normalised template to its ROI and sample it at two resolutions (Sec. 3.2.1).

    Parameters
    ----------
    normalized : NormalizedShape
        The template sample, normalised.
    sample : str
        Its id.
    low, high : int or "auto"
        ``resolution.low`` and ``resolution.high`` (:func:`resolutions`).
    roi : dict or None
        See :func:`intrashape.template.roi_mask`.
    seed : int
    log : logging.Logger

    Returns
    -------
    TemplateRecord
    """
    low, high = resolutions(normalized, low, high)
    sampled = {
        res: sample_template(normalized.points, normalized.faces, n, roi=roi, seed=seed)
        for res, n in (("low", low), ("high", high))
    }
    for res, n in (("low", low), ("high", high)):
        log.info(
            "template %s, %s resolution: %d points (asked %d)",
            sample,
            res,
            len(sampled[res].points),
            n,
        )
    return TemplateRecord(
        sample=sample,
        points=normalized.points,
        faces=normalized.faces,
        low_points=sampled["low"].points,
        high_points=sampled["high"].points,
        high_faces=sampled["high"].faces,
    )


def mean_template(
    template: TemplateRecord, rough: RoughRecord, frame: NormalizedShape, *, log=LOG
) -> NormalizedShape:
    """The next round's template: the mean of this round's restored group (``restore.iterations``).

    Parameters
    ----------
    template : TemplateRecord
        This round's template.
    rough : RoughRecord
        This round's rough restoration at the high resolution (Eq. 15): every sample's
        restored shape at the template's high-resolution points.
    frame : NormalizedShape
        The first round's template sample: the frame every round shares (its normalisation is
        what maps template coordinates to its input coordinates, e.g. for the groups stage).
    log : logging.Logger

    Returns
    -------
    NormalizedShape
        :func:`intrashape.template.group_mean` of the samples not flagged as matched too
        incompletely (all of them if every one is), with the template's high-resolution
        triangles for a mesh template; ``source`` says what it is.
    """
    dim = template.high_points.shape[1]
    use = ~rough.flagged if (~rough.flagged).any() else np.ones_like(rough.flagged)
    shapes = unstack(rough.A, dim)[use]
    mean = group_mean(shapes, template.high_points)
    moved = np.linalg.norm(mean - template.high_points, axis=1)
    log.info(
        "mean of %d of %d restored samples (template %s): moved the template points by "
        "%.4g RMS radii on average, %.4g at most",
        int(use.sum()),
        len(use),
        template.sample,
        float(moved.mean()),
        float(moved.max()),
    )
    return NormalizedShape(
        points=mean,
        faces=template.high_faces,
        to_normalized=frame.to_normalized,
        rms_radius=frame.rms_radius,
        kind=frame.kind,
        source=f"mean of the restored group (template {template.sample})",
        image_shape=frame.image_shape,
    )

"""Stage summary: what was restored per sample (cluster, missing, repairs, flags)."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from intrashape.artifacts import AlignmentRecord, ClusterRecord, MatrixRecord, RefinementRecord
from intrashape.restore import relative_residual

__all__ = ["summary"]

LOG = logging.getLogger("intrashape")


def summary(
    matrix: MatrixRecord,
    clusters: ClusterRecord,
    refined: list[RefinementRecord],
    aligned: dict[str, AlignmentRecord],
    log=LOG,
) -> pd.DataFrame:
    """What was restored per sample: cluster, missing fraction, repairs, flags, alignment.

    Returns
    -------
    pandas.DataFrame
        ``sample, cluster, missing_fraction, repaired_fraction, c, predicted_error_rms,
        residual, flagged, flag_unreliable, align_rms, align_converged``: the share of
        template points missing and repaired (missing or replaced corruptions,
        :mod:`intrashape.repair`), the c of the refinement, the validated error of the repair
        in RMS radii of the template, ``residual`` (:func:`intrashape.restore.relative_residual`
        of the refinement), ``flagged`` (too much missing: kept out of the group's own
        restoration), ``flag_unreliable`` (not reliably restored, for a reason of
        :data:`intrashape.repair.UNRELIABLE`, which the refine log names).

    Raises
    ------
    ValueError
        If a residual is not finite.
    """
    ids = matrix.sample_ids.tolist()
    residual, repaired, c, error, reliable = {}, {}, {}, {}, {}
    for ref in refined:
        cols = matrix.columns(ref.sample_ids)
        res = relative_residual(ref.E, matrix.observed[:, cols], matrix.D[:, cols])
        names = ref.sample_ids.tolist()
        residual.update(zip(names, res, strict=True))
        repaired.update(zip(names, (ref.method > 0).mean(axis=0), strict=True))
        error.update(zip(names, ref.predicted_error, strict=True))
        reliable.update(zip(names, ref.reliable, strict=True))
        c.update((s, ref.c) for s in names)
    cluster_of = dict(zip(clusters.sample_ids.tolist(), clusters.labels, strict=True))
    table = pd.DataFrame(
        {
            "sample": ids,
            "cluster": np.array([cluster_of[s] for s in ids]),
            "missing_fraction": matrix.missing_fraction,
            "repaired_fraction": [repaired[s] for s in ids],
            "c": [c[s] for s in ids],
            "predicted_error_rms": [error[s] for s in ids],
            "residual": [residual[s] for s in ids],
            "flagged": matrix.flagged,
            "flag_unreliable": [not reliable[s] for s in ids],
            "align_rms": [aligned[s].rms for s in ids],
            "align_converged": [aligned[s].converged for s in ids],
        }
    )
    log.info("\n%s", table.to_string())
    if not np.all(np.isfinite(table["residual"])):
        raise ValueError("a restoration residual is not finite")
    return table

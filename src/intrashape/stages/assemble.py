"""Stage assemble (Eqs. 12-14): D and Omega at one resolution, poorly matched samples flagged."""

from __future__ import annotations

import logging

import numpy as np

from intrashape.artifacts import MatchRecord, MatrixRecord
from intrashape.configcheck import MIN_GROUP
from intrashape.matrix import stack

__all__ = ["assemble"]

LOG = logging.getLogger("intrashape")


def assemble(
    matches: list[MatchRecord],
    sample_ids: list[str],
    *,
    res: str,
    max_missing_fraction: float,
    log=LOG,
) -> MatrixRecord:
    """D and Omega at one resolution (Eqs. 12-14); flag samples matched too poorly.

    Parameters
    ----------
    matches : list of MatchRecord
        One per sample, in ``sample_ids`` order.
    sample_ids : list of str
    res : {"low", "high"}
    max_missing_fraction : float
        ``restore.max_missing_fraction``: a sample with more of the template missing is
        flagged (kept out of the group's own restoration and clustering, Sec. 3.3.2).
    log : logging.Logger

    Returns
    -------
    MatrixRecord

    Raises
    ------
    ValueError
        If a sample has no observed point at all, or fewer than 4 samples are left unflagged
        (naming the samples and the key to change).
    """
    matrix = stack([m.points(res) for m in matches], [m.observed(res) for m in matches], sample_ids)
    missing = np.array([1.0 - m.observed(res).mean() for m in matches])
    flagged = missing > max_missing_fraction
    empty = [sid for sid, frac in zip(sample_ids, missing, strict=True) if frac == 1.0]
    if empty:
        raise ValueError(
            f"sample(s) {', '.join(map(str, empty))}: no template point found a partner at "
            f"{res} resolution (100% missing), so nothing of them can be restored; check their "
            f"alignment (results/logs/align) and match.max_distance, or remove them from the sheet"
        )
    for sid, frac in zip(matrix.sample_ids[flagged], missing[flagged], strict=True):
        log.warning(
            "sample %s: %.0f%% of the template is missing (more than max_missing_fraction "
            "%.2f); it is restored from the rest of the group but kept out of the group's "
            "own restoration and clustering",
            sid,
            100 * frac,
            max_missing_fraction,
        )
    if (~flagged).sum() < MIN_GROUP:
        bad = ", ".join(
            f"{sid} ({100 * frac:.0f}% missing)"
            for sid, frac in zip(matrix.sample_ids[flagged].tolist(), missing[flagged], strict=True)
        )
        raise ValueError(
            f"{res} resolution: only {int((~flagged).sum())} of {len(flagged)} samples are "
            f"usable; flagged for more than restore.max_missing_fraction = "
            f"{max_missing_fraction:g} of the template missing: {bad}. The group's restoration "
            f"needs at least {MIN_GROUP}: check those samples' alignment and match logs, add "
            f"samples, or raise restore.max_missing_fraction"
        )
    log.info(
        "D is %d x %d, %.2f%% of entries missing",
        *matrix.D.shape,
        100 * (1 - matrix.observed.mean()),
    )
    return MatrixRecord(
        D=matrix.D,
        observed=matrix.observed,
        sample_ids=matrix.sample_ids,
        dim=matrix.dim,
        missing_fraction=missing,
        flagged=flagged,
    )

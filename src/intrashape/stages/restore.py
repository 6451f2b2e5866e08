"""Stages restore_rough and refine (Eq. 15, Sec. 4.1).

The group's rough restoration and its per-point confidence, then each cluster's refinement with
the corruptions treated as missing.
"""

from __future__ import annotations

import logging

import numpy as np

from intrashape.artifacts import (
    ClusterRecord,
    MatrixRecord,
    RefinementRecord,
    RoughRecord,
    TemplateRecord,
)
from intrashape.matrix import point_mask, unstack
from intrashape.repair import UNRELIABLE, repair_samples, template_distances
from intrashape.restore import choose_c, restore_group, screen_group

__all__ = ["refine", "restore_rough"]

LOG = logging.getLogger("intrashape")

#: Width of the rim that aligns the group around a damaged region (RMS radii of the
#: template): arc length along a 2D outline, Euclidean on a 3D surface.
RING_WIDTH = {2: 0.25, 3: 0.15}


def restore_rough(
    matrix: MatrixRecord,
    *,
    c: float,
    confidence_z: tuple[float, float],
    tol: float,
    max_iter: int,
    log=LOG,
) -> RoughRecord:
    """Masked RPCA of every sample (Eq. 15, Sec. 4.1.1) and the per-point confidence.

    Parameters
    ----------
    matrix : MatrixRecord
    c : float
        ``restore.c_rough``: a rank-limited estimate whose errors show what does not fit.
    confidence_z : (float, float)
        ``restore.confidence_z`` (:func:`intrashape.merge.group_confidence`).
    tol, max_iter
        ``restore.tol``, ``restore.max_iter``.
    log : logging.Logger

    Returns
    -------
    RoughRecord

    Raises
    ------
    ValueError
        If fewer than 4 unflagged samples are left.
    """
    result, confidence = screen_group(
        matrix.D,
        matrix.observed,
        matrix.flagged,
        dim=matrix.dim,
        c=c,
        z=tuple(confidence_z),
        tol=tol,
        max_iter=max_iter,
        sample_ids=matrix.sample_ids,
    )
    (log.info if result.converged else log.warning)(
        "masked RPCA at c = %g: %d iterations, converged %s, rank %d",
        c,
        result.iterations,
        result.converged,
        result.rank,
    )
    corrupt = (confidence >= 0.5) & matrix.observed[:: matrix.dim]  # per point
    for sid, share in zip(matrix.sample_ids, corrupt.mean(axis=0), strict=True):
        if share > 0:
            log.info("sample %s: %.1f%% of the points do not fit the group", sid, 100 * share)
    return RoughRecord(
        A=result.A,
        E=result.E,
        confidence=confidence,
        sample_ids=matrix.sample_ids,
        flagged=matrix.flagged,
        c=float(c),
        iterations=result.iterations,
        converged=result.converged,
        rank=result.rank,
    )


def refine(
    matrix: MatrixRecord,
    rough: RoughRecord,
    clusters: ClusterRecord,
    template: TemplateRecord,
    cluster: int,
    *,
    c: float | str,
    tol: float,
    max_iter: int,
    max_error: float,
    seed: int,
    log=LOG,
) -> RefinementRecord:
    """Masked RPCA of one cluster's refinement group at high resolution (Sec. 4.1).

    The group (enlarged bottom-up to ``min_cluster_size``) is restored together with the
    cluster's flagged members, which are completed from it. Points the rough restoration at
    this resolution found not to fit the group (confidence >= 0.5: corruptions, Sec. 4.1.2)
    are left out of Omega, so that the refinement restores them instead of fitting them.

    Parameters
    ----------
    matrix : MatrixRecord
        The high-resolution matrix.
    rough : RoughRecord
        The rough restoration at high resolution (its confidence).
    clusters : ClusterRecord
    template : TemplateRecord
        For the template's neighbour graph (held-out regions of :func:`choose_c`).
    cluster : int
    c : float or "auto"
        ``restore.c``; ``auto`` chooses it on the group (:func:`intrashape.restore.choose_c`).
    tol, max_iter, seed
        ``restore.tol``, ``restore.max_iter``, ``seed``.
    max_error : float
        ``restore.max_predicted_error`` (template RMS radii): a group-based fill that validated
        with a larger error is not used (corruption kept, missing part filled smoothly) and
        the sample is not reliably restored (:func:`intrashape.repair.repair_samples`).
    log : logging.Logger

    Returns
    -------
    RefinementRecord

    Raises
    ------
    ValueError
        If fewer than 4 unflagged samples are in the group.
    """
    ids = matrix.sample_ids.tolist()
    members, group = clusters.members(cluster), clusters.group(cluster)
    columns = [ids.index(s) for s in dict.fromkeys(group + members)]
    confidence = rough.confidence[:, columns]
    observed = matrix.observed[:, columns] & np.repeat(confidence < 0.5, matrix.dim, axis=0)
    D, flagged = matrix.D[:, columns], matrix.flagged[columns]
    names = [ids[k] for k in columns]
    grid, errors, smooth = np.array([float("nan")]), np.array([float("nan")]), float("nan")
    graph = template.graph("high")  # held-out regions of choose_c and the repair's regions
    if c == "auto":
        choice = choose_c(
            D,
            observed,
            flagged,
            dim=matrix.dim,
            graph=graph,
            seed=seed,
            max_iter=max_iter,
        )
        c, grid, errors, smooth = choice.c, choice.grid, choice.error, choice.smooth_error
        log.info(
            "cluster %d: c = %g chosen on held-out regions (errors %s; smooth fill %.4g)",
            cluster,
            c,
            ", ".join(f"{g:g}: {e:.4g}" for g, e in zip(grid, errors, strict=True)),
            smooth,
        )
    result = restore_group(
        D, observed, flagged, c=float(c), tol=tol, max_iter=max_iter, sample_ids=names
    )
    log.info(
        "cluster %d: %d members, group of %d; c = %g, %d iterations, converged %s, rank %d",
        cluster,
        len(members),
        len(group),
        c,
        result.iterations,
        result.converged,
        result.rank,
    )
    keep = [columns.index(ids.index(s)) for s in members]
    dim = matrix.dim

    restorations = []

    def model(points, trusted):
        restorations.append(1)
        mask = np.repeat(trusted.T, dim, axis=0)
        D_cv = points.reshape(len(points), -1).T
        return unstack(
            restore_group(D_cv, mask, flagged, c=float(c), tol=tol, max_iter=max_iter).A, dim
        )

    points = unstack(D, dim)
    repairs = repair_samples(
        points,
        unstack(result.A, dim),
        point_mask(matrix.observed[:, columns], dim),
        confidence.T,
        keep,
        graph=graph,
        distances=template_distances(
            template.high_points, ordered=dim == 2, radius=RING_WIDTH[dim]
        ),
        restore=model,
        ring_width=RING_WIDTH[dim],
        max_error=max_error,
        seed=seed,
    )
    log.info(
        "cluster %d: %d damaged region(s) of %d members validated in %d held-out restorations",
        cluster,
        sum(len(repairs[k].regions) for k in keep),
        len(keep),
        len(restorations),
    )
    for k in keep:
        rep = repairs[k]
        log.info(
            "sample %s: %d damaged region(s): %s%s",
            names[k],
            len(rep.regions),
            "; ".join(
                f"{len(r.points)} points {'missing' if r.missing else 'corrupt'} -> {r.fill}"
                f" (held-out errors " + ", ".join(f"{f} {e:.3g}" for f, e in r.errors.items()) + ")"
                for r in rep.regions
            ),
            ""
            if rep.reliable
            else "; NOT reliably restored: "
            + "; ".join(
                f"{UNRELIABLE[reason]} ({max_error:g})"
                if reason == "max_error"
                else UNRELIABLE[reason]
                for reason in rep.reasons
            ),
        )
    return RefinementRecord(
        A=result.A[:, keep],
        E=result.E[:, keep],
        repaired=np.stack([repairs[k].points.reshape(-1) for k in keep], axis=1),
        confidence=np.stack([repairs[k].confidence for k in keep], axis=1),
        method=np.stack([repairs[k].method for k in keep], axis=1),
        reliable=np.array([repairs[k].reliable for k in keep]),
        predicted_error=np.array([repairs[k].predicted_error for k in keep]),
        sample_ids=np.array(members, dtype=str),
        group=np.array(group, dtype=str),
        c=float(c),
        c_grid=np.asarray(grid, float),
        c_error=np.asarray(errors, float),
        smooth_error=float(smooth),
        iterations=result.iterations,
        converged=result.converged,
        rank=result.rank,
    )

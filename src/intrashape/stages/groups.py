"""Stage groups (Sec. 4.2.2): restoration within groups, representatives, clusters of groups.

Reads the high-resolution matrix, its rough restoration (the first restoration of everything,
whose distances choose the neighbours a group borrows and whose confidence removes corrupt
points from Omega, as the refinement does), the template and each sample's frames; see
:mod:`intrashape.groups` for the rule.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from intrashape.artifacts import (
    GroupsRecord,
    MatchRecord,
    MatrixRecord,
    NormalizedShape,
    RestoredRecord,
    RoughRecord,
    TemplateRecord,
)
from intrashape.compare.distances import rms_distance_matrix
from intrashape.evaluate import restoration_error
from intrashape.groups import (
    cluster_groups,
    group_index,
    representatives,
    restoration_pools,
    spread_test,
)
from intrashape.io import Shape, read_shape, write_shape
from intrashape.matrix import point_mask, unstack
from intrashape.merge import blend
from intrashape.restore import restore_group
from intrashape.stages.export import image_size

__all__ = [
    "GroupAnalysis",
    "analyse_groups",
    "load_damaged",
    "write_representatives",
]

LOG = logging.getLogger("intrashape")


@dataclass(frozen=True)
class GroupAnalysis:
    """What :func:`analyse_groups` returns.

    Attributes
    ----------
    record : GroupsRecord
    representatives : (n_groups, n_points, dim) float array
        In the template sample's input coordinates, for export.
    clusters : pandas.DataFrame
        ``group, cluster, outlier, x, y, n_samples, n_damaged`` (an outlier's cluster empty).
    summary : pandas.DataFrame
        One row a statistic (``statistic, value, unit``).
    evaluation : pandas.DataFrame
        Per damaged sample: the mean distance of its missing points to the undamaged original,
        before, after the workflow's restoration (clusters, Sec. 4.1), after restoring from
        the whole set and within its group with the same solver and c (input units).
    """

    record: GroupsRecord
    representatives: np.ndarray
    clusters: pd.DataFrame
    summary: pd.DataFrame
    evaluation: pd.DataFrame


def _merged(D, A, kept, dim, graph):
    """Measured points kept, the others from A shifted to meet them (Sec. 4.1.2 blend)."""
    measured, restored = unstack(D, dim), unstack(A, dim)
    return np.stack(
        [blend(measured[j], restored[j], (~kept[j]).astype(float), graph) for j in range(len(kept))]
    )


def analyse_groups(
    matrix: MatrixRecord,
    rough: RoughRecord,
    template: TemplateRecord,
    template_normalized: NormalizedShape,
    *,
    groups: dict[str, str],
    positions: dict[str, tuple[float, float]],
    damaged: dict[str, tuple[NormalizedShape, MatchRecord, RestoredRecord, Shape]],
    c: float,
    weight: float,
    min_pool: int,
    linkage: str,
    n_clusters: int | None,
    height: float | None,
    outlier_z: float | None,
    n_permutations: int,
    tol: float,
    max_iter: int,
    seed: int,
    log=LOG,
) -> GroupAnalysis:
    """The group analysis of Sec. 4.2.2 (Figs. 15-17).

    Parameters
    ----------
    matrix : MatrixRecord
        High resolution.
    rough : RoughRecord
        Its rough restoration.
    template : TemplateRecord
    template_normalized : NormalizedShape
        The template sample's record: representatives go to its input coordinates, and its RMS
        radius turns template units into input units (mm for the faces).
    groups : dict of str to str
        Sample -> group (the sheet's ``group`` column).
    positions : dict of str to (float, float)
        Group -> (x, y) on the plan (NaN where the sheet has none).
    damaged : dict of str to (NormalizedShape, MatchRecord, RestoredRecord, Shape)
        Per damaged sample (sheet order): its normalisation and match (to carry its shapes back
        to its input coordinates), the workflow's restoration and the undamaged original.
    c, weight, min_pool
        ``groups.c``, ``groups.weight``, ``groups.min_pool`` (:mod:`intrashape.groups`).
    linkage, n_clusters, height, outlier_z
        ``groups.linkage``, ``groups.n_clusters``, ``groups.height`` (mm), ``groups.outlier_z``
        (:func:`intrashape.groups.cluster_groups`); ``n_clusters`` is capped at the number of
        inliers.
    n_permutations, seed
        Of the within/between spread test (:func:`intrashape.groups.spread_test`).
    tol, max_iter
        ``restore.tol``, ``restore.max_iter``.
    log : logging.Logger

    Returns
    -------
    GroupAnalysis

    Raises
    ------
    ValueError
        With fewer than 2 groups, or when the pools cannot hold ``min_pool`` usable samples.
    """
    ids, dim = matrix.sample_ids.tolist(), matrix.dim
    labels = [groups[s] for s in ids]
    names, index = group_index(labels)
    if len(names) < 2:
        raise ValueError(f"the sheet's group column names {len(names)} group(s); need at least 2")
    # points that do not fit the whole set are restored, not fitted (as the refinement does)
    kept = point_mask(matrix.observed, dim) & (rough.confidence < 0.5).T  # (n, M)
    observed = np.repeat(kept.T, dim, axis=0)
    D, flagged = matrix.D, matrix.flagged
    usable = int((~flagged).sum())
    if min_pool > usable:
        log.warning("groups.min_pool %d > %d usable samples: using %d", min_pool, usable, usable)
        min_pool = usable
    graph = template.graph("high")
    pools = restoration_pools(rough.A, labels, dim=dim, usable=~flagged, min_pool=min_pool)
    # a group of one keeps its measured shape; its missing points (null points, corruptions)
    # come from the rough restoration of the whole set instead of the substituted positions
    A = rough.A.copy()
    for name, pool in pools.items():
        own = np.flatnonzero(index == names.index(name))
        w = np.where(np.isin(pool, own), float(weight), 1.0)
        result = restore_group(
            D[:, pool],
            observed[:, pool],
            flagged[pool],
            weights=w,
            c=c,
            tol=tol,
            max_iter=max_iter,
            sample_ids=[ids[k] for k in pool],
        )
        A[:, own] = result.A[:, : len(own)]
        log.info(
            "group %s: %d samples restored from a pool of %d (%s borrowed), own weight %g; "
            "rank %d, %d iterations, converged %s",
            name,
            len(own),
            len(pool),
            len(pool) - len(own),
            weight,
            result.rank,
            result.iterations,
            result.converged,
        )
    for name in sorted(set(names) - set(pools)):
        log.info("group %s has one sample: its shape is kept (Sec. 4.2.2)", name)
    shapes = _merged(D, A, kept, dim, graph)
    measured = unstack(D, dim)
    reps = representatives(shapes, labels)
    scale = float(template_normalized.rms_radius)
    # n_clusters is capped at the inliers, known once the outliers are
    probe = cluster_groups(reps * scale, method=linkage, n_clusters=1, outlier_z=outlier_z)
    k_inliers = int((~probe.outlier).sum())
    if height is None and n_clusters is not None and n_clusters > k_inliers:
        log.warning(
            "groups.n_clusters %d > %d inlier groups: using %d", n_clusters, k_inliers, k_inliers
        )
        n_clusters = k_inliers
    clustering = cluster_groups(
        reps * scale,
        method=linkage,
        n_clusters=None if height is not None else n_clusters,
        height=height,
        outlier_z=outlier_z,
    )
    for g, name in enumerate(names):
        log.info(
            "group %s: nearest other group %.3f mm (outlier above %.3f): %s",
            name,
            clustering.nearest[g],
            clustering.outlier_threshold,
            "OUTLIER" if clustering.outlier[g] else f"cluster {clustering.labels[g]}",
        )
    is_damaged = np.array([s in damaged for s in ids])
    xy = np.array([positions.get(g, (np.nan, np.nan)) for g in names], dtype=float)
    n_samples = np.bincount(index, minlength=len(names))
    n_damaged = np.bincount(index, weights=is_damaged, minlength=len(names)).astype(np.int64)
    clusters = pd.DataFrame(
        {
            "group": names,
            "cluster": pd.array(
                [
                    None if o else int(k)
                    for k, o in zip(clustering.labels, clustering.outlier, strict=True)
                ],
                dtype="Int64",
            ),
            "outlier": np.where(clustering.outlier, "true", "false"),
            "x": xy[:, 0],
            "y": xy[:, 1],
            "n_samples": n_samples,
            "n_damaged": n_damaged,
        }
    )
    # spread over the measured points both samples trust: the restoration within groups
    # would make a group's samples alike by construction
    sample_dist = rms_distance_matrix(measured * scale, kept.astype(float))
    spread = spread_test(sample_dist, labels, n_permutations=n_permutations, seed=seed)
    log.info("spread within / between groups: %s", spread)
    summary = pd.DataFrame(
        [
            ("n_groups", len(names), ""),
            ("n_clusters", int(clustering.labels.max()), ""),
            ("n_outliers", int(clustering.outlier.sum()), ""),
            ("within_group_spread", spread.within, "mm RMS"),
            ("between_group_spread", spread.between, "mm RMS"),
            ("within_between_ratio", spread.ratio, ""),
            ("permutation_p_value", spread.p_value, ""),
            ("n_permutations", spread.n_permutations, ""),
            ("within_pairs", spread.n_within, ""),
            ("between_pairs", spread.n_between, ""),
            ("outlier_threshold", clustering.outlier_threshold, "mm RMS"),
            ("cut_height", clustering.cut_height, "mm RMS"),
        ],
        columns=["statistic", "value", "unit"],
    )
    solver = {"c": c, "tol": tol, "max_iter": max_iter}
    evaluation = _evaluate(matrix, observed, A, kept, labels, damaged, template, solver, log)
    record = GroupsRecord(
        sample_ids=np.array(ids, dtype=str),
        groups=np.array(labels, dtype=str),
        shapes=shapes,
        measured=measured,
        observed=point_mask(matrix.observed, dim),
        damaged=is_damaged,
        group_names=np.array(names, dtype=str),
        reps=reps,
        labels=clustering.labels,
        outlier=clustering.outlier,
        x=xy[:, 0],
        y=xy[:, 1],
        n_samples=n_samples,
        n_damaged=n_damaged,
        distances=clustering.distances,
        linkage=clustering.linkage,
        nearest=clustering.nearest,
        outlier_threshold=clustering.outlier_threshold,
        cut_height=clustering.cut_height,
        scale=scale,
        faces=template.high_faces,
    )
    to_input = template_normalized.transform.inverse()
    return GroupAnalysis(
        record, np.stack([to_input.apply(r) for r in reps]), clusters, summary, evaluation
    )


def _evaluate(matrix, observed, A, kept, labels, damaged, template, solver, log):
    """Hole errors of the damaged samples: workflow, whole set and within-group restorations."""
    columns = [
        "sample",
        "group",
        "missing_fraction",
        "before_missing",
        "workflow_after_missing",
        "whole_set_after_missing",
        "within_group_after_missing",
    ]
    if not damaged:
        return pd.DataFrame(columns=columns)
    D, ids, dim, graph = matrix.D, matrix.sample_ids.tolist(), matrix.dim, template.graph("high")
    whole = restore_group(D, observed, matrix.flagged, sample_ids=ids, **solver)
    cols = [ids.index(s) for s in damaged]
    within = _merged(D[:, cols], A[:, cols], kept[cols], dim, graph)
    global_ = _merged(D[:, cols], whole.A[:, cols], kept[cols], dim, graph)
    rows = []
    for j, sample in enumerate(damaged):
        normalized, matched, restored, original = damaged[sample]
        to_input = normalized.transform.inverse().compose(matched.transform.inverse())
        base = restored.arrays()
        errors = {}
        for name, shape in (("whole_set", global_[j]), ("within_group", within[j])):
            # another restoration of the same sample: the workflow's 2D outline is not its
            arrays = {**base, "points": to_input.apply(shape), "outline": None}
            errors[name] = restoration_error(arrays, original.points, original.faces)
        workflow = restoration_error(base, original.points, original.faces)
        row = {
            "sample": sample,
            "group": labels[cols[j]],
            "missing_fraction": workflow["missing_fraction"],
            "before_missing": workflow["before_missing"],
            "workflow_after_missing": workflow["after_missing"],
            "whole_set_after_missing": errors["whole_set"]["after_missing"],
            "within_group_after_missing": errors["within_group"]["after_missing"],
        }
        log.info("%s", row)
        rows.append(row)
    return pd.DataFrame(rows, columns=columns)


def write_representatives(
    result: GroupAnalysis,
    paths: list[str],
    template: TemplateRecord,
    template_normalized: NormalizedShape,
    template_original: str,
) -> None:
    """Write each representative like a restored shape (``{group}.ply``, ``.csv``, ``.png``).

    A path's file name is the group and its extension the format; points in template order,
    in the template sample's input coordinates (a PNG with the template image's size).
    """
    names = result.record.group_names.tolist()
    for path in paths:
        name, fmt = os.path.basename(path).rsplit(".", 1)
        points = result.representatives[names.index(name)]
        if fmt == "png":
            size, origin = image_size(template_normalized, template_original, points)
            write_shape(path, points, None, size, origin)
        else:
            write_shape(path, points, template.high_faces if fmt == "ply" else None)


def load_damaged(samples, normalized, matched, restored, originals) -> dict:
    """The ``damaged`` argument of :func:`analyse_groups` from the rule's file lists."""
    files = zip(samples, normalized, matched, restored, originals, strict=True)
    return {
        s: (
            NormalizedShape.load(n),
            MatchRecord.load(m),
            RestoredRecord.load(r),
            read_shape(o),
        )
        for s, n, m, r, o in files
    }

"""The figures of the default run, one function per figure rule."""

from __future__ import annotations

import numpy as np
import pandas as pd

from intrashape.artifacts import (
    ClusterRecord,
    MatchRecord,
    MatrixRecord,
    NormalizedShape,
    RefinementRecord,
    RestoredRecord,
    TemplateRecord,
)
from intrashape.figures.clustering import plot_dendrogram
from intrashape.figures.correspondence import plot_matching
from intrashape.figures.restoration import (
    plot_cluster_gallery,
    plot_confidence,
    plot_restoration_summary,
)
from intrashape.geometry.meshes import cluster_vertices
from intrashape.io import Shape
from intrashape.matrix import point_mask, unstack

__all__ = [
    "cluster_figure",
    "confidence_figure",
    "dendrogram_figure",
    "matching_figure",
    "summary_figure",
    "truth_in_template_frame",
]


#: A mesh of more triangles is drawn reduced (:func:`drawable_mesh`).
MAX_TRUTH_TRIANGLES = 100_000
#: Members shown in a cluster's figure at most.
MAX_GALLERY = 24
#: A finer mesh is drawn reduced to about this many vertices (vertex clustering).
DRAWN_VERTICES = 20_000


def dendrogram_figure(clusters: ClusterRecord, path, *, damaged=()) -> str:
    """The dendrogram of the rough restorations with the cut (Figs. 11-12).

    ``damaged``: ids of synthetically damaged samples, marked with a ``*``.
    """
    leaves = list(clusters.leaves)
    return plot_dendrogram(
        clusters.linkage,
        leaves,
        path,
        cut_height=clusters.cut_height,
        clusters=clusters.leaf_clusters,
        damaged=np.array([s in set(damaged) for s in leaves], dtype=bool),
    )


def gallery_members(marked, limit: int) -> np.ndarray:
    """Sorted indices of at most ``limit`` members: the ``marked`` ones first, then the others.

    Parameters
    ----------
    marked : (n,) bool array
        Members that must be shown if there is room (damaged, unreliably restored).
    limit : int

    Returns
    -------
    (min(n, limit),) int array
    """
    marked = np.asarray(marked, dtype=bool)
    first = np.flatnonzero(marked)[:limit]
    rest = np.flatnonzero(~marked)[: limit - len(first)]
    return np.sort(np.concatenate([first, rest]))


def cluster_figure(
    refined: RefinementRecord,
    matrix: MatrixRecord,
    template: TemplateRecord,
    cluster,
    path,
    *,
    merge: bool = True,
    damaged=(),
    truth=None,
) -> str:
    """A cluster's matched inputs above their exported restorations (Figs. 13-14).

    A cluster of more than :data:`MAX_GALLERY` members shows that many: its damaged and its
    unreliably restored members first, then the others in order (the title says so); 160
    panels are unreadable and took 4 GB to draw.

    The restored row is what export writes (``results/restored/{sample}.npz``), in the
    template frame: the repaired shape with ``merge`` (``restore.merge``), else the low-rank
    estimate A. ``damaged``: ids of synthetically damaged samples; ``truth``: sample id ->
    its undamaged original in the template frame (:func:`truth_in_template_frame`).
    """
    ids = refined.sample_ids.tolist()
    damaged = set(damaged)
    marked = [s in damaged or not ok for s, ok in zip(ids, refined.reliable, strict=True)]
    keep = np.arange(len(ids))
    title = f"Cluster {cluster}: inputs above their exported restorations"
    if len(ids) > MAX_GALLERY:
        keep = gallery_members(marked, MAX_GALLERY)
        title = (
            f"Cluster {cluster}: {len(keep)} of its {len(ids)} members (the damaged and "
            f"unreliably restored first), inputs above their exported restorations"
        )
    ids = [ids[k] for k in keep]
    cols = matrix.columns(ids)
    truth = truth or {}
    shown = (refined.repaired if merge else refined.A)[:, keep]
    what = (
        "the exported shapes (results/restored/{sample}.npz: measured where it fits the group,"
        " damaged regions repaired)"
        if merge
        else "the exported shapes (results/restored/{sample}.npz: the low-rank estimate A, Eq. 15)"
    )
    return plot_cluster_gallery(
        ids,
        unstack(matrix.D[:, cols], matrix.dim),
        point_mask(matrix.observed[:, cols], matrix.dim),
        unstack(shown, matrix.dim),
        path,
        faces=template.high_faces,
        title=title,
        damaged=np.array([s in damaged for s in ids], dtype=bool),
        truth=[truth.get(s) for s in ids],
        restored_label="exported",
        restored_note=what,
    )


def drawable_mesh(points: np.ndarray, faces: np.ndarray | None):
    """A mesh as it is drawn in a figure panel: reduced when it is finer than a panel shows.

    A mesh of more than :data:`MAX_TRUTH_TRIANGLES` triangles is reduced to about
    :data:`DRAWN_VERTICES` vertices by :func:`intrashape.geometry.meshes.cluster_vertices`
    (a 500,000-vertex scan drawn as a million triangles took 4.5 GB and minutes per figure for
    a panel of a few hundred pixels). Returns ``(points, faces)``; a cloud is returned as is.
    """
    if faces is None or len(faces) <= MAX_TRUTH_TRIANGLES:
        return points, faces
    reduced = cluster_vertices(points, faces, DRAWN_VERTICES)
    return reduced.points, reduced.faces


def truth_in_template_frame(
    original: Shape, normalized: NormalizedShape, matched: MatchRecord
) -> tuple[np.ndarray, np.ndarray | None]:
    """A damaged sample's undamaged original carried into the template frame, for figures.

    The damaged copy keeps the original's coordinates, so the sample's normalisation and
    alignment (input -> normalised -> template frame) apply to the original as well. A fine
    mesh is reduced for drawing (:func:`drawable_mesh`).
    """
    to_template = matched.transform.compose(normalized.transform)
    return drawable_mesh(to_template.apply(original.points), original.faces)


def matching_figure(
    template: TemplateRecord, normalized: NormalizedShape, matched: MatchRecord, sample: str, path
) -> str:
    """The template matched to one sample (Fig. 20).

    Both shapes, before and after matching, and the correspondence drawn as lines, from the
    sample's match record.
    """
    points, faces = drawable_mesh(matched.transform.apply(normalized.points), normalized.faces)
    return plot_matching(
        template.high_points,
        points,
        matched.high_points,
        matched.high_observed,
        path,
        template_faces=template.high_faces,
        sample_faces=faces,
        names=(template.sample, sample),
        title=f"Shape matching: template {template.sample} to {sample} (Fig. 20)",
    )


def confidence_figure(
    restored: RestoredRecord, template: TemplateRecord, sample: str, path, *, damaged=False
) -> str:
    """A restored shape coloured by the confidence of its points (Sec. 4.1.2).

    Drawn in the sample's input coordinates; ``damaged``: the sample is a synthetic damaged
    copy (said in the title).
    """
    name = f"{sample} (damaged copy)" if damaged else sample
    unreliable = (
        f"\nNOT reliably restored (fills validated to {restored.predicted_error:.2g} RMS radii;"
        " the reason is in the refine log)"
    )
    return plot_confidence(
        restored.points,
        restored.confidence,
        path,
        faces=template.high_faces,
        title=f"{name}: confidence of the restoration{'' if restored.reliable else unreliable}",
    )


FLAG_MEANING = "flagged: too incomplete (restore.max_missing_fraction)\nor not reliably restored"


def summary_figure(table: pd.DataFrame, path, *, damaged=()) -> str:
    """Per-sample missing fraction and residual, flagged samples marked.

    ``damaged``: ids of synthetically damaged samples, marked with a ``*``.
    """
    ids = table["sample"].tolist()
    return plot_restoration_summary(
        ids,
        table["missing_fraction"].to_numpy(),
        table["residual"].to_numpy(),
        table["flagged"].to_numpy(bool)
        | (table["flag_unreliable"].to_numpy(bool) if "flag_unreliable" in table else False),
        path,
        damaged=np.array([s in set(damaged) for s in ids], dtype=bool),
        flag_meaning=FLAG_MEANING,
    )

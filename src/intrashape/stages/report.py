"""The figures of the default run, one function per figure rule."""

from __future__ import annotations

import pandas as pd

from intrashape.artifacts import (
    ClusterRecord,
    MatrixRecord,
    RefinementRecord,
    RestoredRecord,
    TemplateRecord,
)
from intrashape.figures.clustering import plot_dendrogram
from intrashape.figures.restoration import (
    plot_cluster_gallery,
    plot_confidence,
    plot_restoration_summary,
)
from intrashape.matrix import point_mask, unstack

__all__ = ["cluster_figure", "confidence_figure", "dendrogram_figure", "summary_figure"]


def dendrogram_figure(clusters: ClusterRecord, path) -> str:
    """The dendrogram of the rough restorations with the cut (Figs. 11-12)."""
    return plot_dendrogram(
        clusters.linkage,
        list(clusters.leaves),
        path,
        cut_height=clusters.cut_height,
        clusters=clusters.leaf_clusters,
    )


def cluster_figure(
    refined: RefinementRecord, matrix: MatrixRecord, template: TemplateRecord, cluster, path
) -> str:
    """A cluster's matched inputs above their restorations (Figs. 13-14)."""
    cols = matrix.columns(refined.sample_ids)
    return plot_cluster_gallery(
        refined.sample_ids.tolist(),
        unstack(matrix.D[:, cols], matrix.dim),
        point_mask(matrix.observed[:, cols], matrix.dim),
        unstack(refined.A, matrix.dim),
        path,
        faces=template.high_faces,
        title=f"Cluster {cluster}: inputs above restorations",
    )


UNRELIABLE = "\nNOT reliably restored: the group predicts it no better than a smooth fill"


def confidence_figure(restored: RestoredRecord, template: TemplateRecord, sample: str, path) -> str:
    """A restored shape coloured by the confidence of its points (Sec. 4.1.2)."""
    return plot_confidence(
        restored.points,
        restored.confidence,
        path,
        faces=template.high_faces,
        title=f"{sample}: confidence of the restoration{'' if restored.reliable else UNRELIABLE}",
    )


def summary_figure(table: pd.DataFrame, path) -> str:
    """Per-sample missing fraction and residual, flagged samples marked."""
    return plot_restoration_summary(
        table["sample"].tolist(),
        table["missing_fraction"].to_numpy(),
        table["residual"].to_numpy(),
        table["flagged"].to_numpy(bool)
        | (table["flag_unreliable"].to_numpy(bool) if "flag_unreliable" in table else False),
        path,
    )

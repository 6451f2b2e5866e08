"""The figures of the compare stage (Sec. 5), one per figure rule, from its record."""

from __future__ import annotations

from intrashape.artifacts import ComparisonRecord
from intrashape.figures.comparison import (
    UNIT,
    plot_biclusters,
    plot_distance_matrix,
    plot_embeddings,
    plot_filter_effect,
    plot_regions,
)
from intrashape.figures.engine import marked_ids
from intrashape.validate import check_choice

__all__ = ["FIGURES", "comparison_figure"]

_PARTS = {"none": "D (no filter)", "A": "A, the low-rank part (paper)", "E": "E, the sparse part"}


def _names(rec: ComparisonRecord) -> list[str]:
    """Sample ids, the synthetically damaged ones marked with a ``*``."""
    return marked_ids(rec.sample_ids.tolist(), rec.damaged)[0]


def _star(rec: ComparisonRecord) -> str:
    """The title's note on the ``*``, when a sample is damaged."""
    return "\n* = synthetically damaged, then restored" if rec.damaged.any() else ""


def _regions(rec: ComparisonRecord):
    ids = rec.sample_ids.tolist()
    return [
        (rec.region_points(t), [ids.index(s) for s in rec.region_samples(t)])
        for t in range(rec.n_regions)
    ]


def _distance(rec: ComparisonRecord, path):
    return plot_distance_matrix(
        rec.distance, rec.sample_ids.tolist(), rec.linkage, path, damaged=rec.damaged
    )


def _embedding(rec: ComparisonRecord, path):
    q = rec.pca.shape[1]
    embeddings = {
        f"PCA (q={q})": (rec.pca, f"PC {{}} score ({UNIT})"),
        f"Tucker ({q + 1},{q + 1},{q}) of the similarity tensor": (
            rec.tucker,
            f"mode-1 factor {{}} x singular value ({UNIT})",
        ),
        f"CP (R={rec.cp.shape[1] // 2})": (
            rec.cp,
            f"CP component {{}}: mode-1 factor x weight ({UNIT})",
        ),
    }
    return plot_embeddings(
        embeddings, rec.clusters, rec.labels, path, ids=rec.sample_ids.tolist(), damaged=rec.damaged
    )


def _filter(rec: ComparisonRecord, path):
    panels = [
        ("displacement from the reference shape, D", rec.displacement),
        (f"binarised {_PARTS[rec.filter_part]} (used for the regions)", rec.binary),
        (f"filtered: {_PARTS[rec.alt_part]}", rec.alt_filtered),
        (f"binarised {_PARTS[rec.alt_part]} (for comparison)", rec.alt_binary),
    ]
    if rec.filter_part != "none":
        panels.insert(1, (f"filtered: {_PARTS[rec.filter_part]}", rec.filtered))
    return plot_filter_effect(
        panels,
        path,
        ids=_names(rec),
        title="Effect of the RPCA filter on the displacement matrix (Fig. 23)" + _star(rec),
    )


def _biclusters(rec: ComparisonRecord, path):
    return plot_biclusters(
        rec.binary,
        rec.row_labels,
        rec.column_labels,
        _regions(rec),
        path,
        ids=_names(rec),
        title="Binary matrix reordered by cross-associations (Fig. 24)" + _star(rec),
    )


def _shapes(rec: ComparisonRecord, path):
    return plot_regions(
        rec.reference,
        _regions(rec),
        path,
        shapes=rec.points,
        ids=_names(rec),
        faces=rec.faces,
        title="Identifiable regions (Alg. 3; Figs. 19, 24)" + _star(rec),
    )


FIGURES = {
    "distance": _distance,
    "embedding": _embedding,
    "filter": _filter,
    "biclusters": _biclusters,
    "regions": _shapes,
}


def comparison_figure(name: str, record: ComparisonRecord, path) -> str:
    """Draw one figure of the compare stage from its record.

    ``name`` is a key of :data:`FIGURES`: ``distance`` (Fig. 18), ``embedding``, ``filter``
    (Fig. 23), ``biclusters`` and ``regions`` (Figs. 19, 24).
    """
    check_choice(name, "figure", FIGURES)
    return FIGURES[name](record, path)

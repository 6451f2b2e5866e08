"""The figures of the groups stage (Sec. 4.2.2), one per figure rule, from its record."""

from __future__ import annotations

from intrashape.artifacts import GroupsRecord
from intrashape.figures.groups import plot_group_dendrogram, plot_group_members, plot_site_map
from intrashape.validate import check_choice

__all__ = ["FIGURES", "groups_figure"]

#: Figure name -> the paper's figure.
FIGURES = {"members": "Fig. 15", "dendrogram": "Fig. 16", "sitemap": "Fig. 17"}


def groups_figure(name: str, record: GroupsRecord, path: str) -> str:
    """Draw figure ``name`` (a key of :data:`FIGURES`) of the group analysis into ``path``."""
    check_choice(name, "figure", tuple(FIGURES))
    labels, names = record.labels, record.group_names.tolist()
    if name == "members":
        return plot_group_members(
            record.measured,
            record.observed,
            record.groups.tolist(),
            record.reps,
            names,
            labels,
            path,
            faces=record.faces,
            damaged=record.damaged,
        )
    if name == "dendrogram":
        return plot_group_dendrogram(
            record.linkage,
            names,
            labels,
            path,
            cut_height=record.cut_height,
            outlier_threshold=record.outlier_threshold,
        )
    return plot_site_map(record.x, record.y, names, labels, path)

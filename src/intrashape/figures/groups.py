"""Figures of the group analysis (Sec. 4.2.2, Figs. 15-17).

Members above their representatives (Fig. 15), the dendrogram of groups (Fig. 16) and the site
map (Fig. 17).
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import to_hex, to_rgb
from scipy.cluster.hierarchy import dendrogram

from intrashape.figures.engine import _save, _shape_grid, plt

__all__ = ["cluster_colours", "plot_group_dendrogram", "plot_group_members", "plot_site_map"]

OUTLIER_COLOUR = "#000000"
LINK_GREY = "#999999"


def cluster_colours(labels) -> list[str]:
    """A colour per group: ``tab10`` by cluster (1, 2, ...), black for an outlier (0)."""
    palette = plt.get_cmap("tab10")
    return [OUTLIER_COLOUR if k == 0 else to_hex(palette((int(k) - 1) % 10)) for k in labels]


def _light(colour, amount=0.55):
    rgb = np.array(to_rgb(colour))
    return tuple(rgb + (1 - rgb) * amount)


def plot_group_members(
    members: np.ndarray,
    observed: np.ndarray,
    groups,
    reps: np.ndarray,
    names,
    labels,
    path,
    *,
    faces=None,
    damaged=None,
    view: str = "front",
):
    """Fig. 15: each group a column, its samples above its representative (the mean).

    Parameters
    ----------
    members : (n_samples, n_points, dim) float array
        The samples as measured (template order and frame; null points left out).
    observed : (n_samples, n_points) bool array
    groups : (n_samples,) sequence of str
    reps : (n_groups, n_points, dim) float array
        Representatives, in the order of ``names``.
    names : sequence of str
    labels : (n_groups,) int array
        Cluster of each group, 0 for an outlier (the representative's colour).
    path : str
    faces : (n_faces, 3) int array or None
    damaged : (n_samples,) bool array or None
        Marked with ``*`` in the panel title.
    view : {"front", "side"}

    Returns
    -------
    str
        ``path``.
    """
    groups = [str(g) for g in groups]
    damaged = np.zeros(len(groups), bool) if damaged is None else np.asarray(damaged, bool)
    columns = [[i for i, g in enumerate(groups) if g == name] for name in names]
    n_rows = max(len(c) for c in columns)
    colours = cluster_colours(labels)
    panels, titles = [], []
    for r in range(n_rows):
        cells = [col[r] if r < len(col) else None for col in columns]
        panels.append([None if i is None else (members[i], observed[i], None) for i in cells])
        titles.append(
            [
                (names[c] if r == 0 else "") + (" *" if i is not None and damaged[i] else "")
                for c, i in enumerate(cells)
            ]
        )
    panels.append([(reps[g], None, _light(colours[g])) for g in range(len(names))])
    titles.append(["outlier" if k == 0 else f"cluster {k}" for k in labels])
    row_labels = [f"sample {r + 1}" for r in range(n_rows)] + ["representative"]
    return _shape_grid(
        panels,
        path,
        n_cols=len(names),
        faces=faces,
        view=view,
        row_labels=row_labels,
        col_titles=titles,
        title="Samples of each group above its representative (mean of the restored samples)",
        note="* damaged sample (shown as measured, its missing part left out); "
        "representative coloured by its cluster, grey-black for an outlier",
        panel_height=1.6,
    )


def plot_group_dendrogram(
    linkage: np.ndarray,
    names,
    labels,
    path,
    *,
    cut_height: float | None = None,
    outlier_threshold: float | None = None,
    unit: str = "mm",
):
    """Fig. 16: the dendrogram of the group representatives, coloured by cluster.

    Parameters
    ----------
    linkage : (n_groups - 1, 4) float array
        Over all groups (outliers included).
    names : sequence of str
    labels : (n_groups,) int array
        Cluster per group, 0 for an outlier (black, marked "outlier").
    path : str
    cut_height : float or None
        Height of the inliers' cut (dashed line).
    outlier_threshold : float or None
        Nearest-neighbour distance above which a group is an outlier (dotted line).
    unit : str
        Of the heights (axis label).

    Returns
    -------
    str
    """
    names = [str(n) for n in names]
    labels = np.asarray(labels)
    colours = cluster_colours(labels)
    n = len(names)
    leaves_below = {i: {i} for i in range(n)}
    for k, (a, b, _, _) in enumerate(linkage):
        leaves_below[n + k] = leaves_below[int(a)] | leaves_below[int(b)]

    def link_colour(node):
        ks = {int(labels[i]) for i in leaves_below[node]}
        return (
            colours[next(iter(leaves_below[node]))] if len(ks) == 1 and 0 not in ks else LINK_GREY
        )

    fig, ax = plt.subplots(figsize=(max(5.0, 0.5 * n + 2.0), 4.2))
    shown = [f"{nm}\n(outlier)" if k == 0 else nm for nm, k in zip(names, labels, strict=True)]
    tree = dendrogram(
        linkage,
        labels=shown,
        ax=ax,
        link_color_func=link_colour,
        leaf_rotation=90 if n > 12 else 0,
    )
    for tick, leaf in zip(ax.get_xticklabels(), tree["leaves"], strict=True):
        tick.set_color(colours[leaf])
        if labels[leaf] == 0:
            tick.set_fontweight("bold")
    if cut_height is not None and np.isfinite(cut_height):
        ax.axhline(cut_height, ls="--", color="0.3", lw=1, label="cut of the inliers' tree")
    if outlier_threshold is not None and np.isfinite(outlier_threshold):
        ax.axhline(
            outlier_threshold,
            ls=":",
            color="k",
            lw=1,
            label="outlier threshold (nearest-neighbour distance)",
        )
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left")
    ax.set_ylabel(f"RMS distance between representatives ({unit})")
    ax.set_title(
        f"{n} groups in {int(labels.max())} clusters, {int((labels == 0).sum())} outlier(s)",
        fontsize=11,
    )
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    fig.tight_layout()
    return _save(fig, path)


def plot_site_map(x, y, names, labels, path, *, unit: str = "plan units"):
    """Fig. 17: the groups at their plan positions, coloured by cluster, outliers marked.

    Parameters
    ----------
    x, y : (n_groups,) float arrays
        Positions (NaN: not placed, listed under the map).
    names : sequence of str
    labels : (n_groups,) int array
        Cluster per group, 0 for an outlier.
    path : str
    unit : str

    Returns
    -------
    str
    """
    x, y, labels = np.asarray(x, float), np.asarray(y, float), np.asarray(labels)
    names = [str(n) for n in names]
    colours = cluster_colours(labels)
    placed = np.isfinite(x) & np.isfinite(y)
    fig, ax = plt.subplots(figsize=(5.6, 5.2))
    span = max(
        np.ptp(x[placed]) if placed.any() else 1.0, np.ptp(y[placed]) if placed.any() else 1.0
    )
    offset = 0.03 * (span or 1.0)
    for k in sorted(set(labels.tolist())):
        sel = placed & (labels == k)
        if not sel.any():
            continue
        if k == 0:
            ax.scatter(x[sel], y[sel], marker="X", s=160, c=OUTLIER_COLOUR, label="outlier")
        else:
            ax.scatter(
                x[sel],
                y[sel],
                s=140,
                c=colours[int(np.flatnonzero(sel)[0])],
                edgecolors="k",
                linewidths=0.5,
                label=f"cluster {k}",
            )
    for i in np.flatnonzero(placed):
        ax.annotate(names[i], (x[i] + offset, y[i] + offset), fontsize=9)
    ax.set_aspect("equal")
    pad = 0.15 * (span or 1.0)
    if placed.any():
        ax.set_xlim(x[placed].min() - pad, x[placed].max() + pad)
        ax.set_ylim(y[placed].min() - pad, y[placed].max() + pad)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.legend(fontsize=8, loc="best", framealpha=0.8)
    ax.grid(alpha=0.3)
    title = "Clusters of groups on the plan"
    if not placed.all():
        title += "\nnot placed: " + ", ".join(
            n for n, p in zip(names, placed, strict=True) if not p
        )
    ax.set_title(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)

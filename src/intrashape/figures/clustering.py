"""Figures of the clustering (Sec. 4.1): the dendrogram of the rough restorations."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import to_hex
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from intrashape.figures.engine import _save, marked_ids, plt
from intrashape.validate import check_ids

__all__ = ["plot_dendrogram"]


def plot_dendrogram(
    linkage,
    labels,
    path,
    *,
    cut_height=None,
    clusters=None,
    title="Hierarchy of the roughly restored samples",
    orientation: str = "top",
    damaged=None,
):
    """Plot a hierarchical clustering tree (the paper's Figs. 11-12).

    Parameters
    ----------
    linkage : (n_samples - 1, 4) float array
        Scipy linkage matrix (e.g. from ``scipy.cluster.hierarchy.linkage``).
    labels : sequence of str, length n_samples
        Sample ids, used as leaf labels (in the linkage's sample order).
    path : str or path-like
        Output PNG.
    cut_height : float or None
        Height of the cut that defines the flat clusters; drawn as a dashed line.
    clusters : (n_samples,) int array or None
        Flat cluster label of each sample; links whose leaves all share one cluster and the leaf
        labels are drawn in that cluster's colour, links joining clusters in grey.
    title : str
        Figure title.
    orientation : {"top", "left"}
        ``"top"``: root on top, leaves along the bottom; ``"left"``: leaves on the right
        (readable for many samples).
    damaged : (n_samples,) bool array or None
        Samples known to be synthetically damaged copies: their leaf labels get a ``*`` and
        the legend says so.

    Returns
    -------
    str
        The path written.

    Notes
    -----
    The tree is built on Euclidean distances of the rough restorations (Sec. 4.1).
    """
    from scipy.cluster import hierarchy

    Z = np.asarray(linkage, dtype=float)
    if Z.ndim != 2 or Z.shape[1] != 4 or Z.shape[0] < 1:
        raise ValueError(f"linkage must be an (n_samples - 1, 4) array, got shape {Z.shape}")
    try:
        hierarchy.is_valid_linkage(Z, throw=True, name="linkage")
    except (ValueError, TypeError) as exc:
        raise ValueError(f"invalid linkage matrix: {exc}") from exc
    n = Z.shape[0] + 1
    labels = check_ids(labels, n, "labels")
    if orientation not in ("top", "left"):
        raise ValueError(f"orientation must be 'top' or 'left', got {orientation!r}")
    if cut_height is not None and not np.isfinite(cut_height):
        raise ValueError(f"cut_height must be finite, got {cut_height}")
    labels, hurt = marked_ids(labels, damaged)

    leaf_colour = {}
    link_colour_func = None
    handles = []
    if clusters is not None:
        cl = np.asarray(clusters)
        if cl.shape != (n,):
            raise ValueError(f"clusters must have shape ({n},) like labels, got {cl.shape}")
        uniq = list(dict.fromkeys(cl.tolist()))
        cmap = plt.get_cmap("tab10" if len(uniq) <= 10 else "tab20")
        colour_of = {c: to_hex(cmap(i % cmap.N)) for i, c in enumerate(uniq)}
        node_cluster = {i: cl[i] for i in range(n)}
        for k in range(n - 1):
            a, b = node_cluster[int(Z[k, 0])], node_cluster[int(Z[k, 1])]
            node_cluster[n + k] = a if (a is not None and a == b) else None

        def link_colour_func(node):
            c = node_cluster.get(node)
            return colour_of[c] if c is not None else "#808080"

        leaf_colour = {labels[i]: colour_of[cl[i]] for i in range(n)}
        counts = {c: int(np.sum(cl == c)) for c in uniq}
        if len(uniq) <= 20:
            handles = [Patch(color=colour_of[c], label=f"cluster {c} ({counts[c]})") for c in uniq]

    long = max(len(s) for s in labels)
    if orientation == "top":
        size = (float(np.clip(0.22 * n + 2.5, 6, 30)), 4.5 + 0.07 * long)
    else:
        size = (6.5 + 0.07 * long, float(np.clip(0.2 * n + 1.5, 4, 40)))
    fig, ax = plt.subplots(figsize=size, layout="constrained")
    kw = dict(labels=labels, ax=ax, above_threshold_color="#808080")
    if link_colour_func is not None:
        kw["link_color_func"] = link_colour_func
    else:
        kw["color_threshold"] = cut_height if cut_height is not None else 0
    if orientation == "top":
        kw.update(orientation="top", leaf_rotation=90, leaf_font_size=9 if n < 60 else 6)
    else:
        kw.update(orientation="right", leaf_font_size=9 if n < 60 else 6)
    hierarchy.dendrogram(Z, **kw)
    ticks = ax.get_xticklabels() if orientation == "top" else ax.get_yticklabels()
    for t in ticks:
        if t.get_text() in leaf_colour:
            t.set_color(leaf_colour[t.get_text()])
    if cut_height is not None:
        line = ax.axhline if orientation == "top" else ax.axvline
        line(
            cut_height, color="0.2", linestyle="--", linewidth=1.2, label=f"cut at {cut_height:.3g}"
        )
        handles.append(
            Line2D([], [], color="0.2", linestyle="--", label=f"cut at {cut_height:.3g}")
        )
    if hurt.any():
        handles.append(
            Line2D([], [], linestyle="none", marker="$*$", color="0.2", label="damaged copy")
        )
    axis_label = "linkage distance of the shape vectors (template RMS radii)"
    if orientation == "top":
        ax.set_ylabel(axis_label)
    else:
        ax.set_xlabel(axis_label)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    if handles:
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.0, 1.0),
            fontsize=8,
            frameon=False,
            ncol=1 if len(handles) <= 12 else 2,
        )
    ax.set_title(title)
    return _save(fig, path)

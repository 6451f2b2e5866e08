"""Figures of the comparison (Sec. 5): distance matrix, embeddings, Alg. 3's matrices, regions.

Every axis and colour bar names its quantity and unit; shapes are in the template's frame,
whose unit is the template's RMS radius (Eq. 8). Damaged samples (synthetic damage, restored)
are marked with ``*`` after their id.
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from intrashape.figures.engine import (
    _limits,
    _panel_size,
    _save,
    _screen,
    draw_shape,
    marked_ids,
    plt,
)
from intrashape.validate import check_ids

__all__ = [
    "plot_biclusters",
    "plot_distance_matrix",
    "plot_embeddings",
    "plot_filter_effect",
    "plot_regions",
]

UNIT = "template RMS radii"
_REGION_COLOURS = plt.get_cmap("tab10").colors


def plot_distance_matrix(distance, ids, linkage, path, *, damaged=None, unit=UNIT, title=None):
    """The distance matrix in dendrogram order with its dendrogram (the paper's Fig. 18).

    Parameters
    ----------
    distance : (n, n) float array
        Symmetric distances in sheet order.
    ids : sequence of str, length n
    linkage : (n - 1, 4) float array
        Scipy linkage of ``distance`` (its leaves give the order).
    path : str or path-like
    damaged : (n,) bool array or None
        Marked ``*``.
    unit : str
        Unit of the distances, on the colour bar.
    title : str or None

    Returns
    -------
    str
        The path written.
    """
    from scipy.cluster import hierarchy

    D = np.asarray(distance, dtype=float)
    n = D.shape[0]
    if D.shape != (n, n):
        raise ValueError(f"distance must be square, got shape {D.shape}")
    names, _ = marked_ids(check_ids(ids, n, "ids"), damaged)
    size = float(np.clip(0.22 * n + 2.5, 4.5, 12))
    fig = plt.figure(figsize=(size + 1.4, size + 1.2))
    ax_tree = fig.add_axes((0.16, 0.80, 0.64, 0.13))
    dn = hierarchy.dendrogram(
        np.asarray(linkage, float),
        ax=ax_tree,
        no_labels=True,
        color_threshold=0,
        above_threshold_color="0.3",
    )
    ax_tree.set_xlim(0, 10 * n)  # scipy puts leaf i at 10 i + 5
    ax_tree.set_axis_off()
    order = np.asarray(dn["leaves"])
    ax = fig.add_axes((0.16, 0.12, 0.64, 0.66))
    im = ax.imshow(D[np.ix_(order, order)], cmap="magma_r", interpolation="nearest", aspect="auto")
    fs = 8 if n <= 40 else 5
    ax.set_xticks(range(n), [names[i] for i in order], rotation=90, fontsize=fs)
    ax.set_yticks(range(n), [names[i] for i in order], fontsize=fs)
    cax = fig.add_axes((0.83, 0.12, 0.03, 0.66))
    fig.colorbar(im, cax=cax, label=f"RMS distance of corresponding points ({unit})")
    note = "samples in dendrogram order"
    if damaged is not None and np.any(damaged):
        note += "; * = synthetically damaged, then restored"
    fig.text(0.16, 0.02, note, fontsize=8)
    fig.suptitle(title or "Distance matrix of the restored shapes (Fig. 18)", fontsize=12)
    return _save(fig, path)


def _scatter(ax, X, groups, title, damaged, names):
    keys = list(dict.fromkeys(groups.tolist()))
    cmap = plt.get_cmap("tab10" if len(keys) <= 10 else "tab20")
    for j, key in enumerate(keys):
        sel = groups == key
        ax.scatter(X[sel, 0], X[sel, 1], s=28, color=cmap(j % cmap.N), label=str(key) or "?")
    if damaged.any():
        ax.scatter(
            X[damaged, 0],
            X[damaged, 1],
            s=90,
            facecolors="none",
            edgecolors="k",
            linewidths=1.0,
            label="damaged",
        )
    if len(names) <= 30:
        for (x, y), s in zip(X[:, :2], names, strict=True):
            ax.annotate(s, (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6, loc="best", frameon=False, ncol=1 if len(keys) < 8 else 2)


def plot_embeddings(embeddings, clusters, labels, path, *, ids=None, damaged=None, title=None):
    """Each embedding's first two components, coloured by cluster and by known label.

    Parameters
    ----------
    embeddings : dict of str to ((n, >= 2) float array, str)
        Name -> (coordinates, axis label with its unit and ``{}`` for the component
        number, e.g. ``"PC {} score (mm)"``).
    clusters : (n,) int array
        Clusters of Sec. 4.1.
    labels : (n,) str array
        The sheet's ``label`` column ("" unknown); the label column of panels is left out
        when no label is known.
    path : str or path-like
    ids : sequence of str or None
        Sample ids, written beside the points when there are at most 30.
    damaged : (n,) bool array or None
        Circled.
    title : str or None

    Returns
    -------
    str
        The path written.
    """
    clusters = np.asarray(clusters)
    labels = np.asarray(labels, dtype=str)
    n = clusters.size
    names, damaged = marked_ids(check_ids(ids, n, "ids"), damaged)
    has_labels = np.any(labels != "")
    n_cols = 2 if has_labels else 1
    fig, axes = plt.subplots(
        len(embeddings), n_cols, figsize=(4.4 * n_cols, 3.8 * len(embeddings)), squeeze=False
    )
    for r, (name, (X, axis)) in enumerate(embeddings.items()):
        X = np.asarray(X, dtype=float)
        if X.shape[0] != n or X.shape[1] < 2:
            X = np.column_stack([X, np.zeros(n)])[:, :2]
        _scatter(
            axes[r, 0],
            X,
            np.array([f"cluster {c}" for c in clusters]),
            f"{name}: by cluster (Sec. 4.1)",
            damaged,
            names,
        )
        if has_labels:
            _scatter(
                axes[r, 1],
                X,
                np.where(labels == "", "unknown", labels),
                f"{name}: by label (sheet)",
                damaged,
                names,
            )
        for ax in axes[r]:
            ax.set_xlabel(axis.format(1), fontsize=8)
            ax.set_ylabel(axis.format(2), fontsize=8)
            ax.tick_params(labelsize=7)
            # plain tick values: an offset such as "1e-6 - 1.10479" is unreadable (a nearly
            # constant component)
            ax.ticklabel_format(axis="both", style="plain", useOffset=False)
    fig.suptitle(title or "Low-dimensional shape representations (Sec. 5)", fontsize=12)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return _save(fig, path)


def plot_filter_effect(panels, path, *, ids=None, unit=UNIT, title=None):
    """Displacement matrices with and without the RPCA filter and their binarisations (Fig. 23).

    Parameters
    ----------
    panels : list of (str, (n_samples, n_points) float or bool array)
        Title and matrix; bool matrices are drawn black on white, float ones with a colour bar
        in ``unit``.
    path : str or path-like
    ids : sequence of str or None
        Sample ids of the rows (shown when there are at most 40).
    unit : str
    title : str or None

    Returns
    -------
    str
        The path written.
    """
    n_rows = max(np.shape(X)[0] for _, X in panels)
    panel_h = max(1.9, 0.13 * min(n_rows, 40))
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(9, 1.0 + panel_h * len(panels)), squeeze=False
    )
    for ax, (name, X) in zip(axes[:, 0], panels, strict=True):
        X = np.asarray(X)
        if X.dtype == bool:
            im = ax.imshow(
                X, aspect="auto", cmap=ListedColormap(["white", "black"]), interpolation="nearest"
            )
            cb = fig.colorbar(im, ax=ax, ticks=[0.25, 0.75], pad=0.01)
            cb.ax.set_yticklabels(["0", "1 (stands out)"], fontsize=7)
        else:
            lim = float(np.quantile(np.abs(X), 0.995)) or 1.0
            im = ax.imshow(
                X,
                aspect="auto",
                cmap="viridis",
                vmin=min(0.0, X.min()),
                vmax=lim,
                interpolation="nearest",
            )
            cb = fig.colorbar(im, ax=ax, pad=0.01)
            cb.set_label(unit, fontsize=7)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("sample", fontsize=8)
        if ids is not None and len(ids) <= 40:
            ax.set_yticks(range(len(ids)), list(ids), fontsize=6)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("template point k", fontsize=8)
    fig.suptitle(
        title or "Effect of the RPCA filter on the displacement matrix (Fig. 23)", fontsize=11
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return _save(fig, path)


def plot_biclusters(B, row_labels, column_labels, regions, path, *, ids=None, title=None):
    """The binary matrix reordered by its co-clustering, regions outlined (Fig. 24, left).

    Parameters
    ----------
    B : (n_samples, n_points) bool array
    row_labels, column_labels : int arrays
        Groups of the cross-association.
    regions : list of (points, samples)
        Template point indices and sample row indices of each region.
    path : str or path-like
    ids : sequence of str or None
    title : str or None

    Returns
    -------
    str
        The path written.
    """
    B = np.asarray(B, bool)
    n, m = B.shape
    names = check_ids(ids, n, "ids")
    ro = np.argsort(row_labels, kind="stable")
    # the regions' columns first, region by region (their blocks then read as in Fig. 24),
    # the other columns after them by group
    rank = np.full(m, len(regions), dtype=float)
    for t, (points, _) in enumerate(regions):
        rank[np.asarray(points, int)] = t
    co = np.lexsort((np.asarray(column_labels), rank))
    fig, ax = plt.subplots(figsize=(9, 1.5 + 0.12 * min(n, 60)))
    ax.imshow(
        B[np.ix_(ro, co)],
        aspect="auto",
        cmap=ListedColormap(["white", "0.25"]),
        interpolation="nearest",
    )
    for b in np.flatnonzero(np.diff(np.asarray(row_labels)[ro])):
        ax.axhline(b + 0.5, color="0.6", lw=0.5)
    for b in np.flatnonzero(np.diff(np.asarray(column_labels)[co])):
        ax.axvline(b + 0.5, color="0.8", lw=0.3)
    row_pos = np.empty(n, int)
    row_pos[ro] = np.arange(n)
    col_pos = np.empty(m, int)
    col_pos[co] = np.arange(m)
    handles = []
    for t, (points, samples) in enumerate(regions):
        colour = _REGION_COLOURS[t % 10]
        cs, rs = np.sort(col_pos[points]), np.sort(row_pos[samples])
        # a region is a column group: contiguous in the reordered columns; its rows may not be
        for r0, r1 in _runs(rs):
            for c0, c1 in _runs(cs):
                ax.add_patch(
                    Rectangle(
                        (c0 - 0.5, r0 - 0.5), c1 - c0 + 1, r1 - r0 + 1, fill=False, ec=colour, lw=2
                    )
                )
        handles.append(Line2D([], [], color=colour, lw=2, label=f"region {t}"))
    if n <= 40:
        ax.set_yticks(range(n), [names[i] for i in ro], fontsize=6)
    ax.set_xlabel(
        "template points: the regions' first, then the other column groups (grey lines)",
        fontsize=8,
    )
    ax.set_ylabel("samples by row group", fontsize=8)
    if handles:
        ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title(title or "Binary matrix reordered by cross-associations (Fig. 24)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _runs(sorted_positions):
    """Maximal runs of consecutive integers as (first, last) pairs."""
    p = np.asarray(sorted_positions)
    if p.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(p) > 1)
    starts = np.concatenate([[0], cuts + 1])
    ends = np.concatenate([cuts, [p.size - 1]])
    return [(int(p[a]), int(p[b])) for a, b in zip(starts, ends, strict=True)]


def plot_regions(
    reference, regions, path, *, shapes=None, ids=None, faces=None, title=None, max_regions=8
):
    """Identifiable regions drawn on the shapes (Figs. 19 and 24, right).

    One row per region: the reference shape with the region's points in colour, then up to
    five of the samples in which the region is distinctive, region coloured likewise.

    Parameters
    ----------
    reference : (n_points, dim) float array
        The shape regions are drawn on (the template, in the common frame).
    regions : list of (points, samples)
        Template point indices and sample row indices of each region.
    path : str or path-like
    shapes : (n_samples, n_points, dim) float array or None
        The aligned samples, to show the region on its members.
    ids : sequence of str or None
    faces : (n_faces, 3) int array or None
        Triangles of a 3D template.
    title : str or None
    max_regions : int
        Draw at most this many regions (the first ones; all are in the tables).

    Returns
    -------
    str
        The path written.
    """
    ref = np.asarray(reference, dtype=float)
    shown = list(regions)[:max_regions]
    rows = shown if shown else [(np.array([], int), np.array([], int))]
    n_cols = 1 + (0 if shapes is None else min(5, max(len(s) for _, s in rows)))
    names = check_ids(ids, 0 if shapes is None else len(shapes), "ids")
    sets = [ref] + ([] if shapes is None else list(shapes))
    limits = _limits([_screen(s, "front") for s in sets])
    w, h = _panel_size(limits, height=2.2)
    fig = plt.figure(figsize=(max(4.5, 0.3 + n_cols * (w + 0.1)), 0.6 + len(rows) * (h + 0.35)))
    for r, (points, samples) in enumerate(rows):
        colour = _REGION_COLOURS[r % 10]
        values = np.zeros(len(ref))
        values[np.asarray(points, int)] = 1.0
        cmap = ListedColormap(["0.75", colour])
        panels = [("template", ref)]
        if shapes is not None:
            panels += [(names[i], shapes[i]) for i in list(samples)[:5]]
        for c, (name, pts) in enumerate(panels):
            ax = fig.add_subplot(len(rows), n_cols, r * n_cols + c + 1)
            draw_shape(
                ax,
                pts,
                faces=faces,
                values=values,
                cmap=cmap,
                norm=plt.Normalize(0, 1),
                limits=limits,
                linewidth=1.6,
                point_size=3,
            )
            if pts.shape[1] == 3 and len(points):
                # on a shaded surface the region's colour alone is hard to see: mark its points
                uv = _screen(pts[np.asarray(points, int)], "front")
                ax.scatter(*uv.T, s=4, color=colour, linewidths=0, zorder=5)
            head = f"region {r}: {len(points)} points\n" if c == 0 and regions else ""
            ax.set_title(head + name if regions else "no region found", fontsize=8)
    fig.suptitle(title or "Identifiable regions (Alg. 3; Figs. 19, 24)", fontsize=11)
    note = "coloured: the region's template points (3D: also dotted on top); grey: the rest"
    if len(regions) > len(shown):
        note += f"; the first {len(shown)} of {len(regions)} regions"
    fig.text(0.01, 0.005, note, fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    return _save(fig, path)

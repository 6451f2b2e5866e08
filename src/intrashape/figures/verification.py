"""Figures of the verification study (Sec. 3.4, Figs. 7-9): errors, overviews, the c study."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from intrashape.figures.engine import (
    RESTORED_RGB,
    SURFACE_RGB,
    _save,
    _shape_grid,
    check_view,
    mesh_faces,
    plt,
    shape_mask,
    shape_points,
)
from intrashape.validate import check_ids, check_stack

__all__ = [
    "plot_error_curve",
    "plot_parameter_study",
    "plot_verification_bars",
    "plot_verification_overview",
]


def plot_verification_bars(
    table,
    path,
    *,
    title="Verification: error against ground truth",
    ylabel="mean displacement to ground truth (RMS radii)",
    xlabel="sample",
):
    """Plot grouped bars of the verification error per sample and method (the paper's Fig. 8).

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``sample``, ``method``, ``error``; one row per (sample, method).
    path : str or path-like
        Output PNG.
    title, ylabel, xlabel : str
        Figure title and axis labels.

    Returns
    -------
    str
        The path written.
    """
    import pandas as pd

    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"table must be a pandas DataFrame, got {type(table).__name__}")
    missing = {"sample", "method", "error"} - set(table.columns)
    if missing:
        raise ValueError(f"table lacks column(s) {sorted(missing)}; has {list(table.columns)}")
    if table.empty:
        raise ValueError("table has no rows")
    if table.duplicated(["sample", "method"]).any():
        dup = table.loc[table.duplicated(["sample", "method"]), ["sample", "method"]]
        raise ValueError(f"table has repeated (sample, method) rows, e.g. {dup.iloc[0].tolist()}")
    err = pd.to_numeric(table["error"], errors="coerce")
    if err.isna().any():
        raise ValueError("table column 'error' must be numeric without missing values")
    samples = list(pd.unique(table["sample"].astype(str)))
    methods = list(pd.unique(table["method"].astype(str)))
    wide = (
        table.assign(
            sample=table["sample"].astype(str), method=table["method"].astype(str), error=err
        )
        .pivot(index="sample", columns="method", values="error")
        .reindex(index=samples, columns=methods)
    )
    n, k = len(samples), len(methods)
    width = float(np.clip(0.18 * n * k + 2.5, 6, 30))
    fig, ax = plt.subplots(figsize=(width, 4.2), layout="constrained")
    x = np.arange(n)
    bw = 0.8 / k
    cmap = plt.get_cmap("tab10")
    for i, meth in enumerate(methods):
        ax.bar(
            x - 0.4 + bw * (i + 0.5),
            wide[meth].to_numpy(),
            width=bw,
            label=meth,
            color=cmap(i % 10),
        )
    rot = 90 if n > 10 or max(map(len, samples)) > 6 else 0
    ax.set_xticks(x, samples, rotation=rot, fontsize=8)
    ax.set_xlim(-0.6, n - 0.4)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.spines[["top", "right"]].set_visible(False)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(
        title="method", fontsize=8, frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0)
    )
    ax.set_title(title)
    return _save(fig, path)


def plot_verification_overview(
    rows,
    path,
    *,
    faces=None,
    column_titles=None,
    view="front",
    title=None,
    null_style="auto",
    note=None,
):
    """Plot originals, damaged inputs and each method's output side by side (the paper's Fig. 7).

    Parameters
    ----------
    rows : list of list of (points, mask) pairs
        One row per sample, all rows of the same length: typically original, damaged input,
        then each method's output. ``points`` is an (n_points, dim) float array and ``mask``
        an (n_points,) bool array (True = observed) or None.
    path : str or path-like
        Output PNG.
    faces : (n_faces, 3) int array or None
        Triangles shared by all shapes (3D meshes).
    column_titles : sequence of str or None
        One title per column (shown above the first row).
    view : {"front", "side"}
        Projection of 3D shapes.
    title : str or None
        Figure title.
    note : str or None
        Explanation under the grid (what the rows, columns and marks are).
    null_style : {"auto", "omit", "points", "red"}
        How null points (mask False) are shown.

    Returns
    -------
    str
        The path written.
    """
    if not isinstance(rows, Sequence) or len(rows) == 0:
        raise ValueError("rows must be a non-empty list of lists of (points, mask) pairs")
    n_cols = None
    panels = []
    dim = n_pts = None
    for r, row in enumerate(rows):
        if not isinstance(row, Sequence) or len(row) == 0:
            raise ValueError(f"rows[{r}] must be a non-empty list of (points, mask) pairs")
        if n_cols is None:
            n_cols = len(row)
        elif len(row) != n_cols:
            raise ValueError(f"rows[{r}] has {len(row)} entries but rows[0] has {n_cols}")
        prow = []
        for c, item in enumerate(row):
            if not isinstance(item, Sequence) or len(item) != 2:
                raise ValueError(f"rows[{r}][{c}] must be a (points, mask-or-None) pair")
            pts = shape_points(item[0], f"rows[{r}][{c}] points")
            if dim is None:
                dim = pts.shape[1]
            if pts.shape[1] != dim:
                raise ValueError(f"rows[{r}][{c}] has dimension {pts.shape[1]}, expected {dim}")
            if faces is not None and n_pts is not None and len(pts) != n_pts:
                raise ValueError(
                    f"rows[{r}][{c}] has {len(pts)} points but the shared faces need {n_pts}"
                )
            n_pts = len(pts) if n_pts is None else n_pts
            mask = shape_mask(item[1], len(pts), f"rows[{r}][{c}] mask")
            prow.append((pts, mask, SURFACE_RGB if c < 2 else RESTORED_RGB))
        panels.append(prow)
    faces = mesh_faces(faces, dim, n_pts)
    check_view(view)
    titles = None
    if column_titles is not None:
        column_titles = [str(t) for t in column_titles]
        if len(column_titles) != n_cols:
            raise ValueError(f"column_titles has {len(column_titles)} entries for {n_cols} columns")
        titles = [column_titles] + [[None] * n_cols] * (len(rows) - 1)
    return _shape_grid(
        panels,
        path,
        n_cols=n_cols,
        faces=faces,
        view=view,
        col_titles=titles,
        title=title,
        null_style=null_style,
        note=note,
    )


def plot_parameter_study(
    c_values,
    restorations,
    path,
    *,
    faces=None,
    sample_ids=None,
    inputs=None,
    input_masks=None,
    view="front",
    title=None,
):
    """Plot restorations for several values of c (lambda = c / sqrt(max(m, n))), the paper's Fig. 9.

    Parameters
    ----------
    c_values : (n_c,) float array
        The values of c, one grid row each.
    restorations : (n_c, n_samples, n_points, dim) float array
        Restored shapes per c and sample.
    path : str or path-like
        Output PNG.
    faces : (n_faces, 3) int array or None
        Shared triangles (3D meshes).
    sample_ids : sequence of str or None
        Column titles, length n_samples.
    inputs : (n_samples, n_points, dim) float array or None
        Optional first row: the inputs (as in Fig. 9).
    input_masks : (n_samples, n_points) bool array or None
        Observed masks of ``inputs`` (null points shown as in :func:`plot_cluster_gallery`).
    view : {"front", "side"}
        Projection of 3D shapes.
    title : str or None
        Figure title.

    Returns
    -------
    str
        The path written.

    Notes
    -----
    c scales the weight lambda of the sparse term in Eq. (15).
    """
    c = np.asarray(c_values, dtype=float)
    res = check_stack(
        restorations, "restorations", layout="(n_c, n_samples, n_points, dim)", finite=False
    )
    if c.ndim != 1 or c.size != res.shape[0]:
        raise ValueError(
            f"c_values has shape {c.shape} but restorations has {res.shape[0]} rows of c"
        )
    n_c, n, n_pts, dim = res.shape
    if n == 0:
        raise ValueError("restorations holds no samples")
    ids = check_ids(sample_ids, n)
    faces = mesh_faces(faces, dim, n_pts)
    check_view(view)
    panels, labels = [], []
    if inputs is not None:
        inp = check_stack(inputs, "inputs", finite=False)
        if inp.shape != res.shape[1:]:
            raise ValueError(f"inputs has shape {inp.shape}, expected {res.shape[1:]}")
        if input_masks is not None:
            im = np.asarray(input_masks)
            if im.dtype != bool or im.shape != (n, n_pts):
                raise ValueError(f"input_masks must be bool of shape {(n, n_pts)}, got {im.shape}")
        else:
            im = [None] * n
        panels.append([(inp[j], im[j], SURFACE_RGB) for j in range(n)])
        labels.append("input")
    elif input_masks is not None:
        raise ValueError("input_masks given without inputs")
    for i in range(n_c):
        panels.append([(res[i, j], None, RESTORED_RGB) for j in range(n)])
        labels.append(f"c = {c[i]:g}")
    titles = [ids] + [[None] * n] * (len(panels) - 1)
    return _shape_grid(
        panels,
        path,
        n_cols=n,
        faces=faces,
        view=view,
        row_labels=labels,
        col_titles=titles,
        title=title,
    )


def plot_error_curve(
    c_values,
    errors,
    path,
    *,
    labels=None,
    spread=None,
    title="Verification error against c",
    ylabel="mean verification error",
    logx: bool = False,
    logy: bool | None = None,
):
    """Plot the mean verification error against c, one curve per setting.

    Parameters
    ----------
    c_values : (n_c,) float array
        Values of c (lambda = c / sqrt(max(m, n)), Eq. 15).
    errors : (n_curves, n_c) or (n_c,) float array
        Mean verification error per curve and c.
    path : str or path-like
        Output PNG.
    labels : sequence of str or None
        Curve labels (legend), length n_curves.
    spread : array like ``errors`` or None
        Optional +/- band (e.g. standard deviation over samples), drawn lightly.
    title, ylabel : str
        Title and y label.
    logx : bool
        Logarithmic c axis.
    logy : bool or None
        Logarithmic error axis; None chooses it when the positive errors span more than a
        factor of 20 (one large error would squash the other points on a linear axis).

    Returns
    -------
    str
        The path written.
    """
    c = np.asarray(c_values, dtype=float)
    e = np.asarray(errors, dtype=float)
    if e.ndim == 1:
        e = e[None]
    if c.ndim != 1 or c.size == 0:
        raise ValueError(f"c_values must be a non-empty 1D array, got shape {c.shape}")
    if e.ndim != 2 or e.shape[1] != c.size:
        raise ValueError(f"errors must have shape (n_curves, {c.size}), got {np.shape(errors)}")
    if labels is not None:
        labels = [str(s) for s in labels]
        if len(labels) != e.shape[0]:
            raise ValueError(f"labels has {len(labels)} entries for {e.shape[0]} curves")
    s = None
    if spread is not None:
        s = np.asarray(spread, dtype=float).reshape(e.shape) if np.size(spread) == e.size else None
        if s is None:
            raise ValueError(f"spread must have the shape of errors {e.shape}")
    order = np.argsort(c)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    cmap = plt.get_cmap("tab10")
    for i in range(e.shape[0]):
        col = cmap(i % 10)
        ax.plot(
            c[order],
            e[i, order],
            marker="o",
            color=col,
            label=labels[i] if labels is not None else None,
        )
        if s is not None:
            ax.fill_between(
                c[order],
                (e[i] - s[i])[order],
                (e[i] + s[i])[order],
                color=col,
                alpha=0.15,
                linewidth=0,
            )
        if np.isfinite(e[i]).any():
            k = int(np.nanargmin(e[i]))
            ax.scatter([c[k]], [e[i, k]], s=110, facecolors="none", edgecolors=col, zorder=3)
    if logx:
        ax.set_xscale("log")
    positive = e[np.isfinite(e) & (e > 0)]
    if logy is None:
        logy = positive.size > 1 and positive.max() > 20 * positive.min()
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel("c  (lambda = c / sqrt(max(m, n)))")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.spines[["top", "right"]].set_visible(False)
    if labels is not None:
        ax.legend(fontsize=8, frameon=False)
    ax.set_title(title + "\n(circles: minimum of each curve)", fontsize=11)
    return _save(fig, path)

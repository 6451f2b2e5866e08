"""Every plot of the workflow, each a function taking numpy arrays and an output path.

All functions write one PNG (matplotlib, Agg backend, about 120 dpi, under 1 MB) and close
their figure. Shapes are drawn without ``plot_trisurf``:

* 3D triangle meshes are projected onto the view plane and drawn as a
  :class:`~matplotlib.collections.PolyCollection` in painter's order (far triangles first),
  Lambert-shaded from the face normals (two-sided: normals are turned towards the viewer).
* 3D point sets without faces are drawn as a scatter coloured by depth.
* 2D shapes are closed contour lines, lightly filled, in image coordinates (x = column to the
  right, y = row DOWN: the y axis is inverted).

Views for 3D shapes: ``"front"`` (x right, y up, viewer at +z looking along -z) and ``"side"``
(z right, y up, viewer at -x looking along +x: a face looking towards +z is seen in profile
facing right).

Missing (null) points (``mask`` False) are shown according to ``null_style``: ``"omit"`` leaves
them out (triangles touching one are not drawn, contour lines are broken), so the hole shows
the background; ``"points"`` additionally marks them as red dots at their (substituted)
positions; ``"red"`` draws the triangles touching them in shaded red (3D meshes) or the contour
stretch in red (2D). The default ``"auto"`` is ``"omit"`` for meshes and ``"points"`` otherwise.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import Normalize, to_hex, to_rgb  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

__all__ = [
    "draw_shape",
    "plot_cluster_gallery",
    "plot_confidence",
    "plot_dendrogram",
    "plot_error_curve",
    "plot_parameter_study",
    "plot_restoration_summary",
    "plot_verification_bars",
    "plot_verification_overview",
]

DPI = 120
MAX_BYTES = 1_000_000
SURFACE_RGB = (0.86, 0.82, 0.74)  # light stone
RESTORED_RGB = (0.74, 0.82, 0.90)  # light blue-grey, for restored outputs
NULL_RGB = (0.85, 0.1, 0.1)
LINE_RGB = (0.1, 0.1, 0.1)
_VIEWS = ("front", "side")
_NULL_STYLES = ("auto", "omit", "points", "red")

# view -> (screen-right axis, screen-up axis, direction towards the viewer)
_VIEW_FRAMES = {
    "front": (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])),
    "side": (np.array([0, 0, 1.0]), np.array([0, 1.0, 0]), np.array([-1.0, 0, 0])),
}


# ----------------------------------------------------------------------------- validation


def _as_points(points, name: str, *, dim: int | None = None) -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{name} must be an (n_points, 2|3) array, got shape {arr.shape}")
    if dim is not None and arr.shape[1] != dim:
        raise ValueError(f"{name} has dimension {arr.shape[1]}, expected {dim}")
    if arr.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 points, got {arr.shape[0]}")
    return arr


def _as_stack(arr, name: str, ndim: int) -> np.ndarray:
    out = np.asarray(arr, dtype=float)
    if out.ndim != ndim or out.shape[-1] not in (2, 3):
        want = {3: "(n_samples, n_points, dim)", 4: "(n_c, n_samples, n_points, dim)"}[ndim]
        raise ValueError(f"{name} must be a {want} array with dim 2 or 3, got shape {out.shape}")
    return out


def _as_mask(mask, n_points: int, name: str) -> np.ndarray | None:
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.dtype != bool:
        raise ValueError(f"{name} must be a boolean array (True = observed), got dtype {m.dtype}")
    if m.shape != (n_points,):
        raise ValueError(f"{name} must have shape ({n_points},), got {m.shape}")
    return m


def _as_faces(faces, n_points: int) -> np.ndarray | None:
    if faces is None:
        return None
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"faces must be an (n_faces, 3) integer array, got {f.shape} {f.dtype}")
    if f.size and (f.min() < 0 or f.max() >= n_points):
        raise ValueError(
            f"faces index vertices {f.min()}..{f.max()} but the shape has {n_points} points"
        )
    return f


def _check_ids(ids, n: int, name: str = "sample_ids") -> list[str]:
    if ids is None:
        return [str(i) for i in range(n)]
    ids = [str(s) for s in ids]
    if len(ids) != n:
        raise ValueError(f"{name} has {len(ids)} entries but there are {n} samples")
    return ids


def _check_view(view: str) -> None:
    if view not in _VIEWS:
        raise ValueError(f"view must be one of {_VIEWS}, got {view!r}")


def _save(fig, path) -> str:
    """Save ``fig`` as a PNG under 1 MB and close it.

    Large renderings are first reduced to a 256-colour palette (invisible on shaded surfaces),
    then, if still too large, re-rendered at a lower dpi.
    """
    from PIL import Image

    path = os.fspath(path)
    parent = os.path.dirname(path)
    if parent:
        os.makedirs(parent, exist_ok=True)
    try:
        dpi = DPI
        for _ in range(5):
            buf = io.BytesIO()
            fig.savefig(buf, dpi=dpi, format="png", facecolor="white")
            data = buf.getvalue()
            if len(data) >= MAX_BYTES:
                with Image.open(io.BytesIO(data)) as im:
                    pal = im.convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT)
                buf = io.BytesIO()
                pal.save(buf, format="PNG", optimize=True)
                data = buf.getvalue()
            if len(data) < MAX_BYTES:
                break
            dpi = int(dpi * 0.8)
        with open(path, "wb") as fh:
            fh.write(data)
    finally:
        plt.close(fig)
    return path


# ------------------------------------------------------------------------------ rendering


def _project(points: np.ndarray, view: str) -> tuple[np.ndarray, np.ndarray]:
    """Project 3D points: returns (n, 2) screen coordinates and (n,) depth (larger = nearer)."""
    right, up, toward = _VIEW_FRAMES[view]
    uv = np.column_stack([points @ right, points @ up])
    return uv, points @ toward


def _shade(points: np.ndarray, faces: np.ndarray, view: str) -> np.ndarray:
    """Two-sided Lambert shade in [0, 1] per face, light from upper left front."""
    right, up, toward = _VIEW_FRAMES[view]
    v = points[faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    n *= np.where(n @ toward < 0, -1.0, 1.0)[:, None]
    light = toward + 0.55 * up - 0.35 * right
    light /= np.linalg.norm(light)
    return np.clip(n @ light, 0.0, 1.0)


def _resolve_null_style(null_style: str, dim: int, has_faces: bool) -> str:
    if null_style not in _NULL_STYLES:
        raise ValueError(f"null_style must be one of {_NULL_STYLES}, got {null_style!r}")
    if null_style == "auto":
        return "omit" if (dim == 3 and has_faces) else "points"
    return null_style


def _draw_mesh(ax, points, faces, mask, view, rgb, face_values, cmap, norm, null_style):
    uv, depth = _project(points, view)
    shade = _shade(points, faces, view)
    light = 0.22 + 0.78 * shade
    if face_values is not None:
        base = np.asarray(cmap(norm(face_values)))[:, :3]
    else:
        base = np.broadcast_to(np.asarray(rgb, dtype=float), (len(faces), 3))
    colours = base * light[:, None]
    keep = np.ones(len(faces), dtype=bool)
    if mask is not None:
        null_face = ~mask[faces].all(axis=1)
        if null_style == "red":
            colours = np.where(null_face[:, None], np.asarray(NULL_RGB) * light[:, None], colours)
        else:
            keep = ~null_face
    order = np.argsort(depth[faces].mean(axis=1), kind="stable")
    order = order[keep[order]]
    colours = np.clip(colours[order], 0, 1)
    coll = PolyCollection(
        uv[faces[order]],
        facecolors=colours,
        edgecolors=colours,
        linewidths=0.25,
        antialiased=True,
    )
    ax.add_collection(coll)
    if mask is not None and null_style == "points":
        ax.scatter(*uv[~mask].T, s=1.5, color=NULL_RGB, linewidths=0, zorder=3)
    return uv


def _draw_cloud(ax, points, mask, view, values, cmap, norm, null_style, size):
    uv, depth = _project(points, view)
    keep = np.ones(len(points), dtype=bool) if mask is None else mask.copy()
    order = np.argsort(depth, kind="stable")
    order = order[keep[order]]
    if values is None:
        d = depth[order]
        span = np.ptp(depth) if np.ptp(depth) > 0 else 1.0
        c = (d - depth.min()) / span
        ax.scatter(
            *uv[order].T, c=0.15 + 0.8 * c, cmap="bone", vmin=0, vmax=1, s=size, linewidths=0
        )
    else:
        ax.scatter(*uv[order].T, c=values[order], cmap=cmap, norm=norm, s=size, linewidths=0)
    if mask is not None and null_style in ("points", "red"):
        ax.scatter(*uv[~mask].T, s=size, color=NULL_RGB, linewidths=0, zorder=3)
    return uv


def _draw_contour(ax, points, mask, rgb, values, cmap, norm, null_style, linewidth):
    closed = np.vstack([points, points[:1]])
    n = len(points)
    seg = np.stack([closed[:-1], closed[1:]], axis=1)  # (n, 2, 2), segment i: point i -> i+1
    fill_pts = points if mask is None else points[mask]
    if len(fill_pts) >= 3:
        ax.fill(*fill_pts.T, color=rgb, alpha=0.35, linewidth=0, zorder=1)
    seg_ok = np.ones(n, dtype=bool)
    if mask is not None:
        seg_ok = mask & np.roll(mask, -1)
    if values is not None:
        seg_val = 0.5 * (values + np.roll(values, -1))
        lc = LineCollection(
            seg[seg_ok],
            array=seg_val[seg_ok],
            cmap=cmap,
            norm=norm,
            linewidths=linewidth * 2.0,
            zorder=2,
            capstyle="round",
        )
    else:
        lc = LineCollection(seg[seg_ok], colors=[LINE_RGB], linewidths=linewidth, zorder=2)
    ax.add_collection(lc)
    if mask is not None and null_style == "red":
        ax.add_collection(
            LineCollection(seg[~seg_ok], colors=[NULL_RGB], linewidths=linewidth, zorder=2)
        )
    elif mask is not None and null_style == "points":
        ax.scatter(*points[~mask].T, s=4, color=NULL_RGB, linewidths=0, zorder=3)
    return points


def draw_shape(
    ax,
    points,
    *,
    faces=None,
    mask=None,
    view: str = "front",
    color=None,
    values=None,
    cmap="viridis",
    norm=None,
    null_style: str = "auto",
    point_size: float = 2.0,
    linewidth: float = 1.0,
    limits=None,
):
    """Draw one shape on a matplotlib axes (the building block of every shape figure).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes; its axis frame is switched off and the aspect set to equal.
    points : (n_points, dim) float array
        Shape, dim 2 (contour in image coordinates, ordered) or 3 (mesh vertices or cloud).
    faces : (n_faces, 3) int array or None
        Triangles of a 3D mesh; None draws a 3D shape as a depth-coloured scatter.
    mask : (n_points,) bool array or None
        True = observed; False points are null (missing) and drawn as ``null_style`` says.
    view : {"front", "side"}
        Projection of 3D shapes (ignored for 2D).
    color : colour or None
        Surface / fill colour; defaults to a light stone colour.
    values : (n_points,) float array or None
        Per-point values to colour by (per-face mean on meshes, per-segment mean on contours).
    cmap, norm : matplotlib colormap name/object and Normalize, for ``values``.
    null_style : {"auto", "omit", "points", "red"}
        How to show null points (see the module docstring).
    point_size, linewidth : float
        Scatter marker size (3D clouds) and contour line width (2D).
    limits : ((xmin, xmax), (ymin, ymax)) or None
        Common axis limits in screen coordinates; None fits this shape.

    Returns
    -------
    (n_points, 2) float array
        The projected screen coordinates.
    """
    pts = _as_points(points, "points")
    _check_view(view)
    mask = _as_mask(mask, len(pts), "mask")
    faces = _as_faces(faces, len(pts)) if pts.shape[1] == 3 else None
    if values is not None:
        values = np.asarray(values, dtype=float)
        if values.shape != (len(pts),):
            raise ValueError(f"values must have shape ({len(pts)},), got {values.shape}")
    cmap = plt.get_cmap(cmap)
    if norm is None and values is not None:
        norm = Normalize(np.nanmin(values), np.nanmax(values))
    style = _resolve_null_style(null_style, pts.shape[1], faces is not None)
    rgb = to_rgb(color) if color is not None else SURFACE_RGB
    if pts.shape[1] == 2:
        uv = _draw_contour(ax, pts, mask, rgb, values, cmap, norm, style, linewidth)
    elif faces is not None:
        fv = None if values is None else values[faces].mean(axis=1)
        uv = _draw_mesh(ax, pts, faces, mask, view, rgb, fv, cmap, norm, style)
    else:
        uv = _draw_cloud(ax, pts, mask, view, values, cmap, norm, style, point_size)
    if limits is None:
        limits = _limits([uv if mask is None or mask.sum() < 2 else uv[mask]])
    ax.set_xlim(*limits[0])
    if pts.shape[1] == 2:
        ax.set_ylim(limits[1][1], limits[1][0])  # image coordinates: y down
    else:
        ax.set_ylim(*limits[1])
    ax.set_aspect("equal")
    ax.set_axis_off()
    return uv


def _screen(points: np.ndarray, view: str) -> np.ndarray:
    return points if points.shape[1] == 2 else _project(points, view)[0]


def _limits(uv_list, pad: float = 0.04):
    """Return common axis limits of several (n, 2) screen point sets."""
    allp = np.vstack([u for u in uv_list if len(u)])
    lo, hi = np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)
    span = float(np.max(hi - lo)) or 1.0
    lo, hi = lo - pad * span, hi + pad * span
    return (lo[0], hi[0]), (lo[1], hi[1])


def _panel_size(limits, height: float = 2.3) -> tuple[float, float]:
    (x0, x1), (y0, y1) = limits
    aspect = (x1 - x0) / max(y1 - y0, 1e-12)
    width = float(np.clip(height * aspect, 0.5 * height, 1.6 * height))
    return width, min(height, width / aspect)


def _row_label(ax, text: str) -> None:
    ax.text(
        -0.04, 0.5, text, transform=ax.transAxes, rotation=90, ha="right", va="center", fontsize=10
    )


# ------------------------------------------------------------------------------- figures


def plot_dendrogram(
    linkage,
    labels,
    path,
    *,
    cut_height=None,
    clusters=None,
    title="Hierarchy of the roughly restored samples",
    orientation: str = "top",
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
    labels = _check_ids(labels, n, "labels")
    if orientation not in ("top", "left"):
        raise ValueError(f"orientation must be 'top' or 'left', got {orientation!r}")
    if cut_height is not None and not np.isfinite(cut_height):
        raise ValueError(f"cut_height must be finite, got {cut_height}")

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
    if orientation == "top":
        ax.set_ylabel("linkage distance")
    else:
        ax.set_xlabel("linkage distance")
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


def _shape_grid(
    panels,
    path,
    *,
    n_cols,
    faces,
    view,
    row_labels=None,
    col_titles=None,
    title=None,
    limits=None,
    null_style="auto",
    point_size=2.0,
    panel_height=2.3,
):
    """Draw ``panels`` (rows of (points, mask, colour) or None) on a grid laid out in inches."""
    n_rows = len(panels)
    if limits is None:
        uvs = []
        for row in panels:
            for p in row:
                if p is None:
                    continue
                uv = _screen(p[0], view)
                uvs.append(uv if p[1] is None or p[1].sum() < 2 else uv[p[1]])
        limits = _limits(uvs)
    if n_cols > 8:
        panel_height *= 0.8
    w, h = _panel_size(limits, height=panel_height)
    gap = 0.06
    left = 0.3 if row_labels is not None else 0.05
    top = 0.45 if title else 0.05
    title_h = []
    for r in range(n_rows):
        lines = 0
        if col_titles is not None and col_titles[r] is not None:
            lines = max((str(t).count("\n") + 1 for t in col_titles[r] if t), default=0)
        title_h.append(0.05 + 0.17 * lines)
    fig_w = left + n_cols * (w + gap)
    fig_h = top + sum(title_h) + n_rows * (h + gap)
    fig = plt.figure(figsize=(fig_w, fig_h))
    y = fig_h - top
    for r, row in enumerate(panels):
        y -= title_h[r] + h
        for c in range(n_cols):
            p = row[c] if c < len(row) else None
            if p is None:
                continue
            x = left + c * (w + gap)
            ax = fig.add_axes((x / fig_w, y / fig_h, w / fig_w, h / fig_h))
            pts, mask, colour = p
            draw_shape(
                ax,
                pts,
                faces=faces,
                mask=mask,
                view=view,
                color=colour,
                null_style=null_style,
                limits=limits,
                point_size=point_size,
            )
            if col_titles is not None and col_titles[r] is not None and col_titles[r][c]:
                ax.set_title(col_titles[r][c], fontsize=9, pad=2)
            if c == 0 and row_labels is not None and row_labels[r]:
                _row_label(ax, row_labels[r])
        y -= gap
    if title:
        fig.suptitle(title, fontsize=12, y=1 - 0.1 / fig_h, va="top")
    return _save(fig, path)


def _check_faces_for(faces, dim: int, n_points: int):
    if faces is None:
        return None
    if dim != 3:
        raise ValueError("faces were given but the shapes are 2D; faces apply to 3D meshes only")
    return _as_faces(faces, n_points)


def plot_cluster_gallery(
    sample_ids,
    observed,
    masks,
    restored,
    path,
    *,
    faces=None,
    title=None,
    view: str = "front",
    max_columns: int = 12,
    null_style: str = "auto",
):
    """Plot the inputs and restorations of one cluster (the paper's Figs. 13-14).

    Parameters
    ----------
    sample_ids : sequence of str, length n_samples
        Column titles.
    observed : (n_samples, n_points, dim) float array
        Matched inputs (null points already substituted).
    masks : (n_samples, n_points) bool array
        True = observed; False = null (missing) point.
    restored : (n_samples, n_points, dim) float array
        Restored shapes.
    path : str or path-like
        Output PNG.
    faces : (n_faces, 3) int array or None
        Template triangles (3D meshes) shared by all samples.
    title : str or None
        Figure title.
    view : {"front", "side"}
        Projection of 3D shapes.
    max_columns : int
        Columns per row pair; more samples wrap into further (input, restored) row pairs.
    null_style : {"auto", "omit", "points", "red"}
        How null points of the inputs are shown (default: omitted on meshes, so the hole shows
        the background; red dots on contours and clouds).

    Returns
    -------
    str
        The path written.

    Notes
    -----
    Top row of each pair: the columns of D with Omega (Eqs. 12-14); bottom row: the
    restorations (columns of A, Eq. 15).
    """
    obs = _as_stack(observed, "observed", 3)
    res = _as_stack(restored, "restored", 3)
    if res.shape != obs.shape:
        raise ValueError(f"restored has shape {res.shape} but observed has shape {obs.shape}")
    m = np.asarray(masks)
    if m.dtype != bool or m.shape != obs.shape[:2]:
        raise ValueError(
            f"masks must be a bool array of shape {obs.shape[:2]}, got {m.dtype} {m.shape}"
        )
    n, n_pts, dim = obs.shape
    if n == 0:
        raise ValueError("no samples to plot")
    ids = _check_ids(sample_ids, n)
    faces = _check_faces_for(faces, dim, n_pts)
    _check_view(view)
    if max_columns < 1:
        raise ValueError(f"max_columns must be >= 1, got {max_columns}")
    n_cols = min(n, max_columns)
    panels, labels, titles = [], [], []
    for start in range(0, n, n_cols):
        idx = range(start, min(start + n_cols, n))
        panels.append([(obs[j], m[j], SURFACE_RGB) for j in idx])
        panels.append([(res[j], None, RESTORED_RGB) for j in idx])
        labels += ["input", "restored"]
        titles.append([f"{ids[j]}\n{100 * (1 - m[j].mean()):.0f}% missing" for j in idx])
        titles.append([None] * len(idx))
    return _shape_grid(
        panels,
        path,
        n_cols=n_cols,
        faces=faces,
        view=view,
        row_labels=labels,
        col_titles=titles,
        title=title,
        null_style=null_style,
    )


def plot_restoration_summary(
    sample_ids, missing_fraction, residual, flagged, path, *, title="Restoration summary"
):
    """Plot, per sample, the missing fraction and the relative residual, flagged ones marked.

    Parameters
    ----------
    sample_ids : sequence of str, length n_samples
        Bar labels.
    missing_fraction : (n_samples,) float array
        Fraction of template points without a correspondence (null points), in [0, 1].
    residual : (n_samples,) float array
        Relative size of the sparse error E on the observed entries (e.g. RMS of E over the
        observed entries divided by the RMS of D).
    flagged : (n_samples,) bool array
        Samples to highlight (e.g. too much missing or a large residual); named in the title.
    path : str or path-like
        Output PNG.
    title : str
        Figure title (the flagged ids are appended).

    Returns
    -------
    str
        The path written.

    Notes
    -----
    E is the sparse term of Eq. (15); the missing entries are the complement of Omega.
    """
    mf = np.asarray(missing_fraction, dtype=float)
    rs = np.asarray(residual, dtype=float)
    fl = np.asarray(flagged)
    if mf.ndim != 1 or mf.size == 0:
        raise ValueError(f"missing_fraction must be a non-empty 1D array, got shape {mf.shape}")
    n = mf.size
    if rs.shape != (n,):
        raise ValueError(f"residual must have shape ({n},) like missing_fraction, got {rs.shape}")
    if fl.shape != (n,) or fl.dtype != bool:
        raise ValueError(f"flagged must be a bool array of shape ({n},), got {fl.dtype} {fl.shape}")
    ids = _check_ids(sample_ids, n)
    if np.any((mf < 0) | (mf > 1)):
        raise ValueError("missing_fraction must lie in [0, 1]")
    x = np.arange(n)
    width = float(np.clip(0.32 * n + 2.5, 6, 30))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(width, 5.2), sharex=True, layout="constrained")
    normal, hot = "#4c78a8", "#d62728"
    colours = np.where(fl, hot, normal)
    a1.bar(x, mf, color=colours, edgecolor=np.where(fl, "black", "none"))
    a1.set_ylabel("missing fraction")
    a1.set_ylim(0, max(1e-3, min(1.0, float(np.nanmax(mf)) * 1.15)))
    a2.bar(x, rs, color=colours, edgecolor=np.where(fl, "black", "none"))
    a2.set_ylabel("relative residual |E|")
    a2.set_ylim(0, max(1e-12, float(np.nanmax(rs))) * 1.1 if np.isfinite(rs).any() else 1)
    a2.set_xticks(x, ids, rotation=90 if n > 8 or max(map(len, ids)) > 6 else 0, fontsize=8)
    for t, f in zip(a2.get_xticklabels(), fl, strict=True):
        if f:
            t.set_color(hot)
            t.set_fontweight("bold")
    for ax in (a1, a2):
        ax.spines[["top", "right"]].set_visible(False)
        ax.grid(axis="y", alpha=0.3)
    names = [ids[i] for i in np.flatnonzero(fl)]
    handles = [Patch(color=normal, label="ok"), Patch(color=hot, label=f"flagged ({len(names)})")]
    a1.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False
    )
    if names:
        shown = ", ".join(names[:12]) + (" ..." if len(names) > 12 else "")
        title = f"{title}\nflagged: {shown}"
    else:
        title = f"{title}\nno sample flagged"
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def plot_confidence(
    points, confidence, path, *, faces=None, title=None, view: str = "front", cmap="viridis"
):
    """Plot a restored shape coloured by per-point confidence (Sec. 4.1.2).

    Parameters
    ----------
    points : (n_points, dim) float array
        Restored shape, dim 2 (contour) or 3.
    confidence : (n_points,) float array
        Confidence in [0, 1] of each restored point.
    path : str or path-like
        Output PNG.
    faces : (n_faces, 3) int array or None
        Triangles (3D); faces are coloured by the mean confidence of their vertices and
        Lambert-shaded so the shape stays readable.
    title : str or None
        Figure title.
    view : {"front", "side"}
        Projection of 3D shapes.
    cmap : str or Colormap
        Colour map of the confidence (colour bar from 0 to 1).

    Returns
    -------
    str
        The path written.

    Notes
    -----
    Confidence is high for restored points on missing entries (complement of Omega) and on
    observed entries with a large |e_ij| (Eq. 15, E).
    """
    pts = _as_points(points, "points")
    conf = np.asarray(confidence, dtype=float)
    if conf.shape != (len(pts),):
        raise ValueError(f"confidence must have shape ({len(pts)},), got {conf.shape}")
    if not np.all(np.isfinite(conf)) or conf.min() < 0 or conf.max() > 1:
        raise ValueError("confidence must be finite and lie in [0, 1]")
    faces = _check_faces_for(faces, pts.shape[1], len(pts))
    _check_view(view)
    limits = _limits([_screen(pts, view)])
    w, h = _panel_size(limits, height=4.2)
    fig, ax = plt.subplots(figsize=(w + 1.2, h + (0.5 if title else 0.15)))
    fig.subplots_adjust(left=0.02, right=0.8, bottom=0.02, top=0.9 if title else 0.98)
    norm = Normalize(0.0, 1.0)
    cm = plt.get_cmap(cmap)
    draw_shape(
        ax,
        pts,
        faces=faces,
        view=view,
        values=conf,
        cmap=cm,
        norm=norm,
        limits=limits,
        point_size=6.0,
        linewidth=1.5,
    )
    cax = fig.add_axes((0.84, 0.15, 0.035, 0.7))
    fig.colorbar(ScalarMappable(norm=norm, cmap=cm), cax=cax, label="confidence")
    if title:
        ax.set_title(title, fontsize=11)
    return _save(fig, path)


def plot_verification_bars(
    table,
    path,
    *,
    title="Verification: error against ground truth",
    ylabel="mean displacement to ground truth",
):
    """Plot grouped bars of the verification error per sample and method (the paper's Fig. 8).

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``sample``, ``method``, ``error``; one row per (sample, method).
    path : str or path-like
        Output PNG.
    title, ylabel : str
        Figure title and y label.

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
    ax.set_xlabel("sample")
    ax.set_ylabel(ylabel)
    ax.spines[["top", "right"]].set_visible(False)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(
        title="method", fontsize=8, frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0)
    )
    ax.set_title(title)
    return _save(fig, path)


def plot_verification_overview(
    rows, path, *, faces=None, column_titles=None, view="front", title=None, null_style="auto"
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
            pts = _as_points(item[0], f"rows[{r}][{c}] points")
            if dim is None:
                dim = pts.shape[1]
            if pts.shape[1] != dim:
                raise ValueError(f"rows[{r}][{c}] has dimension {pts.shape[1]}, expected {dim}")
            if faces is not None and n_pts is not None and len(pts) != n_pts:
                raise ValueError(
                    f"rows[{r}][{c}] has {len(pts)} points but the shared faces need {n_pts}"
                )
            n_pts = len(pts) if n_pts is None else n_pts
            mask = _as_mask(item[1], len(pts), f"rows[{r}][{c}] mask")
            prow.append((pts, mask, SURFACE_RGB if c < 2 else RESTORED_RGB))
        panels.append(prow)
    faces = _check_faces_for(faces, dim, n_pts)
    _check_view(view)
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
    """Plot restorations for several values of c (lambda = c / sqrt(m)), the paper's Fig. 9.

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
    res = _as_stack(restorations, "restorations", 4)
    if c.ndim != 1 or c.size != res.shape[0]:
        raise ValueError(
            f"c_values has shape {c.shape} but restorations has {res.shape[0]} rows of c"
        )
    n_c, n, n_pts, dim = res.shape
    if n == 0:
        raise ValueError("restorations holds no samples")
    ids = _check_ids(sample_ids, n)
    faces = _check_faces_for(faces, dim, n_pts)
    _check_view(view)
    panels, labels = [], []
    if inputs is not None:
        inp = _as_stack(inputs, "inputs", 3)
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
):
    """Plot the mean verification error against c, one curve per setting.

    Parameters
    ----------
    c_values : (n_c,) float array
        Values of c (lambda = c / sqrt(m), Eq. 15).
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
    ax.set_xlabel("c  (lambda = c / sqrt(m))")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.spines[["top", "right"]].set_visible(False)
    if labels is not None:
        ax.legend(fontsize=8, frameon=False)
    ax.set_title(title + "\n(circles: minimum of each curve)", fontsize=11)
    return _save(fig, path)

"""The figure engine: shape drawing, grids of shapes, limits and the size-capped PNG writer.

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

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import Normalize, to_rgb  # noqa: E402

from intrashape.validate import check_choice, check_faces, check_mask, check_points  # noqa: E402

__all__ = ["draw_shape"]

DPI = 120
MAX_BYTES = 1_000_000
SURFACE_RGB = (0.86, 0.82, 0.74)  # light stone
RESTORED_RGB = (0.74, 0.82, 0.90)  # light blue-grey, for restored outputs
TRUTH_RGB = (0.55, 0.80, 0.50)  # light green, for known undamaged originals (ground truth)
NULL_RGB = (0.85, 0.1, 0.1)
LINE_RGB = (0.1, 0.1, 0.1)
_VIEWS = ("front", "side")
_NULL_STYLES = ("auto", "omit", "points", "red")

# view -> (screen-right axis, screen-up axis, direction towards the viewer)
_VIEW_FRAMES = {
    "front": (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])),
    "side": (np.array([0, 0, 1.0]), np.array([0, 1.0, 0]), np.array([-1.0, 0, 0])),
}


def damaged_flags(damaged, n: int) -> np.ndarray:
    """``damaged`` (None: no sample) as a bool array of ``n`` flags, validated."""
    hurt = np.zeros(n, bool) if damaged is None else np.asarray(damaged)
    if hurt.shape != (n,) or hurt.dtype != bool:
        raise ValueError(
            f"damaged must be a bool array of shape ({n},), got {hurt.dtype} {hurt.shape}"
        )
    return hurt


def marked_ids(ids, damaged) -> tuple[list[str], np.ndarray]:
    """Ids with a ``*`` on the damaged ones, and the flags (:func:`damaged_flags`)."""
    hurt = damaged_flags(damaged, len(ids))
    return [f"{s}*" if d else s for s, d in zip(ids, hurt, strict=True)], hurt


def check_view(view: str) -> None:
    """Raise ValueError unless ``view`` is ``"front"`` or ``"side"``."""
    check_choice(view, "view", _VIEWS)


def shape_points(points, name: str, *, dim: int | None = None) -> np.ndarray:
    """At least 2 points of dimension 2 or 3 (``dim`` if given), as float64."""
    return check_points(points, name, dim=dim, min_points=2, finite=False)


def shape_mask(mask, n_points: int, name: str) -> np.ndarray | None:
    """None, or a bool mask of ``n_points`` entries (True = observed)."""
    return None if mask is None else check_mask(mask, (n_points,), name)


def mesh_faces(faces, dim: int, n_points: int) -> np.ndarray | None:
    """None, or integer triangles of a 3D shape with ``n_points`` points."""
    if faces is None:
        return None
    if dim != 3:
        raise ValueError("faces were given but the shapes are 2D; faces apply to 3D meshes only")
    return check_faces(faces, n_points, "faces", allow_empty=True, float_ok=False)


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
    pts = shape_points(points, "points")
    check_view(view)
    mask = shape_mask(mask, len(pts), "mask")
    faces = mesh_faces(faces, 3, len(pts)) if pts.shape[1] == 3 else None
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


def _wrap(text: str, width_in: float, chars_per_inch: float) -> str:
    """``text`` with each of its lines wrapped to ``width_in`` inches."""
    import textwrap

    width = max(20, int(width_in * chars_per_inch))
    return "\n".join(textwrap.fill(line, width) or line for line in text.split("\n"))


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
    note=None,
):
    """Draw ``panels`` (rows of (points, mask, colour) or None) on a grid laid out in inches.

    A panel may carry a fourth element, its own triangles (e.g. an original scan drawn beside
    shapes on the template's triangles); otherwise ``faces`` applies. ``note``: a line of
    explanation (e.g. of the marks) under the grid.
    """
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
    fig_w = left + n_cols * (w + gap)
    if title:  # wrapped to the figure's width (about 10 characters an inch at 12 pt)
        title = _wrap(title, fig_w, 10.0)
    top = 0.25 + 0.2 * (title.count("\n") + 1) if title else 0.05
    title_h = []
    for r in range(n_rows):
        lines = 0
        if col_titles is not None and col_titles[r] is not None:
            lines = max((str(t).count("\n") + 1 for t in col_titles[r] if t), default=0)
        title_h.append(0.05 + 0.17 * lines)
    if note:  # about 17 characters an inch at 7 pt
        note = _wrap(note, fig_w, 17.0)
    bottom = 0.1 + 0.125 * (note.count("\n") + 1) if note else 0.0
    fig_h = top + sum(title_h) + n_rows * (h + gap) + bottom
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
            pts, mask, colour = p[:3]
            draw_shape(
                ax,
                pts,
                faces=p[3] if len(p) > 3 else faces,
                mask=mask,
                view=view,
                color=colour,
                null_style=null_style,
                limits=limits,
                point_size=point_size,
            )
            if col_titles is not None and col_titles[r] is not None and col_titles[r][c]:
                ax.set_title(col_titles[r][c], fontsize=9, pad=2)
        if row_labels is not None and row_labels[r] and any(p is not None for p in row):
            # beside the row, also when its first panel is empty
            fig.text(
                (left - 0.04) / fig_w,
                (y + h / 2) / fig_h,
                row_labels[r],
                rotation=90,
                ha="right",
                va="center",
                fontsize=10,
            )
        y -= gap
    if title:
        fig.suptitle(title, fontsize=12, y=1 - 0.1 / fig_h, va="top")
    if note:
        fig.text(0.05 / fig_w, 0.06 / fig_h, note, fontsize=7, va="bottom")
    return _save(fig, path)
